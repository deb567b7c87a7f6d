"""Clearance between the backbone and spherical obstacles (``OctArm/Reach-v0``).

An obstacle is a sphere ``|x - c| <= r``; for the planar arm (thesis (2.12)) it is centred in
the arm's plane, so in the X-Z plane it is the disc of the same radius; the spatial arm
(``SpatialPCC.points``) sees the sphere itself. The backbone is sampled at
``points_per_section`` material points per section (``u = 1/n, 2/n, ..., 1``) plus the base;
the clearance of obstacle ``j`` is the smallest signed distance of a sample to its surface,
``min_p |p(q) - c_j| - r_j`` (negative: the backbone is inside). Its gradient is taken at the
closest sample, ``d clearance / dq = n^T J_p(q)`` with ``n = (p - c) / |p - c|`` and ``J_p``
the point's Jacobian (the envelope theorem of the minimum over the curve, exact for a point
fixed on the backbone). One implementation for the env's contact check and reward and for the
baselines' avoidance terms. Exact and finite at ``k = 0`` (the kinematics are).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from octarm_gym.model.planar_kinematics import planar_points

__all__ = ["Clearance", "backbone_samples", "backbone_points", "backbone_clearance"]

_SAMPLES: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}


def backbone_samples(n_sections: int, points_per_section: int) -> tuple[np.ndarray, np.ndarray]:
    """``(sections, us)`` of the sampled backbone: the base (section 0, ``u = 0``), then
    ``u = 1/n .. 1`` of every section (cached)."""
    key = (int(n_sections), int(points_per_section))
    if key not in _SAMPLES:
        if points_per_section < 1:
            raise ValueError(f"points_per_section must be >= 1, got {points_per_section}")
        u = np.arange(1, points_per_section + 1) / points_per_section
        sections = np.concatenate([[0], np.repeat(np.arange(n_sections), points_per_section)])
        us = np.concatenate([[0.0], np.tile(u, n_sections)])
        _SAMPLES[key] = (sections.astype(np.int64), us)
    return _SAMPLES[key]


@dataclass
class Clearance:
    """Backbone-obstacle clearances of a batch ``(B, ...)``.

    Attributes:
        clearance: ``(B, m)`` [m] smallest distance of the sampled backbone to each obstacle's
            surface (negative inside).
        section: ``(B, m)`` int, 0-based section of the closest sample.
        point: ``(B, m, 2)`` [m] the closest sample.
        gradient: ``(B, m, 2n)`` ``d clearance / dq`` at the closest sample (None unless
            asked for).
    """

    clearance: np.ndarray
    section: np.ndarray
    point: np.ndarray
    gradient: np.ndarray | None = None


def backbone_points(q: np.ndarray, sections: np.ndarray, us: np.ndarray,
                    model: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Positions ``(B, P, d)`` and Jacobians ``(B, P, d, n_dof)`` of material points: the
    planar arm (2.12) (``model=None``, ``d = 2``, ``q = [s1, k1, ...]``) or a spatial model's
    (``model.points``, e.g. :class:`~octarm_gym.model.spatial_dynamics.SpatialPCC`, ``d = 3``)."""
    if model is None:
        pos, jac, _ = planar_points(q, sections, us)
        return pos, jac
    out = model.points(q, sections, us)
    return out["pos"], out["jac"]


def backbone_clearance(q: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                       points_per_section: int = 16, gradient: bool = False,
                       model: Any = None) -> Clearance:
    """Clearances of the arm ``q (B, n_dof)`` to obstacles ``centers (B, m, d)`` of ``radii
    (B, m)`` [m] (see the module docstring): the planar arm (``model=None``, centres
    ``(X, Z)``) or a spatial model's (``model.points``, centres ``(X, Y, Z)``); ``m = 0``
    gives empty arrays."""
    q = np.asarray(q, dtype=float)
    centers = np.asarray(centers, dtype=float)
    radii = np.asarray(radii, dtype=float)
    B, n_dof = q.shape
    n = n_dof // 2 if model is None else int(model.n_sections)
    d = 2 if model is None else 3
    m = centers.shape[1]
    sections, us = backbone_samples(n, points_per_section)
    if m == 0:
        empty = np.zeros((B, 0))
        return Clearance(empty, empty.astype(np.int64), np.zeros((B, 0, d)),
                         np.zeros((B, 0, n_dof)) if gradient else None)
    pos, jac = backbone_points(q, sections, us, model)        # (B, P, d), (B, P, d, n_dof)
    diff = pos[:, None, :, :] - centers[:, :, None, :]       # (B, m, P, 2)
    dist = np.sqrt((diff * diff).sum(axis=-1))                # (B, m, P)
    idx = np.argmin(dist, axis=-1)                            # (B, m)
    rows = np.arange(B)[:, None]
    d_min = np.take_along_axis(dist, idx[..., None], axis=-1)[..., 0]
    out = Clearance(d_min - radii, sections[idx], pos[rows, idx])
    if gradient:
        nrm = diff[rows, np.arange(m)[None, :], idx] / np.maximum(d_min, 1e-12)[..., None]
        out.gradient = np.einsum("bmi,bmij->bmj", nrm, jac[rows, idx])
    return out
