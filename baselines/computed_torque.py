"""Computed-torque (inverse-dynamics) PD control, the thesis's comparison controller (3.3)-(3.4).

The "PD controller with an inner linearization loop" of thesis Section 3.3 (after [74]):
the nominal model (3.3) linearizes the plant and a PD law places the error dynamics::

    e   = q_d - q,  edot = qd_d - qd                                   thesis (3.5)-(3.6)
    v   = qdd_d + Kv edot + Kp e
    tau = M_hat(q) v + N_hat(q, qd) qd + G_hat + B_hat + E_hat + D_hat qd   thesis (3.3)

i.e. ``tau = nominal_model.inverse_dynamics(q, qd, v)``. With the exact model the error obeys
``edd + Kv edot + Kp e = 0`` per DOF. Gains of thesis Section 3.4:
``Kp = diag(10, 100, 10, 100, 500, 100)``, ``Kv = 50 I`` (``configs/baselines/computed_torque_pd.yaml``).
Note that these gains make every DOF overdamped, the lengths slowest: for ``Kp = 10``,
``Kv = 50`` the slow pole is at ``-0.20 /s`` (a 5 s time constant).

Integral action (``integral_gain`` Ki, default 0: the thesis PD above, bit for bit;
``computed_torque_pid``): a static force error ``d`` (a regulator-gain or model error) leaves the
PD a static error ``e = M_hat^-1 d / Kp``. The integral state is a generalized force::

    w_{k+1} = clip(w_k + dt M_hat(q) (Ki e),  -f scale, f scale),   tau = ID(q, qd, v) + w

so with the exact model ``e^(3) + Kv edd + Kp edot + Ki e = 0`` and ``w -> d`` at rest (zero
static error). Anti-windup: ``w`` is clamped to ``f = integral_limit`` of the action bound per
component, and a component does not integrate while its command is saturated in the direction
the update would push it. ``w`` restarts at :meth:`reset` and on ``episode_start`` rows.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from octarm_gym.baselines.base import TrackingPolicy
from octarm_gym.envs.interfaces import TaskEnv

__all__ = ["ComputedTorquePD"]


class ComputedTorquePD(TrackingPolicy):
    """Inverse-dynamics PD on the nominal model (``computed_torque_pd``).

    Args:
        env: an ``OctArm/ConfigTracking-v0`` or ``OctArm/SpatialTracking-v0`` env (only its
            policy attributes are read).
        kp: proportional gains ``diag(Kp)`` [1/s^2], a number or one per DOF (on the spatial
            arm also the planar order, each curvature gain for both ``kx`` and ``ky``).
        kv: derivative gains ``diag(Kv)`` [1/s], likewise.
        integral_gain: integral gains ``diag(Ki)`` [1/s^3], >= 0, likewise; 0 is the PD.
        integral_limit: the bound of the integral force, a fraction in (0, 1] of the action
            bound ``action_scale`` (anti-windup).
        actuator_aware, lead_bound: compensate the nominal pressure lag
            (:class:`~octarm_gym.baselines.base.BaselinePolicy`).
    """

    name = "computed_torque_pd"

    def __init__(self, env: TaskEnv, kp: Any, kv: Any, integral_gain: Any = 0.0,
                 integral_limit: float = 0.3, actuator_aware: bool = False,
                 lead_bound: float = 2.0) -> None:
        super().__init__(env, actuator_aware=actuator_aware, lead_bound=lead_bound)
        self.kp = self.dof_gain("kp", kp)
        self.kv = self.dof_gain("kv", kv)
        self.ki = self.dof_gain("integral_gain", integral_gain, positive=False)
        limit = float(integral_limit)
        if not 0.0 < limit <= 1.0:
            raise ValueError(f"{self.name}: integral_limit must be in (0, 1], got {limit}")
        self.integral_bound = limit * self.action_scale
        self.integral_force: np.ndarray | None = None   # w, (B, n_dof); None: all zero

    def predict(self, observation: Any, state: Any = None,
                episode_start: np.ndarray | None = None, deterministic: bool = True
                ) -> tuple[np.ndarray, Any]:
        """As :meth:`BaselinePolicy.predict`; ``episode_start`` rows also restart the integral."""
        if episode_start is not None and self.integral_force is not None:
            start = np.asarray(episode_start, dtype=bool).reshape(-1)
            if start.shape[0] == self.integral_force.shape[0]:
                self.integral_force[start] = 0.0
            else:
                self.integral_force = None
        return super().predict(observation, state, episode_start, deterministic)

    def _reset_state(self, seed: int | None) -> None:
        self.integral_force = None

    def command(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        q, qd, q_d, qd_d, qdd_d = self.tracking_parts(obs)
        e = q_d - q
        v = qdd_d + self.kv * (qd_d - qd) + self.kp * e
        # tau = M_hat v + C_hat qd + G_hat + B_hat + E_hat + D_hat qd, thesis (3.3)
        tau = self.nominal_model.inverse_dynamics(q, qd, v)
        if not np.any(self.ki):
            return tau
        return tau + self._integrate(q, e, tau)

    def _integrate(self, q: np.ndarray, e: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The clamped integral force ``w`` after this step's update (anti-windup)."""
        w = self.integral_force
        if w is None or w.shape != tau.shape:
            w = np.zeros_like(tau)
        dw = self.control_dt * np.einsum("...ij,...j->...i", self.nominal_model.mass_matrix(q),
                                         self.ki * e)
        # conditional integration: no growth of a component saturated in dw's direction
        ratio = (tau + w) / self.action_scale
        frozen = (np.abs(ratio) >= 1.0) & (np.sign(dw) == np.sign(ratio))
        w = np.clip(w + np.where(frozen, 0.0, dw), -self.integral_bound, self.integral_bound)
        self.integral_force = w
        return w
