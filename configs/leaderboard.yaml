# The leaderboard of `octarm leaderboard` (apps/leaderboard/config.py validates it).
# Every (task, scenario, policy) cell runs the same episodes: episode i resets its env with
# seed seeds[i], so the initial state, the trajectory's randomization, the sampled plant
# mismatch and the sensor noise are the same for every policy.

# fixed seed list; a cell runs the first `episodes` of them (--seeds / --episodes override)
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
# the evaluation during training (checkpoint selection, `--checkpoint best`) runs the first
# octarm.eval_episodes of these, disjoint from the test seeds above (checked on load)
validation_seeds: [1000, 1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009]
episodes: 10
episode_seconds: 10.0            # simulated seconds per episode (the env's episode_seconds)
bootstrap:                       # confidence interval of the mean over episodes
  confidence: 0.95
  resamples: 1000
  seed: 0
  min_episodes: 5                # fewer episodes: mean and std only
curve_points: 200                # samples of each episode's error curve kept for the plots

# name -> gymnasium.make(env_id, **kwargs); rank_by: the metric each table sorts by (after
# the failure rate; definitions in apps/leaderboard/metrics.py); scenarios: the ones
# that apply to the task (default: all)
tasks:
  tracking_sines:
    env_id: OctArm/ConfigTracking-v0
    kwargs: {trajectory: sines}
    rank_by: rms_config_error
  tracking_thesis:               # trajectory (3.24) of the thesis simulations, at its 1 kHz loop rate
    env_id: OctArm/ConfigTracking-v0
    kwargs: {trajectory: thesis_sim, control_hz: 1000}
    rank_by: rms_config_error
  self_motion_kinematic:          # spatial 2-section, configuration-velocity actions (4.20)
    env_id: OctArm/SelfMotion-v0
    kwargs: {level: kinematic, mode: general}
    rank_by: return              # drift and shape goal together (a passive arm has no drift)
    scenarios: [nominal, noise]  # no dynamics: no plant mismatch, no actuators
  self_motion_dynamic:            # planar 3-section, generalized forces
    env_id: OctArm/SelfMotion-v0
    kwargs: {level: dynamic}
    rank_by: return
  teleop:                        # trajectory (5.36) at the thesis's 1 kHz loop rate, a seeded random start
    env_id: OctArm/Teleop-v0
    kwargs: {control_hz: 1000}
    rank_by: rms_e2
  teleop_random:                 # a seeded random smooth operator trajectory: the seeds count
    env_id: OctArm/Teleop-v0
    kwargs: {control_hz: 1000, trajectory: random}
    rank_by: rms_e2
  reach:                         # tip to a seeded target past two obstacles (planar, forces)
    env_id: OctArm/Reach-v0
    kwargs: {n_obstacles: 2}
    rank_by: rms_tip_error       # how fast and how close (contact is a failure)
  reach_3d:                      # the same on the spatial arm (SpatialPCC, 9 DOF), 3-D spheres
    env_id: OctArm/Reach-v0
    kwargs: {n_obstacles: 2, spatial: true}
    rank_by: rms_tip_error
  spatial_tracking:              # the 9-DOF arm: bending planes turning on (3.24)'s shape
    env_id: OctArm/SpatialTracking-v0
    kwargs: {trajectory: whirl}
    rank_by: rms_config_error
  self_motion_dynamic_3d:        # the spatial 3-section arm, 9 generalized forces, tip held in 3-D
    env_id: OctArm/SelfMotion-v0
    kwargs: {level: dynamic_3d}
    rank_by: return
    scenarios: [nominal, mismatch, noise]  # pneumatic runs too, left out to keep the board short

# name -> env kwargs merged over the task's kwargs
scenarios:
  nominal: {}
  mismatch:                      # plant parameters scaled per episode, uniform in [low, high]
    mismatch: {mass: [0.8, 1.2], ke: [0.8, 1.2], kb: [0.8, 1.2]}
  noise:                         # sensor noise on the observation
    noise_snr_db: 40
  pneumatic:                     # actuator lag and saturation
    actuation: pneumatic
  # the emulated rig (hardware/rig_env.py), only on the tasks the hardware layer runs: each
  # policy through the deploy stack (encoder counts, the velocity filter, the allocation to
  # regulator voltages, the safety supervisor, an in-process link) against the lockstep
  # emulator, whose plant is the nominal one changed by a hidden calibration drawn from the
  # episode's seed (hidden: seed) within the hidden_ranges of configs/hardware/emulator.yaml;
  # the baselines run with the calibration's policy_defaults, as `octarm deploy` runs them.
  # A safety stop is a failure ("safety stop (hard_limit): ..."). episodes: at most this many
  # episodes per rig cell: a 10 s rig episode costs 2-6 s on an idle machine, minutes on a
  # loaded one (README "Sim-to-real").
  rig:
    rig: {episodes: 5, hidden: seed, calibration: octarm, emulator: {}}

# names of the policy registry (the baselines: baselines/registry.py); a policy
# runs only on the tasks it applies to. overrides: keyword arguments of its factory.
policies:
  computed_torque_pd: {overrides: {}}
  sliding_mode: {overrides: {}}
  sliding_mode_boundary_layer: {overrides: {}}
  computed_torque_pd_lag_comp: {overrides: {}}              # pneumatic lag compensated
  sliding_mode_boundary_layer_lag_comp: {overrides: {}}
  computed_torque_pid: {overrides: {}}                      # integral action (rig's static force error)
  mpc: {overrides: {}}                                      # nonlinear MPC, planar tracking only (solves at 100 Hz)
  teleop_feedback_linearization: {overrides: {}}
  teleop_feedback_linearization_margin: {overrides: {}}       # with a joint-limit margin (guard_margin)
  resolved_rate_self_motion: {overrides: {}}
  resolved_rate_reach: {overrides: {}}
  zero: {overrides: {}}
  random: {overrides: {}}

# --quick: a few seconds per task (README's first command)
# learned agents ranked beside the policies (kind: trained), each on the tasks whose env fits
# its training env: shipped reference agents (agents/zoo/<name>, trained from
# configs/agents/<name>.yml; README "Learned agents") or run directories / .onnx files
# relative to this file. `octarm leaderboard --no-trained` leaves them out.
trained: [ppo_residual_tracking, ppo_tracking, ppo_residual_self_motion_dynamic, ppo_residual_teleop,
          ppo_residual_tracking_rig, ppo_self_motion_dynamic_rig]

quick:
  seeds: [0]
  episode_seconds: 2.0

# extra tables of leaderboard.md (rows side by side, in the order given)
comparisons:
  thesis_chapter3:
    title: "Thesis Chapter 3: sliding mode vs computed-torque PD, nominal and mismatched"
    task: tracking_thesis
    policies: [sliding_mode, sliding_mode_boundary_layer, computed_torque_pd]
    scenarios: [nominal, mismatch]
