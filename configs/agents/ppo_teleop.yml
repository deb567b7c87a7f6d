# PPO on teleoperation (thesis Chapter 5): the slave tip follows the master's. At the
# leaderboard teleop task's 1 kHz loop rate (an agent acts only at the rate it was trained
# at), so 10 s episodes are 10 000 steps: gamma 0.995 looks ~0.2 s ahead.
OctArm/Teleop-v0:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: true
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 5e-4
  clip_range: 0.2
  ent_coef: 0.0
  # tiny exploration: teleop_feedback_linearization rides on the s1 length limit, and white
  # action noise of 0.5 % of tau_max at 1 kHz already ends its episodes within ~1 s
  # ("left limits: s1 < s_min"); larger noise makes every training episode a crash
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-3.0)"
  env_kwargs:
    control_hz: 1000
octarm:
  algo: ppo
  eval_task: teleop
  eval_freq: 100000
  eval_episodes: 3
  eval_episode_seconds: 4.0       # 4000 steps per evaluation episode at 1 kHz
  checkpoint_freq: 50000
