OctArm/ConfigTracking-v0:
  n_envs: 16
  n_timesteps: 400000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.5)
  env_kwargs:
    trajectory: sines
    actuation: pneumatic
    noise_snr_db: 50
    obs_delay_steps: 0
    mismatch:
      mass: [0.85, 1.15]
      ke: [0.85, 1.15]
      kb: [0.85, 1.15]
      force_gain: [0.95, 1.05]
      time_constant: [0.8, 1.6]
  env_wrapper:
  - octarm_gym.agents.residual_env.ResidualAction: {residual_to: computed_torque_pid,
      residual_scale: 0.2}
octarm: {algo: ppo, seed: 0, device: cpu, torch_threads: 1, torch_mkldnn: false, checkpoint_freq: 20000,
  keep_checkpoints: 2, eval_freq: 20000, eval_episodes: 5, eval_task: tracking_sines,
  eval_scenario: rig, eval_episode_seconds: null, log_interval: null, tensorboard: true,
  description: ''}
