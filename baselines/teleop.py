"""Bilateral teleoperation controllers of thesis Chapter 5 (the ``teleop_feedback_linearization`` baseline).

The master (a 2-link revolute arm, simulated inside ``OctArm/Teleop-v0``) runs the
feedback-linearizing task-space law (5.8)-(5.9); it lives in the model
(:func:`octarm_gym.model.master_arm.master_feedback_linearizing_torque`) and is
re-exported here with a small wrapper, :class:`MasterController`.

The policy of this module drives the *slave*, the planar 3-section continuum arm, from the
observation alone (``q``, ``qd`` of the slave and the master tip ``x_master``,
``xd_master``, ``xdd_master``), with the nominal model ``env.unwrapped.nominal_model``:

* slave law (5.13)-(5.14)::

      tau2 = M2 u2 + N2 - J2^T F2
      u2   = J2^+ (xdd_1 + k3 e2dot + k4 e2 - J2dot qd2) + phi_N

  with ``e2 = x_master - x_slave`` (5.12), ``x_slave`` from the nominal planar kinematics and
  ``xdd_1`` the master tip acceleration (``= xdd_d + k1 e1dot + k2 e1`` under (5.9)); with
  the exact model the coordination error obeys ``e2dd + k3 e2d + k4 e2 = 0`` (5.17).
* null-space velocity tracking (5.19)-(5.23)::

      edot_N = (I - J2^+ J2)(g - qd2)                                   (5.19)
      J_phi  = d/dt(J2^+) J2 + J2^+ J2dot J2^+ J2                        (5.22)
      phi_N  = (I - J2^+ J2)(gdot + k_n edot_N) - J_phi (g - qd2)        (5.23)

  Substituting (5.23) into (5.21) gives ``edd_N = -k_n edot_N - J2^+ J2dot edot_N``
  (docs/MODEL.md section 5: the ``+k_n`` printed in (5.24) is a sign slip). The printed error
  dynamics are available as ``null_space_sign="printed"`` (``phi_N`` with ``-k_n``, which
  makes ``edd_N = +k_n edot_N - ...``) only to demonstrate that they diverge.
* manipulability sub-task (5.25)-(5.37)::

      beta = sqrt(det(J2 J2^T))        (5.37)
      y_a  = exp(-k_y beta)            (5.25)
      J_s  = dy_a/dq2 = -k_y y_a dbeta/dq2                               (5.27)
      g    = -k_s J_s^T y_a = k_s k_y y_a^2 grad(beta)                   (5.29)

  i.e. gradient ascent on the manipulability. ``dbeta/dq_i = beta tr(J2^+ dJ2/dq_i)`` is
  analytic (``dJ2/dq_i`` is :func:`planar_jacobian_dot` along the unit vector ``e_i``);
  ``gdot = (dg/dq2) qd2`` is a central difference of the analytic ``g`` along ``qd2`` with a
  fixed configuration step of ``1e-6`` (truncation ~1e-12, round-off ~1e-10 relative).
  ``J2^+``, its analytic rate ``d/dt(J2^+)``, ``beta`` and its gradient are the model's
  (:mod:`octarm_gym.model.redundancy`, re-exported here).

Interaction forces ``F2`` (slave) and ``F1`` (master) are inputs, zero unless supplied.
Gains default to (5.35); the one source of every default is the YAML:
``configs/baselines/teleop_feedback_linearization.yaml`` (slave, sub-task, null-space gains and
the policy's options) and the task's ``master_gains`` (``configs/tasks/teleop.yaml``) for
``k1, k2``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, fields
from types import MappingProxyType
from typing import Any

import numpy as np

from octarm_gym.baselines.base import BaselinePolicy
from octarm_gym.baselines.registry import baseline_config
from octarm_gym.config import check_positive
from octarm_gym.envs.config import load_task_config
from octarm_gym.envs.interfaces import TaskEnv
from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.model.master_arm import MasterArm, master_feedback_linearizing_torque
from octarm_gym.model.planar_kinematics import planar_points
from octarm_gym.model.redundancy import (
    manipulability,
    manipulability_gradient,
    pseudo_inverse_dot,
    right_pseudo_inverse,
)

NULL_SPACE_SIGNS = ("corrected", "printed")
_GD_STEP = 1e-6  # configuration step of the directional central difference for gdot
TELEOP_OBS_KEYS = ("q", "qd", "x_master", "xd_master", "xdd_master")
BASELINE_NAME = "teleop_feedback_linearization"

__all__ = [
    "TeleopGains", "policy_defaults", "MasterController", "master_feedback_linearizing_torque",
    "right_pseudo_inverse", "pseudo_inverse_dot", "manipulability", "SubTask", "subtask",
    "LimitAvoidance", "LimitGuard", "guard_acceleration",
    "null_space_terms", "SlaveControl", "slave_control", "null_space_error_rate",
    "TeleopFeedbackLinearization", "NULL_SPACE_SIGNS",
]


# ---------------------------------------------------------------------------- gains
@functools.cache
def policy_defaults() -> Mapping[str, Any]:
    """The policy's defaults, read once: ``configs/baselines/teleop_feedback_linearization.yaml``
    with its ``k1, k2: null`` replaced by the task's ``master_gains`` (``configs/tasks/teleop.yaml``)."""
    cfg = dict(baseline_config(BASELINE_NAME))
    master = load_task_config("teleop")["master_gains"]
    for name in ("k1", "k2"):
        if cfg.get(name) is None:
            cfg[name] = master[name]
    return MappingProxyType(cfg)


@dataclass(frozen=True)
class TeleopGains:
    """Gains of (5.35): master ``k1, k2``; slave ``k3, k4``; sub-task ``k_y, k_s``; ``k_n``.

    A gain left ``None`` takes its value from the YAML (:func:`policy_defaults`), so
    ``TeleopGains()`` is (5.35) as configured."""

    k1: float | None = None
    k2: float | None = None
    k3: float | None = None
    k4: float | None = None
    k_y: float | None = None
    k_s: float | None = None
    k_n: float | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                value = policy_defaults()[f.name]
            object.__setattr__(self, f.name, check_positive(f"teleop gain {f.name!r}", value))

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def slave_poles(self) -> np.ndarray:
        """Closed-loop poles of (5.17), ``s^2 + k3 s + k4 = 0``."""
        return np.roots([1.0, self.k3, self.k4])

    def master_poles(self) -> np.ndarray:
        """Closed-loop poles of (5.11), ``s^2 + k1 s + k2 = 0``."""
        return np.roots([1.0, self.k1, self.k2])


# ---------------------------------------------------------------------------- master
class MasterController:
    """The master law (5.8)-(5.9), a thin wrapper of the model's
    :func:`~octarm_gym.model.master_arm.master_feedback_linearizing_torque` (not a copy).

    ``torque(q1, qd1, x_d, xd_d, xdd_d, F1=None)`` returns ``tau1`` (shape ``(..., 2)``);
    with the exact model the master error obeys ``e1dd + k1 e1d + k2 e1 = 0`` (5.11).
    """

    def __init__(self, arm: MasterArm | None = None, k1: float | None = None,
                 k2: float | None = None) -> None:
        self.arm = arm if arm is not None else MasterArm()
        gains = TeleopGains(k1=k1, k2=k2)
        self.k1, self.k2 = gains.k1, gains.k2

    def torque(self, q1: np.ndarray, qd1: np.ndarray, x_d: np.ndarray, xd_d: np.ndarray,
               xdd_d: np.ndarray, F1: np.ndarray | None = None) -> np.ndarray:
        return master_feedback_linearizing_torque(self.arm, q1, qd1, x_d, xd_d, xdd_d,
                                                  self.k1, self.k2, F1=F1)


# ---------------------------------------------------------------------------- sub-task
@dataclass(frozen=True)
class SubTask:
    """The manipulability sub-task at one configuration: ``beta`` (5.37), ``y_a`` (5.25),
    ``J_s = dy_a/dq`` (5.27), ``g = -k_s J_s^T y_a`` (5.29) and ``gdot = (dg/dq) qd``."""

    beta: float
    y_a: float
    J_s: np.ndarray
    g: np.ndarray
    g_dot: np.ndarray


def _g_from_jacobians(J: np.ndarray, dJ: np.ndarray, k_y: float, k_s: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(beta, y_a, J_s, g)`` for stacks ``J (B, 2, n)`` and ``dJ (B, n, 2, n)`` (``dJ[:, i] =
    dJ/dq_i``)."""
    beta, grad = manipulability_gradient(J, dJ)  # (5.37)
    y_a = np.exp(-k_y * beta)  # (5.25)
    J_s = -k_y * y_a[:, None] * grad  # (5.27)
    g = -k_s * J_s * y_a[:, None]  # (5.29)
    return beta, y_a, J_s, g


@dataclass(frozen=True)
class LimitAvoidance:
    """Optional joint-limit term added to the sub-task velocity ``g`` (not in the thesis).

    Gradient ascent on the manipulability (5.29) has no bound in this model: ``beta`` grows
    as the base section lengthens and the outer ones shorten, so on its own the sub-task
    drives the slave out of its length limits within ~2 s on trajectory (5.36). Inside a band
    of ``margin`` times the range next to a bound, ``g_i`` gets ``-gain (q_i - edge_i)``
    (a one-sided quadratic potential), which holds the configuration inside the limits.
    ``gain = 0`` switches it off (thesis-faithful sub-task).
    """

    q_min: np.ndarray
    q_max: np.ndarray
    gain: float = 10.0
    margin: float = 0.15

    def __post_init__(self) -> None:
        if not (np.isfinite(self.gain) and self.gain >= 0):
            raise ValueError(f"limit_gain must be >= 0, got {self.gain}")
        if not (0 < self.margin < 0.5):
            raise ValueError(f"limit_margin must lie in (0, 0.5), got {self.margin}")

    def velocity(self, q: np.ndarray) -> np.ndarray:
        """``(..., n)`` velocity pushing ``q`` back from the bands next to its limits."""
        if self.gain == 0:
            return np.zeros_like(q)
        band = self.margin * (self.q_max - self.q_min)
        lo, hi = self.q_min + band, self.q_max - band
        return -self.gain * (np.minimum(q - lo, 0.0) + np.maximum(q - hi, 0.0))


@dataclass(frozen=True)
class LimitGuard:
    """Joint-limit margin on the commanded acceleration ``u2`` of (5.14) (not in the thesis).

    The thesis law bounds neither the range-space motion ``J2^+ v`` of (5.14) nor the
    null-space configuration: (5.19)-(5.23) regulate the null-space *velocity* toward ``g``,
    so a force disturbance (a residual agent's exploration, actuator noise) walks the
    configuration freely along the null space, and on (5.36) the law already settles ~0.03 m
    above ``s_min`` on ``s1``. The guard puts a critically damped wall of natural frequency
    ``rate`` at ``margin`` times each variable's range inside its limits::

        -2 w qd_i - w^2 (q_i - lo_i)  <=  u2_i  <=  -2 w qd_i - w^2 (q_i - hi_i)

    (``lo, hi`` the limits moved inward by the margin): far from a limit both bounds are
    loose; near one the commanded acceleration is at least that of a spring-damper pulling
    the variable back to the margin. A bound ``u2`` breaks is enforced by saturation in the
    null space (Flacco, De Luca, Khatib 2012, acceleration level): the most violating
    variable is fixed at its bound and the task ``J2 u2 = v`` of (5.14) is solved again by the
    others, ``u_F = J_F^+ (v - J_S u_S) + (I - J_F^+ J_F) phi_N,F``, so the coordination error
    still obeys (5.17) while at most ``n - 2`` variables sit on their walls; only past that the
    remaining violations are clipped (the limits win over (5.17)). While a wall is active the
    null-space error dynamics (5.24) and the sub-task (5.25)-(5.37) give way in that variable.
    ``margin = 0`` switches it off: the law of (5.13)-(5.37), bit for bit.
    """

    q_min: np.ndarray
    q_max: np.ndarray
    margin: float = 0.0
    rate: float = 20.0

    def __post_init__(self) -> None:
        if not (0 <= self.margin < 0.5):
            raise ValueError(f"guard_margin must lie in [0, 0.5), got {self.margin}")
        check_positive("guard_rate", self.rate)

    @property
    def active(self) -> bool:
        return self.margin > 0

    def bounds(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` bounds on ``u2`` at ``(q, qd)`` (shape ``(n,)`` each)."""
        band = self.margin * (self.q_max - self.q_min)
        w = self.rate
        damp = -2.0 * w * qd
        return (damp - w**2 * (q - (self.q_min + band)),
                damp - w**2 * (q - (self.q_max - band)))


def guard_acceleration(J: np.ndarray, v: np.ndarray, phi_N: np.ndarray, u: np.ndarray,
                       low: np.ndarray, high: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``u`` (= ``J^+ v + phi_N``, (5.14)) within ``[low, high]`` by saturation in the null
    space (:class:`LimitGuard`); ``scale`` (``(n,)``, the variables' ranges) ranks the
    violations across units."""
    m, n = J.shape
    fixed = np.zeros(n, dtype=bool)
    u = u.copy()
    for _ in range(n - m):
        violation = (np.maximum(low - u, 0.0) + np.maximum(u - high, 0.0)) / scale
        violation[fixed] = 0.0
        if not violation.any():
            return u
        i = int(np.argmax(violation))
        fixed[i] = True
        u[i] = np.clip(u[i], low[i], high[i])
        free = ~fixed
        J_F = J[:, free]
        try:
            J_F_pinv = right_pseudo_inverse(J_F)[0]
        except ValueError:  # the free variables lost the task's rank: limits first
            break
        u[free] = (J_F_pinv @ (v - J[:, fixed] @ u[fixed])
                   + (np.eye(int(free.sum())) - J_F_pinv @ J_F) @ phi_N[free])
    return np.clip(u, low, high)


def subtask(q: np.ndarray, qd: np.ndarray, k_y: float | None = None, k_s: float | None = None,
            limits: LimitAvoidance | None = None) -> SubTask:
    """The sub-task terms of (5.25)-(5.29) for the planar slave at ``(q, qd)`` (shape ``(2n,)``);
    ``k_y, k_s`` default to the YAML's."""
    g = TeleopGains(k_y=k_y, k_s=k_s)
    return _slave_kinematics(np.asarray(q, float), np.asarray(qd, float), g.k_y, g.k_s, limits)[3]


def _slave_kinematics(q: np.ndarray, qd: np.ndarray, k_y: float, k_s: float,
                      limits: LimitAvoidance | None = None
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, SubTask]:
    """One batched kinematics call: tip ``x2``, ``J2``, ``J2dot`` and the sub-task terms
    (``g`` and its directional central difference ``gdot`` along ``qd``)."""
    n = q.shape[-1]
    last = n // 2 - 1
    eye = np.eye(n)
    speed = float(np.max(np.abs(qd)))
    h = _GD_STEP / speed if speed > 0 else 0.0
    qs = [q] if h == 0 else [q, q + h * qd, q - h * qd]
    Q = np.concatenate([q[None, :]] + [np.repeat(x[None, :], n, 0) for x in qs])
    QD = np.concatenate([qd[None, :]] + [eye] * len(qs))
    pos, jac, jac_dot = planar_points(Q, [last], [1.0], qd=QD)
    x2, J2, J2d = pos[0, 0], jac[0, 0], jac_dot[0, 0]
    # groups of n rows: J and dJ/dq_i at q (and at q +- h qd)
    Js = jac[1::n, 0]
    dJs = jac_dot[1:, 0].reshape(len(qs), n, 2, n)
    beta, y_a, J_s, g = _g_from_jacobians(Js, dJs, k_y, k_s)
    if limits is not None:
        g = g + limits.velocity(np.stack(qs))
    g_dot = (g[1] - g[2]) / (2 * h) if h > 0 else np.zeros(n)
    sub = SubTask(beta=float(beta[0]), y_a=float(y_a[0]), J_s=J_s[0], g=g[0], g_dot=g_dot)
    return x2, J2, J2d, sub


# ---------------------------------------------------------------------------- null space
def null_space_terms(J: np.ndarray, Jd: np.ndarray, qd: np.ndarray, g: np.ndarray,
                     g_dot: np.ndarray, k_n: float, sign: str = "corrected",
                     pinv: tuple[np.ndarray, np.ndarray] | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """``(phi_N, edot_N)`` of (5.19), (5.22), (5.23).

    ``sign="corrected"`` (default) is (5.23) as printed, which yields
    ``edd_N = -k_n edot_N - J^+ Jdot edot_N``; ``sign="printed"`` uses ``-k_n`` inside (5.23)
    so that the closed loop is the printed (5.24), ``edd_N = +k_n edot_N - J^+ Jdot edot_N``
    (unstable: kept only to demonstrate the sign slip). ``pinv``: ``right_pseudo_inverse(J)``
    if already computed.
    """
    if sign not in NULL_SPACE_SIGNS:
        raise ValueError(f"null_space_sign must be one of {NULL_SPACE_SIGNS}, got {sign!r}")
    J_pinv, A_inv = pinv if pinv is not None else right_pseudo_inverse(J)
    P = np.eye(J.shape[1]) - J_pinv @ J
    e_dot_N = P @ (g - qd)  # (5.19)
    J_phi = pseudo_inverse_dot(J, Jd, A_inv) @ J + J_pinv @ Jd @ J_pinv @ J  # (5.22)
    kn = k_n if sign == "corrected" else -k_n
    phi_N = P @ (g_dot + kn * e_dot_N) - J_phi @ (g - qd)  # (5.23)
    return phi_N, e_dot_N


def null_space_error_rate(J: np.ndarray, Jd: np.ndarray, e_dot_N: np.ndarray, k_n: float,
                          sign: str = "corrected") -> np.ndarray:
    """Right-hand side of the closed-loop null-space error dynamics,
    ``edd_N = -/+ k_n edot_N - J^+ Jdot edot_N`` (derived from (5.21) with (5.23))."""
    if sign not in NULL_SPACE_SIGNS:
        raise ValueError(f"null_space_sign must be one of {NULL_SPACE_SIGNS}, got {sign!r}")
    J_pinv, _ = right_pseudo_inverse(J)
    kn = -k_n if sign == "corrected" else k_n
    return kn * e_dot_N - J_pinv @ Jd @ e_dot_N


# ---------------------------------------------------------------------------- slave law
@dataclass(frozen=True)
class SlaveControl:
    """Result of one evaluation of the slave law (5.13)-(5.14)."""

    tau: np.ndarray  # (2n,) generalized forces (5.13)
    u: np.ndarray  # (2n,) auxiliary input (5.14) = commanded qdd with the exact model
    phi_N: np.ndarray  # (2n,) null-space vector (5.23)
    e2: np.ndarray  # (2,) coordination error x_master - x_slave (5.12)
    e2_dot: np.ndarray  # (2,)
    e_dot_N: np.ndarray  # (2n,) null-space velocity error (5.19)
    x_slave: np.ndarray  # (2,)
    subtask: SubTask


def slave_control(model: PlanarPCC, q: np.ndarray, qd: np.ndarray, x_master: np.ndarray,
                  xd_master: np.ndarray, xdd_master: np.ndarray,
                  gains: TeleopGains | None = None, F2: np.ndarray | None = None,
                  null_space_sign: str = "corrected", null_space: bool = True,
                  limits: LimitAvoidance | None = None,
                  hold_dt: float | None = None, guard: LimitGuard | None = None
                  ) -> SlaveControl:
    """Slave feedback-linearizing law (5.13)-(5.14) with the null-space term (5.23).

    ``q, qd (2n,)`` slave configuration and rates; ``x_master, xd_master, xdd_master (2,)``
    the master tip (``xdd_master`` is ``xdd_1 = xdd_d + k1 e1dot + k2 e1`` of (5.14)-(5.15)).
    ``F2 (2,)``: interaction force at the slave tip (default zero). ``null_space=False``
    drops ``phi_N`` (plain minimum-norm task-space control). ``limits``: optional
    joint-limit term added to ``g`` (:class:`LimitAvoidance`; ``None`` = thesis sub-task).
    ``guard``: optional joint-limit margin on ``u2`` (:class:`LimitGuard`; ``None`` or margin 0
    = the thesis law).
    ``hold_dt``: the force is held for this long (a sampled-data loop); ``M2`` and ``N2`` are
    then evaluated at the predicted mid-hold state ``(q + qd dt/2 + u2 dt^2/8, qd + u2 dt/2)``
    so that the held force's mean effect matches ``u2`` to second order in ``dt`` (None = at
    ``(q, qd)``, the textbook form).
    """
    gains = gains if gains is not None else TeleopGains()
    q, qd = np.asarray(q, float), np.asarray(qd, float)
    x2, J2, J2d, sub = _slave_kinematics(q, qd, gains.k_y, gains.k_s, limits)
    e2 = np.asarray(x_master, float) - x2  # (5.12)
    e2_dot = np.asarray(xd_master, float) - J2 @ qd
    pinv = right_pseudo_inverse(J2)
    J_pinv = pinv[0]
    v = np.asarray(xdd_master, float) + gains.k3 * e2_dot + gains.k4 * e2 - J2d @ qd
    if null_space:
        phi_N, e_dot_N = null_space_terms(J2, J2d, qd, sub.g, sub.g_dot, gains.k_n,
                                          null_space_sign, pinv=pinv)
    else:
        phi_N = np.zeros_like(q)
        e_dot_N = (np.eye(q.shape[0]) - J_pinv @ J2) @ (sub.g - qd)
    u2 = J_pinv @ v + phi_N  # (5.14)
    if guard is not None and guard.active:
        u2 = guard_acceleration(J2, v, phi_N, u2, *guard.bounds(q, qd),
                                guard.q_max - guard.q_min)
    if hold_dt:
        tau = model.inverse_dynamics(q + 0.5 * hold_dt * qd + hold_dt**2 / 8 * u2,
                                     qd + 0.5 * hold_dt * u2, u2)  # M2 u2 + N2, (5.13)
    else:
        tau = model.inverse_dynamics(q, qd, u2)  # M2 u2 + N2, (5.13)
    if F2 is not None:
        tau = tau - J2.T @ np.asarray(F2, float)
    return SlaveControl(tau=tau, u=u2, phi_N=phi_N, e2=e2, e2_dot=e2_dot, e_dot_N=e_dot_N,
                        x_slave=x2, subtask=sub)


# ---------------------------------------------------------------------------- the policy
class TeleopFeedbackLinearization(BaselinePolicy):
    """The slave of thesis Chapter 5 as a policy for ``OctArm/Teleop-v0`` (``teleop_feedback_linearization``).

    Reads the observation ``q, qd, x_master, xd_master, xdd_master`` and the env's
    ``nominal_model``; returns ``clip(tau2 / action_scale, -1, 1)`` with ``tau2`` of
    (5.13)-(5.14). The master runs inside the env with ``env.unwrapped.master_gains``;
    :attr:`master` is the same law (5.8)-(5.9) for use outside the env.

    Args (each ``None`` takes the value of :func:`policy_defaults`, i.e. the YAML):
        env: an ``OctArm/Teleop-v0`` env (only its policy attributes are read).
        k1, k2: master gains of (5.35) (reference only: they build :attr:`master`; default
            the env's ``master_gains`` if it has them, else the task YAML's).
        k3, k4: slave gains of (5.14) / (5.17).
        k_y, k_s: sub-task gains of (5.25), (5.29).
        k_n: null-space velocity gain of (5.23).
        null_space: include ``phi_N`` (5.23); False gives minimum-norm task-space control.
        null_space_sign: "corrected" (default; ``edd_N = -k_n edot_N - ...``) or "printed"
            (the divergent closed loop of the printed (5.24); demonstration only).
        limit_gain, limit_margin: the joint-limit term added to ``g`` (:class:`LimitAvoidance`;
            ``limit_gain=0`` is the thesis-faithful sub-task).
        guard_margin, guard_rate: the joint-limit margin on the commanded acceleration
            (:class:`LimitGuard`; ``guard_margin=0``, the default, is the law without it, bit
            for bit; ``teleop_feedback_linearization_margin`` sets it).
        zoh_midpoint: the env holds the force for a control period: evaluate ``M2``, ``N2``
            at the predicted mid-period state (see :func:`slave_control`). With it the
            measured ``e2`` follows (5.17) to ~1e-4 relative at 1 kHz; without it the
            elastic forces' change over the hold leaves a ~4 % error in the decay rate.
        F2: interaction force at the slave tip (``(2,)`` N, or a callable ``obs -> (2,)``);
            None = zero.
        actuator_aware, lead_bound: compensate the nominal pressure lag
            (:class:`~octarm_gym.baselines.base.BaselinePolicy`).

    After each :meth:`predict`, :attr:`last` holds the :class:`SlaveControl` of every row
    (``e2``, ``e_dot_N``, ``phi_N``, the sub-task terms: diagnostics for plots and tests).
    """

    name = BASELINE_NAME
    tasks = ("teleop",)
    required_obs = TELEOP_OBS_KEYS

    def __init__(self, env: TaskEnv, k1: float | None = None, k2: float | None = None,
                 k3: float | None = None, k4: float | None = None, k_y: float | None = None,
                 k_s: float | None = None, k_n: float | None = None,
                 null_space: bool | None = None, null_space_sign: str | None = None,
                 limit_gain: float | None = None, limit_margin: float | None = None,
                 guard_margin: float | None = None, guard_rate: float | None = None,
                 zoh_midpoint: bool | None = None,
                 F2: np.ndarray | Callable[[np.ndarray], np.ndarray] | None = None,
                 actuator_aware: bool | None = None, lead_bound: float | None = None) -> None:
        yaml = policy_defaults()
        super().__init__(
            env, actuator_aware=yaml["actuator_aware"] if actuator_aware is None else actuator_aware,
            lead_bound=yaml["lead_bound"] if lead_bound is None else lead_bound)
        (null_space, null_space_sign, limit_gain, limit_margin, guard_margin, guard_rate,
         zoh_midpoint) = (
            yaml[name] if value is None else value
            for name, value in (("null_space", null_space), ("null_space_sign", null_space_sign),
                                ("limit_gain", limit_gain), ("limit_margin", limit_margin),
                                ("guard_margin", guard_margin), ("guard_rate", guard_rate),
                                ("zoh_midpoint", zoh_midpoint)))
        self.n_dof = self.model_dof(" (the slave's planar PCC model)")
        self.check_obs_widths({"q": self.n_dof, "qd": self.n_dof, "x_master": 2, "xd_master": 2,
                               "xdd_master": 2}, "docs/INTERFACES.md teleop layout")
        mg = dict(getattr(getattr(env, "unwrapped", env), "master_gains", None) or {})
        k1 = mg.get("k1") if k1 is None else k1
        k2 = mg.get("k2") if k2 is None else k2
        self.gains = TeleopGains(k1=k1, k2=k2, k3=k3, k4=k4, k_y=k_y, k_s=k_s, k_n=k_n)
        if null_space_sign not in NULL_SPACE_SIGNS:
            raise ValueError(f"{self.name}: null_space_sign must be one of {NULL_SPACE_SIGNS}, "
                             f"got {null_space_sign!r}")
        self.null_space = bool(null_space)
        self.null_space_sign = null_space_sign
        p = self.nominal_model.params
        self.limits = LimitAvoidance(p.q_min, p.q_max, float(limit_gain), float(limit_margin))
        self.guard = LimitGuard(p.q_min, p.q_max, float(guard_margin), float(guard_rate))
        if F2 is not None and not callable(F2):
            F2 = np.asarray(F2, dtype=float)
            if F2.shape != (2,):
                raise ValueError(f"{self.name}: F2 must be a (2,) force or a callable, "
                                 f"got shape {F2.shape}")
        self.F2 = F2
        self.zoh_midpoint = bool(zoh_midpoint)
        self.master = MasterController(k1=self.gains.k1, k2=self.gains.k2)
        self.last: list[SlaveControl] = []

    def command(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        q, qd = self.obs_part(obs, "q"), self.obs_part(obs, "qd")
        xm, xdm, xddm = (self.obs_part(obs, k) for k in ("x_master", "xd_master", "xdd_master"))
        out = np.empty((obs.shape[0], self.n_dof))
        self.last = []
        use_limits = self.limits.gain > 0
        for b in range(obs.shape[0]):
            F2 = self.F2(obs[b]) if callable(self.F2) else self.F2
            sc = slave_control(self.nominal_model, q[b], qd[b], xm[b], xdm[b], xddm[b],
                               self.gains, F2=F2, null_space_sign=self.null_space_sign,
                               null_space=self.null_space,
                               limits=self.limits if use_limits else None,
                               hold_dt=self.control_dt if self.zoh_midpoint else None,
                               guard=self.guard)
            out[b] = sc.tau
            self.last.append(sc)
        return out
