"""Planar piecewise-constant-curvature (PCC) Lagrangian dynamics, docs/MODEL.md section 3.

Equations of motion in the form of thesis (3.3)::

    M(q) qdd + C(q, qd) qd + G(q) + B(q) + E(q) + D qd = tau

with ``q = [s1, k1, s2, k2, ...]``. Mass is distributed uniformly over each section's
material coordinate ``u``; ``M`` and ``C`` are the integrals of ``J^T J`` and ``J^T Jdot``
over the backbone, so ``M`` is symmetric positive definite and ``Mdot - 2C`` is exactly
skew-symmetric (thesis Remark 3). By default the integrals are done in closed form
(:mod:`._pcc_closed_form`); ``n_nodes=N`` selects the Gauss-Legendre reference kernel
(:mod:`._pcc_kernels`) instead. All methods take a leading batch dimension.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from octarm_gym.model import _pcc_closed_form as CF
from octarm_gym.model import _pcc_kernels as K
from octarm_gym.model.batching import broadcast_batch
from octarm_gym.model.params import PlanarParams, default_params

INTEGRATORS = {"rk4": 0, "semi_implicit_euler": 1}
# the integrators' per-row status codes (``step`` returns them; 0 = OK)
STATUS_OK, STATUS_NONFINITE, STATUS_DEGENERATE = K.STATUS_OK, K.STATUS_NONFINITE, K.STATUS_DEGENERATE
STATUS_REASONS = {K.STATUS_OK: None, K.STATUS_NONFINITE: "non-finite state (diverged)",
                  K.STATUS_DEGENERATE: "degenerate configuration (mass matrix not positive definite)"}
# batches at least this large (rows x steps for the integrator) run on all numba threads
_PARALLEL_MIN_FD_ROWS = 256
_PARALLEL_MIN_STEP_WORK = 2000


def gauss_legendre_unit(n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on ``[0, 1]``."""
    if n_nodes < 1:
        raise ValueError(f"n_nodes must be >= 1, got {n_nodes}")
    x, w = np.polynomial.legendre.leggauss(n_nodes)
    return 0.5 * (x + 1.0), 0.5 * w


@dataclass(frozen=True)
class DynamicsTerms:
    """The model terms of a state, batched like its inputs.

    ``M (..., 2n, 2n)`` the inertia matrix; ``h (..., 2n)`` everything but ``M qdd``:
    ``C qd + G + B + E + D qd`` (thesis (3.3), the ``N~`` of (5.1)); ``C (..., 2n, 2n)`` the
    centripetal-Coriolis matrix if it was asked for, else None."""

    M: np.ndarray
    h: np.ndarray
    C: np.ndarray | None = None


@dataclass
class _Terms:
    """All Lagrangian terms of a flattened batch ``(B, ...)`` and its leading shape."""

    lead: tuple[int, ...]
    QD: np.ndarray
    M: np.ndarray
    C: np.ndarray | None
    h: np.ndarray
    G: np.ndarray
    B: np.ndarray
    E: np.ndarray
    V_gravity: np.ndarray
    V_elastic: np.ndarray

    def shaped(self, name: str) -> np.ndarray:
        arr = getattr(self, name)
        return arr.reshape(self.lead + arr.shape[1:])


_F64 = np.dtype(np.float64)


def _is_state(x: object, n: int) -> bool:
    """True for a float64 array of shape ``(n,)`` (the one-state fast path)."""
    return type(x) is np.ndarray and x.dtype is _F64 and x.shape == (n,)


class PlanarPCC:
    """The planar n-section PCC arm of docs/MODEL.md section 3 (default: 3 OctArm-like sections).

    Args:
        params: physical parameters (default: ``configs/model/octarm.yaml``).
        n_nodes: None (default) for the closed-form section integrals (exact; agree with a
            48-node quadrature to ~1e-13 relative, ``tests/test_dynamics_closed_form.py``), or
            the number of Gauss-Legendre nodes per section of the reference kernel (8 gives
            ~1e-10 relative accuracy for bend angles up to 4 rad; ``tests/test_dynamics.py``).
    """

    def __init__(self, params: PlanarParams | None = None, n_nodes: int | None = None) -> None:
        self.params = params if params is not None else default_params()
        self.n_nodes = None if n_nodes is None else int(n_nodes)
        p = self.params
        self._damping = np.ascontiguousarray(p.damping)
        self._n = p.n_dof
        self._pk = CF.pack_params(p.mass, p.radius, p.ke, p.kb, p.s0, p.damping_s, p.damping_k,
                                  p.gravity)
        if self.n_nodes is not None:
            self._nodes, self._weights = gauss_legendre_unit(self.n_nodes)
            self._args = (np.ascontiguousarray(p.mass), np.ascontiguousarray(p.radius ** 2 / 4.0),
                          np.ascontiguousarray(p.gravity), np.ascontiguousarray(p.ke),
                          np.ascontiguousarray(p.kb), np.ascontiguousarray(p.s0))

    @property
    def n_dof(self) -> int:
        return self.params.n_dof

    @property
    def kernel(self) -> str:
        """``"closed_form"`` or ``"quadrature"``."""
        return "closed_form" if self.n_nodes is None else "quadrature"

    def __repr__(self) -> str:
        nodes = "" if self.n_nodes is None else f", n_nodes={self.n_nodes}"
        return f"PlanarPCC(n_sections={self.params.n_sections}{nodes})"

    # ------------------------------------------------------------------ terms
    def _terms(self, q: np.ndarray, qd: np.ndarray | None = None, want_C: bool = False) -> _Terms:
        n = self.n_dof
        if qd is None:
            (Q,), lead = broadcast_batch((q, n, "q"))
            QD = np.zeros_like(Q)
        else:
            (Q, QD), lead = broadcast_batch((q, n, "q"), (qd, n, "qd"))
        B = Q.shape[0]
        M = np.empty((B, n, n))
        if self.n_nodes is None:
            C = np.empty((B, n, n)) if want_C else np.empty((0, n, n))
            vec = np.empty((B, 5, n))
            pot = np.empty((B, 2))
            CF.terms_batch(Q, QD, self._pk, want_C, M, C, vec, pot)
            return _Terms(lead, QD, M, C if want_C else None, vec[:, 0], vec[:, 2], vec[:, 3],
                          vec[:, 4], pot[:, 0], pot[:, 1])
        C, G, Bf, E = np.empty((B, n, n)), np.empty((B, n)), np.empty((B, n)), np.empty((B, n))
        Vg, Ve = np.empty(B), np.empty(B)
        K.terms_batch(Q, QD, *self._args, self._nodes, self._weights, M, C, G, Bf, E, Vg, Ve)
        h = np.einsum("bij,bj->bi", C, QD) + G + Bf + E + QD * self._damping
        return _Terms(lead, QD, M, C, h, G, Bf, E, Vg, Ve)

    def terms(self, q: np.ndarray, qd: np.ndarray, coriolis: bool = False) -> DynamicsTerms:
        """``M`` and ``h = C qd + G + B + E + D qd`` (and ``C`` if ``coriolis``) in one model
        evaluation: what a controller needs per step, thesis (3.3). Shapes as
        :class:`DynamicsTerms`, leading batch shape of ``q`` and ``qd`` broadcast."""
        t = self._terms(q, qd, want_C=coriolis)
        return DynamicsTerms(t.shaped("M"), t.shaped("h"), t.shaped("C") if coriolis else None)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix ``M(q)``, ``(..., 2n, 2n)``, symmetric positive definite."""
        return self._terms(q).shaped("M")

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Centripetal-Coriolis matrix ``C(q, qd)`` (``N`` of thesis (3.3)), ``(..., 2n, 2n)``;
        ``qd^T (Mdot - 2C) qd = 0`` (thesis (3.4))."""
        return self._terms(q, qd, want_C=True).shaped("C")

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity forces ``G(q) = -sum m_i int J^T g du``, ``(..., 2n)``."""
        return self._terms(q).shaped("G")

    def bending_forces(self, q: np.ndarray) -> np.ndarray:
        """Bending forces ``B(q)`` of thesis (3.3): gradient of ``1/2 (kb/s0) (s k)^2``."""
        return self._terms(q).shaped("B")

    def extension_forces(self, q: np.ndarray) -> np.ndarray:
        """Extension forces ``E(q)`` of thesis (3.3): gradient of ``1/2 ke (s - s0)^2``."""
        return self._terms(q).shaped("E")

    def elastic_forces(self, q: np.ndarray) -> np.ndarray:
        """``B(q) + E(q)``, ``(..., 2n)``."""
        t = self._terms(q)
        return (t.B + t.E).reshape(t.lead + (self.n_dof,))

    def damping_forces(self, qd: np.ndarray) -> np.ndarray:
        """Viscous damping ``D qd``, ``(..., 2n)``."""
        qd = np.asarray(qd, dtype=float)
        if qd.shape[-1:] != (self.n_dof,):
            raise ValueError(f"qd must have shape (..., {self.n_dof}), got {qd.shape}")
        return qd * self._damping

    def nonlinear_forces(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Everything but ``M qdd``: ``C qd + G + B + E + D qd`` (the ``N~`` of thesis (5.1))."""
        return self._terms(q, qd).shaped("h")

    # ------------------------------------------------------------------ dynamics
    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Accelerations ``qdd = M^-1 (tau - C qd - G - B - E - D qd)``, ``(..., 2n)``.

        Rows in a degenerate configuration (non-PD ``M``, e.g. ``s <= 0``) return NaN."""
        n = self._n
        if self.n_nodes is None and _is_state(q, n) and _is_state(qd, n) and _is_state(tau, n):
            return CF.forward_dynamics_one(q, qd, tau, self._pk)
        (Q, QD, TAU), lead = broadcast_batch((q, n, "q"), (qd, n, "qd"), (tau, n, "tau"))
        QDD = np.empty_like(Q)
        if self.n_nodes is not None:
            K.forward_dynamics_batch(Q, QD, TAU, *self._args, self._damping, self._nodes,
                                     self._weights, QDD)
        elif Q.shape[0] >= _PARALLEL_MIN_FD_ROWS and numba.get_num_threads() > 1:
            CF.forward_dynamics_parallel(Q, QD, TAU, self._pk, QDD, numba.get_num_threads())
        else:
            CF.forward_dynamics_batch(Q, QD, TAU, self._pk, QDD)
        return QDD.reshape(lead + (n,))

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Generalized forces ``tau = M qdd + C qd + G + B + E + D qd``, thesis (3.3)."""
        n = self._n
        if self.n_nodes is None and _is_state(q, n) and _is_state(qd, n) and _is_state(qdd, n):
            return CF.inverse_dynamics_one(q, qd, qdd, self._pk)
        (Q, QD, QDD), lead = broadcast_batch((q, n, "q"), (qd, n, "qd"), (qdd, n, "qdd"))
        if self.n_nodes is None:
            TAU = np.empty_like(Q)
            CF.inverse_dynamics_batch(Q, QD, QDD, self._pk, TAU)
        else:
            t = self._terms(Q, QD)
            TAU = np.einsum("bij,bj->bi", t.M, QDD) + t.h
        return TAU.reshape(lead + (n,))

    # ------------------------------------------------------------------ energies
    def kinetic_energy(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``T = 1/2 qd^T M qd``, ``(...)``."""
        t = self._terms(q, qd)
        return (0.5 * np.einsum("bi,bij,bj->b", t.QD, t.M, t.QD)).reshape(t.lead)

    def potential_energy(self, q: np.ndarray) -> np.ndarray:
        """Elastic plus gravitational potential ``V``, ``(...)``."""
        t = self._terms(q)
        return (t.V_gravity + t.V_elastic).reshape(t.lead)

    def energy(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Total mechanical energy ``T + V``, ``(...)``."""
        return self.kinetic_energy(q, qd) + self.potential_energy(q)

    # ------------------------------------------------------------------ integration
    def step(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, dt: float = 1e-3,
             n_steps: int = 1, method: str = "rk4"
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Integrate ``n_steps`` fixed steps of ``dt`` under constant ``tau`` (zero-order hold).

        Returns ``(q, qd, status)``; ``status`` (shape ``(...)``, int) is 0 where the state
        stayed finite, else the code of :data:`STATUS_REASONS` (that row keeps its last
        finite state). The inputs are not modified.
        """
        q, qd, status, _ = self._integrate(q, qd, tau, None, dt, n_steps, method)
        return q, qd, status

    def step_loaded(self, q: np.ndarray, qd: np.ndarray, loads: np.ndarray, dt: float = 1e-3,
                    method: str = "rk4", tau: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Integrate ``loads.shape[-3]`` steps of ``dt`` under per-step section loads.

        ``loads (..., n_steps, n, 2)``: in step ``j`` section ``i`` carries the axial force
        ``loads[..., j, i, 0]`` [N] and the bending moment ``loads[..., j, i, 1]`` [N*m] on
        its bend angle; their generalized forces (:func:`section_load_forces`) are evaluated
        at the step's initial configuration and held over the step, plus ``tau`` (constant,
        default zero). One compiled call for all steps (e.g. an actuator whose forces follow
        a known schedule but whose moment arms depend on the configuration). Returns
        ``(q, qd, status, mean applied generalized force)``, as :meth:`step`.
        """
        L = np.asarray(loads, dtype=np.float64)
        n = self.params.n_sections
        if L.ndim < 3 or L.shape[-2:] != (n, 2):
            raise ValueError(f"loads must have shape (..., n_steps, {n}, 2), got {L.shape}")
        tau = np.zeros(self._n) if tau is None else tau
        return self._integrate(q, qd, tau, L, dt, L.shape[-3], method)

    def _integrate(self, q, qd, tau, loads, dt, n_steps, method):
        code = INTEGRATORS.get(method) if isinstance(method, str) else None
        if code is None:
            raise ValueError(f"method must be one of {sorted(INTEGRATORS)}, got {method!r}")
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a positive number, got {dt}")
        n_steps = int(n_steps)
        if n_steps < 0:
            raise ValueError(f"n_steps must be >= 0, got {n_steps}")
        n = self._n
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
            L, APP = _NO_LOADS, _NO_APPLIED
        else:
            L = np.ascontiguousarray(np.broadcast_to(loads, lead + loads.shape[-3:])
                                     ).reshape((B,) + loads.shape[-3:])
            APP = np.empty_like(Q)
        status = np.zeros(B, dtype=np.int64)
        if self.n_nodes is not None:
            status[~(np.isfinite(Q).all(axis=1) & np.isfinite(QD).all(axis=1)
                     & np.isfinite(TAU).all(axis=1))] = K.STATUS_NONFINITE
            if loads is None:
                K.integrate_batch(Q, QD, TAU, float(dt), n_steps, code, *self._args,
                                  self._damping, self._nodes, self._weights, status)
            else:  # the reference kernel knows no loads: one call per step
                APP[:] = 0.0
                for j in range(n_steps):
                    tau_j = TAU + section_load_forces(Q, L[:, j])
                    APP += tau_j
                    K.integrate_batch(Q, QD, tau_j, float(dt), 1, code, *self._args,
                                      self._damping, self._nodes, self._weights, status)
                APP /= max(n_steps, 1)
        elif B > 1 and B * n_steps >= _PARALLEL_MIN_STEP_WORK and numba.get_num_threads() > 1:
            CF.integrate_parallel(Q, QD, TAU, L, self._pk, float(dt), n_steps, code, status, APP,
                                  min(B, numba.get_num_threads()))
        else:  # non-finite inputs are flagged by the kernel
            CF.integrate_batch(Q, QD, TAU, L, self._pk, float(dt), n_steps, code, status, APP)
        out = (Q.reshape(lead + (n,)), QD.reshape(lead + (n,)), status.reshape(lead))
        return out + ((APP.reshape(lead + (n,)) if loads is not None else None),)


_NO_LOADS = np.empty((0, 0, 0, 2))
_NO_APPLIED = np.empty((0, 0))


def section_load_forces(q: np.ndarray, loads: np.ndarray) -> np.ndarray:
    """Generalized forces ``(..., 2n)`` of per-section loads ``(..., n, 2)``: an axial force
    ``f`` and a bending moment ``M`` on the bend angle ``th = k s`` do the virtual work
    ``f ds + M dth``, so ``tau_s = f + k M`` and ``tau_k = s M``."""
    q = np.asarray(q, dtype=float)
    loads = np.asarray(loads, dtype=float)
    f, m = loads[..., 0], loads[..., 1]
    tau = np.stack([f + q[..., 1::2] * m, q[..., 0::2] * m], axis=-1)
    return tau.reshape(tau.shape[:-2] + (q.shape[-1],))
