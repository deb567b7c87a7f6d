OctArm/Teleop-v0:
  n_envs: 16
  n_timesteps: 400000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 0.0001
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-4.0)
  env_kwargs: {control_hz: 1000}
  env_wrapper:
  - octarm_gym.agents.residual_env.ResidualAction: {residual_to: teleop_feedback_linearization,
      residual_scale: 0.02}
octarm: {algo: ppo, seed: 0, device: cpu, torch_threads: 1, torch_mkldnn: false, checkpoint_freq: 50000,
  keep_checkpoints: 2, eval_freq: 100000, eval_episodes: 3, eval_task: teleop, eval_scenario: nominal,
  eval_episode_seconds: 4.0, log_interval: null, tensorboard: true, description: ''}
