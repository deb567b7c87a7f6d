"""The teleoperation master: a 2-link planar revolute arm, thesis Chapter 5, (5.1), (5.7)-(5.11).

The arm moves in the X-Z plane of the continuum slave; joint angles are measured from
+Z toward +X, so ``q = 0`` is straight up along +Z like the straight continuum arm:

    X = l1 sin q1 + l2 sin(q1 + q2),    Z = l1 cos q1 + l2 cos(q1 + q2).

Dynamics (5.1): ``M1 qdd + N1 = tau + J1^T F`` with the standard Euler-Lagrange 2-link
terms, ``N1 = C qd + G + D qd``. All methods are batched: arrays of shape ``(..., 2)``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from octarm_gym.config import check_keys, load_yaml
from octarm_gym.model.params import ValueEquality

DEFAULT_MASTER_CONFIG = "model/master_arm.yaml"
_SCALARS = ("l1", "l2", "m1", "m2", "lc1", "lc2", "I1", "I2")
_POSITIVE = ("l1", "l2", "m1", "m2", "lc1", "lc2")
_FIELDS = _SCALARS + ("gravity", "damping")


@dataclass(frozen=True, eq=False)
class MasterArmParams(ValueEquality):
    """Master arm parameters (thesis 5.1: ``l1 = l2 = 0.6`` m; the rest chosen, see YAML).

    ``l1, l2`` link lengths [m]; ``m1, m2`` masses [kg]; ``lc1, lc2`` joint-to-centre-of-mass
    distances [m]; ``I1, I2`` inertias about the centres of mass [kg m^2]; ``gravity`` the
    vector ``(gX, gZ)`` [m/s^2]; ``damping`` per-joint viscous damping [N m s/rad] (a scalar
    is broadcast to both joints).
    """

    l1: float
    l2: float
    m1: float
    m2: float
    lc1: float
    lc2: float
    I1: float
    I2: float
    gravity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    damping: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        for name in _SCALARS:
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ValueError(
                    f"master arm parameter {name!r} must be a number, got {value!r}"
                ) from None
            if not np.isfinite(value):
                raise ValueError(f"master arm parameter {name!r} must be finite, got {value}")
            if name in _POSITIVE and value <= 0:
                raise ValueError(f"master arm parameter {name!r} must be > 0, got {value}")
            if value < 0:
                raise ValueError(f"master arm parameter {name!r} must be >= 0, got {value}")
            object.__setattr__(self, name, value)
        for name in ("gravity", "damping"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if name == "damping" and arr.ndim == 0:
                arr = np.full(2, float(arr))
            if arr.shape != (2,) or not np.all(np.isfinite(arr)):
                raise ValueError(
                    f"master arm parameter {name!r} must be 2 finite numbers, got {arr.tolist()}"
                )
            if name == "damping" and np.any(arr < 0):
                raise ValueError(f"master arm parameter 'damping' must be >= 0, got {arr.tolist()}")
            arr = arr.copy()
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def replace(self, **changes: Any) -> MasterArmParams:
        """A copy with some fields replaced (validated again)."""
        check_keys(changes, _FIELDS, "MasterArmParams.replace")
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "master arm config") -> MasterArmParams:
        """Build from the flat YAML layout of ``configs/model/master_arm.yaml``."""
        check_keys(data, _FIELDS, where)
        missing = [k for k in _SCALARS if k not in data]
        if missing:
            raise ValueError(f"{where}: missing key(s) {missing}")
        return cls(**data)

    @classmethod
    def from_yaml(cls, path: str | Path = DEFAULT_MASTER_CONFIG) -> MasterArmParams:
        """Load from a YAML file path or a packaged config name."""
        return cls.from_dict(load_yaml(path), where=str(path))


def _pair(x: Any, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim == 0 or x.shape[-1] != 2:
        raise ValueError(f"master arm {name} must have shape (..., 2), got shape {x.shape}")
    return x


def _mat(a00: Any, a01: Any, a10: Any, a11: Any) -> np.ndarray:
    a00, a01, a10, a11 = np.broadcast_arrays(a00, a01, a10, a11)
    return np.stack([np.stack([a00, a01], -1), np.stack([a10, a11], -1)], -2)


def _mv(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("...ij,...j->...i", A, v)


def _solve2(A: np.ndarray, b: np.ndarray, what: str = "matrix") -> np.ndarray:
    """Batched closed-form solve of 2x2 systems ``A x = b``; ValueError if singular."""
    det = A[..., 0, 0] * A[..., 1, 1] - A[..., 0, 1] * A[..., 1, 0]
    scale = np.abs(A).max(axis=(-2, -1)) ** 2
    if np.any(np.abs(det) <= 1e-14 * scale):
        raise ValueError(f"singular {what}: cannot invert it (det = {np.min(np.abs(det)):.3g})")
    x0 = (A[..., 1, 1] * b[..., 0] - A[..., 0, 1] * b[..., 1]) / det
    x1 = (A[..., 0, 0] * b[..., 1] - A[..., 1, 0] * b[..., 0]) / det
    return np.stack([x0, x1], axis=-1)


class MasterArm:
    """2-link planar revolute master of thesis (5.1); all methods take ``(..., 2)`` arrays."""

    def __init__(self, params: MasterArmParams | None = None) -> None:
        self.params = params if params is not None else MasterArmParams.from_yaml()

    # -------------------------------------------------------------- kinematics
    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """End-effector ``x1 = (X, Z)``, shape ``(..., 2)``."""
        q = _pair(q, "q")
        p = self.params
        a1, a12 = q[..., 0], q[..., 0] + q[..., 1]
        return np.stack(
            [p.l1 * np.sin(a1) + p.l2 * np.sin(a12), p.l1 * np.cos(a1) + p.l2 * np.cos(a12)], -1
        )

    def elbow(self, q: np.ndarray) -> np.ndarray:
        """Elbow position ``(X, Z)``, shape ``(..., 2)``."""
        q = _pair(q, "q")
        return self.params.l1 * np.stack([np.sin(q[..., 0]), np.cos(q[..., 0])], -1)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """``J1 = dx1/dq1`` of (5.4), shape ``(..., 2, 2)``."""
        q = _pair(q, "q")
        p = self.params
        a1, a12 = q[..., 0], q[..., 0] + q[..., 1]
        c1, s1, c12, s12 = np.cos(a1), np.sin(a1), np.cos(a12), np.sin(a12)
        return _mat(p.l1 * c1 + p.l2 * c12, p.l2 * c12, -p.l1 * s1 - p.l2 * s12, -p.l2 * s12)

    def jacobian_dot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``dJ1/dt``, shape ``(..., 2, 2)`` (used in (5.5), (5.9))."""
        q, qd = _pair(q, "q"), _pair(qd, "qd")
        p = self.params
        a1, a12 = q[..., 0], q[..., 0] + q[..., 1]
        w1, w12 = qd[..., 0], qd[..., 0] + qd[..., 1]
        c1, s1, c12, s12 = np.cos(a1), np.sin(a1), np.cos(a12), np.sin(a12)
        return _mat(
            -p.l1 * s1 * w1 - p.l2 * s12 * w12,
            -p.l2 * s12 * w12,
            -p.l1 * c1 * w1 - p.l2 * c12 * w12,
            -p.l2 * c12 * w12,
        )

    def inverse_kinematics(self, x: np.ndarray, elbow: str = "up") -> np.ndarray:
        """Closed-form joint angles reaching ``x = (X, Z)``, shape ``(..., 2)``.

        ``elbow="up"`` gives ``q2 >= 0`` (elbow on the counter-clockwise side of the
        base-tip line when X points right and Z up, i.e. above it for targets at +X);
        ``"down"`` gives ``q2 <= 0``. ValueError if a target is out of reach.
        """
        if elbow not in ("up", "down"):
            raise ValueError(f"elbow must be 'up' or 'down', got {elbow!r}")
        x = _pair(x, "x")
        p = self.params
        r2 = x[..., 0] ** 2 + x[..., 1] ** 2
        c2 = (r2 - p.l1**2 - p.l2**2) / (2 * p.l1 * p.l2)
        bad = np.abs(c2) > 1 + 1e-12
        if np.any(bad):
            r = float(np.sqrt(np.atleast_1d(r2)[np.atleast_1d(bad)][0]))
            raise ValueError(
                f"target out of reach of the master arm: distance {r:.6g} m from the base, "
                f"reachable {abs(p.l1 - p.l2):.6g} .. {p.l1 + p.l2:.6g} m"
            )
        q2 = np.arccos(np.clip(c2, -1.0, 1.0))
        if elbow == "down":
            q2 = -q2
        q1 = np.arctan2(x[..., 0], x[..., 1]) - np.arctan2(
            p.l2 * np.sin(q2), p.l1 + p.l2 * np.cos(q2)
        )
        q1 = (q1 + np.pi) % (2 * np.pi) - np.pi
        return np.stack([q1, q2], -1)

    # -------------------------------------------------------------- dynamics (5.1)
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix ``M1(q)``, symmetric positive definite, shape ``(..., 2, 2)``."""
        q = _pair(q, "q")
        p = self.params
        a = p.I1 + p.I2 + p.m1 * p.lc1**2 + p.m2 * (p.l1**2 + p.lc2**2)
        b = p.m2 * p.l1 * p.lc2
        d = p.I2 + p.m2 * p.lc2**2
        c2 = np.cos(q[..., 1])
        return _mat(a + 2 * b * c2, d + b * c2, d + b * c2, d * np.ones_like(c2))

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Christoffel-form ``C(q, qd)`` (so ``M1dot - 2C`` is skew), shape ``(..., 2, 2)``."""
        q, qd = _pair(q, "q"), _pair(qd, "qd")
        p = self.params
        h = -p.m2 * p.l1 * p.lc2 * np.sin(q[..., 1])
        return _mat(h * qd[..., 1], h * (qd[..., 0] + qd[..., 1]), -h * qd[..., 0], 0.0 * h)

    def potential(self, q: np.ndarray) -> np.ndarray:
        """Gravitational potential ``V = -sum m_i g . p_ci``, shape ``(...,)``."""
        q = _pair(q, "q")
        p = self.params
        a1, a12 = q[..., 0], q[..., 0] + q[..., 1]
        e1 = np.stack([np.sin(a1), np.cos(a1)], -1)
        e12 = np.stack([np.sin(a12), np.cos(a12)], -1)
        pc1, pc2 = p.lc1 * e1, p.l1 * e1 + p.lc2 * e12
        return -(p.m1 * pc1 + p.m2 * pc2) @ p.gravity

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """``G(q) = dV/dq``, shape ``(..., 2)``."""
        q = _pair(q, "q")
        p = self.params
        gx, gz = p.gravity
        a1, a12 = q[..., 0], q[..., 0] + q[..., 1]
        c1, s1, c12, s12 = np.cos(a1), np.sin(a1), np.cos(a12), np.sin(a12)
        g2 = -p.m2 * p.lc2 * (c12 * gx - s12 * gz)
        g1 = -(p.m1 * p.lc1 + p.m2 * p.l1) * (c1 * gx - s1 * gz) + g2
        return np.stack([g1, g2], -1)

    def nonlinear_forces(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``N1 = C qd + G + D qd`` of (5.1), shape ``(..., 2)``."""
        qd = _pair(qd, "qd")
        return _mv(self.coriolis_matrix(q, qd), qd) + self.gravity(q) + self.params.damping * qd

    def forward_dynamics(
        self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, F: np.ndarray | None = None
    ) -> np.ndarray:
        """``qdd`` from (5.1): ``M1 qdd + N1 = tau + J1^T F``, shape ``(..., 2)``."""
        rhs = _pair(tau, "tau") - self.nonlinear_forces(q, qd)
        if F is not None:
            rhs = rhs + _mv(np.swapaxes(self.jacobian(q), -1, -2), _pair(F, "F"))
        return _solve2(self.mass_matrix(q), rhs, "master mass matrix")

    def energy(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Total energy ``1/2 qd^T M1 qd + V``, shape ``(...,)``."""
        qd = _pair(qd, "qd")
        kinetic = 0.5 * np.einsum("...i,...ij,...j->...", qd, self.mass_matrix(q), qd)
        return kinetic + self.potential(q)


def master_feedback_linearizing_torque(
    arm: MasterArm,
    q1: np.ndarray,
    qd1: np.ndarray,
    x_d: np.ndarray,
    xd_d: np.ndarray,
    xdd_d: np.ndarray,
    k1: float | np.ndarray,
    k2: float | np.ndarray,
    F1: np.ndarray | None = None,
) -> np.ndarray:
    """Master controller (5.8)-(5.9): ``tau1 = M1 u1 + N1 - J1^T F1`` with
    ``u1 = J1^{-1}(xdd_d + k1 ed1 + k2 e1 - J1dot qd1)``, ``e1 = x_d - x1`` (5.7).

    With the exact model the closed loop is ``edd1 + k1 ed1 + k2 e1 = 0`` (5.11).
    ``k1``, ``k2`` are scalars (or broadcastable). ValueError at a singular ``J1``
    (``q2 = 0`` or ``pi``).
    """
    q1, qd1 = _pair(q1, "q1"), _pair(qd1, "qd1")
    J = arm.jacobian(q1)
    e1 = _pair(x_d, "x_d") - arm.forward_kinematics(q1)
    ed1 = _pair(xd_d, "xd_d") - _mv(J, qd1)
    k1, k2 = np.asarray(k1, dtype=float), np.asarray(k2, dtype=float)
    if k1.ndim:
        k1 = k1[..., None]
    if k2.ndim:
        k2 = k2[..., None]
    v = _pair(xdd_d, "xdd_d") + k1 * ed1 + k2 * e1 - _mv(arm.jacobian_dot(q1, qd1), qd1)
    u1 = _solve2(J, v, "master Jacobian J1 (q2 = 0 or pi)")
    tau = _mv(arm.mass_matrix(q1), u1) + arm.nonlinear_forces(q1, qd1)
    if F1 is not None:
        tau = tau - _mv(np.swapaxes(J, -1, -2), _pair(F1, "F1"))
    return tau
