"""Learned agents: train stable-baselines3 algorithms from configs, load, export.

- configs: :func:`~octarm_gym.agents.config.load_agent_config` (``configs/agents/*.yml``,
  rl-zoo3's hyperparameter format);
- training: :func:`~octarm_gym.agents.train.train` (a run directory, crash-safe
  checkpoints, resume, injected evaluators and callbacks);
- policies: :func:`load_policy` (a run directory or an exported ``.onnx`` file) ->
  ``predict(observation, state=None, episode_start=None, deterministic=True) ->
  (action, state)`` and ``reset()``, like the baselines;
- export: :func:`~octarm_gym.agents.export.export_policy` (ONNX, TorchScript).

Names are imported on first use, so ``import octarm_gym.agents`` (and loading an ONNX
policy) does not import torch.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "load_agent_config": "octarm_gym.agents.config",
    "AgentConfig": "octarm_gym.agents.config",
    "train": "octarm_gym.agents.train",
    "TrainResult": "octarm_gym.agents.train",
    "load_policy": "octarm_gym.agents.policy",
    "load_run_policy": "octarm_gym.agents.policy",
    "TrainedPolicy": "octarm_gym.agents.policy",
    "OnnxPolicy": "octarm_gym.agents.onnx_policy",
    "export_policy": "octarm_gym.agents.export",
    "Evaluation": "octarm_gym.agents.callbacks",
    "combine_residual": "octarm_gym.agents.residual",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'octarm_gym.agents' has no attribute {name!r}")
