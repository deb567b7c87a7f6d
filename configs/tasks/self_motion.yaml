# OctArm/SelfMotion-v0 (thesis Chapter 4): keep the tip at its initial point while the
# shape moves toward a goal on the free variables (a point of the same self-motion manifold).
episode_seconds: 5.0
level: kinematic                # kinematic (spatial 2-section, velocities) | dynamic (planar 3-section, forces) | dynamic_3d (spatial 3-section, forces)
mode: general                   # kinematic level: cc (4.10) | cl (4.12) | co (4.14) | general (4.20)
init: random                    # random (seeded) | thesis (the fixed nominal shape below)
reward:
  # r = -( tip_weight (tip_drift / tip_scale)^2 + shape_weight (shape_error / shape_scale)^2
  #        + action_weight mean(a^2) )
  tip_weight: 1.0
  tip_scale: 0.02               # m
  shape_weight: 1.0
  shape_scale: 0.1              # shape_error is the RMS of (q - goal)/range over the goal variables
  action_weight: 0.01
goal:
  # the goal: walk from q(0) along the null space of the tip Jacobian (range-weighted,
  # restricted to the mode's free variables, with a Newton correction back to the tip) for a
  # random normalized distance; the goal variables are the free ones ("free"), or a random
  # non-empty subset of them each episode ("random_subset").
  distance: [0.1, 0.3]          # RMS of (goal - q0)/range
  n_steps: 10
  variables: free
  limit_margin: 0.1             # keep the goal this fraction of the range inside the limits
kinematic:
  # spatial 2-section, q = [s1, k1, phi1, s2, k2, phi2]; limits of s and k from the first two
  # sections of the planar model config, phi in [-pi, pi].
  qd_max: {s: 0.1, k: 2.0, phi: 0.5}   # action scale: m/s, 1/(m s), rad/s
  # Figure 4.7's tip [0, 0.5274, -0.0921] (thesis 4.3.4) reached with k1 = 5, k2 = 2,
  # phi1 = pi/2, phi2 = 0 and lengths solved for it (tip error < 1e-6 m).
  thesis_q: [0.4127964, 5.0, 1.5707963267948966, 0.3630601, 2.0, 0.0]
  # planar modes (cc, cl) use this planar shape for init: thesis
  thesis_q_planar: [0.38, 3.0, 0.0, 0.34, 4.0, 0.0]
  random_init:
    # planar modes: s ~ s0 (1 +- s_jitter), |k| ~ U(k_range) with random signs, phi = 0;
    # spatial modes: thesis_q + U(-1, 1) * [s_jitter * s, k_jitter, phi_jitter, ...]
    s_jitter: 0.1
    k_range: [2.0, 5.0]
    k_jitter: 0.5
    phi_jitter: 0.5
dynamic:
  # planar 3-section, generalized forces; initial shape at rest (qd = 0), bent and non-singular.
  thesis_q: [0.38, 2.0, 0.34, 2.5, 0.38, 3.0]
  random_init:
    s_jitter: 0.1                # s ~ s0 (1 +- s_jitter)
    k_range: [1.0, 3.5]          # |k| ~ U(k_range), random signs
    max_static_fraction: 0.8     # resample until the static holding force <= this * tau_max (goal too)
dynamic_3d:
  # spatial 3-section (SpatialPCC, q = [s, kx, ky] per section), 9 generalized forces; initial
  # shape at rest, bent out of every plane. thesis_q: |k| = 2, 2.5, 3 1/m in bending planes
  # at 0, 90 and 210 deg.
  thesis_q: [0.38, 2.0, 0.0, 0.34, 0.0, 2.5, 0.38, -2.598076211353316, -1.5]
  random_init:
    s_jitter: 0.1                # s ~ s0 (1 +- s_jitter)
    k_range: [1.0, 3.5]          # |k| ~ U(k_range) in a uniformly random bending plane
    max_static_fraction: 0.8     # resample until the static holding force <= this * tau_max (goal too)
