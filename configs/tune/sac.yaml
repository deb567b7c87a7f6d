# Search space of `octarm tune` for SAC (the default for configs with octarm.algo: sac).
# Format: see ppo.yaml. Ranges after rl-zoo3's SAC sampler (rl_zoo3/hyperparams_opt.py).
learning_rate: {type: float, low: 1.0e-5, high: 1.0e-3, log: true}
batch_size: {type: categorical, choices: [64, 128, 256, 512]}
gamma: {type: categorical, choices: [0.95, 0.98, 0.99, 0.995]}
tau: {type: categorical, choices: [0.005, 0.01, 0.02, 0.05]}
train_freq: {type: categorical, choices: [1, 4, 8, 16]}
gradient_steps: {type: categorical, choices: [1, 4, 8, 16]}
learning_starts: {type: categorical, choices: [1000, 5000, 10000]}
policy_kwargs.net_arch:
  type: categorical
  choices: [[64, 64], [256, 256], [400, 300]]
