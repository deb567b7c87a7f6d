# OctArm/ConfigTracking-v0 (thesis Chapter 3): planar 3-section arm, generalized forces,
# track a desired configuration trajectory q_d(t) (envs/trajectories.py).
episode_seconds: 10.0
trajectory: thesis_sim          # thesis_sim (3.24) | thesis_exp (3.25) | sines | steps
# initial state: q(0) = q_d(0) + offset, offset_i ~ U(-1, 1) * init_offset * (q_max - q_min)_i,
# qd(0) = qd_d(0). 0 starts exactly on the trajectory.
init_offset: 0.02
reward:
  # r = -( sum_i w_i (e_i / (error_scale * range_i))^2 / sum_i w_i + action_weight * mean(a^2) )
  # e = q_d - q, range = q_max - q_min, a the action in [-1, 1].
  weights: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  error_scale: 0.05
  action_weight: 0.01
# Bounds of the reference channels of the observation (random trajectories are scaled
# to respect them; the thesis trajectories are far inside).
qd_ref_max: {s: 1.0, k: 50.0}        # m/s, 1/(m s)
qdd_ref_max: {s: 20.0, k: 500.0}     # m/s^2, 1/(m s^2)
trajectories:
  sines:
    # per DOF: offset + sum of n_components sines with log-uniform frequencies, random
    # phases; offset +- amplitude stays in the central range_fraction of [q_min, q_max].
    n_components: 3
    frequency_hz: [0.05, 0.5]
    range_fraction: {s: 0.6, k: 0.5}
  steps:
    # smoothed steps: hold a level for hold_seconds, move to a new random level with a
    # quintic (minimum-jerk) transition of transition_seconds; levels uniform in the
    # central range_fraction of the limits; all DOFs switch together.
    hold_seconds: [1.0, 2.0]
    transition_seconds: 0.5
    range_fraction: {s: 0.5, k: 0.4}
