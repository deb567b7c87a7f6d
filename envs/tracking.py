"""``OctArm/ConfigTracking-v0``: configuration-space trajectory tracking, thesis Chapter 3."""

from __future__ import annotations

from typing import Any

import numpy as np

from octarm_gym.envs import config as C
from octarm_gym.envs.base import OctArmEnv, OctArmVectorEnv
from octarm_gym.envs.core import Channel, TaskCore
from octarm_gym.envs.trajectories import CONFIG_TRAJECTORIES, make_config_trajectory
from octarm_gym.model.planar_kinematics import planar_backbone


class TrackingCore(TaskCore):
    """Batched logic of the configuration-tracking task."""

    task = "tracking"
    extra_kwargs = ("init_offset",)
    trajectories = CONFIG_TRAJECTORIES

    models = C.MODELS

    def _setup_task(self) -> None:
        self._setup_dynamic_planar()
        if self.model == "appendix_d" and self.trajectory not in self.fixed_trajectories:
            raise ValueError(f"model='appendix_d' is undefined near k = 0 (|k_i| < 0.1 1/m), "
                             f"which trajectory {self.trajectory!r} crosses; use one of "
                             f"{list(self.fixed_trajectories)} (|k| >= 0.8 1/m throughout)")
        self._setup_tracking()

    # the deterministic trajectories, checked against the arm's limits at construction
    fixed_trajectories: tuple[str, ...] = ("thesis_sim", "thesis_exp")

    def _setup_tracking(self) -> None:
        """Reward, reference bounds, trajectory and channels of a tracking task on the arm set
        up before (planar or spatial: one weight and one reference channel per DOF)."""
        cfg = self.config
        n = len(self.q_names)
        self.init_offset = float(cfg["init_offset"])
        if not (np.isfinite(self.init_offset) and self.init_offset >= 0):
            raise ValueError(f"init_offset must be a number >= 0, got {cfg['init_offset']!r}")
        rw = cfg["reward"]
        self.reward_weights = np.asarray(rw["weights"], float)
        if self.reward_weights.shape != (n,) or np.any(self.reward_weights < 0) \
                or self.reward_weights.sum() <= 0:
            raise ValueError(f"reward.weights must be {n} non-negative numbers, not all zero, "
                             f"got {rw['weights']!r}")
        self.error_scale = C.check_positive("reward.error_scale", rw["error_scale"])
        self.action_weight = float(rw["action_weight"])
        span = self.q_max - self.q_min
        # cost = e^2 @ _w_err + |a|^2 * _w_act, reward = 1 / (1 + cost)
        self._w_err = self.reward_weights / self.reward_weights.sum() / (self.error_scale * span) ** 2
        self._w_act = self.action_weight / float(self.action_scale.shape[0])
        self.qd_ref_max = C.per_dof(cfg["qd_ref_max"], self.q_names, "qd_ref_max")
        self.qdd_ref_max = C.per_dof(cfg["qdd_ref_max"], self.q_names, "qdd_ref_max")
        traj_cfg = {k: dict(v) for k, v in cfg["trajectories"].items()}
        for v in traj_cfg.values():
            if "range_fraction" not in v:  # a fixed trajectory's settings
                continue
            v["range_fraction"] = C.per_dof(v["range_fraction"], self.q_names,
                                            "trajectories.range_fraction")
        self._traj_cfg = traj_cfg
        # a template trajectory (fixed ones are used as is; random ones fix the array shapes)
        template = self._make_traj(np.random.default_rng(0))
        if self.trajectory in self.fixed_trajectories:
            lo, hi = template.bounds()[:2]
            bad = np.flatnonzero((lo < self.q_min) | (hi > self.q_max))
            if bad.size:
                i = int(bad[0])
                raise ValueError(f"trajectory {self.trajectory!r} leaves the arm's limits in "
                                 f"{self.q_names[i]} ([{lo[i]:.4g}, {hi[i]:.4g}] vs "
                                 f"[{self.q_min[i]:.4g}, {self.q_max[i]:.4g}])")
        self.desired = template.batched(self.B)
        self.channels = self._q_channels() + [
            Channel("q_d", self.q_min.copy(), self.q_max.copy()),
            Channel("qd_d", -self.qd_ref_max, self.qd_ref_max.copy()),
            Channel("qdd_d", -self.qdd_ref_max, self.qdd_ref_max.copy()),
        ]
        self._ref = None

    def _make_traj(self, rng: np.random.Generator):
        return make_config_trajectory(self.trajectory, rng, self.q_min, self.q_max,
                                      self.episode_seconds, self._traj_cfg, self.qd_ref_max,
                                      self.qdd_ref_max)

    # ------------------------------------------------------------------ episode
    def _reset_row(self, b: int, rng: np.random.Generator, options: dict[str, Any]) -> None:
        traj = self._make_traj(rng)
        self.desired.set_rows(np.array([b]), traj)
        ref = traj(0.0)
        offset = rng.uniform(-1.0, 1.0, size=self.q.shape[1]) * self.init_offset * (self.q_max - self.q_min)
        self.q[b] = ref.q + offset
        self.qd[b] = ref.qd
        self._override_state(b, options)

    def _after_reset(self, rows: np.ndarray) -> None:
        self._ref = self.desired(self.t)

    def _after_physics(self, active: np.ndarray | None) -> None:
        self._ref = self.desired(self.t)

    def _true_observation(self) -> np.ndarray:
        r = self._ref
        return np.concatenate([self.q, self.qd, r.q, r.qd, r.qdd], axis=1)

    def _metrics(self) -> dict[str, np.ndarray]:
        return {"config_error": self._ref.q - self.q}

    def _cost(self, a: np.ndarray, metrics: dict[str, np.ndarray]) -> np.ndarray:
        e = metrics["config_error"]
        # elementwise products and row sums (not BLAS matmul): bit-identical for any batch size
        return (e * e * self._w_err).sum(axis=1) + (a * a).sum(axis=1) * self._w_act

    def render_data(self, b: int) -> dict[str, Any]:
        ghost = planar_backbone(self._ref.q[b], 12)
        return {"backbone": planar_backbone(self.q[b], 12), "ghost": ghost, "target": ghost[-1],
                "time": float(self.t[b]), "title": f"ConfigTracking ({self.trajectory})"}


class ConfigTrackingEnv(OctArmEnv):
    """Configuration-space tracking of the planar 3-section arm (thesis Chapter 3).

    Description:
        The planar 3-section PCC arm (``octarm_gym.model.dynamics.PlanarPCC``, 6 DOF
        ``q = [s1, k1, s2, k2, s3, k3]``) must track a desired configuration trajectory
        ``q_d(t)`` (:mod:`octarm_gym.envs.trajectories`): ``"thesis_sim"`` (3.24),
        ``"thesis_exp"`` (3.25), ``"sines"`` (random, seeded) or ``"steps"`` (random smoothed
        steps). Physics at 1 ms with RK4, the agent at ``control_hz`` (zero-order hold).

    Action Space:
        ``Box(-1, 1, (6,), float32)``: generalized forces ``tau = action * action_scale``,
        ``action_scale = tau_max`` (N for ``s``, N*m^2 for ``k``); out-of-range actions are
        clipped (``info["action_clipped"]``).

    Observation Space (30, float64, physical units):

        ====== ========= ======================================== ============
        index  name      meaning                                  unit
        ====== ========= ======================================== ============
        0-5    q         ``[s1, k1, s2, k2, s3, k3]`` (measured)  m, 1/m
        6-11   qd        its rate (measured)                      m/s, 1/(m s)
        12-17  q_d       desired configuration                    m, 1/m
        18-23  qd_d      desired velocity                         m/s, 1/(m s)
        24-29  qdd_d     desired acceleration                     m/s^2, ...
        ====== ========= ======================================== ============

    Rewards:
        ``1 / (1 + cost)`` per step (``termination_penalty`` subtracted on the step that
        terminates), ``cost = sum_i w_i (e_i / (error_scale range_i))^2 / sum_i w_i
        + action_weight mean(a^2)`` with ``e = q_d - q``, ``range = q_max - q_min``
        (``configs/tasks/tracking.yaml``).

    Starting State:
        ``q = q_d(0) + U(-1, 1) init_offset range``, ``qd = qd_d(0)``.

    Episode End:
        terminated when ``q`` leaves ``[q_min, q_max]``, ``|qd|`` exceeds ``qd_max`` or the
        simulation diverges (``info["termination_reason"]``); truncated after
        ``episode_seconds``.

    Arguments: see ``envs/README.md`` (common kwargs, plus ``init_offset``).
    """

    core_cls = TrackingCore


class ConfigTrackingVectorEnv(OctArmVectorEnv):
    """Batched :class:`ConfigTrackingEnv` (one model call per step for all sub-envs)."""

    core_cls = TrackingCore


__all__ = ["TrackingCore", "ConfigTrackingEnv", "ConfigTrackingVectorEnv"]
