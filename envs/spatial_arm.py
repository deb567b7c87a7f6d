"""The spatial 3-section arm of the 3-D dynamic tasks, shared by their task cores.

``SpatialTracking-v0`` and the ``level="dynamic_3d"`` of ``SelfMotion-v0`` simulate the
spatial PCC Lagrangian :class:`~octarm_gym.model.spatial_dynamics.SpatialPCC` (docs/MODEL.md
section 3, thesis (3.3)) in per-section curvature-vector coordinates
``q = [s1, kx1, ky1, s2, kx2, ky2, ...]``. These functions set a :class:`TaskCore` up with
it (plants, actuation, limits, action scale), sample its per-episode mismatched plants and
check the curvature disk ``|k_i| = hypot(kx_i, ky_i) <= k_max`` that the Box limits of
:class:`TaskCore` cannot express.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from octarm_gym.envs import config as C
from octarm_gym.model.actuation import PneumaticParams
from octarm_gym.model.spatial_actuation import SpatialPneumaticActuation
from octarm_gym.model.spatial_dynamics import SpatialPCC


def spatial_dof_names(n_sections: int) -> tuple[str, ...]:
    """``("s1", "kx1", "ky1", "s2", ...)`` for ``n_sections`` sections."""
    return tuple(f"{v}{i + 1}" for i in range(n_sections) for v in ("s", "kx", "ky"))


def check_gravity_3d(value: Any, magnitude: float) -> np.ndarray:
    """Gravity ``(gX, gY, gZ)`` [m/s^2] in the base frame: ``False``/``None`` zero (on a table),
    ``True`` hanging (``g`` along the base tangent +Z), a pair ``(gX, gZ)`` in the X-Z plane
    (as the planar tasks), or a triple."""
    if value is None or value is False:
        return np.zeros(3)
    if value is True:
        return np.array([0.0, 0.0, float(magnitude)])
    try:
        g = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        g = np.zeros(0)
    if g.shape == (2,):
        g = np.array([g[0], 0.0, g[1]])
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ValueError(f"gravity must be a bool, a pair (gX, gZ) or a triple (gX, gY, gZ) in "
                         f"m/s^2, got {value!r}")
    return g


def _interleave3(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    return np.stack([a, b, c], axis=-1).reshape(-1)


def setup_spatial_arm(core: Any) -> None:
    """Plant(s), actuation, limits and action scale of the spatial arm on ``core`` (after
    ``core.gravity_vector`` was set from the ``gravity`` kwarg by :func:`check_gravity_3d`):
    ``s`` in ``[s_min, s_max]``, ``kx, ky`` in ``[-k_max, k_max]`` (the Box; the disk
    ``|k| <= k_max`` is :func:`curvature_disk_reasons`), ``action_scale = SpatialPCC.tau_max``;
    ``actuation="pneumatic"``: :class:`SpatialPneumaticActuation` (three extensors a section)."""
    p = core.nominal_params
    n = p.n_sections
    core.kinematic = False
    core.q_names = spatial_dof_names(n)
    g = core.gravity_vector
    core.nominal_model = SpatialPCC(p, gravity=g)
    core.k_max = p.k_max.copy()
    core.q_min = _interleave3(p.s_min, -p.k_max, -p.k_max)
    core.q_max = _interleave3(p.s_max, p.k_max, p.k_max)
    core.qd_max = C.per_dof(core.config["qd_max"], core.q_names, "qd_max")
    core.action_scale = core.nominal_model.tau_max
    core._plant_base = p.scaled(**core.plant_scale) if core.plant_scale else p
    core._shared_plant = None if core.mismatch else SpatialPCC(
        core._plant_base, gravity=g, n_nodes=core.nominal_model.n_nodes)
    core._plants = [core._shared_plant] * core.B
    if core.actuation == "pneumatic":
        core.pneumatic = SpatialPneumaticActuation(
            PneumaticParams.from_dict(core.config["pneumatic"], n), core.action_scale)
        core.pressure = np.full((core.B, n, 3), core.pneumatic.params.p_bias)
    else:
        core.pneumatic = None
    core.q = np.tile(core.nominal_model.q_rest, (core.B, 1))
    core.qd = np.zeros((core.B, 3 * n))


def sample_spatial_plant(core: Any, b: int, rng: np.random.Generator) -> None:
    """Row ``b``'s mismatched plant for this episode (the draws of :meth:`TaskCore._sample_plant`)."""
    factors = core._draw_factors(b, rng)
    core._plants[b] = SpatialPCC(core._plant_base.scaled(**factors), gravity=core.gravity_vector,
                                 n_nodes=core.nominal_model.n_nodes)


def curvature_disk_reasons(core: Any, reasons: np.ndarray, ended: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
    """Add the rows whose curvature ``|k_i| = hypot(kx_i, ky_i)`` exceeds ``k_max`` (and that
    did not end already) to the ``(reasons, ended)`` of :meth:`TaskCore._limit_reasons`; their
    state is inside the Box, so it needs no saturation."""
    kmag = np.hypot(core.q[:, 1::3], core.q[:, 2::3])
    over = kmag > core.k_max
    rows = np.flatnonzero(over.any(axis=1) & ~ended)
    for b in rows:
        i = int(np.argmax(over[b]))
        reasons[b] = (f"left limits: |k{i + 1}| > k_max (|k{i + 1}| = {kmag[b, i]:.6g}, "
                      f"limit {core.k_max[i]:.6g})")
    if rows.size:
        ended = ended.copy()
        ended[rows] = True
    return reasons, ended


__all__ = ["check_gravity_3d", "curvature_disk_reasons", "sample_spatial_plant",
           "setup_spatial_arm", "spatial_dof_names"]
