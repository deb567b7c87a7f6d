OctArm/SelfMotion-v0:
  n_envs: 16
  n_timesteps: 1000000.0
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
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)
  env_kwargs: {level: dynamic}
  env_wrapper:
  - octarm_gym.agents.residual_env.ResidualAction: {residual_to: resolved_rate_self_motion,
      residual_scale: 0.1}
octarm: {algo: ppo, seed: 0, device: cpu, torch_threads: 1, torch_mkldnn: false, checkpoint_freq: 50000,
  keep_checkpoints: 2, eval_freq: 100000, eval_episodes: 5, eval_task: self_motion_dynamic,
  eval_scenario: nominal, eval_episode_seconds: null, log_interval: null, tensorboard: true,
  description: ''}
