"""The public method layer of an arm model in the form of thesis (3.3).

    M(q) qdd + C(q, qd) qd + G(q) + B(q) + E(q) + D qd = tau

A model subclasses :class:`LagrangianModel` and supplies three batched kernels on flattened
``(B, n)`` arrays (:meth:`~LagrangianModel._compute`, :meth:`~LagrangianModel._forward`,
:meth:`~LagrangianModel._integrate`); this class gives every model the same methods, the same
``(..., n)`` batching and broadcasting, and the same integrator names and status codes as
:class:`octarm_gym.model.dynamics.PlanarPCC`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from octarm_gym.model._pcc_kernels import STATUS_NONFINITE
from octarm_gym.model.batching import broadcast_batch
from octarm_gym.model.dynamics import INTEGRATORS, DynamicsTerms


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

    # ------------------------------------------------------------------ kernels (subclass)
    def _compute(self, Q: np.ndarray, QD: np.ndarray, want_c: bool) -> dict[str, np.ndarray]:
        """``M (B, n, n)``, ``h = C qd + G + B + E + D qd``, ``C`` (if ``want_c``), ``G``,
        ``B``, ``E`` ``(B, n)``, ``V_gravity``, ``V_elastic`` ``(B,)``."""
        raise NotImplementedError

    def _forward(self, Q: np.ndarray, QD: np.ndarray, TAU: np.ndarray) -> np.ndarray:
        """Accelerations ``(B, n)``; NaN rows where the model is degenerate."""
        raise NotImplementedError

    def _integrate(self, Q: np.ndarray, QD: np.ndarray, TAU: np.ndarray, dt: float,
                   n_steps: int, method: int, status: np.ndarray) -> None:
        """Advance ``Q, QD`` in place; flag failing rows in ``status``, never raise."""
        raise NotImplementedError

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
        evaluation, thesis (3.3); leading batch shape of ``q`` and ``qd`` broadcast."""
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
        (Q, QD, TAU), lead = broadcast_batch((q, n, "q"), (qd, n, "qd"), (tau, n, "tau"))
        return self._forward(Q, QD, TAU).reshape(lead + (n,))

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Generalized forces ``tau = M qdd + C qd + G + B + E + D qd``, thesis (3.3)."""
        n = self.n_dof
        (Q, QD, QDD), lead = broadcast_batch((q, n, "q"), (qd, n, "qd"), (qdd, n, "qdd"))
        t = self._terms(Q, QD)
        return (np.einsum("bij,bj->bi", t.M, QDD) + t.h).reshape(lead + (n,))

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
        stayed finite, else a code of :data:`octarm_gym.model.dynamics.STATUS_REASONS` (that
        row keeps its last finite state). The inputs are not modified.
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
        finite = np.isfinite(Q).all(axis=1) & np.isfinite(QD).all(axis=1) & np.isfinite(TAU).all(axis=1)
        status[~finite] = STATUS_NONFINITE
        self._integrate(Q, QD, TAU, float(dt), int(n_steps), INTEGRATORS[method], status)
        return Q.reshape(lead + (n,)), QD.reshape(lead + (n,)), status.reshape(lead)
