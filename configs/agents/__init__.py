"""Agent training configs (rl-zoo3 hyperparameter format), one per (algorithm, task)."""
