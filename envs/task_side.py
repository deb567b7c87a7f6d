"""The task side of a task core: trajectory, observation, reward, termination and info.

:class:`TaskSide` is the half of :class:`octarm_gym.envs.core.TaskCore` that turns the arm's
state into what the policy and the benchmark see. It never integrates anything: it reads the
state ``q, qd, t`` of each row (written by the simulator's plant side, or measured on the
rig) and the task's own state (desired trajectory, goal, master arm). Its public methods are
the task API that the simulator and the rig (``octarm_gym.hardware.task``) share
(``envs/README.md``, "The task API"):

* :meth:`TaskSide.reset_task`: start episodes (the task's draws, an optional given state);
* :meth:`TaskSide.set_state`: write a measured state and time (one control period later);
* :meth:`TaskSide.clip_action`: the normalized action inside ``[-1, 1]`` and its flags;
* :meth:`TaskSide.evaluate`: advance the task to the current state, then termination,
  reward, observation and ``info``.

The sensor model of the simulator (observation noise, delay) sits here too, as part of the
observation; the rig runs with both off.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from octarm_gym.envs import config as C

_BOUND_NAMES = {"s": ("s_min", "s_max"), "k": ("-k_max", "k_max"), "phi": ("-pi", "pi"),
                "kx": ("-k_max", "k_max"), "ky": ("-k_max", "k_max")}
# the spatial curvature-vector components share the curvature's noise scale
_NOISE_KIND = {"kx": "k", "ky": "k", "kx_dot": "k_dot", "ky_dot": "k_dot"}


@dataclass
class Channel:
    """One named block of the observation vector."""

    name: str
    low: np.ndarray
    high: np.ndarray
    measured: bool = False           # a sensor reading: delayed by obs_delay_steps
    noise_rms: np.ndarray | None = None  # nominal signal RMS of a noisy sensor channel

    @property
    def size(self) -> int:
        return int(np.asarray(self.low).shape[0])


def dof_names(n_dof: int, spatial: bool = False) -> tuple[str, ...]:
    if spatial:
        return tuple(f"{v}{i + 1}" for i in range(n_dof // 3) for v in ("s", "k", "phi"))
    return tuple(f"{v}{i + 1}" for i in range(n_dof // 2) for v in ("s", "k"))



class TaskSide:
    """Observation, termination, reward and info of the ``B`` rows (a mixin of TaskCore).

    Reads the arm state ``q, qd`` (``(B, n_dof)``), the clock ``t`` and ``steps`` (``(B,)``)
    and the limits set by the plant side; a task subclass implements ``_reset_row``,
    ``_true_observation``, ``_metrics``, ``_cost`` and the hooks below.
    """

    B: int
    env_id: str
    config: dict[str, Any]
    kinematic: bool
    q_names: tuple[str, ...]
    q_min: np.ndarray
    q_max: np.ndarray
    qd_max: np.ndarray
    action_scale: np.ndarray
    noise_snr_db: float | None
    obs_delay_steps: int
    max_steps: int
    termination_penalty: float
    channels: list[Channel]
    q: np.ndarray
    qd: np.ndarray
    pneumatic: Any
    pressure: np.ndarray

    # ------------------------------------------------------------------ the task API
    def reset_task(self, rows: np.ndarray, rngs: list[np.random.Generator],
                   options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start new episodes in ``rows`` (the task's draws from ``rngs``: initial state,
        trajectory, goal) at time 0; the reset options ``q``/``qd`` (e.g. a measured state)
        replace the drawn initial state. Returns the observation and info of those rows."""
        rows = np.asarray(rows, dtype=np.int64)
        options = self._checked_reset_options(options)
        for b, rng in zip(rows, rngs, strict=True):
            self.rngs[b] = rng
            self._reset_row(int(b), rng, options)
            self.t[b] = 0.0
            self.steps[b] = 0
        self._after_reset(rows)
        obs = self._observe(rows, reset=True)[rows]
        metrics = self._metrics()
        info = self._base_info(np.zeros((self.B, self.action_dim)),
                               np.zeros((self.B, self.action_dim)), np.zeros(self.B, bool),
                               np.full(self.B, None, dtype=object), metrics,
                               np.zeros(self.B, bool))
        return obs, {k: v[rows] for k, v in info.items()}

    def set_state(self, q: np.ndarray, qd: np.ndarray, t: np.ndarray | float) -> None:
        """Write the arm state ``q, qd`` ``(B, n_dof)`` of every row at time ``t`` (seconds
        since the reset), one control period after the previous state."""
        self.q[:], self.qd[:] = q, qd
        self.t[:] = t
        self.steps += 1

    def evaluate(self, action: Any, tau: np.ndarray, tau_command: np.ndarray,
                 status: np.ndarray | None = None, active: np.ndarray | None = None,
                 terminated: np.ndarray | None = None, reasons: np.ndarray | None = None,
                 clip: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None):
        """The task's response to the current state after the policy's ``action``: advance
        the task state (trajectory, master arm, tip), then termination, reward, observation
        and ``info`` (``tau``: the applied generalized forces, ``tau_command``: the
        commanded ones). Returns batched ``(obs, reward, terminated, truncated, info)``.

        Termination: with ``terminated``/``reasons`` given (the rig's safety supervisor), those;
        else the task's limits and the integrator ``status`` of each row (0: fine).
        ``active`` (the simulator's rows that stepped) limits the noise draws to those rows.
        ``clip``: :meth:`clip_action` of ``action`` if the caller has it already.
        """
        a, clipped, nonfinite = self.clip_action(action) if clip is None else clip
        self._after_physics(active)
        if terminated is None:
            reasons, terminated = self._limit_reasons(
                np.zeros(self.B, dtype=np.int64) if status is None else status)
        truncated = self.steps >= self.max_steps
        if np.count_nonzero(reasons):  # type: ignore[arg-type]  # (~4x cheaper than .any())
            truncated &= ~terminated
        metrics = self._metrics()
        reward = self._reward(a, metrics, terminated)
        obs = self._observe(None if active is None else np.flatnonzero(active))
        info = self._base_info(tau, tau_command, clipped, reasons, metrics, nonfinite)
        return obs, reward, terminated, truncated, info

    def clip_action(self, action: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The normalized action ``(B, action_dim)`` inside ``[-1, 1]`` and the per-row flags
        ``(clipped, nonfinite)``: out-of-range components saturate at the bound, ``+inf`` at
        +1, ``-inf`` at -1, NaN becomes 0; ``clipped`` marks rows with any component changed,
        ``nonfinite`` rows with an infinite or NaN component."""
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (self.B, self.action_dim) and not (self.B == 1
                                                          and a.shape == (self.action_dim,)):
            want = (f"({self.action_dim},)" if self.B == 1
                    else f"({self.B}, {self.action_dim}) (num_envs, action_dim)")
            raise ValueError(f"{self.env_id}: action must have shape {want}, got shape "
                             f"{a.shape}")
        a = a.reshape(self.B, self.action_dim)
        peak = np.abs(a).max()
        if peak <= 1.0:  # the common case: in range and finite (NaN compares False)
            no = np.zeros(self.B, dtype=bool)
            return a, no, no.copy()
        nonfinite = ~np.isfinite(a).all(axis=1)
        clipped = ~(np.abs(a).max(axis=1) <= 1.0)
        if nonfinite.any():
            a = np.where(np.isnan(a), 0.0, a)
        return np.clip(a, -1.0, 1.0), clipped, nonfinite

    def _q_channels(self, with_qd: bool = True) -> list[Channel]:
        """Observation channels ``q`` (and ``qd``) with margins and noise scales."""
        m = float(self.config["obs_margin"])
        span = self.q_max - self.q_min
        rms = self._noise_rms(self.q_names)
        out = [Channel("q", self.q_min - m * span, self.q_max + m * span, True, rms)]
        if with_qd:
            vmax = np.minimum(C.per_dof(self.config["qd_obs_max"], self.q_names, "qd_obs_max"),
                              self.qd_max)
            out.append(Channel("qd", -vmax, vmax, True,
                               self._noise_rms(tuple(n + "_dot" for n in self.q_names))))
        return out

    def _noise_rms(self, names: tuple[str, ...]) -> np.ndarray:
        """Nominal RMS of each named sensor channel (``configs/tasks/common.yaml``)."""
        table = self.config["noise_signal_rms"]
        s0 = self.nominal_params.s0
        out = []
        for name in names:
            kind = re.sub(r"\d", "", name)  # "s", "k", "phi", "s_dot", "k_dot"
            kind = _NOISE_KIND.get(kind, kind)
            if kind == "s":
                out.append(float(s0[int(re.sub(r"\D", "", name)) - 1]))
            else:
                out.append(float(table[kind]))
        return np.array(out)

    def _setup_observation(self) -> None:
        chans = self.channels
        self.obs_slices: dict[str, slice] = {}
        i = 0
        for ch in chans:
            self.obs_slices[ch.name] = slice(i, i + ch.size)
            i += ch.size
        self.obs_dim = i
        self.obs_low = np.concatenate([np.asarray(c.low, float) for c in chans])
        self.obs_high = np.concatenate([np.asarray(c.high, float) for c in chans])
        self.single_observation_space = spaces.Box(self.obs_low, self.obs_high, dtype=np.float64)
        self.action_dim = int(self.action_scale.shape[0])
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(self.action_dim,),
                                              dtype=np.float32)
        measured = np.zeros(self.obs_dim, bool)
        std = np.zeros(self.obs_dim)
        for ch in chans:
            sl = self.obs_slices[ch.name]
            measured[sl] = ch.measured
            if ch.noise_rms is not None and self.noise_snr_db is not None:
                std[sl] = np.asarray(ch.noise_rms) * 10.0 ** (-self.noise_snr_db / 20.0)
        self.obs_noise_std = std
        self._noisy_idx = np.flatnonzero(std > 0)
        self._noisy_std = std[self._noisy_idx]
        self._measured_idx = np.flatnonzero(measured)
        d = self.obs_delay_steps
        self._delay_buf = np.zeros((self.B, d + 1, self._measured_idx.size)) if d else None
        self._delay_pos = np.zeros(self.B, dtype=np.int64)
        # per-row copies of the bounds: same-shape ufuncs are ~2x cheaper than broadcasting
        B = self.B
        self._obs_low_b, self._obs_high_b = np.tile(self.obs_low, (B, 1)), np.tile(self.obs_high, (B, 1))
        self._q_min_b, self._q_max_b = np.tile(self.q_min, (B, 1)), np.tile(self.q_max, (B, 1))
        self._qd_max_b = np.tile(self.qd_max, (B, 1))
        self._scale_b = np.tile(self.action_scale, (B, 1))
        sq = self.obs_slices["q"]
        self._q_clip = (self.obs_low[sq], self.obs_high[sq])
        if "qd" in self.obs_slices:
            sqd = self.obs_slices["qd"]
            self._qd_clip = (self.obs_low[sqd], self.obs_high[sqd])
        self.t = np.zeros(self.B)
        self.steps = np.zeros(self.B, dtype=np.int64)
        self.rngs: list[np.random.Generator | None] = [None] * self.B

    # ------------------------------------------------------------------ limits
    def _limit_reasons(self, status: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per row ``None`` or the termination reason string, and the terminated mask."""
        q = self.q
        bad = q < self._q_min_b
        bad |= q > self._q_max_b
        if not self.kinematic:
            bad |= np.abs(self.qd) > self._qd_max_b
        reasons = np.empty(self.B, dtype=object)  # all None
        if not (np.count_nonzero(bad) or np.count_nonzero(status)):
            return reasons, np.zeros(self.B, dtype=bool)
        for b in np.flatnonzero(status):
            reasons[b] = self._status_reason(int(status[b]))
        for b in np.flatnonzero(bad.any(axis=1)):
            if reasons[b] is not None:
                continue
            i = int(np.argmax(bad[b]))
            name = self.q_names[i]
            kind = name.rstrip("0123456789")
            lo_name, hi_name = _BOUND_NAMES[kind]
            if q[b, i] < self.q_min[i]:
                reasons[b] = (f"left limits: {name} < {lo_name} ({name} = {q[b, i]:.6g}, "
                              f"limit {self.q_min[i]:.6g})")
            elif q[b, i] > self.q_max[i]:
                reasons[b] = (f"left limits: {name} > {hi_name} ({name} = {q[b, i]:.6g}, "
                              f"limit {self.q_max[i]:.6g})")
            else:
                reasons[b] = (f"left limits: |{name}_dot| > qd_max ({name}_dot = "
                              f"{self.qd[b, i]:.6g}, limit {self.qd_max[i]:.6g})")
        # the episode ends here: saturate the state of the ending rows (only those: the others
        # go on) at the observation bounds, so that the terminal observation, reward and info
        # stay finite and bounded even after a blow-up
        ended = bad.any(axis=1) | (status != 0)
        self.q[ended] = np.clip(self.q[ended], self._q_clip[0], self._q_clip[1])
        if not self.kinematic:
            self.qd[ended] = np.clip(self.qd[ended], self._qd_clip[0], self._qd_clip[1])
        self._after_saturation()
        return reasons, ended

    def _after_saturation(self) -> None:
        """Hook: recompute quantities derived from the state after it was saturated."""

    # ------------------------------------------------------------------ observation
    def _observe(self, rows: np.ndarray | None, reset: bool = False) -> np.ndarray:
        """Observation ``(B, obs_dim)``: true values, plus noise and delay on sensor channels
        (drawn for ``rows`` only, all rows if ``None``), clipped to the Box."""
        obs = self._true_observation()
        it = range(self.B) if rows is None else rows
        if self._noisy_idx.size:
            for b in it:
                obs[b, self._noisy_idx] += self.rngs[b].standard_normal(self._noisy_idx.size) \
                    * self._noisy_std
        if self._delay_buf is not None:
            d = self.obs_delay_steps
            for b in it:
                meas = obs[b, self._measured_idx]
                if reset:
                    self._delay_buf[b] = meas
                    self._delay_pos[b] = 0
                else:
                    pos = (self._delay_pos[b] + 1) % (d + 1)
                    self._delay_buf[b, pos] = meas
                    self._delay_pos[b] = pos
                    # the oldest entry of the ring, d steps ago
                    obs[b, self._measured_idx] = self._delay_buf[b, (pos + 1) % (d + 1)]
        if self._noisy_idx.size:
            self._derive_from_measurement(obs)
        np.maximum(obs, self._obs_low_b, out=obs)
        np.minimum(obs, self._obs_high_b, out=obs)
        return obs

    def _derive_from_measurement(self, obs: np.ndarray) -> None:
        """Hook: recompute channels that derive from noisy measurements (e.g. the tip)."""

    def _true_observation(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    reset_options: tuple[str, ...] = ("q", "qd")

    def _checked_reset_options(self, options: dict[str, Any] | None) -> dict[str, Any]:
        """A copy of the reset ``options``; unknown keys raise a ValueError."""
        options = dict(options or {})
        unknown = sorted(set(options) - set(self.reset_options))
        if unknown:
            raise ValueError(f"{self.env_id}: unknown reset option(s) {unknown}; allowed: "
                             f"{sorted(self.reset_options)}")
        return options

    def _reset_row(self, b: int, rng: np.random.Generator, options: dict[str, Any]) -> None:
        raise NotImplementedError  # pragma: no cover

    def _after_reset(self, rows: np.ndarray) -> None:
        """Hook: batched work after the rows' states are set."""

    def _override_state(self, b: int, options: dict[str, Any]) -> None:
        for key in ("q", "qd"):
            if key in options:
                val = np.asarray(options[key], dtype=float)
                target = getattr(self, key)
                if val.shape != target.shape[1:] or not np.all(np.isfinite(val)):
                    raise ValueError(f"reset option {key!r} must be {target.shape[1]} finite "
                                     f"numbers, got {options[key]!r}")
                target[b] = val

    def _after_physics(self, active: np.ndarray | None) -> None:
        """Hook: advance task state other than the arm (e.g. the master arm)."""

    def _metrics(self) -> dict[str, np.ndarray]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _cost(self, a: np.ndarray, metrics: dict[str, np.ndarray]) -> np.ndarray:
        """Per-row non-negative cost of this step (the task's weighted squared errors)."""
        raise NotImplementedError  # pragma: no cover

    def _reward(self, a: np.ndarray, metrics: dict[str, np.ndarray],
                terminated: np.ndarray) -> np.ndarray:
        """Bounded positive reward ``1 / (1 + cost)`` in (0, 1] per step, minus
        ``termination_penalty`` on the step that terminates (``envs/README.md``, "Rewards").

        With the default penalty ``max_steps`` (the largest return an episode can earn), every
        episode that leaves the limits scores below 0 and every episode that lasts scores above
        0: ending an episode early never raises its return. Truncation (the time limit) costs
        nothing, so bootstrapping stays correct.
        """
        reward = 1.0 / (1.0 + self._cost(a, metrics))
        if np.count_nonzero(terminated):
            reward[terminated] -= self.termination_penalty
        return reward

    def _base_info(self, applied, cmd, clipped, reasons, metrics,
                   nonfinite) -> dict[str, np.ndarray]:
        info = {"time": self.t.copy(), "tau": applied if applied is not cmd else cmd.copy(),
                "tau_command": cmd, "action_clipped": clipped, "action_nonfinite": nonfinite,
                "termination_reason": reasons}
        info.update(metrics)
        if self.pneumatic is not None:
            info["pressure"] = self.pressure.reshape(self.B, -1).copy()
        return info


__all__ = ["Channel", "TaskSide", "dof_names"]
