# `octarm reproduce chapter4`: thesis Chapter 4 self-motion (Figures 4.4-4.7) re-run through
# OctArm/SelfMotion-v0 at the kinematic level (spatial 2-section arm, q = [s1, k1, phi1, s2,
# k2, phi2]); the baseline resolved_rate_self_motion sees observations only. Each case starts
# from `q0` (reset option) and drives the shape toward the env's goal on the same self-motion
# manifold (seeded), the tip held at its initial point.
env_id: OctArm/SelfMotion-v0
control_hz: 100
seed: 0
goal_distance: [0.25, 0.25]     # RMS normalized walk length of the env's goal (env config goal.distance)
snapshots: 6                    # time-lapse panels, clockwise from the top left as in the thesis
baseline: resolved_rate_self_motion
overrides: {k_goal: 0.6}          # of the baseline's YAML defaults: a slower approach spreads the motion over the episode
compare_first_order: true       # also run corrector_iterations = 0 (the plain xdot = -K e law) for its drift
cases:
  # figure -> mode, initial configuration, durations [s]
  fig4_4:
    mode: cc                    # (4.10) constant 2nd-section curvature: self-motion by extension
    title: "Planar self-motion due to extension (2nd-section curvature held, (4.10))"
    q0: [0.38, 3.0, 0.0, 0.34, 4.0, 0.0]
    seconds: 5.0
    quick_seconds: 1.0
  fig4_5:
    mode: cl                    # (4.12) constant 2nd-section length: self-motion by bending
    title: "Planar self-motion due to bending (2nd-section length held, (4.12))"
    q0: [0.38, 3.0, 0.0, 0.34, 4.0, 0.0]
    seconds: 5.0
    quick_seconds: 1.0
  fig4_6:
    mode: co                    # (4.14) constant 2nd-section orientation
    title: "Spatial self-motion, 2nd-section orientation held ((4.14))"
    q0: [0.40, 4.0, 0.6, 0.34, 2.5, 0.8]
    seconds: 5.0
    quick_seconds: 1.0
  fig4_7:
    mode: general               # (4.20) K_cc psi_ccN + K_cl psi_clN + K_co psi_coN
    title: "Unconstrained spatial self-motion ((4.20))"
    # q0 solved by least squares so that the tip is the thesis's [0, 0.5274, -0.0921] (4.3.4),
    # starting from this guess (Figure 4.7 shows a strongly bent arm, base at the origin):
    tip: [0.0, 0.5274, -0.0921]
    q0_guess: [0.38, 5.0, 1.5707963267948966, 0.34, 2.0, 0.0]
    seconds: 5.0
    quick_seconds: 1.0
