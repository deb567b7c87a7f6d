# OctArm/SpatialTracking-v0 (thesis Chapter 3 in 3-D): the spatial 3-section arm
# (octarm_gym.model.SpatialPCC, 9 DOF in curvature-vector coordinates
# q = [s1, kx1, ky1, s2, kx2, ky2, s3, kx3, ky3]), generalized forces, track a desired
# configuration trajectory q_d(t) (envs/trajectories.py). Limits: s_min <= s <= s_max and
# |k| = sqrt(kx^2 + ky^2) <= k_max per section (configs/model/octarm.yaml).
episode_seconds: 10.0
trajectory: whirl               # whirl (3-D, on (3.24)) | thesis_sim (3.24) | thesis_exp (3.25) in the X-Z plane | sines | steps
# initial state: q(0) = q_d(0) + offset, offset_i ~ U(-1, 1) * init_offset * (q_max - q_min)_i,
# qd(0) = qd_d(0) (the curvature range of kx, ky is [-k_max, k_max]).
init_offset: 0.02
reward:
  # cost = sum_i w_i (e_i / (error_scale * range_i))^2 / sum_i w_i + action_weight * mean(a^2)
  # e = q_d - q (9), range = q_max - q_min, a the action in [-1, 1]; reward = 1 / (1 + cost).
  weights: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  error_scale: 0.05
  action_weight: 0.01
# Bounds of the reference channels (kx, ky use the k entry).
qd_ref_max: {s: 1.0, k: 50.0}        # m/s, 1/(m s)
qdd_ref_max: {s: 20.0, k: 500.0}     # m/s^2, 1/(m s^2)
trajectories:
  whirl:
    rate_hz: 0.125                   # turns per second of every bending plane (pi/4 rad/s, the rate of (3.25))
  sines:
    # per component (s, kx, ky) as for ConfigTracking; |kx|, |ky| <= 0.5 k_max keeps
    # |k| <= 0.71 k_max inside the disk limit.
    n_components: 3
    frequency_hz: [0.05, 0.5]
    range_fraction: {s: 0.6, k: 0.5}
  steps:
    hold_seconds: [1.0, 2.0]
    transition_seconds: 0.5
    range_fraction: {s: 0.5, k: 0.4}
