"""Planar n-section constant-curvature kinematics, thesis (2.5), (2.7), (2.12).

Configuration ``q = [s1, k1, s2, k2, ...]`` (shape ``(..., 2n)``), task space ``(X, Z)``:
base at the origin, initial tangent along +Z, positive curvature bends toward +X.
``base="inverted"`` mounts the arm upside down (thesis Figure 4.1 right: a rotation by
pi about X, i.e. ``Z -> -Z``). All functions are exact and finite at ``k = 0``.
"""

from __future__ import annotations

import numpy as np

from octarm_gym.model import _pcc_kernels as K
from octarm_gym.model.batching import broadcast_batch

BASES = ("upright", "inverted")


_SIGNS = {"upright": np.array([1.0, 1.0]), "inverted": np.array([1.0, -1.0])}
_TIP_POINTS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _base_sign(base: str) -> np.ndarray:
    try:
        return _SIGNS[base]
    except (KeyError, TypeError):
        raise ValueError(f"base must be one of {BASES}, got {base!r}") from None


def _n_sections(q: np.ndarray) -> int:
    n2 = np.shape(q)[-1] if np.ndim(q) else 0
    if n2 == 0 or n2 % 2:
        raise ValueError(f"planar q must have shape (..., 2n) = [s1, k1, ...], got {np.shape(q)}")
    return n2 // 2


def _tip_points(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The (validated) point set of the section tips, cached per section count."""
    if n not in _TIP_POINTS:
        _TIP_POINTS[n] = (np.arange(n, dtype=np.int64), np.ones(n))
    return _TIP_POINTS[n]


def _evaluate(q, qd, sections: np.ndarray, us: np.ndarray, base: str):
    """``planar_points`` without validating the point set (callers pass a valid one)."""
    n = _n_sections(q)
    sign = _base_sign(base)
    if qd is None:
        (Q,), lead = broadcast_batch((q, 2 * n, "q"))
        QD = np.zeros_like(Q)
    else:
        (Q, QD), lead = broadcast_batch((q, 2 * n, "q"), (qd, 2 * n, "qd"))
    B, P = Q.shape[0], us.shape[0]
    pos = np.empty((B, P, 2))
    jac = np.empty((B, P, 2, 2 * n))
    jac_dot = np.empty((B, P, 2, 2 * n))
    K.points_batch(Q, QD, sections, us, pos, jac, jac_dot)
    if base != "upright":
        pos *= sign
        jac *= sign[:, None]
        jac_dot *= sign[:, None]
    return (pos.reshape(lead + (P, 2)), jac.reshape(lead + (P, 2, 2 * n)),
            jac_dot.reshape(lead + (P, 2, 2 * n)))


def planar_points(q: np.ndarray, sections: np.ndarray, us: np.ndarray,
                  qd: np.ndarray | None = None, base: str = "upright"
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions ``(..., P, 2)``, Jacobians ``(..., P, 2, 2n)`` and their time derivatives
    ``(..., P, 2, 2n)`` of the material points ``u = us[p]`` of sections ``sections[p]``."""
    n = _n_sections(q)
    _base_sign(base)
    sections = np.asarray(sections, dtype=np.int64).reshape(-1)
    us = np.asarray(us, dtype=np.float64).reshape(-1)
    if sections.shape != us.shape:
        raise ValueError(f"sections and us must have the same length, got {sections.shape}, {us.shape}")
    if sections.size and (sections.min() < 0 or sections.max() >= n):
        raise ValueError(f"section indices must lie in [0, {n - 1}], got {np.unique(sections)}")
    if us.size and (us.min() < 0 or us.max() > 1):
        raise ValueError("material coordinates us must lie in [0, 1]")
    return _evaluate(q, qd, sections, us, base)


def planar_section_tips(q: np.ndarray, base: str = "upright") -> np.ndarray:
    """Tip of every section, ``(..., n, 2)``: ``P_i`` of thesis (2.12) applied recursively."""
    return _evaluate(q, None, *_tip_points(_n_sections(q)), base)[0]


def planar_tip(q: np.ndarray, base: str = "upright") -> np.ndarray:
    """Tip position ``(X, Z)`` of the arm, ``(..., 2)``, thesis (2.12)-(2.13)."""
    return planar_section_tips(q, base=base)[..., -1, :]


def planar_tip_terms(q: np.ndarray, qd: np.ndarray | None = None, base: str = "upright"
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tip position ``(..., 2)``, Jacobian ``(..., 2, 2n)`` and its time derivative in one call."""
    pos, jac, jac_dot = _evaluate(q, qd, *_tip_points(_n_sections(q)), base)
    return pos[..., -1, :], jac[..., -1, :, :], jac_dot[..., -1, :, :]


def planar_jacobian(q: np.ndarray, base: str = "upright") -> np.ndarray:
    """Tip Jacobian ``d(X, Z)/dq``, ``(..., 2, 2n)``, analytic."""
    return planar_tip_terms(q, base=base)[1]


def planar_jacobian_dot(q: np.ndarray, qd: np.ndarray, base: str = "upright") -> np.ndarray:
    """Time derivative of the tip Jacobian along ``qd``, ``(..., 2, 2n)``, analytic."""
    return planar_tip_terms(q, qd, base=base)[2]


def planar_backbone(q: np.ndarray, points_per_section: int = 20, base: str = "upright"
                    ) -> np.ndarray:
    """Points along the backbone from the base to the tip, ``(..., n*points_per_section + 1, 2)``."""
    n = _n_sections(q)
    if points_per_section < 1:
        raise ValueError(f"points_per_section must be >= 1, got {points_per_section}")
    u = np.arange(1, points_per_section + 1) / points_per_section
    sections = np.repeat(np.arange(n), points_per_section)
    pos, _, _ = planar_points(q, sections, np.tile(u, n), base=base)
    origin = np.zeros(pos.shape[:-2] + (1, 2))
    return np.concatenate([origin, pos], axis=-2)


__all__ = [
    "BASES", "planar_points", "planar_section_tips", "planar_tip", "planar_tip_terms",
    "planar_jacobian",
    "planar_jacobian_dot", "planar_backbone",
]
