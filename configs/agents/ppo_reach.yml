# PPO on reaching (OctArm/Reach-v0): tip to a seeded target past two obstacles, planar
# 3-section arm, generalized forces. The leaderboard's reach task. rl-zoo3 hyperparameter
# format (the octarm block is ours):
#   octarm train ppo_reach
#   python -m rl_zoo3.train --gym-packages octarm_gym --env OctArm/Reach-v0 \
#       --algo ppo --conf-file configs/agents/ppo_reach.yml
OctArm/Reach-v0:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: true                 # VecNormalize: observations and rewards
  n_steps: 256                    # x 16 envs = 4096 steps per update
  batch_size: 1024
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 5e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  # small exploration noise (std e^-2 = 0.14): full-scale actions leave the limits in ~30 ms,
  # and contact with an obstacle ends the episode with the termination penalty
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-2.0)"
  env_kwargs:
    n_obstacles: 2
octarm:
  algo: ppo
  eval_task: reach
  eval_freq: 100000
  checkpoint_freq: 50000
  description: "PPO from scratch on Reach-v0 (two obstacles)"
