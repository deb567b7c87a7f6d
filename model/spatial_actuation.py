"""Pneumatic actuation of the spatial PCC arm: three extensors per section drive both bending
components (the OctArm's 9 pressure regulators, thesis 3.4, 5.6; docs/MODEL.md section 3).

Geometry: actuator ``j`` of a section sits at ``psi_j = 0, 2pi/3, 4pi/3`` around the
cross-section, at radius ``d``, ``psi`` measured in the section's torsion-free base frame
from +X (the frame of its curvature vector ``(kx, ky)``). Its length is

    l_j = s (1 - d (kx cos psi_j + ky sin psi_j)),

the planar ``l_j = s (1 - k d cos psi_j)`` of :mod:`octarm_gym.model.actuation` with the
curvature vector in place of ``k`` (``ky = 0`` gives it back). By virtual work the forces give
``tau_section = A(q)^T (f - f_bias)``, ``A = dl/d(s, kx, ky)`` with rows
``[1 - d (kx c_j + ky s_j), -s d c_j, -s d s_j]``; zero at the bias pressure for every ``q``
(``sum c_j = sum s_j = 0``). In 3-D the three actuators are independent: ``det A =
-(3 sqrt 3 / 2) s^2 d^2 != 0``, so every ``tau`` has exactly one force solution, and the
allocation is the bounded weighted least squares ``min |W (A^T f - tau - A^T f_bias)|`` over
``f in [0, f_max]^3`` (``W`` the inverse force limits, as in the plane): the unconstrained
solution where it is feasible, else the best of the box's faces (each face's unconstrained
minimum, kept if it lies in the face; the optimum of a convex quadratic on a box is one of
them), batched, exact, no iterations. Pressures and their lag as
:class:`~octarm_gym.model.actuation.PneumaticActuation`.
"""

from __future__ import annotations

import itertools

import numpy as np

from octarm_gym.model.actuation import COS_PSI, PneumaticActuation, PneumaticParams

SIN_PSI = np.sin(np.array([0.0, 2.0 * np.pi / 3.0, 4.0 * np.pi / 3.0]))
# active sets of the 3-force box: per actuator free (0), at 0 (1) or at f_max (2)
_FACES = tuple(itertools.product((0, 1, 2), repeat=3))


class SpatialPneumaticActuation(PneumaticActuation):
    """Force map and allocation for ``n`` spatial sections (``q (..., 3n)`` in curvature-vector
    coordinates ``[s, kx, ky]`` per section, forces ``(..., n, 3)``)."""

    def __init__(self, params: PneumaticParams, tau_max: np.ndarray) -> None:
        self.params = params
        self.n = params.radius.shape[0]
        self._w = 1.0 / np.asarray(tau_max, float).reshape(self.n, 3)  # residual weights

    def _split(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = np.asarray(q, float)
        return q[..., 0::3, None], q[..., 1::3, None], q[..., 2::3, None]

    def moment_arms(self, q: np.ndarray) -> np.ndarray:
        """``A = dl/d(s, kx, ky)`` per section, ``(..., n, 3, 3)`` (actuator, coordinate)."""
        s, kx, ky = self._split(q)
        d = self.params.radius[:, None]
        dc, ds = d * COS_PSI, d * SIN_PSI
        return np.stack([1.0 - kx * dc - ky * ds, -s * dc, -s * ds], axis=-1)

    def actuator_lengths(self, q: np.ndarray) -> np.ndarray:
        """``l_j = s (1 - d (kx cos psi_j + ky sin psi_j))``, ``(..., n, 3)``."""
        s, kx, ky = self._split(q)
        d = self.params.radius[:, None]
        return s * (1.0 - d * (kx * COS_PSI + ky * SIN_PSI))

    def generalized_forces(self, q: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """``tau = A(q)^T (f - f_bias)``, ``(..., 3n)``."""
        df = np.asarray(forces, float) - self.params.f_bias[:, None]
        tau = np.einsum("...njc,...nj->...nc", self.moment_arms(q), df)
        return tau.reshape(tau.shape[:-2] + (3 * self.n,))

    def section_loads(self, forces: np.ndarray) -> np.ndarray:  # pragma: no cover - planar only
        raise NotImplementedError("section loads (axial force, one bending moment) are the "
                                  "planar arm's; the spatial arm bends about two axes")

    def allocate(self, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forces ``f (..., n, 3)`` in ``[0, f_max]`` that best produce ``tau (..., 3n)``."""
        q, tau = np.broadcast_arrays(np.asarray(q, float), np.asarray(tau, float))
        p = self.params
        A = self.moment_arms(q)                                    # (..., n, 3 act, 3 coord)
        At = np.swapaxes(A, -1, -2)                                # tau = At f (coord, act)
        b = tau.reshape(tau.shape[:-1] + (self.n, 3)) + 3.0 * p.f_bias[:, None] \
            * np.array([1.0, 0.0, 0.0])                            # + A^T f_bias
        f = np.linalg.solve(At, b[..., None])[..., 0]              # the unique exact solution
        F = np.broadcast_to(p.f_max[:, None], f.shape)
        bad = ~np.all((f >= 0.0) & (f <= F), axis=-1)
        if not bad.any():
            return f
        # weighted normal equations G x = h of min |W (At x - b)|^2 on the infeasible sections
        Ab, bb, Fb = At[bad], b[bad], F[bad]
        W2 = np.broadcast_to(self._w ** 2, bad.shape + (3,))[bad]  # (m, 3) coordinate weights
        G = np.einsum("mca,mc,mcb->mab", Ab, W2, Ab)
        h = np.einsum("mca,mc,mc->ma", Ab, W2, bb)
        best = np.full(G.shape[0], np.inf)
        best_x = np.zeros_like(h)
        for face in _FACES:
            x = np.where(np.array(face) == 2, Fb, 0.0)
            free = [j for j in range(3) if face[j] == 0]
            if free:
                fixed = [j for j in range(3) if face[j] != 0]
                rhs = h[:, free] - np.einsum("mij,mj->mi", G[:, free][:, :, fixed], x[:, fixed])
                x[:, free] = np.linalg.solve(G[:, free][:, :, free], rhs[..., None])[..., 0]
                ok = np.all((x[:, free] >= 0.0) & (x[:, free] <= Fb[:, free]), axis=-1)
            else:
                ok = np.ones(G.shape[0], dtype=bool)
            val = np.einsum("ma,mab,mb->m", x, G, x) - 2.0 * np.einsum("ma,ma->m", h, x)
            better = ok & (val < best)
            best = np.where(better, val, best)
            best_x[better] = x[better]
        f = f.copy()
        f[bad] = best_x
        return f


__all__ = ["SIN_PSI", "SpatialPneumaticActuation"]
