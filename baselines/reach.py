"""Resolved-rate reaching with obstacle avoidance (the ``resolved_rate_reach`` baseline).

Task-space control on the tip Jacobian of the planar arm (thesis (2.12), Appendix A (1) for
the pseudo-inverse), in the form of the thesis's resolved-rate law (4.6)::

    qd_r = W (J W)^+ xdot + W (I - (J W)^+ (J W)) W^-1 epsilon,      W = diag(q_max - q_min)

integrated into a reference ``q_r`` that computed torque on the nominal model makes the plant
follow, ``tau = M(q) (qdd_r + Kv (qd_r - qd) + Kp (q_r - q)) + N(q, qd)`` (thesis (3.3), the
model evaluated at the predicted mid-step state since the force is held for a control period).
``W`` weighs every variable by its range, so a curvature and a length move alike.

* Tip task: ``xdot = gain (target - tip)``, ``tip`` the observed one (``tip_feedback:
  measured``, an integral action in task space that removes the offset a model mismatch
  leaves) or ``tip(q_r)`` (``reference``); its norm is limited to ``max_speed`` and its change
  to ``max_accel dt`` per step, so the tip moves on a straight line at bounded speed.
* Tip avoidance (repulsive, in the task): within ``influence`` of an obstacle's surface the
  component of ``xdot`` toward the obstacle is removed in proportion to the closeness, a
  repulsive velocity ``avoid_speed (1 - d / influence)`` is added along the outward normal,
  and, when the target lies behind the obstacle, the removed part is turned into a tangential
  one (toward the target's side) so the tip slides around it instead of stalling.
* Body avoidance (null space): ``epsilon = k_avoid sum_j (1 - c_j / influence)^2 grad c_j``
  over the obstacles whose backbone clearance ``c_j`` (:func:`backbone_clearance`, the env's
  own contact geometry) is below ``influence``, plus ``-k_rest (q_r - q_rest)`` (low holding
  forces) and a push away from the configuration limits; it never moves the tip.

The policy reads only ``q, qd, tip, target, obstacles`` from the observation and the nominal
model (``env.unwrapped.nominal_model``), never the simulator's state.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from octarm_gym.baselines.base import BaselinePolicy, gain_vector
from octarm_gym.baselines.self_motion import resolved_rate
from octarm_gym.envs.interfaces import TaskEnv
from octarm_gym.model.obstacles import backbone_clearance
from octarm_gym.model.planar_kinematics import planar_jacobian, planar_tip

TIP_FEEDBACK = ("measured", "reference")
REACH_OBS = ("q", "qd", "tip", "target")

__all__ = ["ResolvedRateReach", "tip_avoidance"]


def _perpendicular(n: np.ndarray) -> np.ndarray:
    """A unit vector across the unit vector ``n`` (2-D: ``n`` turned by +90 deg)."""
    if n.shape[0] == 2:
        return np.array([-n[1], n[0]])
    a = np.eye(3)[int(np.argmin(np.abs(n)))]
    t = a - (a @ n) * n
    return t / np.linalg.norm(t)


def tip_avoidance(xdot: np.ndarray, tip: np.ndarray, target: np.ndarray, centers: np.ndarray,
                  radii: np.ndarray, influence: float, avoid_speed: float) -> np.ndarray:
    """The tip velocity ``xdot (d,)`` shaped near the obstacles ``centers (m, d)``, ``radii
    (m,)`` (see the module docstring), planar (``d = 2``) or spatial (``d = 3``).

    The influence distance of an obstacle shrinks to half the target's own clearance from it,
    so the terms vanish at the target (it may lie close to an obstacle)."""
    out = np.asarray(xdot, dtype=float).copy()
    for c, r in zip(centers, radii, strict=True):
        rel = tip - c
        dist = float(np.linalg.norm(rel))
        d = dist - r
        reach_j = min(influence, 0.5 * (float(np.linalg.norm(target - c)) - r))
        if d >= reach_j or dist <= 0:
            continue
        n = rel / dist
        closeness = max(0.0, 1.0 - d / reach_j)
        w = min(1.0, 2.0 * closeness)
        inward = float(out @ n)
        if inward < 0:
            out = out - w * inward * n
            # slide toward the target's side: the part of (target - tip) across the normal
            e = target - tip
            e_norm = max(float(np.linalg.norm(e)), 1e-9)
            t = e - (e @ n) * n
            side = float(np.linalg.norm(t))
            if side < 1e-9 * e_norm:  # the target right behind: any direction across
                t = _perpendicular(n)
            else:
                t = t / side
            out = out + w * (-inward) * t * (1.0 - side / e_norm)
        out = out + avoid_speed * closeness * n
    return out


class ResolvedRateReach(BaselinePolicy):
    """Resolved-rate reaching with obstacle avoidance for ``OctArm/Reach-v0``.

    Args:
        env: an ``OctArm/Reach-v0`` env, planar or ``spatial=True`` (only its policy
            attributes are read: ``obs_slices``, ``action_scale``, ``nominal_model``,
            ``q_min``, ``q_max``, ``control_dt``).
        gain: [1/s] ``xdot = gain (target - tip)``.
        max_speed: [m/s] limit of ``|xdot|``; max_accel: [m/s^2] limit of its change.
        tip_feedback: "measured" (observed tip) or "reference" (``tip(q_r)``).
        influence: [m] obstacle influence distance of the tip and body terms.
        avoid_speed: [m/s] repulsive tip velocity at an obstacle's surface.
        k_avoid: [1/s] gain of the body avoidance in the null space (0: off).
        k_rest: [1/s] null-space pull toward the rest shape.
        limit_margin: fraction of the range near a limit where the null space pushes back.
        kp, kv: computed-torque gains [1/s^2], [1/s] (scalar or per DOF) with ideal torques;
            softer gains (400/40) lose a plant 20 % softer in bending than the model (the
            curvatures are so light that ``M Kp`` falls below the bending-stiffness error).
        kp_pneumatic, kv_pneumatic: the gains used when ``env.unwrapped.actuation`` is
            ``"pneumatic"``: the 50 ms pressure lag turns 1000/65 into a limit cycle of a few
            cm and 2500/100 into a divergence.
        actuator_aware, lead_bound: compensate the nominal pressure lag
            (:class:`~octarm_gym.baselines.base.BaselinePolicy`).
    """

    name = "resolved_rate_reach"
    tasks = ("reach",)
    required_obs = REACH_OBS

    def __init__(self, env: TaskEnv, gain: float = 4.0, max_speed: float = 0.4,
                 max_accel: float = 2.0, tip_feedback: str = "measured",
                 influence: float = 0.08, avoid_speed: float = 0.3, k_avoid: float = 2.0,
                 k_rest: float = 0.5, limit_margin: float = 0.1, kp: Any = 1000.0,
                 kv: Any = 65.0, kp_pneumatic: Any = 400.0, kv_pneumatic: Any = 40.0,
                 actuator_aware: bool = False, lead_bound: float = 2.0) -> None:
        super().__init__(env, actuator_aware=actuator_aware, lead_bound=lead_bound)
        n = self.model_dof(" (computed torque)")
        u = getattr(env, "unwrapped", env)
        # planar (PlanarPCC, tip (X, Z)) or spatial (SpatialPCC: model.tip, tip_jacobian)
        self.spatial = hasattr(self.nominal_model, "tip_jacobian")
        self.dim = d = 3 if self.spatial else 2
        self.check_obs_widths({"q": n, "qd": n, "tip": d, "target": d}, "the reach task")
        for key, value in (("gain", gain), ("max_speed", max_speed), ("max_accel", max_accel),
                           ("influence", influence), ("avoid_speed", avoid_speed),
                           ("k_avoid", k_avoid), ("k_rest", k_rest),
                           ("limit_margin", limit_margin)):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{self.name}: {key} must be a number >= 0, got {value!r}")
        if tip_feedback not in TIP_FEEDBACK:
            raise ValueError(f"{self.name}: tip_feedback must be one of {TIP_FEEDBACK}, got "
                             f"{tip_feedback!r}")
        self.gain, self.max_speed, self.max_accel = float(gain), float(max_speed), float(max_accel)
        self.tip_feedback = tip_feedback
        self.influence, self.avoid_speed = float(influence), float(avoid_speed)
        self.k_avoid, self.k_rest, self.limit_margin = float(k_avoid), float(k_rest), float(limit_margin)
        # the actuator type is part of the task's declaration (env.unwrapped.actuation), not
        # of the simulator's state: a controller knows whether it drives pneumatic muscles
        self.actuation = getattr(u, "actuation", "torque")
        pneumatic = self.actuation == "pneumatic"
        self.kp = gain_vector("kp_pneumatic" if pneumatic else "kp",
                              kp_pneumatic if pneumatic else kp, n, owner=self.name)
        self.kv = gain_vector("kv_pneumatic" if pneumatic else "kv",
                              kv_pneumatic if pneumatic else kv, n, owner=self.name)
        model = self.nominal_model
        self.q_min = np.asarray(u.q_min, dtype=float)
        self.q_max = np.asarray(u.q_max, dtype=float)
        self.q_rest = model.q_rest if self.spatial else model.params.q_rest
        self.W = self.q_max - self.q_min
        self.n_q = n
        self.n_obstacles = (self.obs_width("obstacles") // (d + 1)
                            if "obstacles" in self.obs_slices else 0)
        self._q_ref: np.ndarray | None = None
        self._qd_ref: np.ndarray | None = None
        self._xdot: np.ndarray | None = None

    def _reset_state(self, seed: int | None) -> None:
        self._q_ref = self._qd_ref = self._xdot = None

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """As :meth:`BaselinePolicy.predict`; ``episode_start`` restarts the reference of
        those rows from the observed configuration."""
        if episode_start is not None and self._q_ref is not None:
            starts = np.broadcast_to(np.asarray(episode_start, dtype=bool),
                                     (self._q_ref.shape[0],))
            self._q_ref[starts] = np.nan  # re-initialized from the observation
        return super().predict(observation, state, episode_start, deterministic)

    def _obstacles(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = self.dim
        if not self.n_obstacles:
            return np.zeros((obs.shape[0], 0, d)), np.zeros((obs.shape[0], 0))
        o = self.obs_part(obs, "obstacles").reshape(obs.shape[0], -1, d + 1)
        return o[..., :d], o[..., d]

    def _epsilon(self, q_r: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """Null-space drive ``(B, n)``: body avoidance, rest pull, limit push."""
        eps = -self.k_rest * (q_r - self.q_rest)
        if self.n_obstacles and self.k_avoid and self.influence > 0:
            c = backbone_clearance(q_r, centers, radii, gradient=True,
                                   model=self.nominal_model if self.spatial else None)
            w = np.maximum(0.0, 1.0 - c.clearance / self.influence) ** 2   # (B, m)
            # grad c is d clearance / dq; in the range-weighted coordinates its W-scaled form
            eps = eps + self.k_avoid * np.einsum("bm,bmj->bj", w, c.gradient) * self.W ** 2
        lo = self.q_min + self.limit_margin * self.W
        hi = self.q_max - self.limit_margin * self.W
        eps = eps + np.maximum(0.0, lo - q_r) * 10.0 - np.maximum(0.0, q_r - hi) * 10.0
        return eps

    def command(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        q, qd, tip, target = (self.obs_part(obs, k) for k in REACH_OBS)
        B, dt, n = obs.shape[0], self.control_dt, self.n_q
        if self._q_ref is None or self._q_ref.shape[0] != B:
            self._q_ref = np.full((B, n), np.nan)
            self._qd_ref = np.zeros((B, n))
            self._xdot = np.zeros((B, self.dim))
        new = np.isnan(self._q_ref).any(axis=1)
        self._q_ref[new], self._qd_ref[new], self._xdot[new] = q[new], 0.0, 0.0
        q_r = self._q_ref
        centers, radii = self._obstacles(obs)
        tip_r = self.nominal_model.tip(q_r) if self.spatial else planar_tip(q_r)
        err = target - (tip if self.tip_feedback == "measured" else tip_r)
        xdot = self.gain * err
        speed = np.linalg.norm(xdot, axis=1, keepdims=True)
        xdot = xdot * np.minimum(1.0, self.max_speed / np.maximum(speed, 1e-12))
        step = xdot - self._xdot
        dv = np.linalg.norm(step, axis=1, keepdims=True)
        xdot = self._xdot + step * np.minimum(1.0, self.max_accel * dt / np.maximum(dv, 1e-12))
        self._xdot = xdot.copy()
        if self.n_obstacles:
            xdot = np.stack([tip_avoidance(xdot[b], tip_r[b], target[b], centers[b], radii[b],
                                           self.influence, self.avoid_speed) for b in range(B)])
        eps = self._epsilon(q_r, centers, radii)
        J = self.nominal_model.tip_jacobian(q_r) if self.spatial else planar_jacobian(q_r)
        Jw = J * self.W[None, None, :]
        qd_r = np.empty((B, n))
        for b in range(B):
            z_p, z_n = resolved_rate(Jw[b], xdot[b], eps[b] / self.W)  # (4.6), weighted
            qd_r[b] = self.W * (z_p + z_n)
        qdd_r = (qd_r - self._qd_ref) / dt
        v = qdd_r + self.kv * (qd_r - qd) + self.kp * (q_r - q)
        self._q_ref = np.clip(q_r + qd_r * dt, self.q_min, self.q_max)
        self._qd_ref = qd_r
        # tau = M(q) v + N(q, qd) at the predicted mid-step state (the force is held for dt)
        tau = self.nominal_model.inverse_dynamics(q + 0.5 * dt * qd + dt * dt / 8 * v,
                                                  qd + 0.5 * dt * v, v)
        return tau

    @property
    def reference(self) -> np.ndarray | None:
        """The current reference configuration ``(B, n)`` (None before use)."""
        return None if self._q_ref is None else self._q_ref.copy()
