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
  learning_rate: 3.0e-05
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)
  env_kwargs: {control_hz: 1000}
  env_wrapper:
  - octarm_gym.agents.residual_env.ResidualAction: {residual_to: teleop_feedback_linearization_margin,
      residual_scale: 0.01}
octarm: {algo: ppo, seed: 0, device: cpu, torch_threads: 1, torch_mkldnn: false, checkpoint_freq: 50000,
  keep_checkpoints: 2, eval_freq: 100000, eval_episodes: 5, eval_task: teleop, eval_scenario: nominal,
  eval_episode_seconds: 4.0, log_interval: null, tensorboard: true, description: ''}
