# PPO on dynamic self-motion (thesis Chapter 4, planar 3-section arm, generalized forces):
# hold the tip while the shape moves to its goal. The leaderboard's self_motion_dynamic.
OctArm/SelfMotion-v0:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: true
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 5e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-2.0)"
  env_kwargs:
    level: dynamic
octarm:
  algo: ppo
  eval_task: self_motion_dynamic
  eval_freq: 100000
  checkpoint_freq: 50000
