"""The floor of every leaderboard: a passive (``zero``) and a ``random`` policy, for every task.

``zero`` always returns the action 0: no generalized force (or no configuration velocity for
kinematic self-motion), i.e. the passive arm. ``random`` draws actions uniformly in the
env's action box from its own generator, seeded by the ``seed`` argument or
``reset(seed=...)``: the same seed gives the same action sequence. It ignores
``deterministic`` (randomness is the point of it). ``amplitude`` scales the box toward the
action 0 (the passive arm): 1, the default, is the whole box; a rig's calibration sets a
smaller one (``policy_defaults``), since full-scale random forces drive the arm to its limits.
"""

from __future__ import annotations

import numpy as np

from octarm_gym.baselines.base import BaselinePolicy
from octarm_gym.envs.interfaces import TaskEnv

__all__ = ["ZeroPolicy", "RandomPolicy"]


class ZeroPolicy(BaselinePolicy):
    """Action 0 for every observation (``zero``)."""

    name = "zero"

    def __init__(self, env: TaskEnv) -> None:
        super().__init__(env)

    def command(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return np.zeros((obs.shape[0], self.action_dim))


class RandomPolicy(BaselinePolicy):
    """Uniform actions in the action box (``random``).

    Args:
        env: any env of this package.
        seed: seed of the policy's generator (None: fresh OS entropy); ``reset(seed=s)``
            reseeds it.
        amplitude: the fraction of the action box drawn from, in ``(0, 1]``: the actions
            are ``amplitude * uniform(low, high)``, the same draws scaled toward 0.
    """

    name = "random"

    def __init__(self, env: TaskEnv, seed: int | None = None, amplitude: float = 1.0) -> None:
        super().__init__(env)
        if isinstance(amplitude, bool) or not (np.isfinite(amplitude) and 0 < amplitude <= 1):
            raise ValueError(f"{self.name}: amplitude must be a number in (0, 1], "
                             f"got {amplitude!r}")
        self.amplitude = float(amplitude)
        space = self.action_space
        low = getattr(space, "low", None)
        high = getattr(space, "high", None)
        if low is None or high is None:
            low, high = -np.ones(self.action_dim), np.ones(self.action_dim)
        self.low = np.clip(np.asarray(low, dtype=float).reshape(-1), -1.0, 1.0)
        self.high = np.clip(np.asarray(high, dtype=float).reshape(-1), -1.0, 1.0)
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def _reset_state(self, seed: int | None) -> None:
        if seed is not None:
            self.seed = seed
            self.rng = np.random.default_rng(seed)

    def command(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        a = self.rng.uniform(self.low, self.high, size=(obs.shape[0], self.action_dim))
        return self.amplitude * a * self.action_scale  # amplitude 1: the draws, bit for bit
