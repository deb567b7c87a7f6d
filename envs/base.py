"""Gymnasium wrappers around a batched task core: the single env (B = 1) and the vector env.

Both expose the attributes of ``docs/INTERFACES.md`` (``task``, ``obs_slices``,
``action_scale``, ``nominal_params``, ``nominal_model``, ``control_dt``, ``physics_dt``, and
``level``/``mode``/``master_gains`` where they apply), forwarded from the core.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from octarm_gym.envs.core import TaskCore, row_info

RENDER_FPS = 30
FORWARDED = ("task", "obs_slices", "action_scale", "nominal_params", "nominal_model",
             "control_dt", "physics_dt", "control_hz", "n_substeps", "episode_seconds",
             "max_steps", "q_names", "q_min", "q_max", "qd_max", "obs_noise_std", "trajectory",
             "noise_snr_db", "obs_delay_steps", "actuation", "config", "state",
             "plant_params", "kinematic", "termination_penalty")


class _Forward:
    """Attribute forwarding to ``self._core`` (the contract attributes and a few more)."""

    _core: TaskCore

    @property
    def core(self) -> TaskCore:
        """The batched task core (its task API: ``reset_task``, ``set_state``, ``evaluate``;
        ``envs/README.md``, "The task API")."""
        return self._core

    def __getattr__(self, name: str) -> Any:
        if name != "_core" and "_core" in self.__dict__ and (
                name in FORWARDED or name in getattr(self._core, "forwarded_extra", ())):
            return getattr(self._core, name)
        raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")


class OctArmEnv(_Forward, gym.Env):
    """Single OctArm env: the task core with one row. Subclasses set ``core_cls``."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": RENDER_FPS}
    core_cls: type[TaskCore] = TaskCore

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        self._core = self.core_cls(1, {**kwargs, "render_mode": render_mode})
        self.render_mode = render_mode
        self.observation_space = self._core.single_observation_space
        self.action_space = self._core.single_action_space
        self._renderer = None
        if render_mode == "human":  # fail here, not silently at the first frame, without a display
            from octarm_gym.envs.rendering import make_renderer
            self._renderer = make_renderer(self._core, human=True)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        obs, info = self._core.reset_rows(np.zeros(1, dtype=np.int64), [self.np_random], options)
        if self.render_mode == "human":
            self.render()
        return obs[0].copy(), row_info(info, 0)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self._core.step(action)
        if self.render_mode == "human":
            self.render()
        return (obs[0].copy(), float(reward[0]), bool(terminated[0]), bool(truncated[0]),
                row_info(info, 0))

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode="
                            "'rgb_array' or 'human' at construction")
            return None
        if self._renderer is None:
            from octarm_gym.envs.rendering import make_renderer
            self._renderer = make_renderer(self._core, human=self.render_mode == "human")
        return self._renderer.render(self._core.render_data(0))

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class OctArmVectorEnv(_Forward, VectorEnv):
    """Natively batched vector env: all sub-envs stepped in one batched model call.

    Autoreset mode ``NEXT_STEP`` (Gymnasium's default, as :class:`SyncVectorEnv`): the step
    after a sub-env terminates or truncates resets it (reward 0, not terminated/truncated)
    and returns its first observation. ``reset(seed=s)`` seeds sub-env ``i`` with ``s + i``,
    so sub-env ``i`` reproduces a single env reset with ``seed=s + i``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": RENDER_FPS,
                "autoreset_mode": AutoresetMode.NEXT_STEP}
    core_cls: type[TaskCore] = TaskCore

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode == "human":
            raise ValueError("render_mode must be None or 'rgb_array' for the vector env, "
                             "got 'human'")
        self._core = self.core_cls(num_envs, {**kwargs, "render_mode": render_mode})
        self.num_envs = self._core.B
        self.render_mode = render_mode
        self.single_observation_space = self._core.single_observation_space
        self.single_action_space = self._core.single_action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)
        self._renderer = None

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must be None, an int or {self.num_envs} seeds, "
                                 f"got {len(seeds)}")
        super().reset(seed=seeds[0] if isinstance(seed, list) else seed)
        for i, s in enumerate(seeds):
            if s is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(s)
        rows = np.arange(self.num_envs)
        obs, info = self._core.reset_rows(rows, self._rngs, options)
        self._needs_reset[:] = False
        return obs, _vector_info(info)

    def step(self, actions: np.ndarray):
        pending = self._needs_reset
        active = None if not pending.any() else ~pending
        obs, reward, terminated, truncated, info = self._core.step(actions, active)
        if active is not None:
            rows = np.flatnonzero(pending)
            obs_r, info_r = self._core.reset_rows(rows, [self._rngs[i] for i in rows])
            obs[rows] = obs_r
            reward[rows] = 0.0
            terminated[rows] = False
            truncated[rows] = False
            for k, v in info_r.items():
                info[k][rows] = v
        self._needs_reset = terminated | truncated
        return obs, reward, terminated, truncated, _vector_info(info)

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode is None:
            return None
        if self._renderer is None:
            from octarm_gym.envs.rendering import make_renderer
            self._renderer = make_renderer(self._core, human=False)
        return tuple(self._renderer.render(self._core.render_data(b))
                     for b in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _vector_info(info: dict[str, np.ndarray]) -> dict[str, Any]:
    """Gymnasium's vector info layout: every key with a ``_key`` mask (all sub-envs set)."""
    out: dict[str, Any] = {}
    for k, v in info.items():
        out[k] = v
        out["_" + k] = np.ones(v.shape[0], dtype=bool)
    return out


__all__ = ["OctArmEnv", "OctArmVectorEnv", "RENDER_FPS"]
