# Residual PPO on teleoperation: a bounded correction of the thesis's slave controller
# (teleop_feedback_linearization, (5.13)-(5.37)), at the leaderboard's 1 kHz.
OctArm/Teleop-v0:
  n_envs: 16
  n_timesteps: !!float 4e5
  policy: MlpPolicy
  normalize: true
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  clip_range: 0.2
  ent_coef: 0.0
  # tiny exploration: teleop_feedback_linearization rides on the s1 length limit, and white
  # action noise of 0.5 % of tau_max at 1 kHz already ends its episodes within ~1 s
  # ("left limits: s1 < s_min"): with exploration noise of e^-2 * 2 % = 0.27 % of tau_max the
  # training episodes still crashed within 0.7-3 s (the termination penalty swamped the
  # return), so the noise is e^-4 * 2 % = 0.04 % of tau_max
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-4.0)"
  env_kwargs:
    control_hz: 1000
  env_wrapper:
    - octarm_gym.agents.residual_env.ResidualAction:
        residual_to: teleop_feedback_linearization
        residual_scale: 0.02            # 2 % of tau_max: FL rides on the s1 limit
octarm:
  algo: ppo
  eval_task: teleop
  eval_freq: 100000
  eval_episodes: 3
  eval_episode_seconds: 4.0
  checkpoint_freq: 50000
