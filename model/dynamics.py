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

import numba
import numpy as np

from octarm_gym.model import _pcc_closed_form as CF
from octarm_gym.model import _pcc_kernels as K
from octarm_gym.model.integrator import (
    INTEGRATORS,
    STATUS_DEGENERATE,
    STATUS_NONFINITE,
    STATUS_OK,
    STATUS_REASONS,
)
from octarm_gym.model.lagrangian import DynamicsTerms, LagrangianModel, is_state
from octarm_gym.model.params import PlanarParams, default_params

__all__ = ["INTEGRATORS", "STATUS_DEGENERATE", "STATUS_NONFINITE", "STATUS_OK", "STATUS_REASONS",
           "DynamicsTerms", "PlanarPCC", "gauss_legendre_unit", "section_load_forces"]

# batches at least this large (rows, rows x steps for the integrator) run on all numba threads
_PARALLEL_MIN_FD_ROWS = 256
_PARALLEL_MIN_STEP_WORK = 2000


def gauss_legendre_unit(n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on ``[0, 1]``."""
    if n_nodes < 1:
        raise ValueError(f"n_nodes must be >= 1, got {n_nodes}")
    x, w = np.polynomial.legendre.leggauss(n_nodes)
    return 0.5 * (x + 1.0), 0.5 * w


class PlanarPCC(LagrangianModel):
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
        self.n_dof = p.n_dof
        self._damping = np.ascontiguousarray(p.damping)
        self._pk = CF.pack_params(p.mass, p.radius, p.ke, p.kb, p.s0, p.damping_s, p.damping_k,
                                  p.gravity)
        if self.n_nodes is None:
            self._integrators = (CF.integrate_rows, CF.integrate_parallel, CF.workspace)
            self._integrator_args = self._pk
            self._parallel_min_step_work = _PARALLEL_MIN_STEP_WORK
        else:
            self._nodes, self._weights = gauss_legendre_unit(self.n_nodes)
            self._args = (np.ascontiguousarray(p.mass), np.ascontiguousarray(p.radius ** 2 / 4.0),
                          np.ascontiguousarray(p.gravity), np.ascontiguousarray(p.ke),
                          np.ascontiguousarray(p.kb), np.ascontiguousarray(p.s0))
            self._integrators = (K.integrate_rows, K.integrate_parallel, K.workspace)
            self._integrator_args = self._args + (self._damping, self._nodes, self._weights)

    @property
    def kernel(self) -> str:
        """``"closed_form"`` or ``"quadrature"``."""
        return "closed_form" if self.n_nodes is None else "quadrature"

    def __repr__(self) -> str:
        nodes = "" if self.n_nodes is None else f", n_nodes={self.n_nodes}"
        return f"PlanarPCC(n_sections={self.params.n_sections}{nodes})"

    # ------------------------------------------------------------------ kernels
    def _compute(self, Q: np.ndarray, QD: np.ndarray, want_c: bool) -> dict[str, np.ndarray]:
        B, n = Q.shape
        M = np.empty((B, n, n))
        if self.n_nodes is None:
            C = np.empty((B, n, n)) if want_c else np.empty((0, n, n))
            vec = np.empty((B, 5, n))
            pot = np.empty((B, 2))
            CF.terms_batch(Q, QD, self._pk, want_c, M, C, vec, pot)
            out = {"M": M, "h": vec[:, 0], "G": vec[:, 2], "B": vec[:, 3], "E": vec[:, 4],
                   "V_gravity": pot[:, 0], "V_elastic": pot[:, 1]}
        else:
            C, G, Bf, E = np.empty((B, n, n)), np.empty((B, n)), np.empty((B, n)), np.empty((B, n))
            Vg, Ve = np.empty(B), np.empty(B)
            K.terms_batch(Q, QD, *self._args, self._nodes, self._weights, M, C, G, Bf, E, Vg, Ve)
            h = np.einsum("bij,bj->bi", C, QD) + G + Bf + E + QD * self._damping
            out = {"M": M, "h": h, "G": G, "B": Bf, "E": E, "V_gravity": Vg, "V_elastic": Ve}
        if want_c:
            out["C"] = C
        return out

    def _forward(self, Q: np.ndarray, QD: np.ndarray, TAU: np.ndarray) -> np.ndarray:
        QDD = np.empty_like(Q)
        if self.n_nodes is not None:
            K.forward_dynamics_batch(Q, QD, TAU, *self._integrator_args, QDD)  # type: ignore[call-arg, misc]
        elif Q.shape[0] >= _PARALLEL_MIN_FD_ROWS and numba.get_num_threads() > 1:
            CF.forward_dynamics_parallel(Q, QD, TAU, self._pk, QDD, numba.get_num_threads())
        else:
            CF.forward_dynamics_batch(Q, QD, TAU, self._pk, QDD)
        return QDD

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """As :meth:`LagrangianModel.forward_dynamics`; one float64 state ``(2n,)`` of the
        closed-form kernel is one compiled call (the controllers' per-step path)."""
        n = self.n_dof
        if self.n_nodes is None and is_state(q, n) and is_state(qd, n) and is_state(tau, n):
            return CF.forward_dynamics_one(q, qd, tau, self._pk)
        return super().forward_dynamics(q, qd, tau)

    def _inverse_state(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        if self.n_nodes is None:
            return CF.inverse_dynamics_one(q, qd, qdd, self._pk)
        return super()._inverse_state(q, qd, qdd)

    def _inverse(self, Q: np.ndarray, QD: np.ndarray, QDD: np.ndarray) -> np.ndarray:
        if self.n_nodes is not None:
            return super()._inverse(Q, QD, QDD)
        TAU = np.empty_like(Q)
        CF.inverse_dynamics_batch(Q, QD, QDD, self._pk, TAU)
        return TAU

    # ------------------------------------------------------------------ integration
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
        tau = np.zeros(self.n_dof) if tau is None else tau
        return self._run(q, qd, tau, L, dt, L.shape[-3], method)  # type: ignore[return-value]


def section_load_forces(q: np.ndarray, loads: np.ndarray) -> np.ndarray:
    """Generalized forces ``(..., 2n)`` of per-section loads ``(..., n, 2)``: an axial force
    ``f`` and a bending moment ``M`` on the bend angle ``th = k s`` do the virtual work
    ``f ds + M dth``, so ``tau_s = f + k M`` and ``tau_k = s M``."""
    q = np.asarray(q, dtype=float)
    loads = np.asarray(loads, dtype=float)
    f, m = loads[..., 0], loads[..., 1]
    tau = np.stack([f + q[..., 1::2] * m, q[..., 0::2] * m], axis=-1)
    return tau.reshape(tau.shape[:-2] + (q.shape[-1],))
