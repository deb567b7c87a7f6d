"""The one fixed-step integrator of every arm model: classical RK4 and semi-implicit Euler.

:func:`make_integrator` compiles the row loop for a model's acceleration function (numba),
serial and parallel; the stage arithmetic (:func:`stage_update`) and the status rule
(:func:`commit`) are the same inline functions for every model. A model whose acceleration is
not compiled (:class:`~octarm_gym.model.appendix_d.AppendixDModel`) drives those same two
functions over its rows (:func:`stage_rows`, :func:`commit_rows`).

Status codes of a row: :data:`STATUS_OK`; :data:`STATUS_NONFINITE` (a non-finite input or
state, diverged); :data:`STATUS_DEGENERATE` (an acceleration failed: mass matrix not positive
definite, or the model undefined there). A failing row keeps its last finite state.
"""

from __future__ import annotations

import math
import os
import types
from collections.abc import Callable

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
def stage_update(stage, method, dt, q, v, a, qt, vt, sq, sv) -> bool:
    """Take the acceleration ``a`` at the trial state ``(qt, vt)`` of ``stage``; write the next
    stage's trial state, or after the last stage the end of the step, into ``(qt, vt)``.
    Returns True after the last stage.

    ``method`` 0, classical RK4: stages at ``0, dt/2, dt/2, dt`` with weights ``1, 2, 2, 1``
    summed in ``sq``, ``sv`` (zero on entry). ``method`` 1, semi-implicit Euler: the velocity
    first, then the position with the new velocity (symplectic for a constant ``M``, first
    order here)."""
    ndof = q.shape[0]
    if method != 0:
        for r in range(ndof):
            vt[r] = v[r] + dt * a[r]
            qt[r] = q[r] + dt * vt[r]
        return True
    w = 1.0 if stage == 0 or stage == 3 else 2.0
    c = dt if stage == 2 else 0.5 * dt
    for r in range(ndof):
        sq[r] += w * vt[r]
        sv[r] += w * a[r]
        qt[r] = q[r] + c * vt[r]
        vt[r] = v[r] + c * a[r]
    if stage < 3:
        return False
    for r in range(ndof):
        qt[r] = q[r] + dt / 6.0 * sq[r]
        vt[r] = v[r] + dt / 6.0 * sv[r]
    return True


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
    """:func:`stage_update` of every row (the driver of a model without a compiled acceleration)."""
    for b in range(Q.shape[0]):
        stage_update(stage, method, dt, Q[b], V[b], A[b], QT[b], VT[b], SQ[b], SV[b])


@njit(cache=True)
def commit_rows(Q, V, QT, VT, OK, status) -> None:
    """:func:`commit` of every row into ``status``."""
    for b in range(Q.shape[0]):
        status[b] = commit(Q[b], V[b], QT[b], VT[b], OK[b])


def _integrate_rows(Q, QD, TAU, L, args, dt, n_steps, method, status, APP, lo, hi):
    """Rows ``lo..hi``: advance ``(Q, QD)`` in place by ``n_steps`` steps of ``dt``.

    Generalized forces: ``TAU`` (constant) or, if ``L (B, n_steps, ...)`` is not empty,
    ``LOAD_FORCES(q, TAU[b], L[b, step], out)`` at each step's initial configuration, held over
    the step, their mean into ``APP``. A row with a non-finite input or a nonzero ``status`` on
    entry is not advanced (its loads still count as applied)."""
    ndof = Q.shape[1]
    ws = ALLOC(ndof)  # noqa: F821 - ALLOC, ACCEL, LOAD_FORCES, ROWS: bound by _specialize
    X = np.empty((6, ndof))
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
                LOAD_FORCES(q, TAU[b], L[b, step], tl)  # noqa: F821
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
                ok &= ACCEL(qt, vt, tau, args, ws, a)  # noqa: F821
                if stage_update(stage, method, dt, q, v, a, qt, vt, sq, sv):
                    break
            status[b] = commit(q, v, qt, vt, ok)
        if loaded and n_steps > 0:
            for r in range(ndof):
                APP[b, r] /= n_steps


def _integrate_parallel(Q, QD, TAU, L, args, dt, n_steps, method, status, APP, n_chunks):
    """``ROWS`` over ``n_chunks`` contiguous row blocks in parallel."""
    B = Q.shape[0]
    for c in prange(n_chunks):
        ROWS(Q, QD, TAU, L, args, dt, n_steps, method, status, APP,  # noqa: F821
             c * B // n_chunks, (c + 1) * B // n_chunks)


@njit(cache=True, inline="always")
def no_load_forces(q, tau, loads, out) -> None:
    """The load map of a model without section loads: ``out = tau``."""
    for r in range(q.shape[0]):
        out[r] = tau[r]


def _specialize(template: Callable, name: str, parallel: bool, source: str, **names):
    """``template`` compiled with the global ``names`` bound (numba caches it on disk). The
    name carries the stamp of ``source`` (the file of the acceleration) so that an edit there
    recompiles, as numba does for an edit of this file."""
    st = os.stat(source)
    tag = f"{name}_{st.st_mtime_ns:x}_{st.st_size:x}"
    fn = types.FunctionType(template.__code__, {**template.__globals__, **names}, tag)
    fn.__qualname__ = tag
    fn.__doc__ = template.__doc__
    return njit(cache=True, parallel=parallel)(fn)


def make_integrator(accel: Callable, alloc: Callable, load_forces: Callable = no_load_forces
                    ) -> tuple[Callable, Callable]:
    """The integrator of one model: ``(rows, parallel)`` compiled functions.

    ``accel(q, v, tau, args, ws, out) -> bool`` (numba, preferably ``inline="always"``) writes
    the accelerations of one state into ``out`` and returns False where they fail (a degenerate
    state); ``alloc(n_dof)`` makes its workspace ``ws`` (once per call); ``load_forces(q, tau,
    loads, out)`` maps one step's loads to generalized forces.

    ``rows(Q, QD, TAU, L, args, dt, n_steps, method, status, APP, lo, hi)`` integrates rows
    ``lo..hi`` (see :func:`_integrate_rows`; ``method`` a value of :data:`INTEGRATORS`,
    ``L`` = :data:`NO_LOADS` and ``APP`` = :data:`NO_APPLIED` without loads);
    ``parallel(..., APP, n_chunks)`` splits all rows into ``n_chunks`` blocks on numba threads.
    """
    py = getattr(accel, "py_func", accel)
    name = f"integrate_{py.__module__.rsplit('.', 1)[-1].lstrip('_')}_{py.__name__}"
    source = py.__code__.co_filename
    rows = _specialize(_integrate_rows, name, False, source, ACCEL=accel, ALLOC=alloc,
                       LOAD_FORCES=load_forces)
    par = _specialize(_integrate_parallel, name + "_parallel", True, source, ROWS=rows)
    return rows, par
