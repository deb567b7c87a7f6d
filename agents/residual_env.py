"""Training wrappers of the residual option (:mod:`octarm_gym.agents.residual`).

- :class:`ResidualVecEnv`: a stable-baselines3 ``VecEnvWrapper`` over the raw batched vec
  env (``octarm train``): every step, the baseline answers the whole batch of raw
  observations in one call and the agent's actions are added to its actions.
- :class:`ResidualAction`: the same for one ``gymnasium.Env``, the ``env_wrapper`` entry of an
  rl-zoo3 config (``python -m rl_zoo3.train ... --conf-file configs/agents/*residual*.yml``).

Both sit below observation normalization: the baseline reads physical observations.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from octarm_gym.agents.residual import ResidualController, ResidualSpec
from octarm_gym.envs.interfaces import TaskEnv

__all__ = ["ResidualVecEnv", "ResidualAction"]


class ResidualVecEnv(VecEnvWrapper):
    """``venv`` with actions ``clip(a_base(obs) + residual_scale * a, -1, 1)``.

    ``policy_env``: a single env of the same task and kwargs that the baseline is built from
    (it reads the public policy attributes of ``env.unwrapped``).
    """

    def __init__(self, venv: VecEnv, spec: ResidualSpec, policy_env: TaskEnv) -> None:
        super().__init__(venv)
        self.controller = ResidualController(spec, policy_env)
        self._obs: np.ndarray | None = None
        self._starts = np.ones(self.num_envs, dtype=bool)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self._obs = np.asarray(obs)
        self._starts = np.ones(self.num_envs, dtype=bool)
        self.controller.reset()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        if self._obs is None:
            raise RuntimeError("ResidualVecEnv: step before reset")
        base = self.controller.base_action(self._obs, self._starts)
        combined = self.controller.combine(actions, base)
        self.venv.step_async(combined.astype(self.action_space.dtype))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self._obs = np.asarray(obs)  # after autoreset: the new episodes' first observations
        self._starts = np.asarray(dones, dtype=bool).copy()
        return obs, rewards, dones, infos


class ResidualAction(gym.Wrapper):
    """One env acting ``clip(a_base(obs) + residual_scale * a, -1, 1)``, the baseline
    ``residual_to`` built from ``env`` (rl-zoo3 ``env_wrapper`` kwargs)."""

    def __init__(self, env: gym.Env, residual_to: str, residual_scale: float) -> None:
        super().__init__(env)
        self.controller = ResidualController(ResidualSpec(residual_to, float(residual_scale)),
                                             env)
        self._obs: np.ndarray | None = None
        self._start = True

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        self._obs = np.asarray(obs)
        self._start = True
        self.controller.reset()
        return obs, info

    def step(self, action: np.ndarray):
        if self._obs is None:
            raise RuntimeError("ResidualAction: step before reset")
        base = self.controller.base_action(self._obs[None], np.array([self._start]))[0]
        combined = self.controller.combine(action, base).astype(self.action_space.dtype)
        obs, reward, terminated, truncated, info = self.env.step(combined)
        self._obs = np.asarray(obs)
        self._start = False
        return obs, reward, terminated, truncated, info
