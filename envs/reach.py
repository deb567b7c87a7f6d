"""``OctArm/Reach-v0``: bring the tip to a target point, past obstacles the backbone must not touch.

The planar 3-section PCC arm (thesis (3.3), generalized-force actions, as the other dynamic
tasks) starts at rest in a random bent shape; the target is the tip (2.12) of a random goal
shape, so it is reachable with a bounded holding force. ``n_obstacles`` spheres centred in the
arm's plane (discs in X-Z) are placed near the straight tip path, but only where the straight
line in configuration space from the start to the goal shape keeps a margin from them: a
collision-free motion always exists, the naive tip path is often blocked. Contact of the
sampled backbone with an obstacle terminates the episode with the reason in info.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from octarm_gym.envs import config as C
from octarm_gym.envs.base import OctArmEnv, OctArmVectorEnv
from octarm_gym.envs.core import Channel, TaskCore
from octarm_gym.envs.spatial_arm import (
    check_gravity_3d,
    curvature_disk_reasons,
    sample_spatial_plant,
    setup_spatial_arm,
)
from octarm_gym.model.obstacles import backbone_clearance, backbone_points, backbone_samples
from octarm_gym.model.planar_kinematics import planar_backbone, planar_tip

MAX_OBSTACLES = 8
_CHUNK = 16  # obstacle candidates evaluated together


class ReachCore(TaskCore):
    """Batched logic of the reaching task."""

    task = "reach"
    extra_kwargs = ("n_obstacles", "spatial")
    reset_options = ("q", "qd", "target", "obstacles")

    def _check_gravity(self, value: Any, magnitude: float) -> np.ndarray:
        # the first hook after the config is merged: the arm's dimension is fixed here
        spatial = self.config["spatial"]
        if not isinstance(spatial, (bool, np.bool_)):
            raise ValueError(f"spatial must be True or False, got {spatial!r}")
        self.spatial = bool(spatial)
        if not self.spatial:
            return super()._check_gravity(value, magnitude)
        self.gravity_vector = check_gravity_3d(value, magnitude)
        return self.gravity_vector[[0, 2]]  # the planar parameters keep (gX, gZ)

    def _setup_task(self) -> None:
        if self.spatial:  # SpatialPCC, q = [s1, kx1, ky1, ...] (envs/spatial_arm.py)
            setup_spatial_arm(self)
            self.render_3d = True
            self._model = self.nominal_model
        else:
            self._setup_dynamic_planar()
            self._model = None
        self.dim = d = 3 if self.spatial else 2
        cfg = self.config
        n_obs = cfg["n_obstacles"]
        if isinstance(n_obs, bool) or not isinstance(n_obs, (int, np.integer)) \
                or not 0 <= n_obs <= MAX_OBSTACLES:
            raise ValueError(f"n_obstacles must be an integer in [0, {MAX_OBSTACLES}], "
                             f"got {n_obs!r}")
        self.n_obstacles = int(n_obs)
        rw = cfg["reward"]
        self._w_tip = float(rw["tip_weight"]) / C.check_positive("reward.tip_scale",
                                                                 rw["tip_scale"]) ** 2
        self.proximity_scale = C.check_positive("reward.proximity_scale", rw["proximity_scale"])
        self.proximity_weight = float(rw["proximity_weight"])
        self._w_act = float(rw["action_weight"]) / float(self.action_scale.shape[0])
        self._start, self._target_cfg, self._obs_cfg = cfg["start"], cfg["target"], cfg["obstacles"]
        self.contact_points = int(cfg["contact_points_per_section"])
        if self.contact_points < 1:
            raise ValueError(f"contact_points_per_section must be >= 1, got "
                             f"{cfg['contact_points_per_section']!r}")
        r_lo, r_hi = (float(x) for x in self._obs_cfg["radius"])
        if not 0 < r_lo <= r_hi:
            raise ValueError(f"obstacles.radius must be [low, high] with 0 < low <= high, got "
                             f"{self._obs_cfg['radius']!r}")
        self.radius_range = (r_lo, r_hi)
        L = float(np.sum(self.nominal_params.s_max))
        self.reach = L
        box = (np.full(d, -L), np.full(d, L))
        self.channels = self._q_channels() + [
            Channel("tip", *box, measured=True),     # from the measured q
            Channel("target", *box),
        ]
        if self.n_obstacles:
            lo = np.tile([-2 * L] * d + [0.0], self.n_obstacles)
            hi = np.tile([2 * L] * d + [r_hi], self.n_obstacles)
            self.channels.append(Channel("obstacles", lo, hi))
        B, m = self.B, self.n_obstacles
        self.target = np.zeros((B, d))
        self.centers = np.zeros((B, m, d))
        self.radii = np.zeros((B, m))
        self.goal_q = self.q.copy()
        self._tip = np.zeros((B, d))
        self._clear = np.zeros((B, m))
        self._section = np.zeros((B, m), dtype=np.int64)

    @property
    def forwarded_extra(self) -> tuple[str, ...]:
        return ("n_obstacles", "contact_points", "goal_q", "spatial") + (
            ("k_max", "gravity_vector") if self.spatial else ())

    def _tip_of(self, q: np.ndarray) -> np.ndarray:
        """Tip ``(..., d)``: planar (2.12) or the spatial model's."""
        return self.nominal_model.tip(q) if self.spatial else planar_tip(q)

    # ------------------------------------------------------------------ episode
    def _static_ok(self, q: np.ndarray, fraction: float) -> np.ndarray:
        hold = self.nominal_model.terms(q, np.zeros_like(q)).h  # G + B + E at rest
        return np.all(np.abs(hold) <= fraction * self.action_scale, axis=-1)

    def _shape(self, rng: np.random.Generator, spec: dict[str, Any], tries: int = 20
               ) -> np.ndarray:
        """A random bent shape at rest with a bounded static holding force (spatial: the
        curvature vector of magnitude ``|U(-1, 1)| k_max`` in a uniform direction)."""
        p = self.nominal_params
        n = p.n_sections
        q = np.zeros(self.q.shape[1])
        for _ in range(tries):
            s = p.s0 * (1.0 + rng.uniform(-1.0, 1.0, size=n) * float(spec["s_jitter"]))
            k = rng.uniform(-1.0, 1.0, size=n) * float(spec["k_max"])
            if self.spatial:
                a = rng.uniform(0.0, 2.0 * np.pi, size=n)
                q = np.stack([s, k * np.cos(a), k * np.sin(a)], axis=-1).reshape(-1)
            else:
                q = np.stack([s, k], axis=-1).reshape(-1)
            q = np.clip(q, self.q_min, self.q_max)
            if self._static_ok(q[None], float(spec["max_static_fraction"]))[0]:
                return q
        return q

    def _place_obstacles(self, b: int, rng: np.random.Generator, q0: np.ndarray,
                         goal: np.ndarray, target: np.ndarray) -> None:
        """Obstacles of row ``b`` (``configs/tasks/reach.yaml``, ``obstacles``): per obstacle
        ``max_tries`` candidates drawn at once, the first admissible one kept."""
        oc = self._obs_cfg
        T, n, d = int(oc["max_tries"]), self.nominal_params.n_sections, self.dim
        margin, start_margin = float(oc["placement_margin"]), float(oc["start_margin"])
        sections, us = backbone_samples(n, self.contact_points)
        px, pz = (float(x) for x in oc["parking"])  # (X, Z); Y = 0 in 3-D
        parking = np.array([px, pz] if d == 2 else [px, 0.0, pz])
        lam = np.linspace(0.0, 1.0, int(oc["path_samples"]))[:, None]
        path_pts = backbone_points((1.0 - lam) * q0 + lam * goal, sections, us,
                                   self._model)[0]  # (S, P, d)
        first = int(np.argmax(sections >= int(oc["min_section"]) - 1))

        def clearance(pts: np.ndarray, c: np.ndarray, r: np.ndarray) -> np.ndarray:
            diff = pts.reshape(1, -1, d) - c[:, None, :]
            return np.sqrt(np.einsum("cpi,cpi->cp", diff, diff).min(axis=1)) - r

        for j in range(self.n_obstacles):
            lam_c = rng.uniform(*oc["along"], size=T)
            idx = rng.integers(first, sections.size, size=T)
            r = rng.uniform(*self.radius_range, size=T)
            if d == 2:
                ang = rng.uniform(0.0, 2.0 * np.pi, size=T)
                direction = np.stack([np.cos(ang), np.sin(ang)], axis=1)
            else:
                direction = rng.standard_normal((T, 3))
                direction /= np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-12)
            dist = r + margin + rng.uniform(0.0, float(oc["offset"]), size=T)
            self.centers[b, j], self.radii[b, j] = parking, self.radius_range[0]
            for lo in range(0, T, _CHUNK):  # the first admissible candidate, in draw order
                sl = slice(lo, min(lo + _CHUNK, T))
                shapes = (1.0 - lam_c[sl])[:, None] * q0 + lam_c[sl, None] * goal
                p = backbone_points(shapes, sections, us, self._model)[0][
                    np.arange(shapes.shape[0]), idx[sl]]
                c = p + dist[sl, None] * direction[sl]
                rr = r[sl]
                ok = (np.linalg.norm(c - target, axis=1) > rr + margin) \
                    & (clearance(path_pts[0], c, rr) > start_margin)
                for i in range(j):
                    ok &= np.linalg.norm(c - self.centers[b, i], axis=1) > rr + self.radii[b, i]
                if ok.any():
                    ok[ok] = clearance(path_pts, c[ok], rr[ok]) > margin
                if ok.any():
                    k = int(np.argmax(ok))
                    self.centers[b, j], self.radii[b, j] = c[k], rr[k]
                    break

    def _reset_row(self, b: int, rng: np.random.Generator, options: dict[str, Any]) -> None:
        q0 = self._shape(rng, self._start)
        tc = self._target_cfg
        tip0 = self._tip_of(q0)
        goal = q0
        d_lo, d_hi = (float(x) for x in tc["distance"])
        for _ in range(int(tc["max_tries"])):
            goal = self._shape(rng, tc)
            if d_lo <= np.linalg.norm(self._tip_of(goal) - tip0) <= d_hi:
                break
        target = self._tip_of(goal)
        self._place_obstacles(b, rng, q0, goal, target)
        self.q[b], self.qd[b] = q0, 0.0
        self.goal_q[b], self.target[b] = goal, target
        self._override_state(b, options)
        if "target" in options:
            t = np.asarray(options["target"], dtype=float)
            axes = "(X, Y, Z)" if self.spatial else "(X, Z)"
            if t.shape != (self.dim,) or not np.all(np.isfinite(t)):
                raise ValueError(f"reset option 'target' must be {self.dim} finite numbers "
                                 f"{axes} in m, got {options['target']!r}")
            self.target[b] = t
        if "obstacles" in options:
            o = np.asarray(options["obstacles"], dtype=float)
            d = self.dim
            if o.shape != (self.n_obstacles, d + 1) or not np.all(np.isfinite(o)) \
                    or np.any(o[:, d] <= 0):
                axes = "X, Y, Z" if self.spatial else "X, Z"
                raise ValueError(f"reset option 'obstacles' must be {self.n_obstacles} rows "
                                 f"({axes}, radius) of finite numbers, radius > 0, got "
                                 f"{options['obstacles']!r}")
            self.centers[b], self.radii[b] = o[:, :d], o[:, d]

    def _sample_plant(self, b: int, rng: np.random.Generator) -> None:
        if self.spatial:
            if self.mismatch:
                sample_spatial_plant(self, b, rng)
            return
        super()._sample_plant(b, rng)

    def _update(self) -> None:
        self._tip = self._tip_of(self.q)
        c = backbone_clearance(self.q, self.centers, self.radii, self.contact_points,
                               model=self._model)
        self._clear, self._section = c.clearance, c.section

    def _after_reset(self, rows: np.ndarray) -> None:
        self._update()

    def _after_physics(self, active: np.ndarray | None) -> None:
        self._update()

    def _after_saturation(self) -> None:
        self._update()

    def _limit_reasons(self, status: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        reasons, ended = super()._limit_reasons(status)
        if self.spatial:  # the curvature disk |k_i| <= k_max
            reasons, ended = curvature_disk_reasons(self, reasons, ended)
        if self.n_obstacles:
            hit = (self._clear < 0.0).any(axis=1) & ~ended
            for b in np.flatnonzero(hit):
                j = int(np.argmin(self._clear[b]))
                reasons[b] = (f"contact: the backbone touched obstacle {j + 1} (section "
                              f"{int(self._section[b, j]) + 1}, clearance "
                              f"{self._clear[b, j]:.4g} m)")
            ended = ended | hit
        return reasons, ended

    # ------------------------------------------------------------------ observation, reward
    def _true_observation(self) -> np.ndarray:
        parts = [self.q, self.qd, self._tip, self.target]
        if self.n_obstacles:
            parts.append(np.concatenate([self.centers, self.radii[..., None]],
                                        axis=-1).reshape(self.B, -1))
        return np.concatenate(parts, axis=1)

    def _derive_from_measurement(self, obs: np.ndarray) -> None:
        obs[:, self.obs_slices["tip"]] = self._tip_of(obs[:, self.obs_slices["q"]])

    def _metrics(self) -> dict[str, np.ndarray]:
        d = self.target - self._tip
        self._err2 = (d * d).sum(axis=1)
        clear = self._clear.min(axis=1) if self.n_obstacles else np.full(self.B, np.inf)
        return {"tip_error": np.sqrt(self._err2), "clearance": clear}

    def _cost(self, a: np.ndarray, metrics: dict[str, np.ndarray]) -> np.ndarray:
        cost = self._err2 * self._w_tip + (a * a).sum(axis=1) * self._w_act
        if self.n_obstacles and self.proximity_weight:
            h = np.maximum(0.0, 1.0 - self._clear / self.proximity_scale)
            cost = cost + self.proximity_weight * (h * h).sum(axis=1)
        return cost

    def render_data(self, b: int) -> dict[str, Any]:
        backbone = self.nominal_model.backbone if self.spatial else planar_backbone
        return {"backbone": backbone(self.q[b], 12),
                "ghost": backbone(self.goal_q[b], 12), "target": self.target[b].copy(),
                "obstacles": np.concatenate([self.centers[b], self.radii[b][:, None]], axis=1),
                "time": float(self.t[b]), "title": "Reach (3-D)" if self.spatial else "Reach"}


class ReachEnv(OctArmEnv):
    """Reach a target point with the tip of the planar 3-section arm, avoiding obstacles.

    Description:
        The planar 3-section PCC arm (``octarm_gym.model.dynamics.PlanarPCC``, thesis (3.3),
        6 DOF ``q = [s1, k1, s2, k2, s3, k3]``) starts at rest in a random bent shape and must
        bring its tip (2.12) to ``target`` and hold it there, while its backbone keeps clear
        of ``n_obstacles`` spheres centred in the arm's plane (discs in X-Z). The target is
        the tip of a random goal shape (reachable, bounded holding force); each obstacle lies
        near the straight tip path but off the straight configuration-space path from the
        start to the goal shape, so a collision-free motion exists.

    Action Space:
        ``Box(-1, 1, (6,), float32)``: generalized forces ``tau = action * tau_max``.

    Observation Space (float64, physical units, ``16 + 3 n_obstacles``):

        ========= =========== ============================================ ============
        index     name        meaning                                      unit
        ========= =========== ============================================ ============
        0-5       q           ``[s1, k1, s2, k2, s3, k3]`` (measured)      m, 1/m
        6-11      qd          its rate (measured)                          m/s, 1/(m s)
        12-13     tip         tip ``(X, Z)`` from the measured ``q``       m
        14-15     target      target ``(X, Z)``                            m
        16-       obstacles   per obstacle ``(X, Z, radius)``              m
        ========= =========== ============================================ ============

    Rewards:
        ``1 / (1 + cost)`` per step (``termination_penalty`` subtracted on the step that
        terminates), ``cost = tip_weight (tip_error / tip_scale)^2 + proximity_weight
        sum_j max(0, 1 - clearance_j / proximity_scale)^2 + action_weight mean(a^2)``
        (``configs/tasks/reach.yaml``).

    Starting State:
        ``s = s0 (1 +- 10 %)``, ``k ~ U(-2, 2)`` 1/m, at rest, static holding force within
        80 % of ``tau_max``; reset options ``q``, ``qd``, ``target`` ``(2,)`` and
        ``obstacles`` ``(n_obstacles, 3)`` override the draws.

    Episode End:
        terminated when the sampled backbone touches an obstacle (``"contact: ..."``), ``q``
        leaves its limits, ``|qd| > qd_max`` or the simulation diverges
        (``info["termination_reason"]``); truncated after ``episode_seconds`` (5 s).

    Arguments: see ``envs/README.md`` (common kwargs, plus ``n_obstacles``).
    """

    core_cls = ReachCore


class ReachVectorEnv(OctArmVectorEnv):
    """Batched :class:`ReachEnv` (one model call per step for all sub-envs)."""

    core_cls = ReachCore


__all__ = ["ReachCore", "ReachEnv", "ReachVectorEnv", "MAX_OBSTACLES"]
