"""The one fixed-step integrator of every arm model: classical RK4 and semi-implicit Euler.

The row loop (:func:`row_loop`) is written once and takes the model's acceleration function;
each compiled kernel module makes its integrator of it with two module-level functions (numba
caches them keyed on that module's file, like every kernel of the package)::

    @njit(cache=True, _nrt=False)
    def integrate_rows(Q, QD, TAU, L, args, dt, n_steps, method, status, APP, lo, hi, ws, X):
        row_loop(accel, load_forces, Q, QD, TAU, L, args, dt, n_steps, method, status, APP,
                 lo, hi, ws, X)

    @njit(cache=True, parallel=True)
    def integrate_parallel(Q, QD, TAU, L, args, dt, n_steps, method, status, APP, n_chunks):
        in_chunks(integrate_rows, workspace, Q, QD, TAU, L, args, dt, n_steps, method, status,
                  APP, n_chunks)

with ``ws = workspace(ndof)`` the acceleration's workspace and ``X = loop_workspace(ndof)``.
The templates are inlined there (``inline="always"``), and so is an acceleration function
declared ``inline="always"``: the row loop is one compiled function per model, as fast as a
hand-written one. It is compiled without numba's reference counting (``_nrt=False``; it
allocates nothing): the arrays that the inlined functions name would otherwise cost an atomic
increment and decrement each, at every stage (40 % of a planar step). An edit of this file
reaches a cached integrator only when its kernel module changes or its cache is cleared
(numba's cache follows one file).

The stage arithmetic (:func:`rk4_weights`, :func:`rk4_element`, :func:`rk4_end`,
:func:`euler_element`, one coordinate each) and the status rule (:func:`commit`) are the same
inline functions for every model. A model whose acceleration is not compiled
(:class:`~octarm_gym.model.appendix_d.AppendixDModel`) drives those same functions over its
rows (:func:`stage_rows`, :func:`commit_rows`).

Status codes of a row: :data:`STATUS_OK`; :data:`STATUS_NONFINITE` (a non-finite input or
state, diverged); :data:`STATUS_DEGENERATE` (an acceleration failed: mass matrix not positive
definite, or the model undefined there). A failing row keeps its last finite state.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_DEGENERATE = 2
STATUS_REASONS = {STATUS_OK: None, STATUS_NONFINITE: "non-finite state (diverged)",
                  STATUS_DEGENERATE: "degenerate configuration (mass matrix not positive definite)"}
INTEGRATORS = {"rk4": 0, "semi_implicit_euler": 1}
NO_LOADS = np.empty((0, 0, 0, 2))
NO_APPLIED = np.empty((0, 0))


@njit(cache=True, inline="always")
def rk4_weights(stage: int, dt: float) -> tuple[float, float]:
    """Classical RK4, stage ``0..3``: the weight ``w`` (``1, 2, 2, 1``) of the slope taken at
    this stage's trial state and the offset ``c`` (``dt/2, dt/2, dt``) of the next trial state."""
    return (1.0 if stage == 0 or stage == 3 else 2.0), (dt if stage == 2 else 0.5 * dt)


@njit(cache=True, inline="always")
def rk4_element(w, c, q, v, a, vt, sq, sv) -> tuple[float, float, float, float]:
    """One coordinate of an RK4 stage: the slopes ``(vt, a)`` of the trial state, weighted
    ``w``, added to the sums ``(sq, sv)``; the next trial state ``(q + c vt, v + c a)``.
    Returns ``(qt, vt, sq, sv)``."""
    return q + c * vt, v + c * a, sq + w * vt, sv + w * a


@njit(cache=True, inline="always")
def rk4_end(dt, q, v, sq, sv) -> tuple[float, float]:
    """One coordinate of the end of an RK4 step: ``(q, v) + dt/6 (sq, sv)``."""
    return q + dt / 6.0 * sq, v + dt / 6.0 * sv


@njit(cache=True, inline="always")
def euler_element(dt, q, v, a) -> tuple[float, float]:
    """One coordinate of a semi-implicit Euler step: the velocity first, then the position with
    the new velocity (symplectic for a constant ``M``, first order here)."""
    vn = v + dt * a
    return q + dt * vn, vn


@njit(cache=True, inline="always")
def commit(q, v, qt, vt, ok) -> int:
    """The step's status: degenerate unless every acceleration ``ok``; non-finite unless the
    end state ``(qt, vt)`` is finite; else copy it into ``(q, v)`` and return OK."""
    if not ok:
        return STATUS_DEGENERATE
    for r in range(q.shape[0]):
        if not (math.isfinite(qt[r]) and math.isfinite(vt[r])):
            return STATUS_NONFINITE
    for r in range(q.shape[0]):
        q[r] = qt[r]
        v[r] = vt[r]
    return STATUS_OK


@njit(cache=True)
def stage_rows(stage, method, dt, Q, V, A, QT, VT, SQ, SV) -> None:
    """Stage ``stage`` of every row (the driver of a model without a compiled acceleration):
    from the accelerations ``A`` at the trial states ``(QT, VT)``, the next trial states, or
    after the last stage the ends of the step (:func:`row_loop`'s arithmetic)."""
    w, c = rk4_weights(stage, dt)
    for b in range(Q.shape[0]):
        for r in range(Q.shape[1]):
            if method != 0:
                QT[b, r], VT[b, r] = euler_element(dt, Q[b, r], V[b, r], A[b, r])
                continue
            QT[b, r], VT[b, r], SQ[b, r], SV[b, r] = rk4_element(
                w, c, Q[b, r], V[b, r], A[b, r], VT[b, r], SQ[b, r], SV[b, r])
            if stage == 3:
                QT[b, r], VT[b, r] = rk4_end(dt, Q[b, r], V[b, r], SQ[b, r], SV[b, r])


@njit(cache=True)
def commit_rows(Q, V, QT, VT, OK, status) -> None:
    """:func:`commit` of every row into ``status``."""
    for b in range(Q.shape[0]):
        status[b] = commit(Q[b], V[b], QT[b], VT[b], OK[b])


@njit(inline="always")
def row_loop(accel, load_forces, Q, QD, TAU, L, args, dt, n_steps, method, status, APP, lo, hi,
             ws, X) -> None:
    """Rows ``lo..hi``: advance ``(Q, QD)`` in place by ``n_steps`` steps of ``dt``.

    ``accel(q, v, tau, args, ws, out) -> bool`` writes the accelerations of one state into
    ``out`` and returns False where they fail (a degenerate state); ``ws`` is its workspace.
    Generalized forces: ``TAU`` (constant) or, if ``L (B, n_steps, ...)`` is not empty,
    ``load_forces(q, TAU[b], L[b, step], out)`` at each step's initial configuration, held over
    the step, their mean into ``APP``. ``method``: a value of :data:`INTEGRATORS`. ``X (6,
    ndof)`` is the loop's own workspace. A row with a non-finite input or a nonzero ``status``
    on entry is not advanced (its loads still count as applied). Allocates nothing."""
    ndof = Q.shape[1]
    a, qt, vt, sq, sv, tl = X[0], X[1], X[2], X[3], X[4], X[5]
    n_stages = 4 if method == 0 else 1
    loaded = L.shape[0] > 0
    for b in range(lo, hi):
        q = Q[b]
        v = QD[b]
        tau = TAU[b]
        for r in range(ndof):
            if not (math.isfinite(q[r]) and math.isfinite(v[r]) and math.isfinite(tau[r])):
                status[b] = STATUS_NONFINITE
        if loaded:
            for r in range(ndof):
                APP[b, r] = 0.0
        for step in range(n_steps):
            if loaded:
                load_forces(q, TAU[b], L[b, step], tl)
                for r in range(ndof):
                    APP[b, r] += tl[r]
                tau = tl
            if status[b] != STATUS_OK:
                continue
            ok = True
            for r in range(ndof):
                qt[r] = q[r]
                vt[r] = v[r]
                sq[r] = 0.0
                sv[r] = 0.0
            for stage in range(n_stages):
                ok &= accel(qt, vt, tau, args, ws, a)
                if method != 0:
                    for r in range(ndof):
                        qt[r], vt[r] = euler_element(dt, q[r], v[r], a[r])
                    break
                w, c = rk4_weights(stage, dt)
                for r in range(ndof):
                    qt[r], vt[r], sq[r], sv[r] = rk4_element(w, c, q[r], v[r], a[r], vt[r],
                                                             sq[r], sv[r])
            if method == 0:
                for r in range(ndof):
                    qt[r], vt[r] = rk4_end(dt, q[r], v[r], sq[r], sv[r])
            status[b] = commit(q, v, qt, vt, ok)
        if loaded and n_steps > 0:
            for r in range(ndof):
                APP[b, r] /= n_steps


@njit(cache=True)
def loop_workspace(ndof: int) -> np.ndarray:
    """The ``(6, ndof)`` workspace ``X`` of :func:`row_loop`."""
    return np.empty((6, ndof))


@njit(inline="always")
def in_chunks(rows, alloc, Q, QD, TAU, L, args, dt, n_steps, method, status, APP, n_chunks
              ) -> None:
    """``rows`` (a compiled :func:`row_loop`) over ``n_chunks`` contiguous row blocks on numba
    threads (inside a ``parallel=True`` function), each with its workspaces ``alloc(ndof)``
    and :func:`loop_workspace`."""
    B, ndof = Q.shape
    for c in prange(n_chunks):
        rows(Q, QD, TAU, L, args, dt, n_steps, method, status, APP, c * B // n_chunks,
             (c + 1) * B // n_chunks, alloc(ndof), loop_workspace(ndof))


@njit(cache=True, inline="always")
def no_load_forces(q, tau, loads, out) -> None:
    """The load map of a model without section loads: ``out = tau``."""
    for r in range(q.shape[0]):
        out[r] = tau[r]
