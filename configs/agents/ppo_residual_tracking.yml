# Residual PPO on configuration tracking (tracking_sines): the agent's action, scaled by
# residual_scale, is added to computed-torque PD's (clipped to the action box). The PD loop
# keeps exploration from crashing the arm; the agent learns a bounded correction, e.g. for
# the model mismatch PD suffers from. rl-zoo3 builds the same residual from env_wrapper:
#   python -m rl_zoo3.train --gym-packages octarm_gym --env OctArm/ConfigTracking-v0 \
#       --algo ppo --conf-file configs/agents/ppo_residual_tracking.yml
OctArm/ConfigTracking-v0:
  n_envs: 16
  n_timesteps: !!float 5e6         # the shipped agent (agents/zoo): ~15 min at 5,500 steps/s
  policy: MlpPolicy
  normalize: true
  n_steps: 256                    # x 16 envs = 4096 steps per update
  batch_size: 1024
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)"
  env_kwargs:
    trajectory: sines
    mismatch: true                # train on the per-episode plant mismatch of the leaderboard
  env_wrapper:
    - octarm_gym.agents.residual_env.ResidualAction:
        residual_to: computed_torque_pd
        residual_scale: 0.2
octarm:
  algo: ppo
  eval_task: tracking_sines
  eval_scenario: mismatch
  eval_freq: 100000
  checkpoint_freq: 50000
