# Residual PPO on teleoperation: a bounded correction of the thesis's slave controller with a
# joint-limit margin (teleop_feedback_linearization_margin: (5.13)-(5.37) with guard_margin),
# at the leaderboard's 1 kHz.
OctArm/Teleop-v0:
  n_envs: 16
  n_timesteps: !!float 6e5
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
  # exploration noise e^-2.5 * 5 % = 0.41 % of tau_max: the law without the margin rides on
  # the s1 length limit, and white action noise of 0.5 % of tau_max ended 6/10 of its
  # validation episodes within 0.4-4.2 s; with the margin none ended (README "Learned agents")
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-2.5)"
  env_kwargs:
    control_hz: 1000
  env_wrapper:
    - octarm_gym.agents.residual_env.ResidualAction:
        residual_to: teleop_feedback_linearization_margin
        residual_scale: 0.05            # 5 % of tau_max
octarm:
  algo: ppo
  eval_task: teleop
  eval_freq: 100000
  eval_episodes: 5
  eval_episode_seconds: 4.0
  checkpoint_freq: 50000
