"""Residual actions: the agent's action added to a baseline's, ``clip(a_base + scale * a, -1, 1)``.

A residual agent starts from a working controller (e.g. ``computed_torque_pd``) and learns a
bounded correction of it, so that its random exploration early in training perturbs a
closed loop instead of crashing the undamped arm. The one combination :func:`combine_residual`
is used by the training wrappers (``octarm_gym.agents.residual_env``) and by every loaded
policy (SB3 run, ONNX file), so a trained agent acts exactly as it was trained.

This module imports neither torch nor stable-baselines3 (the ONNX policy uses it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from octarm_gym.envs.interfaces import TaskEnv

__all__ = ["ResidualSpec", "ResidualController", "combine_residual", "RESIDUAL_WRAPPER"]

# the rl-zoo3 ``env_wrapper`` entry naming the residual (configs/agents/*_residual_*.yml)
RESIDUAL_WRAPPER = "octarm_gym.agents.residual_env.ResidualAction"


@dataclass(frozen=True)
class ResidualSpec:
    """The baseline ``residual_to`` (a name of ``octarm_gym.baselines.registry``) and the
    scale of the agent's part, ``residual_scale`` (> 0, in action units)."""

    residual_to: str
    residual_scale: float

    def to_dict(self) -> dict[str, Any]:
        return {"residual_to": self.residual_to, "residual_scale": self.residual_scale}


def combine_residual(agent_action: np.ndarray, base_action: np.ndarray, scale: float,
                     low: np.ndarray | float = -1.0, high: np.ndarray | float = 1.0
                     ) -> np.ndarray:
    """``clip(base_action + scale * agent_action, low, high)`` (shapes broadcast)."""
    a = np.asarray(base_action, dtype=np.float64) + scale * np.asarray(agent_action,
                                                                      dtype=np.float64)
    return np.clip(a, low, high)


class ResidualController:
    """The baseline of a :class:`ResidualSpec`, built for ``env``, and the combination.

    ``base_action(obs, episode_start)`` is the baseline's deterministic action for a batch
    ``(B, obs_dim)`` (``episode_start`` ``(B,)`` restarts per-episode baseline state);
    ``combine(agent_action, base_action)`` applies :func:`combine_residual` within the
    env's action box.
    """

    def __init__(self, spec: ResidualSpec, env: TaskEnv) -> None:
        from octarm_gym.baselines.registry import make_baseline

        self.spec = spec
        self.baseline = make_baseline(spec.residual_to, env)
        space = getattr(env, "single_action_space", None) or env.action_space
        self.low = np.asarray(space.low, dtype=np.float64)
        self.high = np.asarray(space.high, dtype=np.float64)

    def base_action(self, obs: np.ndarray, episode_start: np.ndarray | None = None
                    ) -> np.ndarray:
        action, _ = self.baseline.predict(obs, episode_start=episode_start, deterministic=True)
        return np.asarray(action, dtype=np.float64)

    def combine(self, agent_action: np.ndarray, base_action: np.ndarray) -> np.ndarray:
        return combine_residual(agent_action, base_action, self.spec.residual_scale,
                                self.low, self.high)

    def reset(self) -> None:
        reset = getattr(self.baseline, "reset", None)
        if reset is not None:
            reset()
