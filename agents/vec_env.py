"""A stable-baselines3 ``VecEnv`` over a batched OctArm task core (one model call per step).

``make_sb3_vec_env("OctArm/ConfigTracking-v0", n_envs=16, seed=0, trajectory="sines")``
behaves like ``DummyVecEnv`` over 16 single envs (same-step autoreset, ``terminal_observation``
and ``TimeLimit.truncated`` in the infos, sub-env ``i`` seeded with ``seed + i``), but steps
all sub-envs together, so sub-env ``i`` reproduces a single env reset with ``seed + i``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from octarm_gym.envs.core import TaskCore, row_info
from octarm_gym.envs.tasks import BY_ID


class OctArmSB3VecEnv(VecEnv):
    """SB3 vectorized env of ``n_envs`` episodes of the task ``env_id`` (kwargs as the env's)."""

    def __init__(self, env_id: str, n_envs: int = 1, seed: int | None = None,
                 **kwargs: Any) -> None:
        if env_id not in BY_ID:
            raise ValueError(f"env_id must be one of {sorted(BY_ID)}, got {env_id!r}")
        if kwargs.get("render_mode") not in (None, "rgb_array"):
            raise ValueError("render_mode must be None or 'rgb_array' for the SB3 vec env")
        self._core: TaskCore = BY_ID[env_id].load_core()(n_envs, kwargs)
        self._rngs: list[np.random.Generator | None] = [None] * self._core.B
        self._actions = np.zeros((self._core.B, self._core.action_dim))
        self._renderer = None
        self.render_mode = kwargs.get("render_mode")
        super().__init__(self._core.B, self._core.single_observation_space,
                         self._core.single_action_space)
        if seed is not None:
            self.seed(seed)

    @property
    def core(self) -> TaskCore:
        return self._core

    def reset(self) -> np.ndarray:
        for i, s in enumerate(self._seeds):
            if s is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(s)
        obs, info = self._core.reset_rows(np.arange(self.num_envs), self._rngs,
                                          self._options[0] if self._options[0] else None)
        self.reset_infos = [row_info(info, i) for i in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        obs, reward, terminated, truncated, info = self._core.step(self._actions)
        dones = terminated | truncated
        infos = [row_info(info, i) for i in range(self.num_envs)]
        for i in range(self.num_envs):
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        rows = np.flatnonzero(dones)
        if rows.size:
            for i in rows:
                infos[i]["terminal_observation"] = obs[i].copy()
            obs_r, info_r = self._core.reset_rows(rows, [self._rngs[i] for i in rows])
            obs[rows] = obs_r
            for j, i in enumerate(rows):
                self.reset_infos[i] = row_info(info_r, j)
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            return [None] * self.num_envs
        if self._renderer is None:
            from octarm_gym.envs.rendering import make_renderer
            self._renderer = make_renderer(self._core, human=False)
        return [self._renderer.render(self._core.render_data(b)) for b in range(self.num_envs)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = self.render_mode if attr_name == "render_mode" else getattr(self._core, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"the sub-envs of {type(self).__name__} share one batched core; "
                             f"set_attr({attr_name!r}) is not supported")

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None,
                   **method_kwargs) -> list[Any]:
        raise AttributeError(f"{type(self).__name__} has no per-sub-env methods "
                             f"(env_method({method_name!r}))")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper],
                       indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


def make_sb3_vec_env(env_id: str, n_envs: int = 1, seed: int | None = None,
                     **kwargs: Any) -> OctArmSB3VecEnv:
    """The batched SB3 ``VecEnv`` of ``env_id`` (see :class:`OctArmSB3VecEnv`)."""
    return OctArmSB3VecEnv(env_id, n_envs, seed, **kwargs)


__all__ = ["OctArmSB3VecEnv", "make_sb3_vec_env"]
