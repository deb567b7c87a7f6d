"""``OctArm/Teleop-v0``: a 2-link master drives the continuum slave, thesis Chapter 5.

The master (``octarm_gym.model.master_arm.MasterArm``, thesis (5.1)) follows the operator's
trajectory ``x_d(t)`` ((5.36) or a random smooth one) under its feedback-linearizing
controller (5.8)-(5.9) with gains ``k1, k2`` (5.35), from an offset start so that ``e1``
decays. With the exact model the controller makes the master's closed loop exactly
``e1dd + k1 e1d + k2 e1 = 0`` (5.11); ``master_model="analytic"`` (default) propagates that
linear closed loop exactly (matrix exponential per control step, no integration error),
``master_model="simulated"`` integrates the master's dynamics (5.1) under the torque
(5.8)-(5.9) with RK4 at 1 ms (identical up to ~1e-10 m, many times slower). Nothing flows
back from the slave to the master (``F1 = 0``).

The agent drives the slave, the planar 3-section PCC arm, with generalized forces; it sees the
slave's ``q, qd`` and the master tip's position, velocity and acceleration.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg import expm

from octarm_gym.envs import config as C
from octarm_gym.envs.base import OctArmEnv, OctArmVectorEnv
from octarm_gym.envs.core import Channel, TaskCore
from octarm_gym.envs.trajectories import OPERATOR_TRAJECTORIES, make_operator_trajectory
from octarm_gym.model.master_arm import MasterArm, master_feedback_linearizing_torque
from octarm_gym.model.planar_kinematics import planar_backbone, planar_points
from octarm_gym.model.redundancy import manipulability

MASTER_MODELS = ("analytic", "simulated")
ELBOWS = ("up", "down")
INITS = ("random", "thesis")


def _check_pair(name: str, value: Any) -> np.ndarray:
    out = np.asarray(value, dtype=float)
    if out.shape != (2,) or not np.all(np.isfinite(out)):
        raise ValueError(f"{name} must be a pair (dX, dZ) in m, got {value!r}")
    return out


class TeleopCore(TaskCore):
    """Batched logic of the teleoperation task."""

    task = "teleop"
    extra_kwargs = ("master_model", "master_offset", "init")
    trajectories = OPERATOR_TRAJECTORIES

    def _setup_task(self) -> None:
        self._setup_dynamic_planar()
        cfg = self.config
        self.master = MasterArm()
        gains = cfg["master_gains"]
        self.master_gains = {"k1": C.check_positive("master_gains.k1", gains["k1"]),
                             "k2": C.check_positive("master_gains.k2", gains["k2"])}
        self.master_model = C.check_choice("master_model", cfg["master_model"], MASTER_MODELS)
        self.master_elbow = C.check_choice("master_elbow", cfg["master_elbow"], ELBOWS)
        self.init = C.check_choice("init", cfg["init"], INITS)
        self.master_offset = _check_pair("master_offset", cfg["master_offset"])
        ri = cfg["random_init"]
        self.random_offset = _check_pair("random_init.master_offset", ri["master_offset"])
        self.random_s_jitter = float(ri["s_jitter"])
        self.random_k_jitter = float(ri["k_jitter"])
        self.k_y = C.check_positive("k_y", cfg["k_y"])
        rw = cfg["reward"]
        self.e2_scale = C.check_positive("reward.e2_scale", rw["e2_scale"])
        self.beta_min = C.check_positive("reward.beta_min", rw["beta_min"])
        self.beta_weight, self.action_weight = float(rw["beta_weight"]), float(rw["action_weight"])
        self._w_e2, self._w_act = 1.0 / self.e2_scale ** 2, self.action_weight / 6.0
        si = cfg["slave_init"]
        self.slave_k0, self.slave_k_jitter = float(si["k0"]), float(si["k_jitter"])
        self.slave_s_jitter = float(si["s_jitter"])
        self._traj_cfg = cfg["trajectories"]
        template = make_operator_trajectory(self.trajectory, np.random.default_rng(0),
                                            self._traj_cfg)
        self.operator = template.batched(self.B)
        k1, k2 = self.master_gains["k1"], self.master_gains["k2"]
        A = np.zeros((4, 4))
        A[0:2, 2:4] = np.eye(2)
        A[2:4, 0:2] = -k2 * np.eye(2)
        A[2:4, 2:4] = -k1 * np.eye(2)
        self._phi_T = expm(A * self.control_dt).T  # z(t + dt) = Phi z(t), z = [e1, e1d]
        reach = self.master.params.l1 + self.master.params.l2
        xd_max, xdd_max = float(cfg["xd_master_max"]), float(cfg["xdd_master_max"])
        self.channels = self._q_channels() + [
            Channel("x_master", np.full(2, -reach), np.full(2, reach), measured=True),
            Channel("xd_master", np.full(2, -xd_max), np.full(2, xd_max), measured=True),
            Channel("xdd_master", np.full(2, -xdd_max), np.full(2, xdd_max), measured=True),
            # derived from the measured q and x_master (_derive_from_measurement)
            Channel("x_slave", np.full(2, -reach), np.full(2, reach)),
            Channel("e2", np.full(2, -2 * reach), np.full(2, 2 * reach)),
        ]
        B = self.B
        self.e1_state = np.zeros((B, 4))
        self.q_master = np.zeros((B, 2))
        self.qd_master = np.zeros((B, 2))
        self.x_master = np.zeros((B, 2))
        self.xd_master = np.zeros((B, 2))
        self.xdd_master = np.zeros((B, 2))
        self._ref = None
        self._slave = None

    @property
    def forwarded_extra(self) -> tuple[str, ...]:
        return ("master_gains", "master", "master_model", "k_y", "operator")

    # ------------------------------------------------------------------ episode
    def _reset_row(self, b: int, rng: np.random.Generator, options: dict[str, Any]) -> None:
        traj = make_operator_trajectory(self.trajectory, rng, self._traj_cfg)
        self.operator.set_rows(np.array([b]), traj)
        n = self.nominal_params.n_sections
        if self.init == "thesis":
            s_jit, k0, k_jit = self.slave_s_jitter, self.slave_k0, self.slave_k_jitter
        else:
            s_jit, k0, k_jit = self.random_s_jitter, 0.0, self.random_k_jitter
        s = self.nominal_params.s0 * (1.0 + rng.uniform(-1.0, 1.0, size=n) * s_jit)
        k = k0 + rng.uniform(-1.0, 1.0, size=n) * k_jit
        self.q[b] = np.stack([s, k], axis=-1).reshape(-1)
        self.qd[b] = 0.0
        self._override_state(b, options)
        ref = traj(0.0)
        if self.init == "thesis" or self.kwargs["master_offset"] is not None:
            offset = self.master_offset
        else:
            offset = rng.uniform(-1.0, 1.0, size=2) * self.random_offset
        x0 = ref.q + offset  # the master starts at rest, offset from x_d(0)
        self.e1_state[b] = np.concatenate([ref.q - x0, ref.qd])
        self.q_master[b] = self.master.inverse_kinematics(x0, self.master_elbow)
        self.qd_master[b] = 0.0

    def _after_reset(self, rows: np.ndarray) -> None:
        self._master_outputs(rows)
        self._update_slave()

    def _master_outputs(self, rows: np.ndarray | None) -> None:
        """Master tip position/velocity/acceleration of ``rows`` from the master state."""
        ref = self.operator(self.t)
        if self.master_model == "analytic":
            e, ed = self.e1_state[:, 0:2], self.e1_state[:, 2:4]
            k1, k2 = self.master_gains["k1"], self.master_gains["k2"]
            x, xd, xdd = ref.q - e, ref.qd - ed, ref.qdd + k1 * ed + k2 * e
        else:
            x = self.master.forward_kinematics(self.q_master)
            J = self.master.jacobian(self.q_master)
            xd = np.einsum("bij,bj->bi", J, self.qd_master)
            qdd = self._master_accel(self.q_master, self.qd_master, self.t)
            xdd = (np.einsum("bij,bj->bi", J, qdd)
                   + np.einsum("bij,bj->bi", self.master.jacobian_dot(self.q_master,
                                                                      self.qd_master),
                               self.qd_master))
        sel = slice(None) if rows is None else rows
        self.x_master[sel], self.xd_master[sel], self.xdd_master[sel] = x[sel], xd[sel], xdd[sel]
        self._ref = ref

    def _master_accel(self, q: np.ndarray, qd: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Master joint acceleration under (5.8)-(5.9) at time ``t`` (thesis (5.1), F1 = 0)."""
        r = self.operator(t)
        tau = master_feedback_linearizing_torque(self.master, q, qd, r.q, r.qd, r.qdd,
                                                 self.master_gains["k1"],
                                                 self.master_gains["k2"])
        return self.master.forward_dynamics(q, qd, tau)

    def _after_physics(self, active: np.ndarray | None) -> None:
        if self.master_model == "analytic":
            # row-wise products and sums (not BLAS matmul): bit-identical for any batch size
            z = (self.e1_state[:, None, :] * self._phi_T.T[None]).sum(axis=-1)
        else:
            q, qd = self.q_master.copy(), self.qd_master.copy()
            h = self.physics_dt
            t = self.t - self.control_dt
            for _ in range(self.n_substeps):  # classical RK4 on (q1, qd1)
                a1 = self._master_accel(q, qd, t)
                q2, v2 = q + 0.5 * h * qd, qd + 0.5 * h * a1
                a2 = self._master_accel(q2, v2, t + 0.5 * h)
                q3, v3 = q + 0.5 * h * v2, qd + 0.5 * h * a2
                a3 = self._master_accel(q3, v3, t + 0.5 * h)
                q4, v4 = q + h * v3, qd + h * a3
                a4 = self._master_accel(q4, v4, t + h)
                q = q + h / 6.0 * (qd + 2 * v2 + 2 * v3 + v4)
                qd = qd + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
                t = t + h
        if active is None:
            if self.master_model == "analytic":
                self.e1_state = z
            else:
                self.q_master, self.qd_master = q, qd
            self._master_outputs(None)
        else:
            if self.master_model == "analytic":
                self.e1_state[active] = z[active]
            else:
                self.q_master[active], self.qd_master[active] = q[active], qd[active]
            self._master_outputs(np.flatnonzero(active))
        self._update_slave()

    def _after_saturation(self) -> None:
        self._update_slave()

    def _update_slave(self) -> None:
        n = self.nominal_params.n_sections
        pos, jac, _ = planar_points(self.q, [n - 1], [1.0])
        self._slave = (pos[:, 0, :], jac[:, 0, :, :])

    def _true_observation(self) -> np.ndarray:
        tip = self._slave[0]
        return np.concatenate([self.q, self.qd, self.x_master, self.xd_master,
                               self.xdd_master, tip, self.x_master - tip], axis=1)

    def _derive_from_measurement(self, obs: np.ndarray) -> None:
        """The slave tip and e2 as a controller would compute them from the sensors."""
        n = self.nominal_params.n_sections
        tip = planar_points(obs[:, self.obs_slices["q"]], [n - 1], [1.0])[0][:, 0, :]
        obs[:, self.obs_slices["x_slave"]] = tip
        obs[:, self.obs_slices["e2"]] = obs[:, self.obs_slices["x_master"]] - tip

    def _metrics(self) -> dict[str, np.ndarray]:
        tip, J = self._slave
        beta = manipulability(J)  # (5.37)
        return {"e1": self._ref.q - self.x_master,   # (5.7)
                "e2": self.x_master - tip,           # (5.12)
                "beta": beta, "y_a": np.exp(-self.k_y * beta)}  # (5.25)

    def _cost(self, a: np.ndarray, metrics: dict[str, np.ndarray]) -> np.ndarray:
        e2 = metrics["e2"]
        # a hinge on the manipulability: zero unless beta falls below beta_min (no term of
        # the cost is unavoidable; the thesis's y_a (5.25) stays in info)
        low = np.maximum(0.0, 1.0 - metrics["beta"] / self.beta_min)
        return ((e2 * e2).sum(axis=1) * self._w_e2 + low * low * self.beta_weight
                + (a * a).sum(axis=1) * self._w_act)

    def render_data(self, b: int) -> dict[str, Any]:
        if self.master_model == "analytic":
            qm = self.master.inverse_kinematics(
                np.clip(self.x_master[b], -1e9, 1e9), self.master_elbow)
        else:
            qm = self.q_master[b]
        master = np.stack([np.zeros(2), self.master.elbow(qm), self.master.forward_kinematics(qm)])
        return {"backbone": planar_backbone(self.q[b], 12), "master": master,
                "target": self._ref.q[b].copy(), "time": float(self.t[b]),
                "title": f"Teleop ({self.trajectory})"}


class TeleopEnv(OctArmEnv):
    """Teleoperation of the continuum slave by a 2-link master (thesis Chapter 5).

    Description:
        The master follows ``x_d(t)`` ((5.36): ``[0.01 sin t, 1 + 0.01 cos t]``, or a random
        smooth trajectory) under its feedback-linearizing controller (5.8)-(5.9), gains
        ``k1 = 3, k2 = 10`` (5.35), starting at rest ``master_offset`` away from ``x_d(0)``.
        The slave (planar 3-section PCC) starts at rest: ``init="thesis"`` near straight
        (curvatures 0.01, as the thesis) with the master ``master_offset`` from ``x_d(0)``;
        ``init="random"`` (default) with seeded lengths, curvatures and master offset
        (``random_init`` in ``configs/tasks/teleop.yaml``). The agent commands the slave's
        generalized forces so that its tip follows the master's: ``e2 = x_master - x_slave``
        (5.12).

    Action Space:
        ``Box(-1, 1, (6,), float32)``: ``tau = action * tau_max``.

    Observation Space (22, float64): ``q`` 0-5 and ``qd`` 6-11 of the slave (measured),
        ``x_master`` 12-13 (m), ``xd_master`` 14-15 (m/s), ``xdd_master`` 16-17 (m/s^2),
        master tip in the X-Z plane of the slave's base frame; ``x_slave`` 18-19 (m), the
        slave tip computed from the measured ``q``, and ``e2`` 20-21 (m) = ``x_master -
        x_slave`` (5.12) from the measured values.

    Rewards:
        ``1 / (1 + cost)`` per step (``termination_penalty`` subtracted on the step that
        terminates), ``cost = (|e2|/e2_scale)^2 + beta_weight max(0, 1 - beta/beta_min)^2
        + action_weight mean(a^2)``, ``beta = sqrt(det(J2 J2^T))`` (5.37).

    Episode End:
        terminated when the slave leaves its limits or diverges; truncated after
        ``episode_seconds``.

    Arguments: see ``envs/README.md`` (common kwargs, plus ``master_model``,
    ``master_offset``, ``init``).
    """

    core_cls = TeleopCore


class TeleopVectorEnv(OctArmVectorEnv):
    """Batched :class:`TeleopEnv`."""

    core_cls = TeleopCore


__all__ = ["TeleopCore", "TeleopEnv", "TeleopVectorEnv", "MASTER_MODELS"]
