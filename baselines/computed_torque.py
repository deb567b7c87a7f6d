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

Plant-error feedback (``stiffness_feedback``, ``integral_gain``; default 0: the thesis PD above,
bit for bit; :mod:`octarm_gym.baselines.plant_error`): ``tau`` above plus the elastic forces at
each coordinate's desired value and a clamped force integral, for a rig whose stiffnesses and
regulator gains are not the model's (``computed_torque_pid``; the rig's ``policy_defaults``).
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
        stiffness_feedback, integral_gain, integral_limit: the plant-error feedback
            (:class:`~octarm_gym.baselines.base.TrackingPolicy`), off by default.
        actuator_aware, lead_bound: compensate the nominal pressure lag
            (:class:`~octarm_gym.baselines.base.BaselinePolicy`).
    """

    name = "computed_torque_pd"

    def __init__(self, env: TaskEnv, kp: Any, kv: Any, stiffness_feedback: Any = 0.0,
                 integral_gain: Any = 0.0, integral_limit: float = 0.3,
                 actuator_aware: bool = False, lead_bound: float = 2.0) -> None:
        super().__init__(env, actuator_aware=actuator_aware, lead_bound=lead_bound,
                         stiffness_feedback=stiffness_feedback, integral_gain=integral_gain,
                         integral_limit=integral_limit)
        self.kp = self.dof_gain("kp", kp)
        self.kv = self.dof_gain("kv", kv)

    def command(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        q, qd, q_d, qd_d, qdd_d = self.tracking_parts(obs)
        v = qdd_d + self.kv * (qd_d - qd) + self.kp * (q_d - q)
        # tau = M_hat v + C_hat qd + G_hat + B_hat + E_hat + D_hat qd, thesis (3.3)
        return self.nominal_model.inverse_dynamics(q, qd, v) + self.plant_error_forces(q, q_d)
