# PPO on dynamic self-motion (self_motion_dynamic) for the emulated rig, from scratch on 20 %
# of the force range (a residual over zero: resolved_rate_self_motion, the task's thesis
# controller, leaves the length limits within 0.5 s under pneumatic actuation, s3 > 0.55 m in
# the simulator, s2 past the rig's hard limit on the emulator, so there is nothing to correct;
# the passive arm does not drift). Trained in the simulator on the
# rig scenario's distribution (the same as configs/agents/ppo_residual_tracking_rig.yml:
# pneumatic actuation, the emulator's hidden_ranges of masses, ke, kb, regulator gain and
# lag, 50 dB observation noise, no observation delay; README "Agents for the rig").
OctArm/SelfMotion-v0:
  n_envs: 16
  n_timesteps: !!float 6e4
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
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.5)"
  env_kwargs:
    level: dynamic
    actuation: pneumatic
    noise_snr_db: 50
    obs_delay_steps: 0
    mismatch: {mass: [0.85, 1.15], ke: [0.85, 1.15], kb: [0.85, 1.15],
               force_gain: [0.98, 1.02], time_constant: [0.8, 1.6]}
  env_wrapper:
    - octarm_gym.agents.residual_env.ResidualAction:
        residual_to: zero
        residual_scale: 0.2
octarm:
  algo: ppo
  eval_task: self_motion_dynamic
  eval_scenario: pneumatic
  eval_freq: 20000
  checkpoint_freq: 20000
