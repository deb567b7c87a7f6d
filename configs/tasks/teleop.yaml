# OctArm/Teleop-v0 (thesis Chapter 5): the 2-link master follows the operator trajectory
# x_d(t) under its feedback-linearizing controller (5.8)-(5.9); the agent drives the planar
# 3-section slave so that its tip follows the master's, e2 = x_master - x_slave (5.12).
episode_seconds: 10.0
trajectory: thesis              # thesis (5.36) | random (smooth sum of sines)
master_gains: {k1: 3.0, k2: 10.0}     # (5.35)
master_model: analytic          # analytic: exact closed loop (5.11); simulated: integrate (5.1) under (5.8)-(5.9)
master_elbow: up                # inverse-kinematics branch of the master's initial configuration
init: random                    # random (seeded start, random_init below) | thesis (the fixed start of Ch. 5)
master_offset: [0.02, -0.02]    # m, init: thesis: initial master tip = x_d(0) + offset, at rest (e1 decays)
k_y: 1.0                        # (5.35), y_a = exp(-k_y beta) (5.25)
random_init:
  # init: random: s = s0 (1 + U(-1, 1) s_jitter), k = U(-1, 1) k_jitter, master offset
  # U(-1, 1) * master_offset per axis (an explicit master_offset kwarg fixes it instead)
  s_jitter: 0.05
  k_jitter: 0.5                 # 1/m (the thesis controller handles all such starts)
  master_offset: [0.03, 0.03]   # m
slave_init:
  # init: thesis. The thesis starts the slave at rest "with the section curvatures set near 0":
  # s = s0 (1 + U(-1, 1) s_jitter), k = k0 + U(-1, 1) k_jitter.
  k0: 0.01
  k_jitter: 0.0
  s_jitter: 0.0
reward:
  # r = 1 / (1 + cost) (envs/README.md "Rewards"),
  # cost = (|e2| / e2_scale)^2 + beta_weight * max(0, 1 - beta / beta_min)^2 + action_weight * mean(a^2):
  # the manipulability beta (5.37) costs only below beta_min (the straight arm has beta = 0.69;
  # the thesis controller keeps beta >= 0.6), so perfect tracking costs nothing.
  e2_scale: 0.02                # m
  beta_min: 0.3
  beta_weight: 1.0
  action_weight: 0.01
trajectories:
  random:
    # x_d = center + per axis a sum of n_components sines, log-uniform frequencies, random
    # phases, total amplitude <= amplitude per axis.
    center: [0.0, 1.0]
    amplitude: [0.1, 0.08]
    n_components: 3
    frequency_hz: [0.03, 0.3]
# Bounds of the master channels of the observation.
xd_master_max: 2.0              # m/s
xdd_master_max: 20.0            # m/s^2
