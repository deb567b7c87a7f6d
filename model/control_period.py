"""One control period of the planar arm (zero-order hold, RK4) in one compiled call.

:class:`ControlPeriod` advances ``B`` rows of the closed-form :class:`PlanarPCC` (thesis
(3.3), docs/MODEL.md section 3) by the ``n_steps`` physics steps of one control period, in
place, with no Python per physics step and no validation per call:

* torque actuation: :meth:`PlanarPCC.step` under the held generalized forces, the same
  kernel call (:func:`octarm_gym.model._pcc_closed_form.integrate_rows`) on all rows, or one
  call per row when every row has its own plant (the per-episode mismatch);
* pneumatic actuation: the arithmetic of :meth:`PneumaticActuation.substeps` driving
  :meth:`PlanarPCC.step` one physics step at a time (:mod:`octarm_gym.model.actuation`),
  operation for operation: per row the bounded least-squares allocation of the commanded
  generalized forces at the period's initial configuration (the closed form of
  :meth:`PneumaticActuation.allocate`), the pressure command ``p_cmd = f / area`` (times the
  regulators' ``force_gain``, capped at ``p_max``), then per physics step the mean lagged
  pressure ``p_cmd + (p - p_cmd) m``, its generalized forces ``tau = A(q)^T (f - f_bias)`` at
  the step's initial configuration, one RK4 step and the exact lag
  ``p <- p_cmd + (p - p_cmd) e``.

A row whose integrator status turns non-zero keeps its last finite state and status (its
forces still count as applied); rows left out by ``active`` are not advanced. Both give the
bits of the Python loops they replace (``tests/test_pneumatic_compiled.py``).
"""

from __future__ import annotations

import os

import numba
import numpy as np
from numba import njit, prange

from octarm_gym.model import _pcc_closed_form as CF
from octarm_gym.model import _pcc_kernels as K
from octarm_gym.model import actuation, integrator
from octarm_gym.model.actuation import COS_PSI, PneumaticActuation
from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.model.integrator import loop_workspace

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
    """``x^T G x - 2 h^T x`` of the weighted least squares at ``x = (a, c)``."""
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


# columns of the packed actuator constants, one row per section (ControlPeriod)
A_RADIUS, A_AREA, A_FBIAS, A_FMAX, A_W2S, A_W2K, A_PMAX = range(7)


@njit(cache=True)
def _pneumatic_rows(Q, QD, P, TAU, active, pks, plant_of_row, ac, gain, lag, dt, n_steps, status,
                 APP, lo, hi) -> None:
    """Rows ``lo..hi`` of :meth:`ControlPeriod.run`; ``ac (n, 7)`` the packed actuator
    constants, ``lag (B, n, 2)`` the lag coefficients ``(e, m)`` per row and section."""
    n_sec = ac.shape[0]
    ndof = 2 * n_sec
    nq = hi - lo
    pc = np.empty((nq, n_sec, 3))
    tau = np.empty((nq, ndof))
    no_loads = np.empty((0, 0, 0, 2))
    no_app = np.empty((0, 0))
    ws, X = CF.workspace(ndof), loop_workspace(ndof)
    shared = pks.shape[0] == 1
    for r in range(nq):
        b = lo + r
        status[b] = 0 if active[b] else _INACTIVE
        for i in range(n_sec):
            fa, fc = _allocate_section(Q[b, 2 * i], Q[b, 2 * i + 1], TAU[b, 2 * i],
                                       TAU[b, 2 * i + 1], ac[i, A_RADIUS], ac[i, A_FMAX],
                                       ac[i, A_FBIAS], ac[i, A_W2S], ac[i, A_W2K])
            for j in range(3):
                f = fa if j == 0 else 0.5 * fc
                pj = f / ac[i, A_AREA]
                if gain.shape[0] > 0:  # the regulators deliver gain x the pressure asked for
                    pj = pj * gain[b, i]
                    if pj > ac[i, A_PMAX]:
                        pj = ac[i, A_PMAX]
                pc[r, i, j] = pj
        for c in range(ndof):
            APP[b, c] = 0.0
    for _ in range(n_steps):
        for r in range(nq):
            b = lo + r
            for i in range(n_sec):
                s, k = Q[b, 2 * i], Q[b, 2 * i + 1]
                e, m = lag[b, i, 0], lag[b, i, 1]
                t_s = 0.0
                t_k = 0.0
                for j in range(3):
                    dc = ac[i, A_RADIUS] * COS_PSI[j]
                    df = (pc[r, i, j] + (P[b, i, j] - pc[r, i, j]) * m) * ac[i, A_AREA] \
                        - ac[i, A_FBIAS]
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
            CF.integrate_rows(Q[lo:hi], QD[lo:hi], tau, no_loads, pks[0], dt, 1, 0,
                              status[lo:hi], no_app, 0, nq, ws, X)
        else:
            for r in range(nq):
                b = lo + r
                CF.integrate_rows(Q[b:b + 1], QD[b:b + 1], tau[r:r + 1], no_loads,
                                  pks[plant_of_row[b]], dt, 1, 0, status[b:b + 1], no_app, 0, 1,
                                  ws, X)
    for r in range(nq):
        b = lo + r
        if not active[b]:
            status[b] = 0
        for c in range(ndof):
            APP[b, c] /= max(n_steps, 1)


@njit(cache=True)
def _pneumatic_serial(Q, QD, P, TAU, active, pks, plant_of_row, ac, gain, lag, dt, n_steps,
                   status, APP) -> None:
    _pneumatic_rows(Q, QD, P, TAU, active, pks, plant_of_row, ac, gain, lag, dt, n_steps, status,
                 APP, 0, Q.shape[0])


@njit(cache=True, parallel=True)
def _pneumatic_parallel(Q, QD, P, TAU, active, pks, plant_of_row, ac, gain, lag, dt, n_steps,
                     status, APP, n_chunks) -> None:
    B = Q.shape[0]
    for c in prange(n_chunks):
        _pneumatic_rows(Q, QD, P, TAU, active, pks, plant_of_row, ac, gain, lag, dt, n_steps,
                     status, APP, c * B // n_chunks, (c + 1) * B // n_chunks)


@njit(cache=True)
def _torque_rows(Q, QD, TAU, active, pks, plant_of_row, dt, n_steps, status, lo, hi) -> None:
    """Rows ``lo..hi`` of the torque period: :func:`CF.integrate_rows` under ``TAU``."""
    no_loads = np.empty((0, 0, 0, 2))
    no_app = np.empty((0, 0))
    ws, X = CF.workspace(Q.shape[1]), loop_workspace(Q.shape[1])
    for b in range(lo, hi):
        status[b] = 0 if active[b] else _INACTIVE
    if pks.shape[0] == 1:
        CF.integrate_rows(Q[lo:hi], QD[lo:hi], TAU[lo:hi], no_loads, pks[0], dt, n_steps, 0,
                          status[lo:hi], no_app, 0, hi - lo, ws, X)
    else:
        for b in range(lo, hi):
            if active[b]:
                CF.integrate_rows(Q[b:b + 1], QD[b:b + 1], TAU[b:b + 1], no_loads,
                                  pks[plant_of_row[b]], dt, n_steps, 0, status[b:b + 1], no_app,
                                  0, 1, ws, X)
    for b in range(lo, hi):
        if not active[b]:
            status[b] = 0


@njit(cache=True)
def _torque_serial(Q, QD, TAU, active, pks, plant_of_row, dt, n_steps, status) -> None:
    _torque_rows(Q, QD, TAU, active, pks, plant_of_row, dt, n_steps, status, 0, Q.shape[0])


@njit(cache=True, parallel=True)
def _torque_parallel(Q, QD, TAU, active, pks, plant_of_row, dt, n_steps, status,
                     n_chunks) -> None:
    B = Q.shape[0]
    for c in prange(n_chunks):
        _torque_rows(Q, QD, TAU, active, pks, plant_of_row, dt, n_steps, status,
                     c * B // n_chunks, (c + 1) * B // n_chunks)


def dependency_stamp() -> tuple[tuple[float, int], ...]:
    """``(mtime, size)`` of the source files the kernels of this module compile in: the
    closed-form kernel they call, the integrator templates it inlines and the modules whose
    constants they read."""
    return tuple((st.st_mtime, st.st_size) for st in
                 (os.stat(m.__file__) for m in (CF, K, integrator, actuation)))  # type: ignore[arg-type]


def _stale_with_dependencies() -> None:
    """numba's disk cache checks only the file of each function: a kernel cached before an
    edit of ``_pcc_closed_form.py`` would keep the old integrator. Add the dependencies'
    stamps to the freshness stamp of every cached kernel of this module (a no-op on a numba
    without that layout)."""
    stamp = dependency_stamp()
    for obj in list(globals().values()):
        cache_file = getattr(getattr(obj, "_cache", None), "_cache_file", None)
        if cache_file is not None and hasattr(cache_file, "_source_stamp"):
            cache_file._source_stamp = (cache_file._source_stamp, stamp)


_stale_with_dependencies()


def supports(plant: object) -> bool:
    """True if ``plant`` is a closed-form :class:`PlanarPCC` (the kernel this period runs)."""
    return type(plant) is PlanarPCC and plant.kernel == "closed_form"


class ControlPeriod:
    """The compiled control period of ``n_rows`` planar rows.

    ``plant``: the closed-form :class:`PlanarPCC` of every row, or with ``per_row`` the
    initial plant of each row, which :meth:`set_plant` replaces; ``act``: the rows'
    :class:`PneumaticActuation` (pneumatic actuation) or None (torque). :meth:`run` advances
    the state (and the pressures) in place.
    """

    def __init__(self, plant: PlanarPCC, n_rows: int, per_row: bool = False,
                 act: PneumaticActuation | None = None) -> None:
        if not supports(plant):
            raise ValueError(f"ControlPeriod needs a closed-form PlanarPCC, got {plant!r}")
        self.act = act
        self.B = int(n_rows)
        self._pks = np.repeat(plant._pk[None], self.B if per_row else 1, axis=0)
        self._plant_of_row = np.arange(self.B, dtype=np.int64) if per_row \
            else np.zeros(self.B, dtype=np.int64)
        self._all = np.ones(self.B, dtype=bool)
        if act is not None:
            p = act.params
            w2 = act._w ** 2
            self._ac = np.stack([p.radius, p.area, p.f_bias, p.f_max, w2[:, 0], w2[:, 1],
                                 np.full(act.n, p.p_max)], axis=1)
            self._no_gain = np.empty((0, 0))
            self._lag_key: tuple | None = None

    def set_plant(self, b: int, plant: PlanarPCC) -> None:
        """Row ``b``'s plant from now on (``per_row`` only)."""
        if self._pks.shape[0] != self.B or not supports(plant):
            raise ValueError("set_plant needs per_row=True and a closed-form PlanarPCC")
        self._pks[b] = plant._pk

    def _lag(self, dt: float, time_constant: np.ndarray | None) -> np.ndarray:
        """``(e, m)`` of :meth:`PneumaticActuation.lag_coefficients` per row and section,
        ``(B, n, 2)`` (recomputed when ``dt`` or the lags change)."""
        key = (dt, None if time_constant is None else time_constant.tobytes())
        if key != self._lag_key:
            e, m = self.act.lag_coefficients(dt, time_constant)  # type: ignore[union-attr]
            shape = (self.B, self.act.n, 1)  # type: ignore[union-attr]
            self._lag_em = np.concatenate([np.broadcast_to(e, shape), np.broadcast_to(m, shape)],
                                          axis=2)
            self._lag_key = key
        return self._lag_em

    def run(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, dt: float, n_steps: int,
            active: np.ndarray | None = None, pressure: np.ndarray | None = None,
            gain: np.ndarray | None = None, time_constant: np.ndarray | None = None
            ) -> tuple[np.ndarray, np.ndarray]:
        """Advance ``n_steps`` RK4 steps of ``dt`` under the generalized forces ``tau (B, 2n)``
        (pneumatic: under the pressures allocated for them): ``q, qd (B, 2n)`` (and
        ``pressure (B, n, 3)`` [Pa]), float64, in place. ``active (B,)``: the rows to advance
        (None: all; the others keep state and pressures). Pneumatic only: ``gain (B, n)``
        the regulators' force gain, ``time_constant (B, n, 1)`` per-actuator lags (None: the
        params'). Returns ``(applied generalized force (B, 2n), status (B,))``: ``tau``
        itself for torque, the mean over the steps for pneumatic actuation."""
        if q.dtype != np.float64 or qd.dtype != np.float64:
            raise TypeError("ControlPeriod.run needs float64 q and qd (advanced in place)")
        status = np.zeros(self.B, dtype=np.int64)
        tau = np.asarray(tau, dtype=np.float64)
        rows = self._all if active is None else np.asarray(active, dtype=bool)
        chunks = 0  # (numba.get_num_threads costs a few us: only asked for large batches)
        if self.B > 1 and self.B * n_steps >= _PARALLEL_MIN_WORK:
            threads = numba.get_num_threads()
            chunks = min(self.B, threads) if threads > 1 else 0
        if self.act is None:
            args = (q, qd, tau, rows, self._pks, self._plant_of_row, float(dt), int(n_steps),
                    status)
            _torque_parallel(*args, chunks) if chunks else _torque_serial(*args)
            return tau, status
        if pressure is None or pressure.dtype != np.float64:
            raise TypeError("pneumatic ControlPeriod.run needs the float64 pressures (B, n, 3)")
        applied = np.empty_like(q)
        args = (q, qd, pressure, tau, rows,  # type: ignore[assignment]
                self._pks, self._plant_of_row, self._ac,
                self._no_gain if gain is None else np.asarray(gain, dtype=np.float64),
                self._lag(dt, time_constant), float(dt), int(n_steps), status, applied)
        _pneumatic_parallel(*args, chunks) if chunks else _pneumatic_serial(*args)  # type: ignore[call-arg]
        return applied, status


__all__ = ["ControlPeriod", "supports"]
