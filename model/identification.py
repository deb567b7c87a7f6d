"""System identification of the pneumatic planar PCC arm: pure functions on arrays.

The thesis model (3.3), ``M(q) qdd + C(q, qd) qd + B(q) + E(q) + D qd = tau``, is linear
in the per-section masses (``M`` and ``C`` are integrals of the section's mass density),
in ``ke`` (``E``), ``kb`` (``B``) and the damping ``D``. The actuators give
``tau = A(q)^T (area p - area p_bias)`` (:mod:`.actuation`) with the lagged pressures
``dp/dt = (p_cmd - p) / T`` of the regulators' commands ``p_cmd = offset + gamma g v``
(``g`` the calibration's pressure per volt, ``gamma`` its unknown error per section).

Unknowns ``theta`` (:data:`PARAMETERS`): mass, ke, kb, damping_s, damping_k and
regulator_gain ``gamma`` per section, and the lag ``time_constant`` ``T``; everything else
(rest lengths, geometry, areas, bias pressure) is taken as measured.

* :func:`fit_equation_error`: (3.3) at the samples, ``q, qd, qdd`` from a Savitzky-Golay
  fit of the measured ``q`` (:func:`smooth`); the model side is ``Y(q, qd, qdd) theta``
  (:func:`regressor`), the actuator side is smoothed the same way. A start.
* :func:`fit_simulation_error`: the model simulated on the logged voltages over short
  windows, each from the measured (smoothed) state at its start (multiple shooting), against
  the measured ``q``, with the command dead time (the link's latency, in physics steps,
  fractional values mixing the neighbouring whole-step schedules) fitted too. The finish.

Both use :func:`scipy.optimize.least_squares` with bounds; intervals are
``1.96 sqrt(diag(s^2 (J^T J)^-1))`` from the Jacobian at the optimum (residuals taken as
independent, so they are optimistic for correlated samples).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import least_squares, minimize_scalar
from scipy.signal import lfilter, savgol_filter

from octarm_gym.model.actuation import PneumaticActuation, PneumaticParams
from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.model.params import PlanarParams

PER_SECTION = ("mass", "ke", "kb", "damping_s", "damping_k", "regulator_gain")
LINEAR = PER_SECTION[:5]  # the PlanarParams fields (3.3) is linear in
# bounds as factors of the nominal value (damping: absolute, [0, upper])
_FACTOR_BOUNDS = (0.1, 10.0)
_GAIN_BOUNDS = (0.3, 3.0)
_LAG_BOUNDS = (1e-3, 1.0)
_DAMPING_UPPER = {"damping_s": 1e3, "damping_k": 10.0}
_DAMPING_SCALE = {"damping_s": 1.0, "damping_k": 1e-2}


def parameter_names(n: int) -> list[str]:
    """``mass1 .. regulator_gain<n>, time_constant``: the order of ``theta``."""
    return [f"{k}{i + 1}" for k in PER_SECTION for i in range(n)] + ["time_constant"]


PARAMETERS = tuple(parameter_names(3))


@dataclass(frozen=True)
class Segment:
    """One contiguous stretch of a run at control period ``h`` [s].

    ``v (K, 9)``: the voltages held over interval ``k`` (``[k h, (k + 1) h)``, plus the
    dead time); ``v_hold (9,)``: the voltages held long before it (pressures settled);
    ``q (K, 2n)``: the configuration measured at the end of interval ``k``;
    ``q_start (2n,)``: at its start (time 0)."""

    h: float
    v: np.ndarray
    v_hold: np.ndarray
    q: np.ndarray
    q_start: np.ndarray

    @property
    def q_all(self) -> np.ndarray:
        """``(K + 1, 2n)``: ``q`` at times ``0, h, ..., K h``."""
        return np.vstack([self.q_start[None, :], self.q])


@dataclass(frozen=True)
class Plant:
    """What is known: the nominal arm, the actuator geometry and the regulators' calibrated
    ``gain``/``offset`` per channel ``(9,)``; ``dt`` the physics step [s]."""

    params: PlanarParams
    pneumatic: PneumaticParams
    gain: np.ndarray
    offset: np.ndarray
    dt: float = 1e-3

    @property
    def n(self) -> int:
        return self.params.n_sections

    def theta(self) -> np.ndarray:
        """The nominal ``theta`` (regulator gain factors 1)."""
        p = self.params
        return np.concatenate([getattr(p, k) for k in LINEAR] + [np.ones(self.n),
                              [self.pneumatic.time_constant]])

    def split(self, theta: np.ndarray) -> tuple[PlanarParams, np.ndarray, float]:
        """``(params, gamma (n,), T)`` of ``theta``."""
        n = self.n
        fields = {k: np.asarray(theta[i * n:(i + 1) * n]) for i, k in enumerate(LINEAR)}
        return self.params.replace(**fields), np.asarray(theta[5 * n:6 * n]), float(theta[-1])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = [], []
        for k in PER_SECTION:
            if k in _DAMPING_UPPER:
                lo.append(np.zeros(self.n))
                hi.append(np.full(self.n, _DAMPING_UPPER[k]))
            elif k == "regulator_gain":
                lo.append(np.full(self.n, _GAIN_BOUNDS[0]))
                hi.append(np.full(self.n, _GAIN_BOUNDS[1]))
            else:
                nom = getattr(self.params, k)
                lo.append(nom * _FACTOR_BOUNDS[0])
                hi.append(nom * _FACTOR_BOUNDS[1])
        return (np.concatenate(lo + [[_LAG_BOUNDS[0]]]), np.concatenate(hi + [[_LAG_BOUNDS[1]]]))

    def scales(self) -> np.ndarray:
        """Typical magnitudes of ``theta`` (``least_squares``'s ``x_scale``)."""
        p = self.params
        out = [p.mass, p.ke, p.kb, np.full(self.n, _DAMPING_SCALE["damping_s"]),
               np.full(self.n, _DAMPING_SCALE["damping_k"]), np.ones(self.n)]
        return np.concatenate(out + [[self.pneumatic.time_constant]])


# ---------------------------------------------------------------------- pressures
def step_voltages(seg: Segment, m: int, delay_steps: float) -> np.ndarray:
    """The voltages per physics step ``(K m, 9)`` when command ``k`` reaches the regulators
    ``delay_steps`` steps into interval ``k`` (``v_hold`` before the first); a fractional
    dead time mixes the two neighbouring whole-step schedules linearly."""
    d = int(np.floor(delay_steps))
    frac = float(delay_steps) - d
    v = np.repeat(seg.v, m, axis=0)
    pad = np.repeat(seg.v_hold[None, :], d + 1, axis=0)
    full = np.vstack([pad, v])
    late = full[:v.shape[0]]            # d + 1 steps
    early = full[1:v.shape[0] + 1]      # d steps
    return early if frac == 0.0 else (1.0 - frac) * early + frac * late


def command_pressures(plant: Plant, seg: Segment, gamma: np.ndarray, delay_steps: float
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Per physics step ``(K m, 9)`` the commanded pressures ``clip(offset + gamma g v, 0,
    p_max)`` (:func:`step_voltages`), and the held ones ``(9,)``."""
    g = plant.gain * np.repeat(gamma, 3)

    def pc(v: np.ndarray) -> np.ndarray:
        return np.clip(plant.offset + g * v, 0.0, plant.pneumatic.p_max)

    return pc(step_voltages(seg, steps_per_interval(plant, seg), delay_steps)), pc(seg.v_hold)


def lagged_pressures(p_cmd: np.ndarray, p0: np.ndarray, T: float, dt: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """The first-order lag integrated exactly under piecewise-constant ``p_cmd (N, 9)`` from
    ``p0 (9,)``: pressures at the step boundaries ``(N + 1, 9)`` and each step's mean
    ``(N, 9)`` (the force the emulator and the simulator apply over a step)."""
    e = float(np.exp(-dt / T))
    mean_w = (1.0 - e) * T / dt
    zi = (e * p0)[None, :]
    p_next = lfilter([1.0 - e], [1.0, -e], p_cmd, axis=0, zi=zi)[0]
    p = np.vstack([p0[None, :], p_next])
    return p, p_cmd + (p[:-1] - p_cmd) * mean_w


def steps_per_interval(plant: Plant, seg: Segment) -> int:
    m = int(round(seg.h / plant.dt))
    if m < 1 or abs(m * plant.dt - seg.h) > 1e-9:
        raise ValueError(f"the control period {seg.h} s is not a multiple of the physics step "
                         f"{plant.dt} s")
    return m


# ---------------------------------------------------------------------- equation error
def smooth(q: np.ndarray, h: float, window_s: float = 0.1, order: int = 3
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Savitzky-Golay estimates of ``q, qd, qdd`` at the samples ``(N, ...)`` (zero lag)."""
    w = max(order + 2, int(round(window_s / h)) | 1)
    if q.shape[0] < w:
        raise ValueError(f"{q.shape[0]} samples are fewer than the smoothing window ({w})")
    return tuple(savgol_filter(q, w, order, deriv=d, delta=h, axis=0) for d in range(3))


def regressor(params: PlanarParams, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
              ) -> np.ndarray:
    """``Y (N, 2n, 5n)`` with ``Y theta_lin = M qdd + C qd + B + E + D qd`` (3.3) for
    ``theta_lin = [mass, ke, kb, damping_s, damping_k]`` (per section), by the exact
    differences of a model linear in them."""
    n = params.n_sections
    base = PlanarPCC(params).inverse_dynamics(q, qd, qdd)
    cols = []
    for k in LINEAR:
        for i in range(n):
            val = np.array(getattr(params, k), float)
            step = val[i] if val[i] > 0 else 1.0
            val[i] += step
            tau = PlanarPCC(params.replace(**{k: val})).inverse_dynamics(q, qd, qdd)
            cols.append((tau - base) / step)
    return np.stack(cols, axis=-1)


@dataclass
class _EqData:
    seg: Segment
    q: np.ndarray
    Y: np.ndarray
    window: int
    skip: int


def _actuator_columns(plant: Plant, act: PneumaticActuation, d: _EqData, T: float,
                      delay: int) -> tuple[np.ndarray, np.ndarray]:
    """The actuator side of (3.3) at the samples, linear in the regulator gains ``gamma``:
    ``tau = const + W gamma`` with ``W (K, 2n, n)``, ``const (K, 2n)``, both smoothed like
    ``q`` (pressures inside ``[0, p_max]``, as an excitation keeps them)."""
    seg, n = d.seg, plant.n
    m = steps_per_interval(plant, seg)
    v = step_voltages(seg, m, delay)
    gv = lagged_pressures(plant.gain * v, plant.gain * seg.v_hold, T, plant.dt)[0][m::m]
    A = act.moment_arms(d.q)  # (K, n, 3, 2)
    area = plant.pneumatic.area[:, None]
    per = np.einsum("knjc,knj->knc", A, area * gv.reshape(-1, n, 3))  # (K, n, 2)
    W = np.zeros((per.shape[0], 2 * n, n))
    for i in range(n):
        W[:, 2 * i:2 * i + 2, i] = per[:, i]
    const = np.einsum("knjc,nj->knc", A, area * (plant.offset.reshape(n, 3)
                                                  - plant.pneumatic.p_bias))
    const = const.reshape(-1, 2 * n)
    sg = {"window_length": d.window, "polyorder": 3, "axis": 0}
    return savgol_filter(W, **sg), savgol_filter(const, **sg)


def _trim(d: _EqData, x: np.ndarray) -> np.ndarray:
    return x[d.skip:x.shape[0] - d.window // 2]


@dataclass(frozen=True)
class Fit:
    """A fit: ``theta``, its 95 % half-widths ``ci95``, residual RMS per DOF ``rms (2n,)``
    (generalized forces [N, N*m^2] for equation error, ``q`` [m, 1/m] for simulation
    error), the command dead time found [physics steps], the method."""

    names: tuple[str, ...]
    theta: np.ndarray
    ci95: np.ndarray
    rms: np.ndarray
    delay_steps: float
    method: str
    cost: float
    extra: dict[str, Any] = field(default_factory=dict)


def _confidence(res: Any) -> np.ndarray:
    """95 % half-widths from the Jacobian at the optimum, ``cov = s^2 (J^T J)^-1``."""
    J, r = res.jac, res.fun
    dof = max(1, r.size - J.shape[1])
    s2 = float(r @ r) / dof
    cov = s2 * np.linalg.pinv(J.T @ J)
    return 1.96 * np.sqrt(np.clip(np.diag(cov), 0.0, None))


def _solve(fun: Any, x0: np.ndarray, plant: Plant, max_nfev: int | None = None,
           jac: Any = "2-point", extra: tuple[tuple[float, float], float] | None = None
           ) -> Any:
    """``least_squares`` over ``theta`` (plus one ``extra`` parameter: its bounds, scale)."""
    lo, hi = plant.bounds()
    scale = plant.scales()
    if extra is not None:
        lo, hi = np.append(lo, extra[0][0]), np.append(hi, extra[0][1])
        scale = np.append(scale, extra[1])
    x0 = np.clip(x0, lo + 1e-12, hi - 1e-12)
    return least_squares(fun, x0, jac=jac, bounds=(lo, hi), x_scale=scale, method="trf",
                         max_nfev=max_nfev)


def fit_equation_error(plant: Plant, segments: Sequence[Segment],
                       delays: Sequence[int] | None = None, window_s: float = 0.1,
                       skip_s: float = 0.5) -> Fit:
    """Least squares on (3.3) at the samples (see the module docstring). ``delays``: dead
    times to try [physics steps], the best is kept (default 0 only: the simulation-error
    fit estimates the dead time; smoothed accelerations cannot resolve a millisecond).
    ``skip_s``: seconds left out at each segment's start (the smoother's edge).

    For a given lag ``T`` the problem is linear in the other parameters (solved exactly);
    ``T`` is searched per dead time, then :func:`~scipy.optimize.least_squares` polishes
    all of them with bounds and gives the Jacobian for the intervals."""
    if not segments:
        raise ValueError("no data to identify from")
    data = []
    for seg in segments:
        q, qd, qdd = smooth(seg.q, seg.h, window_s)
        w = max(5, int(round(window_s / seg.h)) | 1)
        data.append(_EqData(seg, q, regressor(plant.params, q, qd, qdd), w,
                            int(round(skip_s / seg.h))))
    act = PneumaticActuation(plant.pneumatic, plant.params.tau_max)
    w_dof = 1.0 / plant.params.tau_max
    n5 = 5 * plant.n

    def system(T: float, delay: int) -> tuple[np.ndarray, np.ndarray]:
        rows, rhs = [], []
        for d in data:
            W, const = _actuator_columns(plant, act, d, T, delay)
            rows.append(_trim(d, np.concatenate([d.Y, -W], axis=-1) * w_dof[:, None])
                        .reshape(-1, n5 + plant.n))
            rhs.append(_trim(d, const * w_dof).ravel())
        return np.vstack(rows), np.concatenate(rhs)

    def projected(log_T: float, delay: int) -> tuple[float, np.ndarray]:
        A, b = system(float(np.exp(log_T)), delay)
        # normal equations, (K 2n) x 6n -> 6n x 6n (einsum: no BLAS threads for a thin A)
        AtA, Atb = np.einsum("ki,kj->ij", A, A), np.einsum("ki,k->i", A, b)
        x = np.linalg.lstsq(AtA, Atb, rcond=None)[0]
        return float(b @ b - 2.0 * x @ Atb + x @ AtA @ x), x

    best = None
    lo, hi = np.log(_LAG_BOUNDS[0]), np.log(_LAG_BOUNDS[1])
    for delay in ((0,) if delays is None else delays):
        opt = minimize_scalar(lambda lt, dl=delay: projected(lt, dl)[0], bounds=(lo, hi),
                              method="bounded", options={"xatol": 1e-4})
        if best is None or opt.fun < best[0]:
            best = (opt.fun, delay, np.append(projected(opt.x, delay)[1], np.exp(opt.x)))
    _, delay, theta0 = best

    def residual(theta: np.ndarray) -> np.ndarray:
        A, b = system(float(theta[-1]), delay)
        return A @ theta[:-1] - b

    def jacobian(theta: np.ndarray) -> np.ndarray:  # exact in all but T
        T, dT = float(theta[-1]), 1e-6 * float(theta[-1])
        A, b = system(T, delay)
        A1, b1 = system(T + dT, delay)
        return np.hstack([A, (((A1 - A) @ theta[:-1] - (b1 - b)) / dT)[:, None]])

    res = _solve(residual, theta0, plant, max_nfev=5, jac=jacobian)
    rms = np.sqrt(np.mean((res.fun.reshape(-1, plant.params.n_dof) / w_dof) ** 2, axis=0))
    return Fit(tuple(parameter_names(plant.n)), res.x, _confidence(res), rms, delay,
               "equation error", float(res.cost))


# ---------------------------------------------------------------------- simulation error
def simulate_windows(plant: Plant, theta: np.ndarray, seg: Segment, starts: np.ndarray,
                     length: int, delay: float, qd_start: np.ndarray) -> np.ndarray:
    """The model ``theta`` on the segment's voltages, one window per start sample index
    ``j`` (from ``q_all[j]``, ``qd_start`` rows), ``length`` intervals: ``q (B, length, 2n)``
    at the ends of intervals ``j .. j + length - 1``."""
    params, gamma, T = plant.split(theta)
    m = steps_per_interval(plant, seg)
    act = PneumaticActuation(plant.pneumatic, params.tau_max)
    pc, p0 = command_pressures(plant, seg, gamma, delay)
    p_mean = lagged_pressures(pc, p0, T, plant.dt)[1]
    loads = act.section_loads(act.forces(p_mean.reshape(-1, plant.n, 3)))  # (K m, n, 2)
    model = PlanarPCC(params)
    q = seg.q_all[starts].copy()
    qd = np.asarray(qd_start, float).copy()
    out = np.empty((len(starts), length, params.n_dof))
    idx = starts[:, None] * m + np.arange(m)[None, :]
    for i in range(length):
        q, qd, status, _ = model.step_loaded(q, qd, loads[idx + i * m], plant.dt)
        out[:, i] = q
    return out


def fit_simulation_error(plant: Plant, segments: Sequence[Segment], theta0: np.ndarray,
                         delay_steps: float = 0.0, window_s: float = 2.0, smooth_s: float = 0.1,
                         skip_s: float = 0.5, max_windows: int | None = None,
                         max_nfev: int | None = 30) -> Fit:
    """Least squares on the simulated ``q`` over windows of ``window_s`` (see the module
    docstring), from ``theta0`` (e.g. the equation-error fit). ``max_windows``: use at
    most this many windows, evenly spread (the cost is one simulation of them per
    parameter and Jacobian)."""
    prepared = []
    all_starts = []
    for seg in segments:
        L = max(1, int(round(window_s / seg.h)))
        first = int(round(skip_s / seg.h))
        all_starts.append(np.arange(first, seg.q.shape[0] - L + 1, L))
    total = sum(s.size for s in all_starts)
    if total == 0:
        raise ValueError(f"the segments are shorter than the {window_s:g} s windows")
    for seg, starts in zip(segments, all_starts):
        if max_windows is not None and total > max_windows:
            keep = int(round(starts.size * max_windows / total))
            starts = starts[np.unique(np.linspace(0, starts.size - 1, keep).round().astype(int))
                            ] if keep else starts[:0]
        if starts.size == 0:
            continue
        L = max(1, int(round(window_s / seg.h)))
        q_s, qd_s, _ = smooth(seg.q_all, seg.h, smooth_s)
        target = seg.q[starts[:, None] + np.arange(L)[None, :]]
        prepared.append((seg, starts, L, qd_s[starts], target))
    spread = np.concatenate([p[4].reshape(-1, plant.params.n_dof) for p in prepared])
    w = 1.0 / np.maximum(spread.std(axis=0), 1e-9)

    def residual(x: np.ndarray) -> np.ndarray:  # x = [theta, dead time in steps]
        out = []
        for seg, starts, L, qd0, target in prepared:
            sim = simulate_windows(plant, x[:-1], seg, starts, L, x[-1], qd0)
            out.append(((np.nan_to_num(sim, nan=1e3) - target) * w).ravel())
        return np.concatenate(out)

    m = steps_per_interval(plant, segments[0])
    res = _solve(residual, np.append(theta0, delay_steps), plant, max_nfev,
                 extra=((0.0, float(m)), 1.0))
    rms = np.sqrt(np.mean((res.fun.reshape(-1, plant.params.n_dof) / w) ** 2, axis=0))
    ci = _confidence(res)
    return Fit(tuple(parameter_names(plant.n)), res.x[:-1], ci[:-1], rms, float(res.x[-1]),
               "simulation error", float(res.cost), {"nfev": res.nfev, "delay_ci95": ci[-1]})


# ---------------------------------------------------------------------- model files
def model_document(plant: Plant, theta: np.ndarray) -> dict[str, Any]:
    """The identified model as the mapping of ``configs/model/octarm.yaml`` plus a
    ``pneumatic:`` block (``time_constant``, ``regulator_gain`` per section), as
    :func:`~octarm_gym.model.model_file.load_model_file` reads it."""
    params, gamma, T = plant.split(theta)
    sections = []
    for i in range(params.n_sections):
        sections.append({k: float(getattr(params, k)[i]) for k in
                         ("mass", "s0", "ke", "kb", "damping_s", "damping_k", "radius",
                          "s_min", "s_max", "k_max", "tau_s_max", "tau_k_max")})
    return {"gravity": [float(x) for x in params.gravity], "sections": sections,
            "pneumatic": {"time_constant": T, "regulator_gain": [float(x) for x in gamma]}}


__all__ = ["PARAMETERS", "PER_SECTION", "Segment", "Plant", "Fit",
           "parameter_names", "command_pressures", "lagged_pressures", "smooth", "regressor",
           "fit_equation_error", "simulate_windows", "fit_simulation_error", "model_document"]
