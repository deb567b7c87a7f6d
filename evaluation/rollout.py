"""One closed-loop episode of a policy on an env: the one rollout of the applications.

The leaderboard (:func:`octarm_gym.apps.leaderboard.runner.run_episode`) and the thesis
reproductions (:mod:`octarm_gym.apps.reproduce`) both run their episodes with
:func:`rollout`, so a policy sees the same episode in both: the global generators seeded
(:func:`seed_globals`), ``env.reset(seed=seed, options=options)``, the action space seeded,
``policy.reset(seed=seed)`` (or ``policy.reset()``; see :func:`reset_policy`), then
``policy.predict(obs, state=..., episode_start=..., deterministic=True)`` (the
stable-baselines3 signature) and ``env.step`` until the episode terminates or truncates.
The policy sees only the observations.
"""

from __future__ import annotations

import inspect
import math
import random
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from octarm_gym.envs.interfaces import Policy, TaskEnv

__all__ = ["Rollout", "rollout", "reset_policy", "seed_globals"]


def seed_globals(seed: int | None) -> None:
    """Seed numpy's and Python's global generators (policies that draw from them see the
    same numbers in every process and every run)."""
    if seed is not None:
        np.random.seed(seed)
        random.seed(seed)


def reset_policy(policy: Policy, seed: int | None) -> None:
    """``policy.reset(seed=seed)`` if it takes a seed, ``policy.reset()`` if it has one."""
    reset = getattr(policy, "reset", None)
    if not callable(reset):
        return
    try:
        params = inspect.signature(reset).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins without a signature
        params = {}
    if "seed" in params or any(p.kind is p.VAR_KEYWORD for p in params.values()):
        reset(seed=seed)
    else:
        reset()


def _copy(v: Any) -> Any:
    return np.array(v, copy=True) if isinstance(v, np.ndarray) else v


@dataclass
class Rollout:
    """One closed-loop episode, filled step by step (so a failed episode keeps its steps).

    ``obs`` ``(T+1, obs_dim)`` (with the reset observation), ``actions`` ``(T, n_a)`` (as
    sent to ``env.step``), ``rewards`` ``(T,)``, ``infos`` (T dicts), ``t`` ``(T,)`` the time
    after each step, ``terminated``, ``truncated``, and the policy's ``saturation_rate``;
    ``extra["solve_times"]`` the policy's ``solve_times`` (seconds per step), if it has them.
    """

    control_dt: float
    action_scale: np.ndarray
    observations: list[np.ndarray] = field(default_factory=list)
    action_list: list[np.ndarray] = field(default_factory=list)
    reward_list: list[float] = field(default_factory=list)
    infos: list[dict[str, Any]] = field(default_factory=list)
    terminated: bool = False
    truncated: bool = False
    policy_saturation_rate: float = math.nan
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def for_env(cls, env: TaskEnv) -> Rollout:
        """An empty rollout with the env's ``control_dt`` and ``action_scale``."""
        u = env.unwrapped
        return cls(float(u.control_dt), np.asarray(u.action_scale, dtype=float))

    @property
    def steps(self) -> int:
        return len(self.infos)

    @property
    def obs(self) -> np.ndarray:
        return np.asarray(self.observations)

    @property
    def actions(self) -> np.ndarray:
        if not self.action_list:
            return np.zeros((0, self.action_scale.size))
        return np.asarray(self.action_list, dtype=float).reshape(len(self.action_list), -1)

    @property
    def rewards(self) -> np.ndarray:
        return np.asarray(self.reward_list, dtype=float)

    @property
    def t(self) -> np.ndarray:
        return np.array([float(info.get("time", (i + 1) * self.control_dt))
                         for i, info in enumerate(self.infos)])

    def stack(self, key: str) -> np.ndarray:
        """``info[key]`` of every step as an array ``(T, ...)``."""
        return np.asarray([info[key] for info in self.infos], dtype=float)


def rollout(env: TaskEnv, policy: Policy, seed: int | None = 0, max_steps: int | None = None,
            options: dict[str, Any] | None = None, record: Rollout | None = None) -> Rollout:
    """Run ``policy`` on ``env`` from ``env.reset(seed=seed, options=options)`` until it
    terminates or truncates (or after ``max_steps``).

    ``record``: the :class:`Rollout` to fill (default: a new one); pass one to keep the steps
    done before an exception of the policy or the env, which propagates.
    """
    ro = Rollout.for_env(env) if record is None else record
    space = env.action_space
    seed_globals(seed)
    obs, _ = env.reset(seed=seed, options=options)
    space.seed(seed)
    reset_policy(policy, seed)
    ro.observations.append(np.array(obs, dtype=float, copy=True))
    state = None
    step = 0
    while max_steps is None or step < max_steps:
        action, state = policy.predict(obs, state=state, episode_start=np.array([step == 0]),
                                       deterministic=True)
        action = np.asarray(action, dtype=space.dtype).reshape(space.shape)
        obs, reward, terminated, truncated, info = env.step(action)
        ro.observations.append(np.array(obs, dtype=float, copy=True))
        ro.action_list.append(np.array(action, dtype=float, copy=True))
        ro.reward_list.append(float(reward))
        ro.infos.append({k: _copy(v) for k, v in info.items()})
        step += 1
        if terminated or truncated:
            ro.terminated, ro.truncated = bool(terminated), bool(truncated)
            break
    ro.policy_saturation_rate = float(getattr(policy, "saturation_rate", math.nan))
    times = getattr(policy, "solve_times", None)  # an optimizing policy's record
    if times is not None:
        ro.extra["solve_times"] = np.asarray(times, dtype=float)
    return ro
