"""Spatial piecewise-constant-curvature (PCC) Lagrangian dynamics, docs/MODEL.md section 3.

The planar model of :mod:`octarm_gym.model.dynamics` with 3-D material points: uniform mass
over each section's material coordinate ``u``, extension ``1/2 ke (s - s0)^2``, bending
``1/2 (kb/s0) s^2 |k|^2``, optional rotary inertia of the cross-sections (disks of radius
``r``: ``m r^2/4`` about a diameter, ``m r^2/2`` about the tangent), gravity along any
direction, viscous damping. Equations of motion in the form of thesis (3.3)::

    M(x) xdd + C(x, xd) xd + G(x) + B(x) + E(x) + D xd = tau

in per-section curvature-vector coordinates ``x = [s1, kx1, ky1, s2, kx2, ky2, ...]``
(``(..., 3n)``): ``(kx_i, ky_i) = k_i (cos Phi_i, sin Phi_i)`` is section ``i``'s curvature
vector in its base frame, propagated without torsion (``Rz(Phi) Ry(k s) Rz(-Phi)``). In these
coordinates ``M`` is regular at ``k = 0``; in the thesis's ``(s, k, phi)`` it is singular there
(the ``phi`` column of the Jacobian vanishes). :func:`from_thesis` and :func:`to_thesis`
convert exactly to and from the thesis's ``q = [s1, k1, phi1, ...]`` (thesis (3.2)), whose
``phi_i`` is relative to the previous section's rotated frame (docs/MODEL.md section 2):
``Phi_i = phi_1 + ... + phi_i``. ``ky = 0`` with gravity in the X-Z plane is exactly
:class:`~octarm_gym.model.dynamics.PlanarPCC` with ``k = kx``.
"""

from __future__ import annotations

import numba
import numpy as np

from octarm_gym.model import _spatial_closed_form as CF
from octarm_gym.model import _spatial_kernels as S
from octarm_gym.model.batching import broadcast_batch
from octarm_gym.model.dynamics import (
    _PARALLEL_MIN_FD_ROWS,
    _PARALLEL_MIN_STEP_WORK,
    gauss_legendre_unit,
)
from octarm_gym.model.lagrangian import LagrangianModel, is_state
from octarm_gym.model.params import PlanarParams, default_params
from octarm_gym.model.spatial_kinematics import from_curvature_vector, to_curvature_vector


# ---------------------------------------------------------------- conversions
def _interleave(*cols: np.ndarray) -> np.ndarray:
    out = np.stack(cols, axis=-1)
    return out.reshape(out.shape[:-2] + (-1,))


def _split3(x: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x = np.asarray(x, dtype=float)
    if x.ndim == 0 or x.shape[-1] == 0 or x.shape[-1] % 3:
        raise ValueError(f"{name} must have shape (..., 3n) with n >= 1 sections, got {x.shape}")
    return x[..., 0::3], x[..., 1::3], x[..., 2::3]


def from_thesis(q: np.ndarray) -> np.ndarray:
    """Thesis ``[s1, k1, phi1, ...]`` (relative ``phi``) -> model ``[s1, kx1, ky1, ...]``.

    ``kx_i = k_i cos Phi_i``, ``ky_i = k_i sin Phi_i``, ``Phi_i = phi_1 + ... + phi_i``: the
    same shape (every material point in the same place), thesis (2.19), (2.21)."""
    return _interleave(*to_curvature_vector(q, absolute=True))


def to_thesis(x: np.ndarray) -> np.ndarray:
    """Model ``[s1, kx1, ky1, ...]`` -> thesis ``[s1, k1, phi1, ...]`` with ``k >= 0``,
    ``Phi_i = atan2(ky_i, kx_i)`` (0 for a straight section) and ``phi_i = Phi_i - Phi_{i-1}``.
    Round trip: ``from_thesis(to_thesis(x)) == x`` (to rounding) for every ``x``."""
    return from_curvature_vector(*_split3(x, "x"), absolute=True)


def rotate_about_base(x: np.ndarray, angle: float | np.ndarray) -> np.ndarray:
    """The whole arm rotated by ``angle`` about the base axis Z: every curvature vector (and
    every curvature rate, if ``x`` is a velocity) turned by ``angle``; thesis: ``phi_1 += angle``."""
    s, kx, ky = _split3(x, "x")
    a = np.asarray(angle, dtype=float)[..., None]
    c, sn = np.cos(a), np.sin(a)
    return _interleave(s, c * kx - sn * ky, sn * kx + c * ky)


# ---------------------------------------------------------------- the model
class SpatialPCC(LagrangianModel):
    """The spatial n-section PCC arm of docs/MODEL.md section 3 in coordinates ``(s, kx, ky)``.

    Args:
        params: the per-section physical parameters (default ``configs/model/octarm.yaml``);
            the same fields as for the planar arm. ``damping_k`` acts on both curvature rates.
        gravity: the gravity vector ``(gX, gY, gZ)`` [m/s^2] in the base frame (base tangent
            +Z). Default: the planar ``params.gravity = (gX, gZ)`` embedded as ``(gX, 0, gZ)``,
            so a planar parameter set gives the same arm in the X-Z plane.
        n_nodes: None (default) for the closed-form section integrals
            (``model/_spatial_closed_form.py``; agree with a 30-node quadrature to 1e-12), or
            the Gauss-Legendre nodes per section of the reference kernel.
    """

    def __init__(self, params: PlanarParams | None = None, gravity: np.ndarray | None = None,
                 n_nodes: int | None = None) -> None:
        self.params = params if params is not None else default_params()
        p = self.params
        if gravity is None:
            g = np.array([p.gravity[0], 0.0, p.gravity[1]])
        else:
            g = np.asarray(gravity, dtype=float)
            if g.shape != (3,) or not np.all(np.isfinite(g)):
                raise ValueError(f"gravity must be a finite 3-vector (gX, gY, gZ), got {gravity!r}")
        self.gravity_vector = g.copy()
        self.gravity_vector.setflags(write=False)
        self.n_nodes = None if n_nodes is None else int(n_nodes)
        self._pk = CF.pack_params(p.mass, p.radius, p.ke, p.kb, p.s0, p.damping_s, p.damping_k, g)
        if self.n_nodes is not None:
            self._nodes, self._weights = gauss_legendre_unit(self.n_nodes)
        n = p.n_sections
        self._damping = np.ascontiguousarray(_interleave(p.damping_s, p.damping_k, p.damping_k))
        self._args = (np.ascontiguousarray(p.mass), np.ascontiguousarray(p.radius ** 2 / 4.0),
                      np.ascontiguousarray(g), np.ascontiguousarray(p.ke),
                      np.ascontiguousarray(p.kb), np.ascontiguousarray(p.s0))
        if self.n_nodes is None:
            self._integrators = (CF.integrate_rows, CF.integrate_parallel, CF.workspace)
            self._integrator_args = self._pk
            self._parallel_min_step_work = _PARALLEL_MIN_STEP_WORK
        else:
            self._integrators = (S.integrate_rows, S.integrate_parallel, S.workspace)
            self._integrator_args = self._args + (self._damping, self._nodes, self._weights)
        self._n = n

    @property
    def n_dof(self) -> int:
        return 3 * self._n

    @property
    def n_sections(self) -> int:
        return self._n

    def __repr__(self) -> str:
        return f"SpatialPCC(n_sections={self._n}, n_nodes={self.n_nodes})"

    # ------------------------------------------------------------------ per-DOF views
    @property
    def damping(self) -> np.ndarray:
        """Per-DOF viscous damping ``[d_s, d_k, d_k, ...]``, ``(3n,)``."""
        return self._damping.copy()

    @property
    def tau_max(self) -> np.ndarray:
        """Per-DOF generalized-force limits ``[tau_s_max, tau_k_max, tau_k_max, ...]``."""
        p = self.params
        return _interleave(p.tau_s_max, p.tau_k_max, p.tau_k_max)

    @property
    def q_rest(self) -> np.ndarray:
        """The straight arm at rest lengths ``[s0, 0, 0, ...]``, ``(3n,)``."""
        z = np.zeros(self._n)
        return _interleave(self.params.s0, z, z)

    # ------------------------------------------------------------------ kernels
    def _compute(self, Q: np.ndarray, QD: np.ndarray, want_c: bool) -> dict[str, np.ndarray]:
        B, n = Q.shape
        out = {"M": np.empty((B, n, n)), "h": np.empty((B, n)),
               "C": np.empty((B if want_c else 1, n, n)), "G": np.empty((B, n)),
               "B": np.empty((B, n)), "E": np.empty((B, n)), "V_gravity": np.empty(B),
               "V_elastic": np.empty(B)}
        mass, inertia, g, ke, kb, s0 = self._args
        if self.n_nodes is None:
            CF.terms_batch(Q, QD, self._pk, bool(want_c), out["M"], out["h"], out["C"], out["G"],
                           out["B"], out["E"], out["V_gravity"], out["V_elastic"])
        else:
            S.terms_batch(Q, QD, mass, inertia, g, ke, kb, s0, self._nodes, self._weights,
                          bool(want_c), out["M"], out["h"], out["C"], out["G"], out["B"],
                          out["E"], out["V_gravity"], out["V_elastic"])
            out["h"] += out["B"] + out["E"] + QD * self._damping
        if not want_c:
            del out["C"]
        return out

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """As :meth:`LagrangianModel.forward_dynamics`; one float64 state ``(3n,)`` of the
        closed-form kernel is one compiled call. NaN rows where ``M`` is not positive definite
        (e.g. ``s <= 0``)."""
        n = self.n_dof
        if self.n_nodes is None and is_state(q, n) and is_state(qd, n) and is_state(tau, n):
            return CF.forward_dynamics_one(q, qd, tau, self._pk)
        return super().forward_dynamics(q, qd, tau)

    def _forward(self, Q: np.ndarray, QD: np.ndarray, TAU: np.ndarray) -> np.ndarray:
        QDD = np.empty_like(Q)
        if self.n_nodes is not None:
            S.forward_dynamics_batch(Q, QD, TAU, self._integrator_args, QDD)
        elif Q.shape[0] >= _PARALLEL_MIN_FD_ROWS and numba.get_num_threads() > 1:
            CF.forward_dynamics_parallel(Q, QD, TAU, self._pk, QDD, numba.get_num_threads())
        else:
            CF.forward_dynamics_batch(Q, QD, TAU, self._pk, QDD)
        return QDD

    # ------------------------------------------------------------------ kinematics
    def points(self, x: np.ndarray, sections: np.ndarray, us: np.ndarray,
               xd: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Material points ``u = us[p]`` of sections ``sections[p]``: ``pos (..., P, 3)``,
        ``jac = d pos / d x`` and ``jac_dot`` ``(..., P, 3, 3n)``, the angular velocity
        ``omega (..., P, 3)`` of the torsion-free frame there and its Jacobian ``jac_w``."""
        n = self.n_dof
        sections = np.asarray(sections, dtype=np.int64).reshape(-1)
        us = np.asarray(us, dtype=np.float64).reshape(-1)
        if sections.shape != us.shape:
            raise ValueError(f"sections and us must have the same length, got {sections.shape}, "
                             f"{us.shape}")
        if sections.size and (sections.min() < 0 or sections.max() >= self._n):
            raise ValueError(f"section indices must lie in [0, {self._n - 1}], got {np.unique(sections)}")
        if us.size and (us.min() < 0 or us.max() > 1):
            raise ValueError("material coordinates us must lie in [0, 1]")
        if xd is None:
            (X,), lead = broadcast_batch((x, n, "x"))
            XD = np.zeros_like(X)
        else:
            (X, XD), lead = broadcast_batch((x, n, "x"), (xd, n, "xd"))
        B, P = X.shape[0], us.shape[0]
        out = {"pos": np.empty((B, P, 3)), "jac": np.empty((B, P, 3, n)),
               "jac_dot": np.empty((B, P, 3, n)), "omega": np.empty((B, P, 3)),
               "jac_w": np.empty((B, P, 3, n))}
        S.points_batch(X, XD, sections, us, out["pos"], out["jac"], out["jac_dot"], out["omega"],
                       out["jac_w"])
        return {k: v.reshape(lead + v.shape[1:]) for k, v in out.items()}

    def frames(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Section tip rotations ``R (..., n, 3, 3)`` (torsion-free) and positions ``(..., n, 3)``."""
        (X,), lead = broadcast_batch((x, self.n_dof, "x"))
        P = np.empty((X.shape[0], self._n, 3))
        R = np.empty((X.shape[0], self._n, 3, 3))
        S.frames_batch(X, P, R)
        return R.reshape(lead + R.shape[1:]), P.reshape(lead + P.shape[1:])

    def tip(self, x: np.ndarray) -> np.ndarray:
        """Tip position ``(..., 3)``."""
        return self.frames(x)[1][..., -1, :]

    def tip_jacobian(self, x: np.ndarray) -> np.ndarray:
        """Tip Jacobian ``d tip / d x``, ``(..., 3, 3n)``."""
        return self.points(x, np.array([self._n - 1]), np.array([1.0]))["jac"][..., 0, :, :]

    def backbone(self, x: np.ndarray, points_per_section: int = 20) -> np.ndarray:
        """Points from the base to the tip, ``(..., n*pps + 1, 3)`` (as
        :func:`~octarm_gym.model.spatial_kinematics.spatial_backbone`)."""
        pps = int(points_per_section)
        if pps < 1:
            raise ValueError(f"points_per_section must be >= 1, got {points_per_section!r}")
        u = np.arange(1, pps + 1) / pps
        pos = self.points(x, np.repeat(np.arange(self._n), pps), np.tile(u, self._n))["pos"]
        return np.concatenate([np.zeros(pos.shape[:-2] + (1, 3)), pos], axis=-2)
