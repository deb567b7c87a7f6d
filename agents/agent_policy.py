"""The one ``predict`` of a loaded agent, shared by :class:`~octarm_gym.agents.policy.TrainedPolicy`
(a run directory, torch) and :class:`~octarm_gym.agents.onnx_policy.OnnxPolicy` (onnxruntime)."""

from __future__ import annotations

from typing import Any

import numpy as np

from octarm_gym.agents.residual import ResidualController

__all__ = ["AgentPolicy"]


class AgentPolicy:
    """The ``predict`` of a loaded agent (:class:`~octarm_gym.envs.interfaces.Policy`): the
    observation check, the network's action (:meth:`act`, per subclass), a residual agent's
    baseline added (:meth:`ResidualController.combine`), the action in :attr:`action_dtype`.

    Subclasses set ``obs_dim``, ``residual`` (None: a plain agent) and ``action_dtype``.
    """

    name = "agent"
    obs_dim: int
    residual: ResidualController | None = None
    action_dtype: Any = np.float32

    def act(self, batch: np.ndarray, deterministic: bool) -> np.ndarray:
        """The network's actions ``(B, action_dim)`` for raw observations ``(B, obs_dim)``."""
        raise NotImplementedError

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=np.float64)
        if obs.ndim not in (1, 2) or obs.shape[-1] != self.obs_dim:
            raise ValueError(f"observation must have shape ({self.obs_dim},) or "
                             f"(batch, {self.obs_dim}), got {obs.shape}")
        single = obs.ndim == 1
        batch = obs.reshape(-1, self.obs_dim)
        action = np.asarray(self.act(batch, deterministic), dtype=np.float64).reshape(
            batch.shape[0], -1)
        if self.residual is not None:
            starts = None if episode_start is None else np.broadcast_to(
                np.asarray(episode_start, dtype=bool).reshape(-1), (batch.shape[0],))
            action = self.residual.combine(action, self.residual.base_action(batch, starts))
        action = action.astype(self.action_dtype)
        return (action[0] if single else action), state

    def reset(self) -> None:
        """Start a new episode (clears the residual baseline's per-episode state)."""
        if self.residual is not None:
            self.residual.reset()
