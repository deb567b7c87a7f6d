"""``OctArm/SpatialTracking-v0``: configuration-space tracking of the spatial 3-section arm.

Thesis Chapter 3's task on the full 9-DOF arm: the thesis's dynamic model is planar
("the available dynamic model ... is planar", 3.4); this task uses the spatial PCC Lagrangian
:class:`~octarm_gym.model.spatial_dynamics.SpatialPCC` (docs/MODEL.md section 3, thesis (3.3))
in per-section curvature-vector coordinates ``q = [s1, kx1, ky1, s2, kx2, ky2, s3, kx3, ky3]``
(regular at ``k = 0``; :func:`~octarm_gym.model.spatial_dynamics.to_thesis` converts to the
thesis's ``(s, k, phi)`` of (3.2)). Everything but the arm is the planar tracking task's
(:class:`~octarm_gym.envs.tracking.TrackingCore`): reward, reference channels, noise, delay,
mismatch, termination.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from octarm_gym.envs.base import OctArmEnv, OctArmVectorEnv
from octarm_gym.envs.spatial_arm import (
    check_gravity_3d,
    curvature_disk_reasons,
    sample_spatial_plant,
    setup_spatial_arm,
    spatial_dof_names,
)
from octarm_gym.envs.tracking import TrackingCore
from octarm_gym.envs.trajectories import SPATIAL_TRAJECTORIES, make_spatial_trajectory

SPATIAL_TRACKING_NAMES = spatial_dof_names(3)


class SpatialTrackingCore(TrackingCore):
    """Batched logic of the spatial tracking task (the planar tracking task on SpatialPCC)."""

    task = "spatial_tracking"
    trajectories = SPATIAL_TRAJECTORIES
    fixed_trajectories = ("whirl", "thesis_sim", "thesis_exp")
    render_3d = True  # envs/rendering.py draws it in a 3-D view
    forwarded_extra = ("k_max", "gravity_vector")  # env attributes besides INTERFACES.md's

    def _check_gravity(self, value: Any, magnitude: float) -> np.ndarray:
        self.gravity_vector = check_gravity_3d(value, magnitude)
        return self.gravity_vector[[0, 2]]  # the planar parameters keep (gX, gZ)

    def _setup_task(self) -> None:
        setup_spatial_arm(self)  # SpatialPCC plants, actuation, limits (envs/spatial_arm.py)
        self._setup_tracking()

    def _sample_plant(self, b: int, rng: np.random.Generator) -> None:
        if self.mismatch:
            sample_spatial_plant(self, b, rng)

    def _make_traj(self, rng: np.random.Generator):
        return make_spatial_trajectory(self.trajectory, rng, self.q_min, self.q_max,
                                       self.episode_seconds, self._traj_cfg, self.qd_ref_max,
                                       self.qdd_ref_max)

    def _limit_reasons(self, status: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The Box limits of :class:`TaskCore`, plus the curvature disk ``|k_i| <= k_max``."""
        return curvature_disk_reasons(self, *super()._limit_reasons(status))

    def render_data(self, b: int) -> dict[str, Any]:
        model = self.nominal_model
        ghost = model.backbone(self._ref.q[b], 12)
        return {"backbone": model.backbone(self.q[b], 12), "ghost": ghost, "target": ghost[-1],
                "time": float(self.t[b]), "title": f"SpatialTracking ({self.trajectory})"}


class SpatialTrackingEnv(OctArmEnv):
    """Configuration-space tracking of the spatial 3-section arm (thesis Chapter 3 in 3-D).

    Description:
        The spatial 3-section PCC arm (``octarm_gym.model.spatial_dynamics.SpatialPCC``, the
        Lagrangian of docs/MODEL.md section 3 in the form of thesis (3.3), 9 DOF
        ``q = [s1, kx1, ky1, s2, kx2, ky2, s3, kx3, ky3]``, ``(kx, ky) = k (cos Phi, sin Phi)``
        each section's curvature vector in its torsion-free base frame) must track a desired
        configuration trajectory ``q_d(t)`` (:mod:`octarm_gym.envs.trajectories`):
        ``"whirl"`` (default: the lengths and curvature magnitudes of (3.24), every bending
        plane turning about its base at 0.125 Hz, sections 120 deg apart), ``"thesis_sim"``
        (3.24) or ``"thesis_exp"`` (3.25) in the X-Z plane (``ky = 0``), ``"sines"`` or
        ``"steps"`` (random, seeded, per component). Physics at 1 ms with RK4, the agent at
        ``control_hz`` (zero-order hold).

    Action Space:
        ``Box(-1, 1, (9,), float32)``: generalized forces ``tau = action * action_scale``,
        ``action_scale = [tau_s_max, tau_k_max, tau_k_max] per section`` (N, N*m^2); clipped
        out-of-range actions are flagged in ``info["action_clipped"]``.

    Observation Space (45, float64, physical units):

        ====== ========= ============================================ ============
        index  name      meaning                                      unit
        ====== ========= ============================================ ============
        0-8    q         ``[s1, kx1, ky1, ..., ky3]`` (measured)      m, 1/m
        9-17   qd        its rate (measured)                          m/s, 1/(m s)
        18-26  q_d       desired configuration                        m, 1/m
        27-35  qd_d      desired velocity                             m/s, 1/(m s)
        36-44  qdd_d     desired acceleration                         m/s^2, ...
        ====== ========= ============================================ ============

    Rewards:
        As ``OctArm/ConfigTracking-v0``: ``1 / (1 + cost)`` per step, ``termination_penalty``
        on the step that terminates, ``cost = sum_i w_i (e_i / (error_scale range_i))^2 /
        sum_i w_i + action_weight mean(a^2)``, ``e = q_d - q`` (9 components,
        ``configs/tasks/spatial_tracking.yaml``).

    Starting State:
        ``q = q_d(0) + U(-1, 1) init_offset range``, ``qd = qd_d(0)``.

    Episode End:
        terminated when a length leaves ``[s_min, s_max]``, a curvature magnitude
        ``|k_i| = hypot(kx_i, ky_i)`` exceeds ``k_max``, ``|qd|`` exceeds ``qd_max`` or the
        simulation diverges (``info["termination_reason"]``); truncated after
        ``episode_seconds``.

    Arguments: the common kwargs of ``envs/README.md`` (``gravity`` also as ``(gX, gY, gZ)``;
    ``actuation="pneumatic"``: three extensors per section at 120 deg driving ``s, kx, ky``,
    :mod:`octarm_gym.model.spatial_actuation`), plus ``init_offset``.
    """

    core_cls = SpatialTrackingCore


class SpatialTrackingVectorEnv(OctArmVectorEnv):
    """Batched :class:`SpatialTrackingEnv` (one model call per step for all sub-envs)."""

    core_cls = SpatialTrackingCore


__all__ = ["SPATIAL_TRACKING_NAMES", "SpatialTrackingCore", "SpatialTrackingEnv",
           "SpatialTrackingVectorEnv"]
