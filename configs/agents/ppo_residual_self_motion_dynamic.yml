# Residual PPO on dynamic self-motion: a bounded correction of the resolved-rate self-motion
# controller (thesis (4.5)-(4.20) with computed torque on top).
OctArm/SelfMotion-v0:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: true
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)"
  env_kwargs:
    level: dynamic
  env_wrapper:
    - octarm_gym.agents.residual_env.ResidualAction:
        residual_to: resolved_rate_self_motion
        residual_scale: 0.1
octarm:
  algo: ppo
  eval_task: self_motion_dynamic
  eval_freq: 100000
  checkpoint_freq: 50000
