"""Resolved-rate self-motion of thesis Chapter 4 (the ``resolved_rate_self_motion`` baseline).

Resolved-motion rate inverse kinematics with a null-space term, thesis (4.5)-(4.9)::

    psidot = J^+ xdot + (I - J^+ J) epsilon,      J^+ = J^T (J J^T)^-1            (4.6)

with ``xdot = -K (tip - tip_target)`` (holds the tip, cancels drift) and ``epsilon`` the
secondary objective: drive the goal variables toward ``shape_goal`` where ``goal_mask`` is
set, ``epsilon = -k_goal mask * (q - shape_goal)`` (plus an optional constant drive
``epsilon`` given at construction). The cases of thesis Section 4.3 remove the columns the
case holds fixed from ``J`` (spatial 2-section ``q = [s1, k1, phi1, s2, k2, phi2]``):

====== ======================================= ======================== =====================
mode   thesis                                  fixed columns            task rows
====== ======================================= ======================== =====================
cc     (4.10) constant 2nd-section curvature   k2 (and phi1, phi2)      X, Z (planar)
cl     (4.12) constant 2nd-section length      s2 (and phi1, phi2)      X, Z (planar)
co     (4.14) constant 2nd-section orientation phi2                     X, Y, Z
general (4.20) K_cc psi_ccN + K_cl psi_clN      none                     X, Y, Z
       + K_co psi_coN
====== ======================================= ======================== =====================

In the general case each ``psi_cN = (I - J_c^+ J_c) epsilon`` is the spatial case ``c`` with
only its own column removed, padded with a zero there (4.16)-(4.18); all three lie in
``N(J)`` and their weighted sum (4.20) is the self-motion, added to the particular solution
``J^+ xdot`` of the full Jacobian.

Three levels (``env.unwrapped.level``):

* ``kinematic`` (spatial 2-section, ``OctArm/SelfMotion-v0`` with ``level="kinematic"``): the
  action is the configuration velocity ``psidot / action_scale``. The env integrates
  ``q += psidot dt`` over the control period, so the tip moves by a second-order amount
  ``~|psidot|^2 dt^2`` per step beyond ``J psidot dt``, which the first-order feedback
  ``-K e`` only holds at ``~|psidot|^2 dt / K``. A Newton corrector (``corrector_iterations``,
  default 2) removes it: it predicts ``q+ = q + psidot dt`` with the nominal kinematics and
  adds ``-J_F(q+)^+ (tip(q+) - tip(q) - xdot dt) / dt`` in the free columns, so the step moves
  the tip by exactly ``xdot dt``. (It corrects the model's curvature, not the measured error:
  chasing a noisy tip in one step would amplify sensor noise by ``1/dt``.)
* ``dynamic`` (planar n-section, generalized-force actions), and ``dynamic_3d`` (the spatial
  3-section arm, its tip and tip Jacobian from the nominal ``SpatialPCC``, case general only):
  a reference ``q_r`` is integrated
  from the same resolved-rate law (RK4 at the control period, ``xdot = -K (tip - tip_target)``
  with the observed tip: an integral action in task space, so a model mismatch leaves no tip
  offset), and the plant tracks it with computed torque on the nominal
  :class:`~octarm_gym.model.dynamics.PlanarPCC`::

      tau = M(q) (qdd_r + Kv (qd_r - qd) + Kp (q_r - q)) + N(q, qd)

  with ``qdd_r = d psidot(q_r)/dq_r . qd_r`` (central difference along ``qd_r``), ``M`` and ``N``
  evaluated at the predicted mid-period state (the force is held for a control period). The
  null-space drive is ramped in over ``ramp_time`` so the reference starts at rest like the
  plant.
  ``case`` (cc: last section's ``k`` fixed, cl: its ``s``, general) replaces ``mode``.

The commanded null-space part is scaled down (never the particular part) when the total
would exceed 95 % of the action limits, so a saturated action never moves the tip.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from octarm_gym.baselines.base import BaselinePolicy, gain_vector
from octarm_gym.envs.interfaces import TaskEnv
from octarm_gym.model.planar_kinematics import planar_jacobian, planar_tip
from octarm_gym.model.redundancy import right_pseudo_inverse
from octarm_gym.model.spatial_kinematics import spatial_jacobian, spatial_tip

SPATIAL_MODES = ("cc", "cl", "co", "general")
PLANAR_CASES = ("cc", "cl", "general")
LEVELS = ("kinematic", "dynamic", "dynamic_3d")
TIP_FEEDBACK = ("measured", "reference")
# spatial 2-section q = [s1, k1, phi1, s2, k2, phi2]: the column each case holds fixed
CASE_COLUMN = {"cc": 4, "cl": 3, "co": 5}
KINEMATIC_OBS = ("q", "tip", "tip_target", "shape_goal", "goal_mask")
DYNAMIC_OBS = ("q", "qd", "tip", "tip_target", "shape_goal", "goal_mask")
_HEADROOM = 0.95  # fraction of the action limits the null-space part may use
_FD_STEP = 1e-6  # configuration step of the directional central difference for qdd_r

__all__ = [
    "SPATIAL_MODES", "PLANAR_CASES", "CASE_COLUMN", "spatial_free_columns",
    "planar_free_columns", "resolved_rate", "spatial_self_motion_velocity",
    "general_null_space", "planar_self_motion_velocity", "ResolvedRateSelfMotion",
]


# ---------------------------------------------------------------------------- case tables
def spatial_free_columns(mode: str) -> tuple[np.ndarray, np.ndarray]:
    """``(free columns, task rows)`` of the spatial 2-section Jacobian for a case.

    cc/cl are planar (``phi1 = phi2 = 0`` held, rows X and Z); co holds ``phi2``; general none.
    """
    if mode not in SPATIAL_MODES:
        raise ValueError(f"mode must be one of {SPATIAL_MODES}, got {mode!r}")
    if mode in ("cc", "cl"):
        fixed = {2, 5, CASE_COLUMN[mode]}
        rows = np.array([0, 2])
    else:
        fixed = {CASE_COLUMN[mode]} if mode == "co" else set()
        rows = np.arange(3)
    return np.array([i for i in range(6) if i not in fixed]), rows


def planar_free_columns(case: str, n_dof: int) -> np.ndarray:
    """Free columns of the planar n-section Jacobian: cc fixes the last section's ``k``,
    cl its ``s``, general none."""
    if case not in PLANAR_CASES:
        raise ValueError(f"planar case must be one of {PLANAR_CASES}, got {case!r}")
    fixed = {"cc": {n_dof - 1}, "cl": {n_dof - 2}, "general": set()}[case]
    return np.array([i for i in range(n_dof) if i not in fixed])


# ---------------------------------------------------------------------------- (4.5)-(4.9)
def resolved_rate(J: np.ndarray, xdot: np.ndarray, epsilon: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """``(psidot_P, psidot_N) = (J^+ xdot, (I - J^+ J) epsilon)`` of (4.6)-(4.8)."""
    Jp = right_pseudo_inverse(J)[0]
    return Jp @ xdot, epsilon - Jp @ (J @ epsilon)


def _expand(v: np.ndarray, cols: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros(n)
    out[cols] = v
    return out


def general_null_space(J: np.ndarray, epsilon: np.ndarray,
                       weights: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> np.ndarray:
    """(4.20): ``K_cc psi_ccN + K_cl psi_clN + K_co psi_coN`` for the spatial ``J (3, 6)``;
    ``psi_cN = (I - J_c^+ J_c) epsilon_c`` with case ``c``'s column removed (4.16)-(4.18)."""
    out = np.zeros(J.shape[1])
    for w, case in zip(weights, ("cc", "cl", "co"), strict=True):
        if w == 0:
            continue
        cols = np.array([i for i in range(J.shape[1]) if i != CASE_COLUMN[case]])
        _, psi = resolved_rate(J[:, cols], np.zeros(J.shape[0]), epsilon[cols])
        out += w * _expand(psi, cols, J.shape[1])
    return out


def _scale_null(qd_p: np.ndarray, qd_n: np.ndarray, limit: np.ndarray | None) -> np.ndarray:
    """``qd_p + alpha qd_n`` with the largest ``alpha in [0, 1]`` inside ``_HEADROOM * limit``."""
    if limit is None:
        return qd_p + qd_n
    lim = _HEADROOM * limit
    alpha = 1.0
    for p, n, m in zip(qd_p, qd_n, lim, strict=True):
        if abs(p + n) > m and n != 0:
            room = max(m - abs(p), 0.0) if abs(p) <= m else 0.0
            alpha = min(alpha, room / abs(n))
    return qd_p + alpha * qd_n


def spatial_self_motion_velocity(q: np.ndarray, tip_target: np.ndarray, mode: str,
                                 epsilon: np.ndarray, gain: float = 10.0,
                                 weights: tuple[float, float, float] = (1.0, 1.0, 1.0),
                                 dt: float | None = None, corrector_iterations: int = 0,
                                 limit: np.ndarray | None = None, tip: np.ndarray | None = None,
                                 base: str = "upright") -> np.ndarray:
    """Configuration velocity ``psidot (6,)`` of case ``mode`` for the spatial 2-section arm.

    ``tip`` (e.g. the measured one) defaults to the nominal ``spatial_tip(q)``;
    ``xdot = -gain (tip - tip_target)``. With ``dt`` and ``corrector_iterations > 0`` the
    Newton corrector makes the nominal kinematics move the tip by exactly ``xdot dt`` over the
    step, ``spatial_tip(q + psidot dt) = spatial_tip(q) + xdot dt`` (see the module
    docstring). ``limit``: per-component velocity limits the null-space part is scaled to
    respect.
    """
    q = np.asarray(q, dtype=float)
    cols, rows = spatial_free_columns(mode)
    tip = spatial_tip(q, base=base) if tip is None else np.asarray(tip, dtype=float)
    xdot = -gain * (tip - np.asarray(tip_target, dtype=float))
    J = spatial_jacobian(q, base=base)
    eps = np.asarray(epsilon, dtype=float)
    if mode == "general":
        qd_p = right_pseudo_inverse(J)[0] @ xdot  # (4.5) with the full Jacobian
        qd_n = general_null_space(J, eps, weights)  # (4.20)
    else:
        JF = J[np.ix_(rows, cols)]
        p, n = resolved_rate(JF, xdot[rows], eps[cols])  # (4.10), (4.12), (4.14)
        qd_p, qd_n = _expand(p, cols, 6), _expand(n, cols, 6)
    qd = _scale_null(qd_p, qd_n, limit)
    if dt is not None and corrector_iterations > 0:
        target = spatial_tip(q, base=base) + xdot * dt
        for _ in range(int(corrector_iterations)):
            q_next = q + qd * dt
            r = (spatial_tip(q_next, base=base) - target)[rows]
            Jn = spatial_jacobian(q_next, base=base)[np.ix_(rows, cols)]
            qd = qd - _expand(right_pseudo_inverse(Jn)[0] @ r, cols, 6) / dt
    return qd


def planar_self_motion_velocity(q: np.ndarray, tip_target: np.ndarray, epsilon: np.ndarray,
                                case: str = "general", gain: float = 10.0,
                                limit: np.ndarray | None = None) -> np.ndarray:
    """Configuration velocity ``psidot (2n,)`` of the planar n-section arm (4.6), columns of
    ``case`` removed, ``xdot = -gain (planar_tip(q) - tip_target)``."""
    q = np.asarray(q, dtype=float)
    cols = planar_free_columns(case, q.shape[-1])
    xdot = -gain * (planar_tip(q) - np.asarray(tip_target, dtype=float))
    J = planar_jacobian(q)[:, cols]
    p, n = resolved_rate(J, xdot, np.asarray(epsilon, dtype=float)[cols])
    return _scale_null(_expand(p, cols, q.shape[-1]), _expand(n, cols, q.shape[-1]), limit)


def _smoothstep(x: float) -> tuple[float, float]:
    """``(r, dr/dx)`` of the C1 ramp ``3x^2 - 2x^3`` on ``[0, 1]`` (1 beyond)."""
    if x >= 1.0:
        return 1.0, 0.0
    x = max(x, 0.0)
    return x * x * (3 - 2 * x), 6 * x * (1 - x)


# ---------------------------------------------------------------------------- the policy
class ResolvedRateSelfMotion(BaselinePolicy):
    """Self-motion with the tip held, for ``OctArm/SelfMotion-v0`` (``resolved_rate_self_motion``).

    Args:
        env: an ``OctArm/SelfMotion-v0`` env (only its policy attributes are read: ``level``,
            ``mode``, ``obs_slices``, ``action_scale``, ``nominal_model``, ``control_dt``).
        gain: ``K`` [1/s] of ``xdot = -K (tip - tip_target)``.
        k_goal: [1/s] secondary objective ``epsilon = -k_goal mask * (q - shape_goal)``.
        epsilon: optional constant drive added to ``epsilon`` (one value per configuration
            variable, physical units per second), e.g. to show a self-motion without goals.
        weights: ``(K_cc, K_cl, K_co)`` of (4.20) for ``mode="general"``.
        corrector_iterations: Newton corrector steps of the kinematic level (0 = the plain
            first-order law).
        mode: override the env's ``mode`` (kinematic level; must match what the env holds
            fixed, else the env ignores components the policy counts on).
        case: the planar case of the dynamic level ("general", "cc", "cl").
        kp, kv: computed-torque gains of the dynamic level [1/s^2], [1/s] (scalar or per DOF).
        ramp_time: [s] the null-space drive of the dynamic level ramps in over this time.
        zoh_midpoint: evaluate the computed torque at the predicted mid-step state (the
            force is held for a control period; this makes the held force's mean effect
            match ``v`` to second order in ``dt``). False = textbook ``M(q) v + N(q, qd)``.
        tip_feedback: dynamic level: "measured" (default) drives the reference with
            ``xdot = -gain (observed tip - tip_target)``, an integral action in task space that
            removes the tip offset a model mismatch leaves; "reference" uses ``tip(q_r)``.
    """

    name = "resolved_rate_self_motion"
    tasks = ("self_motion",)
    required_obs = KINEMATIC_OBS

    def __init__(self, env: TaskEnv, gain: float = 10.0, k_goal: float = 1.0,
                 epsilon: Any = None, weights: Any = (1.0, 1.0, 1.0),
                 corrector_iterations: int = 2, mode: str | None = None,
                 case: str = "general", kp: Any = 2500.0, kv: Any = 100.0,
                 ramp_time: float = 0.5, zoh_midpoint: bool = True,
                 tip_feedback: str = "measured") -> None:
        super().__init__(env)
        u = getattr(env, "unwrapped", env)
        self.level = getattr(u, "level", None)
        if self.level not in LEVELS:
            raise ValueError(f"{self.name}: env.unwrapped.level must be one of {LEVELS}, "
                             f"got {self.level!r}")
        self.base = getattr(u, "base", "upright")
        for name, value in (("gain", gain), ("k_goal", k_goal), ("ramp_time", ramp_time)):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{self.name}: {name} must be a number >= 0, got {value!r}")
        self.gain, self.k_goal, self.ramp_time = float(gain), float(k_goal), float(ramp_time)
        self.zoh_midpoint = bool(zoh_midpoint)
        if tip_feedback not in TIP_FEEDBACK:
            raise ValueError(f"{self.name}: tip_feedback must be one of {TIP_FEEDBACK}, "
                             f"got {tip_feedback!r}")
        self.tip_feedback = tip_feedback
        if int(corrector_iterations) != corrector_iterations or corrector_iterations < 0:
            raise ValueError(f"{self.name}: corrector_iterations must be an integer >= 0, "
                             f"got {corrector_iterations!r}")
        self.corrector_iterations = int(corrector_iterations)
        w = np.asarray(weights, dtype=float)
        if w.shape != (3,) or not np.all(np.isfinite(w)):
            raise ValueError(f"{self.name}: weights must be (K_cc, K_cl, K_co), got {weights!r}")
        self.weights = tuple(float(x) for x in w)
        self.n_q = self.obs_width("q")
        if self.action_dim != self.n_q:
            raise ValueError(f"{self.name}: the action has {self.action_dim} components but "
                             f"q has {self.n_q}")
        self.epsilon = np.zeros(self.n_q) if epsilon is None else self._vector("epsilon", epsilon)
        if self.level == "kinematic":
            self.mode = mode if mode is not None else getattr(u, "mode", None)
            if self.mode not in SPATIAL_MODES:
                raise ValueError(f"{self.name}: mode must be one of {SPATIAL_MODES}, "
                                 f"got {self.mode!r}")
            if self.n_q != 6:
                raise ValueError(f"{self.name}: the kinematic level is the spatial 2-section "
                                 f"arm (q of 6), got q of {self.n_q}")
            self.check_obs_widths({"tip": 3, "tip_target": 3, "shape_goal": 6, "goal_mask": 6},
                                  "the kinematic level")
            env_free = getattr(u, "free", None)
            if env_free is not None:
                moving = np.zeros(6, bool)
                moving[spatial_free_columns(self.mode)[0]] = True
                if np.any(moving & ~np.asarray(env_free, bool)):
                    raise ValueError(f"{self.name}: mode {self.mode!r} moves variables the env's "
                                     f"mode {getattr(u, 'mode', None)!r} holds fixed (the env "
                                     "would ignore them and the tip would drift)")
        else:
            if "qd" not in self.obs_slices:
                raise ValueError(f"{self.name}: the dynamic level needs 'qd' in the observation "
                                 f"(its layout is {list(self.obs_slices)})")
            self.model_dof(" (for the dynamic level)")
            if case not in PLANAR_CASES:
                raise ValueError(f"{self.name}: case must be one of {PLANAR_CASES}, got {case!r}")
            if self.level == "dynamic_3d" and case != "general":
                raise ValueError(f"{self.name}: the 3-D dynamic level has the general case only, "
                                 f"got case={case!r}")
            self.case = case
            self.mode = case
            n = self.n_q
            # the tip and its Jacobian: the planar kinematics (2.12), or the spatial model's
            # own (SpatialPCC in curvature-vector coordinates, 3-D tip) at dynamic_3d
            spatial = self.level == "dynamic_3d"
            self._tip = self.nominal_model.tip if spatial else planar_tip
            self._jac = self.nominal_model.tip_jacobian if spatial else planar_jacobian
            m = 3 if spatial else 2
            self.check_obs_widths({"qd": n, "tip": m, "tip_target": m, "shape_goal": n,
                                   "goal_mask": n}, f"the {self.level} level")
            self.kp = gain_vector("kp", kp, n, owner=self.name)
            self.kv = gain_vector("kv", kv, n, owner=self.name)
        self._q_ref: np.ndarray | None = None  # dynamic level: the reference, (B, n)
        self._t_ref: np.ndarray | None = None  # time since the episode start, (B,)

    # ------------------------------------------------------------------ helpers
    def _vector(self, name: str, value: Any) -> np.ndarray:
        arr = np.asarray(value, dtype=float).reshape(-1)
        if arr.shape != (self.n_q,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"{self.name}: {name} must be {self.n_q} finite numbers "
                             f"(one per configuration variable), got {value!r}")
        return arr

    def secondary_epsilon(self, q: np.ndarray, goal: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """``epsilon = epsilon_const - k_goal mask * (q - shape_goal)``."""
        return self.epsilon - self.k_goal * (np.asarray(mask) > 0.5) * (q - goal)

    def _reset_state(self, seed: int | None) -> None:
        self._q_ref = None
        self._t_ref = None

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """As :meth:`BaselinePolicy.predict`; ``episode_start`` (bool or ``(B,)``) restarts the
        dynamic level's reference from the observed configuration for those rows."""
        if episode_start is not None and self._q_ref is not None:
            starts = np.broadcast_to(np.asarray(episode_start, dtype=bool),
                                     (self._q_ref.shape[0],))
            self._t_ref = np.where(starts, -1.0, self._t_ref)  # -1: re-initialize
        return super().predict(observation, state, episode_start, deterministic)

    # ------------------------------------------------------------------ command
    def command(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        if self.level == "kinematic":
            return self._kinematic(obs)
        return self._dynamic(obs)

    def _kinematic(self, obs: np.ndarray) -> np.ndarray:
        q, tip, target, goal, mask = (self.obs_part(obs, k) for k in KINEMATIC_OBS)
        out = np.empty((obs.shape[0], self.n_q))
        for b in range(obs.shape[0]):
            eps = self.secondary_epsilon(q[b], goal[b], mask[b])
            out[b] = spatial_self_motion_velocity(
                q[b], target[b], self.mode, eps, gain=self.gain, weights=self.weights,
                dt=self.control_dt, corrector_iterations=self.corrector_iterations,
                limit=self.action_scale, tip=tip[b], base=self.base)
        return out

    def _reference_parts(self, q_r: np.ndarray, target: np.ndarray, goal: np.ndarray,
                         mask: np.ndarray, tip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(J^+ xdot, (I - J^+ J) epsilon)`` of the reference (ramp not applied)."""
        cols = planar_free_columns(self.case, self.n_q)
        if self.tip_feedback == "measured":
            xdot = -self.gain * (tip - target)
        else:
            xdot = -self.gain * (self._tip(q_r) - target)
        p, n = resolved_rate(self._jac(q_r)[:, cols], xdot,
                             self.secondary_epsilon(q_r, goal, mask)[cols])
        return _expand(p, cols, self.n_q), _expand(n, cols, self.n_q)

    def _ramp(self, t: float) -> tuple[float, float]:
        if self.ramp_time <= 0:
            return 1.0, 0.0
        r, dr = _smoothstep(t / self.ramp_time)
        return r, dr / self.ramp_time

    def _dynamic(self, obs: np.ndarray) -> np.ndarray:
        q, qd, tip, target, goal, mask = (self.obs_part(obs, k) for k in DYNAMIC_OBS)
        B, dt = obs.shape[0], self.control_dt
        if self._q_ref is None or self._q_ref.shape[0] != B:
            self._q_ref = q.copy()
            self._t_ref = np.zeros(B)
        restart = self._t_ref < 0
        self._q_ref[restart] = q[restart]
        self._t_ref[restart] = 0.0
        v = np.empty((B, self.n_q))
        for b in range(B):
            args = (target[b], goal[b], mask[b], tip[b])

            def F(x: np.ndarray, s: float, args: tuple = args) -> np.ndarray:
                p, n = self._reference_parts(x, *args)
                return p + self._ramp(s)[0] * n

            t, q_r = float(self._t_ref[b]), self._q_ref[b]
            p, n = self._reference_parts(q_r, *args)
            ramp, dramp = self._ramp(t)
            qd_r = p + ramp * n
            # qdd_r = (dF/dq) qd_r + dF/dt, the first a central difference along qd_r
            speed = float(np.max(np.abs(qd_r)))
            qdd_r = dramp * n
            if speed > 0:
                h = _FD_STEP / speed
                qdd_r = qdd_r + (F(q_r + h * qd_r, t) - F(q_r - h * qd_r, t)) / (2 * h)
            v[b] = qdd_r + self.kv * (qd_r - qd[b]) + self.kp * (q_r - q[b])
            # advance the reference by one control period (RK4)
            k2 = F(q_r + 0.5 * dt * qd_r, t + 0.5 * dt)
            k3 = F(q_r + 0.5 * dt * k2, t + 0.5 * dt)
            k4 = F(q_r + dt * k3, t + dt)
            self._q_ref[b] = q_r + dt / 6 * (qd_r + 2 * k2 + 2 * k3 + k4)
            self._t_ref[b] = t + dt
        # tau = M(q) v + N(q, qd): computed torque on the nominal model
        if self.zoh_midpoint:
            # the force is held for dt: evaluate the model at the predicted mid-step state
            return self.nominal_model.inverse_dynamics(q + 0.5 * dt * qd + dt * dt / 8 * v,
                                                       qd + 0.5 * dt * v, v)
        return self.nominal_model.inverse_dynamics(q, qd, v)

    @property
    def reference(self) -> np.ndarray | None:
        """The dynamic level's current reference configuration ``(B, n)`` (None before use)."""
        return None if self._q_ref is None else self._q_ref.copy()
