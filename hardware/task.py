"""The simulated task's own bookkeeping, driven by measurements instead of the simulator.

On the rig the observation, reward and ``info`` must be exactly those of the simulated task
(so that any policy runs unchanged and the leaderboard's metrics apply). Rather than
re-implementing each task's layout, :class:`TaskMirror` holds the task's core
(:class:`octarm_gym.envs.core.TaskCore`, one row) and, every control period, overwrites its
arm state with the measured one and lets the core compute the rest (the desired trajectory
at that time, the master arm of teleoperation, the tip of self-motion). The core's plant is
never stepped.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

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
        core = getattr(self.env, "_core", None)
        if not isinstance(core, TaskCore) or core.B != 1:
            raise ValueError(f"{env_id} is not an OctArm Gym task")
        if core.kinematic:
            raise ValueError(f"{env_id} at the kinematic level commands velocities; the rig "
                             f"takes generalized forces (use level='dynamic')")
        self.core = core
        self.env_id = env_id

    @property
    def config(self) -> dict[str, Any]:
        return self.core.config

    def reset(self, q: np.ndarray, qd: np.ndarray, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """A new episode (its random trajectory/goal drawn from ``seed``) starting from the
        measured ``q, qd``; the task's observation and info."""
        self.env.reset(seed=seed, options=options)
        c = self.core
        c.q[0], c.qd[0] = q, qd
        c.t[0], c.steps[0] = 0.0, 0
        c._after_reset(np.zeros(1, dtype=np.int64))
        obs = c._observe(None, reset=True)[0].copy()
        zeros = np.zeros((1, c.action_dim))
        return obs, self._info(zeros, zeros, False, False, None, c._metrics())

    def _info(self, tau: np.ndarray, tau_command: np.ndarray, clipped: bool, nonfinite: bool,
              reason: str | None, metrics: dict[str, np.ndarray]) -> dict[str, Any]:
        info = self.core._base_info(tau, tau_command, np.array([clipped]),
                                    np.array([reason], dtype=object), metrics,
                                    nonfinite=np.array([nonfinite]))
        return row_info(info, 0)

    def observe(self, q: np.ndarray, qd: np.ndarray, t: float, action: np.ndarray,
                tau: np.ndarray, tau_command: np.ndarray, terminated: bool,
                reason: str | None) -> tuple[np.ndarray, float, dict[str, Any]]:
        """Advance the task by one control period to time ``t`` with the measured state;
        ``action`` is the policy's (the reward's action cost uses it as the task does)."""
        c = self.core
        c.q[0], c.qd[0] = q, qd
        c.t[0] = t
        c.steps[0] += 1
        c._after_physics(None)
        metrics = c._metrics()
        raw = np.asarray(action, float).reshape(1, -1)
        nonfinite = not bool(np.all(np.isfinite(raw)))
        clipped = not bool(np.all(np.abs(raw) <= 1.0))
        a = np.clip(np.where(np.isnan(raw), 0.0, raw), -1.0, 1.0)
        reward = float(c._reward(a, metrics, np.array([terminated]))[0])
        obs = c._observe(None)[0].copy()
        info = self._info(np.asarray(tau, float)[None, :], np.asarray(tau_command, float)[None, :],
                          clipped, nonfinite, reason, metrics)
        return obs, reward, info


__all__ = ["SIM_ONLY", "TaskMirror"]
