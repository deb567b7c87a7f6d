# Residual SAC on configuration tracking (tracking_sines), the off-policy reference agent.
# Speed on 2 CPU cores: 8 batched envs give 8 transitions per env step, and one gradient
# step per env step (train_freq 1, gradient_steps 1) is one update per 8 transitions, about
# 8x the throughput of SAC's default one-update-per-transition (which ran at ~30 steps/s).
OctArm/ConfigTracking-v0:
  n_envs: 8
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  buffer_size: 200000             # the whole run: the checkpoint's replay buffer stays small
  learning_starts: 2000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  gamma: 0.98
  tau: 0.01
  learning_rate: !!float 5e-4
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-2.0)"
  env_kwargs:
    trajectory: sines
    mismatch: true
  env_wrapper:
    - octarm_gym.agents.residual_env.ResidualAction:
        residual_to: computed_torque_pd
        residual_scale: 0.2
octarm:
  algo: sac
  eval_task: tracking_sines
  eval_scenario: mismatch
  eval_freq: 40000
  checkpoint_freq: 20000
