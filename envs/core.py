"""Batched task logic shared by the OctArm Gym envs.

A task core holds ``B`` independent episodes as ``(B, ...)`` arrays and steps them together:
the single :class:`gymnasium.Env` of a task is the core with ``B = 1``, its
:class:`gymnasium.vector.VectorEnv` the core with ``B = num_envs``. With one plant model for
all rows (no per-episode mismatch) a control step is ONE call of the compiled batched
integrator :meth:`PlanarPCC.step` for all rows.

Each row ``b`` draws its randomness from its own generator ``rngs[b]`` (the env's
``np_random``), always in the same order, so that row ``b`` of a vector env reproduces a
single env seeded like it, bit for bit:

* reset: plant mismatch factors (sorted field names, one factor per section), then the task's
  initial state/trajectory/goal draws, then the sensor noise of the first observation;
* step: the sensor noise of the observation.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from octarm_gym.envs import config as C
from octarm_gym.model._pcc_kernels import STATUS_DEGENERATE
from octarm_gym.model.actuation import PneumaticActuation, PneumaticParams
from octarm_gym.model.dynamics import STATUS_REASONS, PlanarPCC
from octarm_gym.model.params import PlanarParams

PLANAR_NAMES = ("s1", "k1", "s2", "k2", "s3", "k3")
SPATIAL_NAMES = ("s1", "k1", "phi1", "s2", "k2", "phi2")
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


class TaskCore:
    """Common machinery: config, validation, plant(s), actuation, noise, delay, limits."""

    task: str = ""
    env_id: str = ""
    extra_kwargs: tuple[str, ...] = ()
    trajectories: tuple[str, ...] = ()
    models: tuple[str, ...] = ("pcc",)  # the dynamic models (``model`` kwarg) the task allows

    # ------------------------------------------------------------------ construction
    def __init__(self, num_envs: int, kwargs: dict[str, Any]) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        self.B = int(num_envs)
        allowed = C.COMMON_KWARGS + self.extra_kwargs
        C.check_unknown_kwargs({k: v for k, v in kwargs.items() if k not in allowed},
                               allowed, self.env_id)
        kw = {k: kwargs.get(k) for k in allowed}
        cfg = C.load_task_config(self.task, kw["config"])
        for key in ("episode_seconds", "control_hz", "trajectory", "noise_snr_db",
                    "obs_delay_steps", "actuation", "gravity") + self.extra_kwargs:
            if kw.get(key) is not None and key in cfg:
                cfg[key] = kw[key]
        self.config = cfg
        self.kwargs = kw
        C.check_choice("render_mode", kw["render_mode"], C.RENDER_MODES)
        self.physics_dt = C.check_positive("physics_dt", cfg["physics_dt"])
        self.control_hz, self.n_substeps = C.check_control_hz(cfg["control_hz"], self.physics_dt)
        self.control_dt = self.n_substeps * self.physics_dt
        self.episode_seconds = C.check_positive("episode_seconds", cfg["episode_seconds"])
        self.max_steps = max(1, int(round(self.episode_seconds * self.control_hz)))
        self.termination_penalty = C.check_termination_penalty(cfg["termination_penalty"],
                                                               self.max_steps)
        if self.trajectories:
            self.trajectory = C.check_choice("trajectory", cfg["trajectory"], self.trajectories)
        else:
            if kw["trajectory"] is not None:
                raise ValueError(f"{self.env_id} has no desired trajectory; trajectory must be "
                                 f"None, got {kw['trajectory']!r}")
            self.trajectory = None
        self.noise_snr_db = C.check_snr(cfg["noise_snr_db"])
        self.obs_delay_steps = C.check_int_nonneg("obs_delay_steps", cfg["obs_delay_steps"])
        self.actuation = C.check_choice("actuation", cfg["actuation"], C.ACTUATIONS)
        gravity = self._check_gravity(cfg["gravity"], cfg["gravity_magnitude"])
        self.nominal_params: PlanarParams = C.check_nominal_params(kw["params"]).replace(
            gravity=gravity)
        n = self.nominal_params.n_sections
        self.plant_scale = C.check_plant_scale(kw["plant_scale"], n)
        self.mismatch = C.check_mismatch(kw["mismatch"], cfg["mismatch_default"], n)
        self.model = C.check_choice("model", "pcc" if kw["model"] is None else kw["model"],
                                    C.MODELS)
        if self.model not in self.models:
            raise ValueError(f"{self.env_id}: model must be one of {list(self.models)}, got "
                             f"{self.model!r} (the Appendix D model is undefined near k = 0, "
                             "where this task goes)")
        self._setup_task()
        if self.model == "appendix_d" and self.nominal_model.__class__.__name__ != "AppendixDModel":
            raise ValueError(f"{self.env_id}: model='appendix_d' (the planar 3-section dynamics "
                             "of Appendix D) needs a planar dynamic level; use model='pcc'")
        self._finish_setup()

    def _check_gravity(self, value: Any, magnitude: float) -> np.ndarray:
        """The planar parameters' gravity ``(gX, gZ)`` from the ``gravity`` kwarg."""
        return C.check_gravity(value, magnitude)

    def _setup_task(self) -> None:  # pragma: no cover - abstract
        """Set ``channels``, ``action_scale``, limits, the dynamic/kinematic flag, the models."""
        raise NotImplementedError

    def _setup_dynamic_planar(self) -> None:
        """Plant(s), actuation and limits of the planar 3-section arm (dynamic tasks)."""
        p = self.nominal_params
        self.kinematic = False
        self.q_names = dof_names(p.n_dof)
        self.nominal_model = self._make_model(p)
        self.q_min, self.q_max = p.q_min.copy(), p.q_max.copy()
        self.qd_max = C.per_dof(self.config["qd_max"], self.q_names, "qd_max")
        self.action_scale = p.tau_max.copy()
        self._plant_base = p.scaled(**self.plant_scale) if self.plant_scale else p
        self._shared_plant = None if self.mismatch else self._make_model(self._plant_base)
        self._plants: list[PlanarPCC | None] = [self._shared_plant] * self.B
        if self.actuation == "pneumatic":
            self.pneumatic = PneumaticActuation(
                PneumaticParams.from_dict(self.config["pneumatic"], p.n_sections), p.tau_max)
            self.pressure = np.full((self.B, p.n_sections, 3), self.pneumatic.params.p_bias)
        else:
            self.pneumatic = None
        self.q = np.tile(p.q_rest, (self.B, 1))
        self.qd = np.zeros((self.B, p.n_dof))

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

    def _finish_setup(self) -> None:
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

    # ------------------------------------------------------------------ plant
    def plant_params(self, b: int = 0) -> PlanarParams:
        """Parameters of the plant simulated in row ``b`` this episode."""
        plant = self._plants[b]
        return plant.params if plant is not None else self._plant_base

    def _make_model(self, params: PlanarParams) -> Any:
        """A planar dynamic model of ``params`` (``model`` kwarg): :class:`PlanarPCC` (with
        the nominal model's quadrature), or the printed Appendix D model, solved with any
        non-singular mass matrix (``require_pd=False``: the print's M is indefinite along the
        thesis trajectories); it is undefined for ``|k_i| < 0.1`` 1/m, where its integrator
        stops the row (``_status_reason``)."""
        if self.model == "appendix_d":
            from octarm_gym.model.appendix_d import AppendixDModel
            return AppendixDModel(params, require_pd=False)
        nominal = getattr(self, "nominal_model", None)
        return PlanarPCC(params, nominal.n_nodes if nominal is not None else None)

    def _status_reason(self, code: int) -> str:
        """The termination reason of an integrator status code."""
        if self.model == "appendix_d" and code == STATUS_DEGENERATE:
            return ("diverged: left the Appendix D model's domain (it needs every |k_i| >= "
                    f"{self.nominal_model.min_curvature} 1/m and a non-singular M)")
        return "diverged: " + str(STATUS_REASONS.get(code, code))

    def _sample_plant(self, b: int, rng: np.random.Generator) -> None:
        if not self.mismatch:
            return
        factors = {k: rng.uniform(lo, hi) for k, (lo, hi) in self.mismatch.items()}
        self._plants[b] = self._make_model(self._plant_base.scaled(**factors))

    def _plant_step(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, n_steps: int,
                    rows: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance the rows (all if ``rows is None``) of ``(q, qd)`` under ``tau``; the other
        rows (sub-envs waiting for their autoreset) are returned unchanged with status 0."""
        if self._shared_plant is not None:
            if rows is None or rows.size == self.B:
                return self._shared_plant.step(q, qd, tau, self.physics_dt, n_steps)
            # the kernel integrates each row on its own: a subset gives the same bits
            q, qd = q.copy(), qd.copy()
            status = np.zeros(self.B, dtype=np.int64)
            if rows.size:
                q[rows], qd[rows], status[rows] = self._shared_plant.step(
                    q[rows], qd[rows], tau[rows], self.physics_dt, n_steps)
            return q, qd, status
        q, qd = q.copy(), qd.copy()
        status = np.zeros(self.B, dtype=np.int64)
        for b in (range(self.B) if rows is None else rows):
            q[b], qd[b], status[b] = self._plants[b].step(q[b], qd[b], tau[b], self.physics_dt,
                                                          n_steps)
        return q, qd, status

    def _physics(self, cmd: np.ndarray, active: np.ndarray | None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Apply the physical command for one control period: ``(applied, status)``."""
        rows = None if active is None else np.flatnonzero(active)
        if self.pneumatic is None:
            q, qd, status = self._plant_step(self.q, self.qd, cmd, self.n_substeps, rows)
            applied = cmd
        else:
            act = self.pneumatic
            p_cmd = act.pressures(act.allocate(self.q, cmd))
            q, qd, p, applied, status = act.substeps(
                lambda q, qd, tau: self._plant_step(q, qd, tau, 1, rows), self.q, self.qd,
                self.pressure, p_cmd, self.physics_dt, self.n_substeps)
            if active is None:
                self.pressure = p
            else:
                self.pressure[active] = p[active]
        if active is None:
            self.q, self.qd = q, qd
        else:
            self.q[active], self.qd[active] = q[active], qd[active]
        return applied, status

    # ------------------------------------------------------------------ limits
    def _limit_reasons(self, status: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per row ``None`` or the termination reason string, and the terminated mask."""
        q = self.q
        bad = q < self._q_min_b
        bad |= q > self._q_max_b
        if not self.kinematic:
            bad |= np.abs(self.qd) > self._qd_max_b
        reasons = np.full(self.B, None, dtype=object)
        if not (bad.any() or status.any()):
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

    # ------------------------------------------------------------------ reset / step
    def reset_rows(self, rows: np.ndarray, rngs: list[np.random.Generator],
                   options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start new episodes in ``rows`` with generators ``rngs``; obs and info of those rows."""
        rows = np.asarray(rows, dtype=np.int64)
        options = dict(options or {})
        allowed = self.reset_options
        unknown = sorted(set(options) - set(allowed))
        if unknown:
            raise ValueError(f"{self.env_id}: unknown reset option(s) {unknown}; allowed: "
                             f"{sorted(allowed)}")
        for b, rng in zip(rows, rngs, strict=True):
            self.rngs[b] = rng
            self._sample_plant(int(b), rng)
            self._reset_row(int(b), rng, options)
            self.t[b] = 0.0
            self.steps[b] = 0
            if self.pneumatic is not None:
                self.pressure[b] = self.pneumatic.params.p_bias
        self._after_reset(rows)
        obs = self._observe(rows, reset=True)[rows]
        metrics = self._metrics()
        info = self._base_info(np.zeros((self.B, self.action_dim)),
                               np.zeros((self.B, self.action_dim)), np.zeros(self.B, bool),
                               np.full(self.B, None, dtype=object), metrics,
                               np.zeros(self.B, bool))
        return obs, {k: v[rows] for k, v in info.items()}

    reset_options: tuple[str, ...] = ("q", "qd")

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

    def step(self, action: np.ndarray, active: np.ndarray | None = None):
        """One control step of every row (of the ``active`` rows only if given; the others
        keep their state and draw no random numbers). Returns batched
        ``(obs, reward, terminated, truncated, info)``."""
        a, clipped, nonfinite = self._action(action)
        cmd = a * self._scale_b
        applied, status = self._physics(cmd, active)
        if active is None:
            self.t += self.control_dt
            self.steps += 1
        else:
            self.t[active] += self.control_dt
            self.steps[active] += 1
        self._after_physics(active)
        reasons, terminated = self._limit_reasons(status)
        truncated = self.steps >= self.max_steps
        if reasons.any():
            truncated &= ~terminated
        metrics = self._metrics()
        reward = self._reward(a, metrics, terminated)
        obs = self._observe(None if active is None else np.flatnonzero(active))
        info = self._base_info(applied, cmd, clipped, reasons, metrics, nonfinite)
        return obs, reward, terminated, truncated, info

    def _action(self, action: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
        if terminated.any():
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

    # ------------------------------------------------------------------ introspection
    @property
    def state(self) -> dict[str, np.ndarray]:
        """True (noise-free, undelayed) state of every row, copies."""
        out = {"q": self.q.copy(), "time": self.t.copy()}
        if not self.kinematic:
            out["qd"] = self.qd.copy()
        return out

    def render_data(self, b: int) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError


def row_info(info: dict[str, np.ndarray], b: int) -> dict[str, Any]:
    """The info dict of one row: scalars as Python/NumPy scalars, vectors as fresh arrays."""
    out: dict[str, Any] = {}
    for k, v in info.items():
        x = v[b]
        if isinstance(x, np.ndarray):
            out[k] = x.copy()
        elif isinstance(x, np.bool_):
            out[k] = bool(x)
        elif isinstance(x, np.floating):
            out[k] = float(x)
        else:
            out[k] = x
    return out


__all__ = ["Channel", "TaskCore", "PLANAR_NAMES", "SPATIAL_NAMES", "dof_names", "row_info"]
