"""The public method layer of every arm model in the form of thesis (3.3).

    M(q) qdd + C(q, qd) qd + G(q) + B(q) + E(q) + D qd = tau

A model subclasses :class:`LagrangianModel` and supplies batched kernels on flattened
``(B, n)`` arrays: :meth:`~LagrangianModel._compute` (the terms), :meth:`~LagrangianModel._forward`
(the accelerations) and the integrator, either compiled (``_integrators``, a kernel module's
``integrate_rows`` and ``integrate_parallel`` from the templates of
:mod:`octarm_gym.model.integrator`, with its ``_integrator_args``) or its own
:meth:`~LagrangianModel._integrate`. This class gives every model the same methods, the same
``(..., n)`` batching and broadcasting, and the same integrator names and status codes; one
float64 state ``(n,)`` skips the batching (:meth:`~LagrangianModel._forward_state`), as do the
``(B, n)`` float64 arrays the envs step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from octarm_gym.model.batching import broadcast_batch
from octarm_gym.model.integrator import INTEGRATORS, NO_APPLIED, NO_LOADS, loop_workspace

_F64 = np.dtype(np.float64)


def is_state(x: object, n: int) -> bool:
    """True for a float64 array of shape ``(n,)`` (the one-state fast path)."""
    return type(x) is np.ndarray and x.dtype is _F64 and x.shape == (n,)


@dataclass(frozen=True)
class DynamicsTerms:
    """The model terms of a state, batched like its inputs.

    ``M (..., n, n)`` the inertia matrix; ``h (..., n)`` everything but ``M qdd``:
    ``C qd + G + B + E + D qd`` (thesis (3.3), the ``N~`` of (5.1)); ``C (..., n, n)`` the
    centripetal-Coriolis matrix if it was asked for, else None."""

    M: np.ndarray
    h: np.ndarray
    C: np.ndarray | None = None


@dataclass
class Terms:
    """All terms of a flattened batch ``(B, ...)``; ``C`` is None unless it was asked for."""

    lead: tuple[int, ...]
    Q: np.ndarray
    QD: np.ndarray
    M: np.ndarray
    h: np.ndarray
    C: np.ndarray | None
    G: np.ndarray
    B: np.ndarray
    E: np.ndarray
    V_gravity: np.ndarray
    V_elastic: np.ndarray

    def shaped(self, arr: np.ndarray) -> np.ndarray:
        return arr.reshape(self.lead + arr.shape[1:])


class LagrangianModel:
    """Methods shared by the arm models; subclasses set ``n_dof`` and ``_damping``."""

    n_dof: int
    _damping: np.ndarray
    # a kernel module's compiled integrator (integrate_rows, integrate_parallel, workspace)
    # and its model arguments, or None
    _integrators: tuple[Callable, Callable, Callable] | None = None
    _integrator_args: object = None
    # rows x steps from which a batch is integrated on all numba threads (None: never)
    _parallel_min_step_work: int | None = None

    # ------------------------------------------------------------------ kernels (subclass)
    def _compute(self, Q: np.ndarray, QD: np.ndarray, want_c: bool) -> dict[str, np.ndarray]:
        """``M (B, n, n)``, ``h = C qd + G + B + E + D qd``, ``C`` (if ``want_c``), ``G``,
        ``B``, ``E`` ``(B, n)``, ``V_gravity``, ``V_elastic`` ``(B,)``."""
        raise NotImplementedError

    def _forward(self, Q: np.ndarray, QD: np.ndarray, TAU: np.ndarray) -> np.ndarray:
        """Accelerations ``(B, n)``; NaN rows where the model is degenerate."""
        raise NotImplementedError

    def _forward_state(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Accelerations of one float64 state ``(n,)``."""
        return self._forward(q[None], qd[None], tau[None])[0]

    def _inverse_state(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Generalized forces of one float64 state ``(n,)``."""
        return self._inverse(q[None], qd[None], qdd[None])[0]

    def _inverse(self, Q: np.ndarray, QD: np.ndarray, QDD: np.ndarray) -> np.ndarray:
        """Generalized forces ``(B, n)`` of a flattened batch, thesis (3.3)."""
        t = self._terms(Q, QD)
        return np.einsum("bij,bj->bi", t.M, QDD) + t.h

    def _integrate(self, Q: np.ndarray, QD: np.ndarray, TAU: np.ndarray, L: np.ndarray,
                   APP: np.ndarray, dt: float, n_steps: int, method: int,
                   status: np.ndarray) -> None:
        """Advance ``Q, QD`` in place with the compiled integrator (per-step loads ``L``, their
        mean applied force into ``APP``); flag failing rows in ``status``, never raise."""
        rows, parallel, _ = self._integrators  # type: ignore[misc]
        B = Q.shape[0]
        work = self._parallel_min_step_work
        threads = numba.get_num_threads()
        if work is not None and B > 1 and B * n_steps >= work and threads > 1:
            parallel(Q, QD, TAU, L, self._integrator_args, dt, n_steps, method, status, APP,
                     min(B, threads))
        else:
            rows(Q, QD, TAU, L, self._integrator_args, dt, n_steps, method, status, APP, 0, B,
                 *self._row_workspace())

    def _row_workspace(self) -> tuple[object, np.ndarray]:
        """The workspaces ``(ws, X)`` of the serial integrator, made once per model (a compiled
        call holds the GIL to its end, so a model never runs two at a time)."""
        ws = self.__dict__.get("_ws")
        if ws is None:
            ws = self._ws = (self._integrators[2](self.n_dof),  # type: ignore[index]
                             loop_workspace(self.n_dof))
        return ws

    # ------------------------------------------------------------------ terms
    def _terms(self, q: np.ndarray, qd: np.ndarray | None = None, want_c: bool = False) -> Terms:
        n = self.n_dof
        if qd is None:
            (Q,), lead = broadcast_batch((q, n, "q"))
            QD = np.zeros_like(Q)
        else:
            (Q, QD), lead = broadcast_batch((q, n, "q"), (qd, n, "qd"))
        t = self._compute(Q, QD, want_c)
        return Terms(lead, Q, QD, t["M"], t["h"], t.get("C"), t["G"], t["B"], t["E"],
                     t["V_gravity"], t["V_elastic"])

    def terms(self, q: np.ndarray, qd: np.ndarray, coriolis: bool = False) -> DynamicsTerms:
        """``M`` and ``h = C qd + G + B + E + D qd`` (and ``C`` if ``coriolis``) in one model
        evaluation: what a controller needs per step, thesis (3.3); leading batch shape of
        ``q`` and ``qd`` broadcast."""
        t = self._terms(q, qd, want_c=coriolis)
        C = t.shaped(t.C) if coriolis and t.C is not None else None
        return DynamicsTerms(t.shaped(t.M), t.shaped(t.h), C)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix ``M(q)``, ``(..., n, n)``."""
        t = self._terms(q)
        return t.shaped(t.M)

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Centripetal-Coriolis matrix ``C(q, qd)`` (``N`` of thesis (3.3)), ``(..., n, n)``."""
        t = self._terms(q, qd, want_c=True)
        assert t.C is not None
        return t.shaped(t.C)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity forces ``G(q)``, ``(..., n)``."""
        t = self._terms(q)
        return t.shaped(t.G)

    def bending_forces(self, q: np.ndarray) -> np.ndarray:
        """Bending forces ``B(q)`` of thesis (3.3), ``(..., n)``."""
        t = self._terms(q)
        return t.shaped(t.B)

    def extension_forces(self, q: np.ndarray) -> np.ndarray:
        """Extension forces ``E(q)`` of thesis (3.3), ``(..., n)``."""
        t = self._terms(q)
        return t.shaped(t.E)

    def elastic_forces(self, q: np.ndarray) -> np.ndarray:
        """``B(q) + E(q)``, ``(..., n)``."""
        t = self._terms(q)
        return t.shaped(t.B + t.E)

    def damping_forces(self, qd: np.ndarray) -> np.ndarray:
        """Viscous damping ``D qd``, ``(..., n)``."""
        (QD,), lead = broadcast_batch((qd, self.n_dof, "qd"))
        return (QD * self._damping).reshape(lead + (self.n_dof,))

    def nonlinear_forces(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Everything but ``M qdd``: ``C qd + G + B + E + D qd`` (the ``N~`` of thesis (5.1))."""
        t = self._terms(q, qd)
        return t.shaped(t.h)

    # ------------------------------------------------------------------ dynamics
    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Accelerations ``qdd = M^-1 (tau - C qd - G - B - E - D qd)``, ``(..., n)``.

        Rows in a degenerate configuration (``M`` not positive definite) return NaN."""
        n = self.n_dof
        if is_state(q, n) and is_state(qd, n) and is_state(tau, n):
            return self._forward_state(q, qd, tau)
        (Q, QD, TAU), lead = broadcast_batch((q, n, "q"), (qd, n, "qd"), (tau, n, "tau"))
        return self._forward(Q, QD, TAU).reshape(lead + (n,))

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Generalized forces ``tau = M qdd + C qd + G + B + E + D qd``, thesis (3.3)."""
        n = self.n_dof
        if is_state(q, n) and is_state(qd, n) and is_state(qdd, n):
            return self._inverse_state(q, qd, qdd)
        (Q, QD, QDD), lead = broadcast_batch((q, n, "q"), (qd, n, "qd"), (qdd, n, "qdd"))
        return self._inverse(Q, QD, QDD).reshape(lead + (n,))

    # ------------------------------------------------------------------ energies
    def kinetic_energy(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``T = 1/2 qd^T M qd``, ``(...)``."""
        t = self._terms(q, qd)
        return t.shaped(0.5 * np.einsum("bi,bij,bj->b", t.QD, t.M, t.QD))

    def potential_energy(self, q: np.ndarray) -> np.ndarray:
        """Elastic plus gravitational potential ``V``, ``(...)``."""
        t = self._terms(q)
        return t.shaped(t.V_gravity + t.V_elastic)

    def energy(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Total mechanical energy ``T + V``, ``(...)``."""
        return self.kinetic_energy(q, qd) + self.potential_energy(q)

    # ------------------------------------------------------------------ integration
    def step(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, dt: float = 1e-3,
             n_steps: int = 1, method: str = "rk4"
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Integrate ``n_steps`` fixed steps of ``dt`` under constant ``tau`` (zero-order hold).

        Returns ``(q, qd, status)``; ``status`` (shape ``(...)``, int) is 0 where the state
        stayed finite, else a code of :data:`octarm_gym.model.integrator.STATUS_REASONS`
        (that row keeps its last finite state). The inputs are not modified.
        """
        q, qd, status, _ = self._run(q, qd, tau, None, dt, n_steps, method)
        return q, qd, status

    def _run(self, q, qd, tau, loads: np.ndarray | None, dt: float, n_steps: int, method: str
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        """:meth:`step` with optional per-step loads ``(..., n_steps, ...)`` (then also the mean
        applied generalized force)."""
        code = INTEGRATORS.get(method) if isinstance(method, str) else None
        if code is None:
            raise ValueError(f"method must be one of {sorted(INTEGRATORS)}, got {method!r}")
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a positive number, got {dt}")
        n_steps = int(n_steps)
        if n_steps < 0:
            raise ValueError(f"n_steps must be >= 0, got {n_steps}")
        n = self.n_dof
        if (type(q) is np.ndarray and type(qd) is np.ndarray and type(tau) is np.ndarray
                and q.ndim == 2 and q.shape == qd.shape == tau.shape and q.shape[1] == n
                and q.dtype is _F64 and qd.dtype is _F64 and tau.dtype is _F64):
            lead = q.shape[:1]  # fast path: (B, n) float64 arrays, as the envs pass them
            Q, QD, TAU = q.copy(), qd.copy(), np.ascontiguousarray(tau)
        else:
            (Q, QD, TAU), lead = broadcast_batch((q, n, "q"), (qd, n, "qd"), (tau, n, "tau"))
            Q, QD = Q.copy(), QD.copy()
        B = Q.shape[0]
        if loads is None:
            L, APP = NO_LOADS, NO_APPLIED
        else:
            L = np.ascontiguousarray(np.broadcast_to(loads, lead + loads.shape[-3:])
                                     ).reshape((B,) + loads.shape[-3:])
            APP = np.empty_like(Q)
        status = np.zeros(B, dtype=np.int64)
        self._integrate(Q, QD, TAU, L, APP, float(dt), n_steps, code, status)
        out = (Q.reshape(lead + (n,)), QD.reshape(lead + (n,)), status.reshape(lead))
        return out + ((APP.reshape(lead + (n,)) if loads is not None else None),)
