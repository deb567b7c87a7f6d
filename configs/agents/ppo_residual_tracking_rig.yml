# Residual PPO on configuration tracking (tracking_sines) for the emulated rig: a bounded
# correction of computed_torque_pid (the PD with the plant-error feedback: the rig's default
# PD, configs/hardware/octarm.yaml), trained in the simulator on the rig scenario's
# distribution (README "Agents for the rig"):
# - pneumatic actuation (the 50 ms pressure lag, one-sided extensor forces);
# - the emulator's hidden plant (configs/hardware/emulator.yaml hidden_ranges): masses, ke,
#   kb in [0.85, 1.15], the lag 0.04-0.08 s as a time_constant factor [0.8, 1.6] on the
#   nominal 0.05 s, the regulator gain 0.95-1.05 as the actuator's force_gain (it scales the
#   bias pressure too: the base's force integral holds it); the nominal damping is zero, so
#   the rig's added damping has no mismatch factor here;
# - sensing as observation noise: 50 dB (1 mm on the lengths, 0.006 1/m on the curvatures;
#   the encoders' 20 um counts and the velocity filter are below that);
# - latency: none (obs_delay_steps 0). The rig's 1-1.5 ms command latency and the velocity
#   filter's 2.9 ms lag are under one 10 ms control step.
# The checkpoint is chosen on the rig scenario itself, on the validation seeds (eval_scenario).
OctArm/ConfigTracking-v0:
  n_envs: 16
  n_timesteps: !!float 4e5
  policy: MlpPolicy
  normalize: true
  n_steps: 256                    # x 16 envs = 4096 steps per update
  batch_size: 1024
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.5)"
  env_kwargs:
    trajectory: sines
    actuation: pneumatic
    noise_snr_db: 50
    obs_delay_steps: 0
    mismatch: {mass: [0.85, 1.15], ke: [0.85, 1.15], kb: [0.85, 1.15],
               force_gain: [0.95, 1.05], time_constant: [0.8, 1.6]}
  env_wrapper:
    - octarm_gym.agents.residual_env.ResidualAction:
        residual_to: computed_torque_pid
        residual_scale: 0.2
octarm:
  algo: ppo
  eval_task: tracking_sines
  eval_scenario: rig
  eval_freq: 20000
  checkpoint_freq: 20000
