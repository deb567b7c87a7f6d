# Search space of `octarm tune` for PPO (the default for configs with octarm.algo: ppo).
# Keys as for `octarm train --set` (a hyperparameter of the env block, policy_kwargs.x,
# octarm.x); each with a distribution Optuna samples from:
#   {type: float, low: A, high: B, log: true|false, step: S}
#   {type: int, low: A, high: B, log: true|false, step: S}
#   {type: categorical, choices: [any YAML values]}
# The ranges follow rl-zoo3's PPO sampler (rl_zoo3/hyperparams_opt.py), narrowed to the
# OctArm tasks' 100 Hz control (gamma, gae_lambda) and to our small exploration noise.
learning_rate: {type: float, low: 1.0e-5, high: 2.0e-3, log: true}
n_steps: {type: categorical, choices: [64, 128, 256, 512]}
batch_size: {type: categorical, choices: [128, 256, 512, 1024]}
n_epochs: {type: int, low: 3, high: 20}
gamma: {type: categorical, choices: [0.95, 0.98, 0.99, 0.995]}
gae_lambda: {type: categorical, choices: [0.9, 0.95, 0.98]}
clip_range: {type: categorical, choices: [0.1, 0.2, 0.3]}
ent_coef: {type: float, low: 1.0e-8, high: 1.0e-2, log: true}
max_grad_norm: {type: float, low: 0.3, high: 2.0}
policy_kwargs.log_std_init: {type: float, low: -3.0, high: -0.5}
policy_kwargs.net_arch:
  type: categorical
  choices:
    - {pi: [64, 64], vf: [64, 64]}
    - {pi: [128, 128], vf: [128, 128]}
    - {pi: [256, 256], vf: [256, 256]}
