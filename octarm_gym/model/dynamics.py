"""Planar piecewise-constant-curvature (PCC) Lagrangian dynamics, MODEL.md section 3.

Equations of motion in the form of thesis (3.3)::

    M(q) qdd + C(q, qd) qd + G(q) + B(q) + E(q) + D qd = tau

with ``q = [s1, k1, s2, k2, ...]``. Mass is distributed uniformly over each section's
material coordinate ``u``; ``M`` and ``C`` are Gauss-Legendre integrals of ``J^T J`` and
``J^T Jdot`` over the backbone, so ``M`` is symmetric positive definite and ``Mdot - 2C`` is
exactly skew-symmetric (thesis Remark 3). All methods take a leading batch dimension.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from octarm_gym.model import _pcc_kernels as K
from octarm_gym.model.batching import broadcast_batch
from octarm_gym.model.params import PlanarParams, default_params

INTEGRATORS = {"rk4": 0, "semi_implicit_euler": 1}
STATUS_REASONS = {K.STATUS_OK: None, K.STATUS_NONFINITE: "non-finite state (diverged)",
                  K.STATUS_DEGENERATE: "degenerate configuration (mass matrix not positive definite)"}


def gauss_legendre_unit(n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on ``[0, 1]``."""
    if n_nodes < 1:
        raise ValueError(f"n_nodes must be >= 1, got {n_nodes}")
    x, w = np.polynomial.legendre.leggauss(n_nodes)
    return 0.5 * (x + 1.0), 0.5 * w


@dataclass
class _Terms:
    """All Lagrangian terms of a flattened batch ``(B, ...)`` and its leading shape."""

    lead: tuple[int, ...]
    Q: np.ndarray
    QD: np.ndarray
    M: np.ndarray
    C: np.ndarray
    G: np.ndarray
    B: np.ndarray
    E: np.ndarray
    V_gravity: np.ndarray
    V_elastic: np.ndarray

    def shaped(self, name: str) -> np.ndarray:
        arr = getattr(self, name)
        return arr.reshape(self.lead + arr.shape[1:])


class PlanarPCC:
    """The planar n-section PCC arm of MODEL.md section 3 (default: 3 OctArm-like sections).

    Args:
        params: physical parameters (default: ``configs/model/octarm.yaml``).
        n_nodes: Gauss-Legendre nodes per section for the mass integrals (8 gives ~1e-12
            relative accuracy for bend angles up to 4 rad; see ``tests/test_dynamics.py``).
    """

    def __init__(self, params: PlanarParams | None = None, n_nodes: int = 8) -> None:
        self.params = params if params is not None else default_params()
        self.n_nodes = int(n_nodes)
        self._nodes, self._weights = gauss_legendre_unit(self.n_nodes)
        p = self.params
        self._inertia = np.ascontiguousarray(p.radius ** 2 / 4.0)
        self._args = (np.ascontiguousarray(p.mass), self._inertia,
                      np.ascontiguousarray(p.gravity), np.ascontiguousarray(p.ke),
                      np.ascontiguousarray(p.kb), np.ascontiguousarray(p.s0))
        self._damping = np.ascontiguousarray(p.damping)

    @property
    def n_dof(self) -> int:
        return self.params.n_dof

    def __repr__(self) -> str:
        return f"PlanarPCC(n_sections={self.params.n_sections}, n_nodes={self.n_nodes})"

    # ------------------------------------------------------------------ terms
    def _terms(self, q: np.ndarray, qd: np.ndarray | None = None) -> _Terms:
        n = self.n_dof
        if qd is None:
            (Q,), lead = broadcast_batch((q, n, "q"))
            QD = np.zeros_like(Q)
        else:
            (Q, QD), lead = broadcast_batch((q, n, "q"), (qd, n, "qd"))
        B = Q.shape[0]
        t = _Terms(lead, Q, QD, np.empty((B, n, n)), np.empty((B, n, n)), np.empty((B, n)),
                   np.empty((B, n)), np.empty((B, n)), np.empty(B), np.empty(B))
        K.terms_batch(Q, QD, *self._args, self._nodes, self._weights,
                      t.M, t.C, t.G, t.B, t.E, t.V_gravity, t.V_elastic)
        return t

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix ``M(q)``, ``(..., 2n, 2n)``, symmetric positive definite."""
        return self._terms(q).shaped("M")

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Centripetal-Coriolis matrix ``C(q, qd)`` (``N`` of thesis (3.3)), ``(..., 2n, 2n)``;
        ``qd^T (Mdot - 2C) qd = 0`` (thesis (3.4))."""
        return self._terms(q, qd).shaped("C")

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
        t = self._terms(q, qd)
        h = np.einsum("bij,bj->bi", t.C, t.QD) + t.G + t.B + t.E + t.QD * self._damping
        return h.reshape(t.lead + (self.n_dof,))

    # ------------------------------------------------------------------ dynamics
    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Accelerations ``qdd = M^-1 (tau - C qd - G - B - E - D qd)``, ``(..., 2n)``.

        Rows in a degenerate configuration (non-PD ``M``, e.g. ``s <= 0``) return NaN."""
        n = self.n_dof
        (Q, QD, TAU), lead = broadcast_batch((q, n, "q"), (qd, n, "qd"), (tau, n, "tau"))
        QDD = np.empty_like(Q)
        K.forward_dynamics_batch(Q, QD, TAU, *self._args, self._damping, self._nodes,
                                 self._weights, QDD)
        return QDD.reshape(lead + (n,))

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Generalized forces ``tau = M qdd + C qd + G + B + E + D qd``, thesis (3.3)."""
        n = self.n_dof
        (Q, QD, QDD), lead = broadcast_batch((q, n, "q"), (qd, n, "qd"), (qdd, n, "qdd"))
        t = self._terms(Q, QD)
        tau = (np.einsum("bij,bj->bi", t.M, QDD) + np.einsum("bij,bj->bi", t.C, QD)
               + t.G + t.B + t.E + QD * self._damping)
        return tau.reshape(lead + (n,))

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
        if method not in INTEGRATORS:
            raise ValueError(f"method must be one of {sorted(INTEGRATORS)}, got {method!r}")
        if not (dt > 0 and np.isfinite(dt)):
            raise ValueError(f"dt must be a positive number, got {dt}")
        if int(n_steps) < 0:
            raise ValueError(f"n_steps must be >= 0, got {n_steps}")
        n = self.n_dof
        (Q, QD, TAU), lead = broadcast_batch((q, n, "q"), (qd, n, "qd"), (tau, n, "tau"))
        Q, QD = Q.copy(), QD.copy()
        status = np.zeros(Q.shape[0], dtype=np.int64)
        status[~(np.isfinite(Q).all(axis=1) & np.isfinite(QD).all(axis=1)
                 & np.isfinite(TAU).all(axis=1))] = K.STATUS_NONFINITE
        K.integrate_batch(Q, QD, TAU, float(dt), int(n_steps), INTEGRATORS[method],
                          *self._args, self._damping, self._nodes, self._weights, status)
        return Q.reshape(lead + (n,)), QD.reshape(lead + (n,)), status.reshape(lead)
