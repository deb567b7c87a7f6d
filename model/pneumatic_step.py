"""One control period of the pneumatic planar arm in one compiled call.

The same arithmetic as :meth:`PneumaticActuation.substeps` driving :meth:`PlanarPCC.step`
one physics step at a time (:mod:`octarm_gym.model.actuation`, docs/MODEL.md section 3), with
the Python loop moved into the compiled code: per row, the bounded least-squares allocation
of the commanded generalized forces at the period's initial configuration (the closed form of
:meth:`PneumaticActuation.allocate`), the pressure command ``p_cmd = f / area`` (times the
regulators' ``force_gain``, capped at ``p_max``), then per physics step the mean lagged
pressure ``p_cmd + (p - p_cmd) m``, its generalized forces ``tau = A(q)^T (f - f_bias)`` at
the step's initial configuration, one RK4 step of the closed-form kernel
(:func:`octarm_gym.model._pcc_closed_form.integrate_batch`, thesis (3.3)) and the exact lag
``p <- p_cmd + (p - p_cmd) e``. A row whose integrator status turns non-zero keeps its last
finite state and status (its forces still count as applied), as in the reference loop.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

from octarm_gym.model import _pcc_closed_form as CF
from octarm_gym.model.actuation import COS_PSI, PneumaticActuation
from octarm_gym.model.dynamics import PlanarPCC

# rows x physics steps from which the period runs on all numba threads (as PlanarPCC.step)
_PARALLEL_MIN_WORK = 2000
_INACTIVE = -1  # status of a row that waits (not advanced; its forces still count as applied)


@njit(cache=True, inline="always")
def _clip(x: float, hi: float) -> float:
    """``np.clip(x, 0, hi)`` (NaN passes through)."""
    if x < 0.0:
        return 0.0
    if x > hi:
        return hi
    return x


@njit(cache=True, inline="always")
def _objective(g_aa, g_ac, g_cc, h_a, h_c, a, c):
    return g_aa * a * a + 2 * g_ac * a * c + g_cc * c * c - 2 * (h_a * a + h_c * c)


@njit(cache=True)
def _allocate_section(s, k, t_s, t_k, d, F, fb, w0, w1):
    """``(f0, f1 + f2)`` of one section: :meth:`PneumaticActuation.allocate` for one state,
    operation for operation (the reduced 2-unknown problem, unconstrained solution if
    feasible, else the best of the four box edges)."""
    sd, kd = s * d, k * d
    m00, m01, m10, m11 = 1.0 - kd, 1.0 + 0.5 * kd, -sd, 0.5 * sd
    b0 = t_s + 3.0 * fb
    b1 = t_k
    det = m00 * m11 - m01 * m10
    a_u = (m11 * b0 - m01 * b1) / det
    c_u = (m00 * b1 - m10 * b0) / det
    g_aa = w0 * m00 ** 2 + w1 * m10 ** 2
    g_ac = w0 * m00 * m01 + w1 * m10 * m11
    g_cc = w0 * m01 ** 2 + w1 * m11 ** 2
    h_a = w0 * m00 * b0 + w1 * m10 * b1
    h_c = w0 * m01 * b0 + w1 * m11 * b1
    C = 2.0 * F
    best_a, best_c = 0.0 * F, _clip((h_c - g_ac * (0.0 * F)) / g_cc, C)
    best = _objective(g_aa, g_ac, g_cc, h_a, h_c, best_a, best_c)
    for cand in range(1, 4):
        if cand == 1:
            a = 1.0 * F
            c = _clip((h_c - g_ac * a) / g_cc, C)
        else:
            c = (0.0 if cand == 2 else 1.0) * C
            a = _clip((h_a - g_ac * c) / g_aa, F)
        val = _objective(g_aa, g_ac, g_cc, h_a, h_c, a, c)
        if val < best:
            best, best_a, best_c = val, a, c
    if a_u >= 0 and a_u <= F and c_u >= 0 and c_u <= C:
        return a_u, c_u
    return best_a, best_c


@njit(cache=True)
def _period_rows(Q, QD, P, TAU, active, pks, plant_of_row, radius, area, f_bias, f_max,
                 p_max, w2, gain, E, Mlag, dt, n_steps, status, APP, lo, hi) -> None:
    """Rows ``lo..hi`` of :func:`pneumatic_period`."""
    n_sec = radius.shape[0]
    ndof = 2 * n_sec
    nq = hi - lo
    pc = np.empty((nq, n_sec, 3))
    tau = np.empty((nq, ndof))
    no_loads = np.empty((0, 0, 0, 2))
    no_app = np.empty((0, 0))
    shared = pks.shape[0] == 1
    for r in range(nq):
        b = lo + r
        status[b] = 0 if active[b] else _INACTIVE
        for i in range(n_sec):
            fa, fc = _allocate_section(Q[b, 2 * i], Q[b, 2 * i + 1], TAU[b, 2 * i],
                                       TAU[b, 2 * i + 1], radius[i], f_max[i], f_bias[i],
                                       w2[i, 0], w2[i, 1])
            for j in range(3):
                f = fa if j == 0 else 0.5 * fc
                pj = f / area[i]
                if gain.shape[0] > 0:  # the regulators deliver gain x the pressure asked for
                    pj = pj * gain[b, i]
                    if pj > p_max:
                        pj = p_max
                pc[r, i, j] = pj
        for c in range(ndof):
            APP[b, c] = 0.0
    for _ in range(n_steps):
        for r in range(nq):
            b = lo + r
            for i in range(n_sec):
                s, k = Q[b, 2 * i], Q[b, 2 * i + 1]
                m, e = Mlag[b, i], E[b, i]
                t_s = 0.0
                t_k = 0.0
                for j in range(3):
                    dc = radius[i] * COS_PSI[j]
                    df = (pc[r, i, j] + (P[b, i, j] - pc[r, i, j]) * m) * area[i] - f_bias[i]
                    t_s += (1.0 - k * dc) * df
                    t_k += (-s * dc) * df
                tau[r, 2 * i] = t_s
                tau[r, 2 * i + 1] = t_k
                if active[b]:
                    for j in range(3):
                        P[b, i, j] = pc[r, i, j] + (P[b, i, j] - pc[r, i, j]) * e
            for c in range(ndof):
                APP[b, c] += tau[r, c]
        if shared:
            CF.integrate_batch(Q[lo:hi], QD[lo:hi], tau, no_loads, pks[0], dt, 1, 0,
                               status[lo:hi], no_app)
        else:
            for r in range(nq):
                b = lo + r
                CF.integrate_batch(Q[b:b + 1], QD[b:b + 1], tau[r:r + 1], no_loads,
                                   pks[plant_of_row[b]], dt, 1, 0, status[b:b + 1], no_app)
    for r in range(nq):
        b = lo + r
        if not active[b]:
            status[b] = 0
        for c in range(ndof):
            APP[b, c] /= max(n_steps, 1)


@njit(cache=True)
def _period_serial(Q, QD, P, TAU, active, pks, plant_of_row, radius, area, f_bias, f_max,
                   p_max, w2, gain, E, Mlag, dt, n_steps, status, APP) -> None:
    _period_rows(Q, QD, P, TAU, active, pks, plant_of_row, radius, area, f_bias, f_max, p_max,
                 w2, gain, E, Mlag, dt, n_steps, status, APP, 0, Q.shape[0])


@njit(cache=True, parallel=True)
def _period_parallel(Q, QD, P, TAU, active, pks, plant_of_row, radius, area, f_bias, f_max,
                     p_max, w2, gain, E, Mlag, dt, n_steps, status, APP, n_chunks) -> None:
    B = Q.shape[0]
    for c in prange(n_chunks):
        _period_rows(Q, QD, P, TAU, active, pks, plant_of_row, radius, area, f_bias, f_max,
                     p_max, w2, gain, E, Mlag, dt, n_steps, status, APP, c * B // n_chunks,
                     (c + 1) * B // n_chunks)


def supports(plant: object) -> bool:
    """True if ``plant`` is a closed-form :class:`PlanarPCC` (the kernel this period runs)."""
    return type(plant) is PlanarPCC and plant.kernel == "closed_form"


class PneumaticPeriod:
    """The compiled control period of ``n_rows`` planar pneumatic rows.

    ``act``: the rows' :class:`PneumaticActuation`; ``plant``: the closed-form
    :class:`PlanarPCC` of every row, or with ``per_row`` the initial plant of each row, which
    :meth:`set_plant` replaces. :meth:`run` advances the state and pressures in place.
    """

    def __init__(self, act: PneumaticActuation, plant: PlanarPCC, n_rows: int,
                 per_row: bool = False) -> None:
        if not supports(plant):
            raise ValueError(f"PneumaticPeriod needs a closed-form PlanarPCC, got {plant!r}")
        p = act.params
        self.act = act
        self.B = int(n_rows)
        self._radius = np.ascontiguousarray(p.radius)
        self._area = np.ascontiguousarray(p.area)
        self._f_bias = np.ascontiguousarray(p.f_bias)
        self._f_max = np.ascontiguousarray(p.f_max)
        self._w2 = np.ascontiguousarray(act._w ** 2)
        self._pks = np.repeat(plant._pk[None], self.B if per_row else 1, axis=0)
        self._plant_of_row = np.arange(self.B, dtype=np.int64) if per_row \
            else np.zeros(self.B, dtype=np.int64)
        self._all = np.ones(self.B, dtype=bool)
        self._no_gain = np.empty((0, 0))
        self._lag_key: tuple | None = None

    def set_plant(self, b: int, plant: PlanarPCC) -> None:
        """Row ``b``'s plant from now on (``per_row`` only)."""
        if self._pks.shape[0] != self.B or not supports(plant):
            raise ValueError("set_plant needs per_row=True and a closed-form PlanarPCC")
        self._pks[b] = plant._pk

    def _lag(self, dt: float, time_constant: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """``(e, m)`` of :meth:`PneumaticActuation.lag_coefficients` per row and section."""
        key = (dt, None if time_constant is None else time_constant.tobytes())
        if key != self._lag_key:
            e, m = self.act.lag_coefficients(dt, time_constant)
            shape = (self.B, self.act.n, 1)
            self._E = np.ascontiguousarray(np.broadcast_to(e, shape)[..., 0])
            self._M = np.ascontiguousarray(np.broadcast_to(m, shape)[..., 0])
            self._lag_key = key
        return self._E, self._M

    def run(self, q: np.ndarray, qd: np.ndarray, p: np.ndarray, tau: np.ndarray, dt: float,
            n_steps: int, active: np.ndarray | None = None, gain: np.ndarray | None = None,
            time_constant: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Advance ``n_steps`` physics steps of ``dt`` (RK4) under the pressures allocated for
        the generalized forces ``tau (B, 2n)``: ``q, qd (B, 2n)`` and ``p (B, n, 3)`` [Pa]
        in place (C-contiguous float64). ``active (B,)``: the rows to advance (None: all;
        the others keep state and pressures). ``gain (B, n)``: the regulators' force gain;
        ``time_constant (B, n, 1)``: per-actuator lags (None: the params'). Returns
        ``(mean applied generalized force (B, 2n), status (B,))``."""
        E, M = self._lag(dt, time_constant)
        status = np.zeros(self.B, dtype=np.int64)
        applied = np.empty_like(q)
        args = (q, qd, p, np.ascontiguousarray(tau, dtype=np.float64),
                self._all if active is None else np.ascontiguousarray(active, dtype=bool),
                self._pks, self._plant_of_row, self._radius, self._area, self._f_bias,
                self._f_max, float(self.act.params.p_max), self._w2,
                self._no_gain if gain is None else np.ascontiguousarray(gain, dtype=np.float64),
                E, M, float(dt), int(n_steps), status, applied)
        threads = numba.get_num_threads()
        if self.B > 1 and self.B * n_steps >= _PARALLEL_MIN_WORK and threads > 1:
            _period_parallel(*args, min(self.B, threads))
        else:
            _period_serial(*args)
        return applied, status


__all__ = ["PneumaticPeriod", "supports"]
