"""``OctArm/SelfMotion-v0``: reshape the arm while its tip stays put, thesis Chapter 4.

Three levels:

* ``level="kinematic"``: the spatial 2-section arm of Chapter 4,
  ``q = [s1, k1, phi1, s2, k2, phi2]`` (thesis (3.2)); the action is a configuration
  velocity; ``mode`` restricts it as in the thesis: ``"cc"`` (4.10) constant second-section
  curvature (``k2`` fixed, planar: ``phi1 = phi2 = 0``), ``"cl"`` (4.12) constant
  second-section length (``s2`` fixed, planar), ``"co"`` (4.14) constant second-section
  orientation (``phi2`` fixed), ``"general"`` (4.20) nothing fixed. The env ignores the
  action components a mode holds fixed. Integration ``q += qd dt`` is exact.
* ``level="dynamic"``: the planar 3-section PCC arm under generalized forces.
* ``level="dynamic_3d"``: the spatial 3-section PCC arm
  (:class:`~octarm_gym.model.spatial_dynamics.SpatialPCC`, thesis (3.3) in curvature-vector
  coordinates ``q = [s1, kx1, ky1, ...]``, :mod:`octarm_gym.envs.spatial_arm`) under nine
  generalized forces, the tip held in 3-D; pneumatic actuation, mismatch and
  gravity ``(gX, gY, gZ)`` as for ``SpatialTracking-v0``.

The goal is a configuration on the same self-motion manifold as the start: a walk from
``q(0)`` along the null space of the (range-weighted) tip Jacobian restricted to the free
variables, with a Newton correction back to the initial tip at every step.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from octarm_gym.envs import config as C
from octarm_gym.envs.base import OctArmEnv, OctArmVectorEnv
from octarm_gym.envs.core import SPATIAL_NAMES, Channel, TaskCore, dof_names
from octarm_gym.envs.spatial_arm import (
    check_gravity_3d,
    curvature_disk_reasons,
    sample_spatial_plant,
    setup_spatial_arm,
)
from octarm_gym.model.planar_kinematics import planar_backbone, planar_points, planar_tip
from octarm_gym.model.spatial_kinematics import spatial_backbone, spatial_jacobian, spatial_tip

LEVELS = ("kinematic", "dynamic", "dynamic_3d")
MODES = ("cc", "cl", "co", "general")
INITS = ("random", "thesis")
GOAL_VARIABLES = ("free", "random_subset")
# components each kinematic mode holds fixed, order [s1, k1, phi1, s2, k2, phi2]
FIXED = {
    "cc": ("phi1", "k2", "phi2"),   # (4.10): k2 constant, planar
    "cl": ("phi1", "s2", "phi2"),   # (4.12): s2 constant, planar
    "co": ("phi2",),                # (4.14): phi2 constant
    "general": (),                  # (4.20)
}
PLANAR_MODES = ("cc", "cl")


class SelfMotionCore(TaskCore):
    """Batched logic of the self-motion task (all levels)."""

    task = "self_motion"
    extra_kwargs = ("level", "mode", "init")
    models = C.MODELS  # appendix_d at the dynamic level only

    def _check_gravity(self, value: Any, magnitude: float) -> np.ndarray:
        if self.config["level"] != "dynamic_3d":
            return super()._check_gravity(value, magnitude)
        self.gravity_vector = check_gravity_3d(value, magnitude)
        return self.gravity_vector[[0, 2]]  # the planar parameters keep (gX, gZ)

    def _setup_task(self) -> None:
        cfg, kw = self.config, self.kwargs
        self.level = C.check_choice("level", cfg["level"], LEVELS)
        self.init = C.check_choice("init", cfg["init"], INITS)
        rw = cfg["reward"]
        self.tip_weight, self.shape_weight = float(rw["tip_weight"]), float(rw["shape_weight"])
        self.tip_scale = C.check_positive("reward.tip_scale", rw["tip_scale"])
        self.shape_scale = C.check_positive("reward.shape_scale", rw["shape_scale"])
        self.action_weight = float(rw["action_weight"])
        g = cfg["goal"]
        self.goal_distance = tuple(float(x) for x in g["distance"])
        if len(self.goal_distance) != 2 or not 0 <= self.goal_distance[0] <= self.goal_distance[1]:
            raise ValueError(f"goal.distance must be [low, high] with 0 <= low <= high, got "
                             f"{g['distance']!r}")
        self.goal_steps = int(g["n_steps"])
        if self.goal_steps < 1:
            raise ValueError(f"goal.n_steps must be >= 1, got {g['n_steps']!r}")
        self.goal_variables = C.check_choice("goal.variables", g["variables"], GOAL_VARIABLES)
        self.goal_margin = float(g["limit_margin"])
        if self.level == "kinematic":
            self.mode = C.check_choice("mode", cfg["mode"], MODES)
            bad = {"actuation": self.actuation != "torque", "mismatch": bool(self.mismatch),
                   "plant_scale": bool(self.plant_scale),
                   "gravity": bool(np.any(self.nominal_params.gravity != 0))}
            for key, is_bad in bad.items():
                if is_bad:
                    allowed = "'torque'" if key == "actuation" else "None/False"
                    raise ValueError(f"{key} needs level='dynamic' (the kinematic level has no "
                                     f"dynamics); for level='kinematic' {key} must be {allowed}")
            self._setup_kinematic()
        else:
            if kw["mode"] is not None:
                raise ValueError(f"mode applies to level='kinematic' only; for level='dynamic' "
                                 f"it must be None, got {kw['mode']!r}")
            self.mode = None
            if self.level == "dynamic_3d":  # the spatial 3-section arm, SpatialPCC
                setup_spatial_arm(self)
                dyn = cfg["dynamic_3d"]
                self._tip_fn = self.nominal_model.tip
                self.render_3d = True
                tip_dim = 3
            else:
                self._setup_dynamic_planar()
                dyn = cfg["dynamic"]
                self._tip_fn = planar_tip
                tip_dim = 2
            self.free = np.ones(len(self.q_names), bool)
            self._thesis_q = np.asarray(dyn["thesis_q"], float)
            self._rand = dyn["random_init"]
            self._tip_rows = slice(None)
        if self.level == "kinematic":
            tip_dim = 3
        n_q = len(self.q_names)
        self.range = self.q_max - self.q_min
        L = float(np.sum(self.q_max[0::3] if self.level != "dynamic" else self.q_max[0::2]))
        tip_box = (np.full(tip_dim, -L), np.full(tip_dim, L))
        self.channels = self._q_channels(with_qd=self.level != "kinematic") + [
            Channel("tip", *tip_box, measured=True),
            Channel("tip_target", *tip_box),
            Channel("shape_goal", self.q_min.copy(), self.q_max.copy()),
            Channel("goal_mask", np.zeros(n_q), np.ones(n_q)),
        ]
        B = self.B
        self.tip_target = np.zeros((B, tip_dim))
        self.goal = self.q.copy()
        self.goal_mask = np.tile(self.free.astype(float), (B, 1))
        # shape_error^2 = sum_i _shape_w[b, i] (q_i - goal_i)^2, the mean over the goal variables
        self._shape_w = np.zeros((B, n_q))
        self._w_tip = self.tip_weight / self.tip_scale ** 2
        self._w_shape = self.shape_weight / self.shape_scale ** 2
        self._w_act = self.action_weight / float(n_q)
        self._walk = np.zeros((B, n_q))
        self._walk_len = np.zeros(B)
        self._tip = np.zeros((B, tip_dim))

    def _setup_kinematic(self) -> None:
        p = self.nominal_params
        if p.n_sections < 2:
            raise ValueError("the kinematic self-motion level needs a model with >= 2 sections")
        kin = self.config["kinematic"]
        self.kinematic = True
        self.q_names = SPATIAL_NAMES
        self.nominal_model = None
        self.pneumatic = None
        self._shared_plant = None
        self._plants = [None] * self.B
        self._plant_base = p
        self.q_min = np.array([p.s_min[0], -p.k_max[0], -np.pi, p.s_min[1], -p.k_max[1], -np.pi])
        self.q_max = np.array([p.s_max[0], p.k_max[0], np.pi, p.s_max[1], p.k_max[1], np.pi])
        self.qd_max = C.per_dof(kin["qd_max"], self.q_names, "kinematic.qd_max")
        self.action_scale = self.qd_max.copy()
        self.free = np.array([n not in FIXED[self.mode] for n in self.q_names])
        self._thesis_q = np.asarray(kin["thesis_q_planar" if self.mode in PLANAR_MODES
                                        else "thesis_q"], float)
        self._rand = kin["random_init"]
        self._tip_fn = spatial_tip
        # planar modes keep Y = 0: use only the X, Z rows of the Jacobian for the goal walk
        self._tip_rows = [0, 2] if self.mode in PLANAR_MODES else slice(None)
        self.q = np.tile(self._thesis_q, (self.B, 1))
        self.qd = np.zeros((self.B, 6))

    @property
    def forwarded_extra(self) -> tuple[str, ...]:
        return ("level", "mode", "free", "goal_variables", "init")

    # ------------------------------------------------------------------ episode
    def _initial_q(self, rng: np.random.Generator) -> np.ndarray:
        if self.init == "thesis":
            return self._thesis_q.copy()
        r = self._rand
        s0 = self.nominal_params.s0
        if self.level == "kinematic" and self.mode not in PLANAR_MODES:
            q = self._thesis_q.copy()
            jit = np.array([r["s_jitter"] * q[0], r["k_jitter"], r["phi_jitter"],
                            r["s_jitter"] * q[3], r["k_jitter"], r["phi_jitter"]])
            return q + rng.uniform(-1.0, 1.0, size=6) * jit
        if self.level == "dynamic_3d":
            return self._initial_q_3d(rng)
        n = 2 if self.level == "kinematic" else self.nominal_params.n_sections
        k_lo, k_hi = r["k_range"]
        tries = 1 if self.level == "kinematic" else 20
        for _ in range(tries):
            s = s0[:n] * (1.0 + rng.uniform(-1.0, 1.0, size=n) * r["s_jitter"])
            k = rng.uniform(k_lo, k_hi, size=n) * rng.choice([-1.0, 1.0], size=n)
            if self.level == "kinematic":
                return np.array([s[0], k[0], 0.0, s[1], k[1], 0.0])
            q = np.stack([s, k], axis=-1).reshape(-1)
            if self._static_ok(q[None])[0]:
                return q
        return self._thesis_q.copy()

    def _initial_q_3d(self, rng: np.random.Generator) -> np.ndarray:
        """A bent spatial shape at rest: ``s ~ s0 (1 +- s_jitter)``, ``|k| ~ U(k_range)`` in a
        uniformly random bending plane per section, resampled until it is statically holdable."""
        r, s0 = self._rand, self.nominal_params.s0
        n = s0.shape[0]
        k_lo, k_hi = r["k_range"]
        for _ in range(20):
            s = s0 * (1.0 + rng.uniform(-1.0, 1.0, size=n) * r["s_jitter"])
            k = rng.uniform(k_lo, k_hi, size=n)
            a = rng.uniform(0.0, 2.0 * np.pi, size=n)
            q = np.stack([s, k * np.cos(a), k * np.sin(a)], axis=-1).reshape(-1)
            if self._static_ok(q[None])[0]:
                return q
        return self._thesis_q.copy()

    def _tip_jac(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tip ``(B, m)`` and tip Jacobian ``(B, m, n_q)`` (one kinematics call when planar)."""
        if self.kinematic:
            return spatial_tip(q), spatial_jacobian(q)
        if self.level == "dynamic_3d":
            return self.nominal_model.tip(q), self.nominal_model.tip_jacobian(q)
        n = self.nominal_params.n_sections
        pos, jac, _ = planar_points(q, [n - 1], [1.0])
        return pos[:, 0], jac[:, 0]

    def _static_ok(self, q: np.ndarray) -> np.ndarray:
        """Rows whose static holding force is within ``max_static_fraction * tau_max``."""
        if self.level == "kinematic":
            return np.ones(q.shape[0], bool)
        # G + B + E at rest, where the model is defined (Appendix D: not near k = 0)
        defined = getattr(self.nominal_model, "defined", None)
        ok = np.ones(q.shape[0], bool) if defined is None else defined(q)
        hold = np.zeros_like(q)
        if ok.any():
            hold[ok] = self.nominal_model.terms(q[ok], np.zeros_like(q[ok])).h
        frac = float(self._rand["max_static_fraction"])
        return ok & np.all(np.abs(hold) <= frac * self.action_scale, axis=-1)

    def _reset_row(self, b: int, rng: np.random.Generator, options: dict[str, Any]) -> None:
        self.q[b] = self._initial_q(rng)
        self.qd[b] = 0.0
        # goal walk: a random initial direction in the free variables and a distance
        v = rng.standard_normal(self.free.size) * self.free
        self._walk[b] = v / max(np.linalg.norm(v), 1e-12)
        self._walk_len[b] = rng.uniform(*self.goal_distance)
        mask = self.free.copy()
        if self.goal_variables == "random_subset":
            idx = np.flatnonzero(self.free)
            pick = rng.random(idx.size) < 0.5
            if not pick.any():
                pick[rng.integers(idx.size)] = True
            mask[:] = False
            mask[idx[pick]] = True
        self.goal_mask[b] = mask
        self._shape_w[b] = mask / max(mask.sum(), 1) / self.range ** 2
        self._override_state(b, options)

    def _after_reset(self, rows: np.ndarray) -> None:
        q0 = self.q[rows]
        tip0 = self._tip_fn(q0)
        self.tip_target[rows] = tip0
        self.goal[rows] = self._goal_walk(q0, tip0, self._walk[rows], self._walk_len[rows])
        self._tip = self._tip_fn(self.q)

    def _goal_walk(self, q0: np.ndarray, tip0: np.ndarray, direction: np.ndarray,
                   distance: np.ndarray) -> np.ndarray:
        """Walk ``distance`` (RMS of the normalized displacement over the free variables)
        along the self-motion manifold through ``q0``; a step that would come within
        ``limit_margin`` of the limits (or, dynamic level, need more than the static force
        limit) is not taken and the walk turns around."""
        W = self.range * self.free
        n_free = max(int(self.free.sum()), 1)
        h = distance * np.sqrt(n_free) / self.goal_steps
        lo = self.q_min + self.goal_margin * self.range
        hi = self.q_max - self.goal_margin * self.range
        rows = self._tip_rows
        q, v = q0.copy(), direction.copy()
        Jw = self._tip_jac(q)[1][:, rows, :] * W[None, None, :]
        for _ in range(self.goal_steps):
            Jp = np.linalg.pinv(Jw)
            step = v - np.einsum("bij,bj->bi", Jp, np.einsum("bij,bj->bi", Jw, v))
            v = step / np.maximum(np.linalg.norm(step, axis=1, keepdims=True), 1e-12)
            q_new = q + v * (h[:, None] * W)
            # one Newton step back onto the tip; its Jacobian serves the next projection too
            tip, J = self._tip_jac(q_new)
            Jw_new = J[:, rows, :] * W[None, None, :]
            err = (tip0 - tip)[:, rows]
            q_new = q_new + np.einsum("bij,bj->bi", np.linalg.pinv(Jw_new), err) * W
            ok = np.all((q_new >= lo) & (q_new <= hi), axis=1) & self._static_ok(q_new)
            # a row whose step would leave the allowed set stays and turns around
            q = np.where(ok[:, None], q_new, q)
            Jw = np.where(ok[:, None, None], Jw_new, Jw)
            v = np.where(ok[:, None], v, -v)
        for _ in range(2):  # polish: the goal's tip equals the initial tip to ~1e-9 m
            tip, J = self._tip_jac(q)
            Jw = J[:, rows, :] * W[None, None, :]
            err = (tip0 - tip)[:, rows]
            q = q + np.einsum("bij,bj->bi", np.linalg.pinv(Jw), err) * W
        return q

    def _sample_plant(self, b: int, rng: np.random.Generator) -> None:
        if self.level == "dynamic_3d" and self.mismatch:
            sample_spatial_plant(self, b, rng)
        else:
            super()._sample_plant(b, rng)

    def _limit_reasons(self, status: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        reasons, ended = super()._limit_reasons(status)
        if self.level == "dynamic_3d":  # and the curvature disk |k_i| <= k_max
            reasons, ended = curvature_disk_reasons(self, reasons, ended)
        return reasons, ended

    def _physics(self, cmd: np.ndarray, active: np.ndarray | None):
        if not self.kinematic:
            return super()._physics(cmd, active)
        applied = cmd * self.free
        if active is None:
            self.q = self.q + applied * self.control_dt
        else:
            self.q[active] += applied[active] * self.control_dt
        return applied, np.zeros(self.B, dtype=np.int64)

    def _after_physics(self, active: np.ndarray | None) -> None:
        self._tip = self._tip_fn(self.q)

    def _after_saturation(self) -> None:
        self._tip = self._tip_fn(self.q)

    def _true_observation(self) -> np.ndarray:
        parts = [self.q] + ([] if self.kinematic else [self.qd])
        return np.concatenate(parts + [self._tip, self.tip_target, self.goal, self.goal_mask],
                              axis=1)

    def _derive_from_measurement(self, obs: np.ndarray) -> None:
        obs[:, self.obs_slices["tip"]] = self._tip_fn(obs[:, self.obs_slices["q"]])

    def _metrics(self) -> dict[str, np.ndarray]:
        d = self._tip - self.tip_target
        drift2 = (d * d).sum(axis=1)
        e = self.q - self.goal
        shape2 = (e * e * self._shape_w).sum(axis=1)
        self._sq = (drift2, shape2)  # squared metrics, reused by the reward
        return {"tip_drift": np.sqrt(drift2), "shape_error": np.sqrt(shape2)}

    def _cost(self, a: np.ndarray, metrics: dict[str, np.ndarray]) -> np.ndarray:
        drift2, shape2 = self._sq
        return drift2 * self._w_tip + shape2 * self._w_shape + (a * a).sum(axis=1) * self._w_act

    def render_data(self, b: int) -> dict[str, Any]:
        if self.kinematic:
            return {"backbone": spatial_backbone(self.q[b], 12),
                    "ghost": spatial_backbone(self.goal[b], 12),
                    "target": self.tip_target[b].copy(), "time": float(self.t[b]),
                    "title": f"SelfMotion (kinematic, {self.mode})"}
        if self.level == "dynamic_3d":
            model = self.nominal_model
            return {"backbone": model.backbone(self.q[b], 12),
                    "ghost": model.backbone(self.goal[b], 12),
                    "target": self.tip_target[b].copy(), "time": float(self.t[b]),
                    "title": "SelfMotion (dynamic, 3-D)"}
        return {"backbone": planar_backbone(self.q[b], 12),
                "ghost": planar_backbone(self.goal[b], 12),
                "target": self.tip_target[b].copy(), "time": float(self.t[b]),
                "title": "SelfMotion (dynamic)"}


class SelfMotionEnv(OctArmEnv):
    """Self-motion: keep the tip at its initial point while reshaping (thesis Chapter 4).

    Description:
        ``level="kinematic"`` (default): spatial 2-section arm, configuration-velocity
        actions, constraint ``mode`` cc (4.10) / cl (4.12) / co (4.14) / general (4.20);
        ``level="dynamic"``: planar 3-section PCC arm, generalized-force actions;
        ``level="dynamic_3d"``: the spatial 3-section arm (9 DOF ``[s, kx, ky]`` per
        section), generalized-force actions (9), the tip held in 3-D. The goal
        ``shape_goal`` is a configuration of the same self-motion manifold (same tip); the
        goal variables are marked by ``goal_mask``.

    Action Space:
        ``Box(-1, 1, (6,), float32)``. Kinematic: ``qd = action * action_scale`` with
        ``action_scale = qd_max`` (m/s, 1/(m s), rad/s); the components the mode fixes are
        ignored. Dynamic: ``tau = action * tau_max``.

    Observation Space (float64, physical units):
        kinematic (24): ``q`` 0-5 ``[s1, k1, phi1, s2, k2, phi2]`` (m, 1/m, rad; measured),
        ``tip`` 6-8 (m, base frame, from the measured ``q``), ``tip_target`` 9-11 (m),
        ``shape_goal`` 12-17, ``goal_mask`` 18-23 (1 = goal variable).
        dynamic (28): ``q`` 0-5, ``qd`` 6-11, ``tip`` 12-13 (X, Z), ``tip_target`` 14-15,
        ``shape_goal`` 16-21, ``goal_mask`` 22-27.
        dynamic_3d (42): ``q`` 0-8 ``[s1, kx1, ky1, ...]``, ``qd`` 9-17, ``tip`` 18-20,
        ``tip_target`` 21-23, ``shape_goal`` 24-32, ``goal_mask`` 33-41.

    Rewards:
        ``1 / (1 + cost)`` per step (``termination_penalty`` subtracted on the step that
        terminates), ``cost = tip_weight (tip_drift/tip_scale)^2 + shape_weight
        (shape_error/shape_scale)^2 + action_weight mean(a^2)``
        (``configs/tasks/self_motion.yaml``).

    Starting State:
        ``init="random"``: a seeded bent, non-singular shape (Figure 4.7-like for the
        spatial modes); ``init="thesis"``: the fixed nominal shape. At rest.

    Episode End:
        terminated when ``q`` leaves its limits (or ``|qd| > qd_max``, dynamic) or the
        simulation diverges; truncated after ``episode_seconds``.

    Arguments: see ``envs/README.md`` (common kwargs, plus ``level``, ``mode``, ``init``).
    """

    core_cls = SelfMotionCore


class SelfMotionVectorEnv(OctArmVectorEnv):
    """Batched :class:`SelfMotionEnv`."""

    core_cls = SelfMotionCore


__all__ = ["SelfMotionCore", "SelfMotionEnv", "SelfMotionVectorEnv", "LEVELS", "MODES",
           "FIXED", "dof_names"]
