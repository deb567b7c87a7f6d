"""The simulated task's own bookkeeping, driven by measurements instead of the simulator.

On the rig the observation, reward and ``info`` must be exactly those of the simulated task
(so that any policy runs unchanged and the leaderboard's metrics apply). Rather than
re-implementing each task's layout, :class:`TaskMirror` holds the task's core (one row) and
drives it through the task API of :class:`octarm_gym.envs.task_side.TaskSide`
(``envs/README.md``, "The task API"): ``reset_task`` from the measured start,
``set_state`` with each measured state, ``evaluate`` for the desired trajectory at that time,
the master arm of teleoperation, the tip of self-motion, the reward and the info. The core's
plant side is never stepped.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding

from octarm_gym.envs.core import TaskCore, row_info

# kwargs of the simulated tasks that describe the simulator, not the task
SIM_ONLY = ("mismatch", "plant_scale", "noise_snr_db", "obs_delay_steps", "actuation",
            "render_mode")


class TaskMirror:
    """The observation/reward/info of ``env_id`` for measured states (one row)."""

    def __init__(self, env_id: str, **kwargs: Any) -> None:
        bad = sorted(k for k in kwargs if k in SIM_ONLY and kwargs[k] is not None)
        if bad:
            raise ValueError(f"{bad} describe the simulator, not the rig; they do not apply to "
                             f"the hardware env")
        self.env = gym.make(env_id, **kwargs).unwrapped
        core = getattr(self.env, "core", None)
        if not isinstance(core, TaskCore) or core.B != 1:
            raise ValueError(f"{env_id} is not an OctArm Gym task")
        if core.kinematic:
            raise ValueError(f"{env_id} at the kinematic level commands velocities; the rig "
                             f"takes generalized forces (use level='dynamic')")
        self.core = core
        self.env_id = env_id
        self.rng: np.random.Generator | None = None

    @property
    def config(self) -> dict[str, Any]:
        return self.core.config

    def reset(self, q: np.ndarray, qd: np.ndarray, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """A new episode (its random trajectory/goal drawn from ``seed``, as ``env.reset``
        seeds its generator) starting from the measured ``q, qd``; the task's observation
        and info."""
        if seed is not None or self.rng is None:
            self.rng = seeding.np_random(seed)[0]
        obs, info = self.core.reset_task(np.zeros(1, dtype=np.int64), [self.rng],
                                         {**(options or {}), "q": q, "qd": qd})
        return obs[0].copy(), row_info(info, 0)

    def observe(self, q: np.ndarray, qd: np.ndarray, t: float, action: np.ndarray,
                tau: np.ndarray, tau_command: np.ndarray, terminated: bool,
                reason: str | None) -> tuple[np.ndarray, float, dict[str, Any]]:
        """Advance the task by one control period to time ``t`` with the measured state;
        ``action`` is the policy's (the reward's action cost uses it as the task does),
        ``terminated``/``reason`` the safety supervisor's."""
        c = self.core
        c.set_state(np.asarray(q, float)[None, :], np.asarray(qd, float)[None, :], t)
        obs, reward, _, _, info = c.evaluate(
            np.asarray(action, float).reshape(1, -1), np.asarray(tau, float)[None, :],
            np.asarray(tau_command, float)[None, :], terminated=np.array([terminated]),
            reasons=np.array([reason], dtype=object))
        return obs[0].copy(), float(reward[0]), row_info(info, 0)


__all__ = ["SIM_ONLY", "TaskMirror"]
