"""The plant side of a task core: the arm's model(s), plant mismatch, actuation, integration.

:class:`PlantSide` is one half of :class:`octarm_gym.envs.core.TaskCore` (the other is
:class:`octarm_gym.envs.task_side.TaskSide`). It owns what only the simulator has: the plant
model of each row (the nominal one, scaled by ``plant_scale``, or drawn per episode within
the ``mismatch`` ranges), the pneumatic actuation (regulator lag and extensor forces,
:class:`~octarm_gym.model.actuation.PneumaticActuation`) and the integration of one control
period (zero-order hold: one compiled call of
:class:`~octarm_gym.model.control_period.ControlPeriod`, the pneumatic lag and allocation
inside it; :meth:`PlanarPCC.step` from Python for the other plants). It writes the true
state ``q, qd`` that the task side then evaluates; on the rig the measured state takes its
place and no plant runs.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from octarm_gym.envs import config as C
from octarm_gym.envs.task_side import dof_names
from octarm_gym.model.actuation import PneumaticActuation, PneumaticParams
from octarm_gym.model.control_period import ControlPeriod, supports
from octarm_gym.model.dynamics import STATUS_DEGENERATE, STATUS_REASONS, PlanarPCC
from octarm_gym.model.params import PlanarParams


class PlantSide:
    """Model(s), mismatch, actuation and integration of the ``B`` rows (a mixin of TaskCore).

    Sets ``kinematic``, ``q_names``, ``nominal_model``, the limits ``q_min, q_max, qd_max``,
    ``action_scale``, ``pneumatic`` (or None), ``pressure``, the state ``q, qd`` and
    ``control_period`` (the compiled control period of closed-form PCC plants, or None: the
    plants' ``step`` from Python, :meth:`_plant_step` and :meth:`_pneumatic_reference`).
    """

    B: int
    model: str
    config: dict[str, Any]
    nominal_params: PlanarParams
    plant_scale: dict[str, np.ndarray]
    mismatch: dict[str, tuple[np.ndarray, np.ndarray]]
    actuator_factors: dict[str, np.ndarray]
    actuation: str
    physics_dt: float
    n_substeps: int
    control_period: ControlPeriod | None = None

    def _setup_dynamic_planar(self) -> None:
        """Plant(s), actuation and limits of the planar 3-section arm (dynamic tasks)."""
        p = self.nominal_params
        self.kinematic = False
        self.q_names = dof_names(p.n_dof)
        self.nominal_model = self._make_model(p)
        self.q_min, self.q_max = p.q_min.copy(), p.q_max.copy()
        self.qd_max = C.per_dof(self.config["qd_max"], self.q_names, "qd_max")
        self.action_scale = p.tau_max.copy()
        self._plant_base = p.scaled(**self.plant_scale) if self.plant_scale else p
        self._shared_plant = None if self.mismatch else self._make_model(self._plant_base)
        self._plants: list[PlanarPCC | None] = [self._shared_plant] * self.B
        if self.actuation == "pneumatic":
            self.pneumatic = PneumaticActuation(
                PneumaticParams.from_dict(self.config["pneumatic"], p.n_sections), p.tau_max)
            self.pressure = np.full((self.B, p.n_sections, 3), self.pneumatic.params.p_bias)
        else:
            self.pneumatic = None
        template = (self._shared_plant if self._shared_plant is not None
                    else self._make_model(self._plant_base))
        self.control_period = ControlPeriod(template, self.B, self._shared_plant is None,
                                            self.pneumatic) if supports(template) else None
        self.q = np.tile(p.q_rest, (self.B, 1))
        self.qd = np.zeros((self.B, p.n_dof))

    def plant_params(self, b: int = 0) -> PlanarParams:
        """Parameters of the plant simulated in row ``b`` this episode."""
        plant = self._plants[b]
        return plant.params if plant is not None else self._plant_base

    def _make_model(self, params: PlanarParams) -> Any:
        """A planar dynamic model of ``params`` (``model`` kwarg): :class:`PlanarPCC` (with
        the nominal model's quadrature), or the printed Appendix D model, solved with any
        non-singular mass matrix (``require_pd=False``: the print's M is indefinite along the
        thesis trajectories); it is undefined for ``|k_i| < 0.1`` 1/m, where its integrator
        stops the row (``_status_reason``)."""
        if self.model == "appendix_d":
            from octarm_gym.model.appendix_d import AppendixDModel
            return AppendixDModel(params, require_pd=False)
        nominal = getattr(self, "nominal_model", None)
        return PlanarPCC(params, nominal.n_nodes if nominal is not None else None)

    def _status_reason(self, code: int) -> str:
        """The termination reason of an integrator status code."""
        if self.model == "appendix_d" and code == STATUS_DEGENERATE:
            return ("diverged: left the Appendix D model's domain (it needs every |k_i| >= "
                    f"{self.nominal_model.min_curvature} 1/m and a non-singular M)")
        return "diverged: " + str(STATUS_REASONS.get(code, code))

    def _draw_factors(self, b: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Row ``b``'s mismatch factors of this episode (sorted fields, one per section):
        the actuator ones are kept in ``actuator_factors``, the plant ones returned."""
        factors = {k: rng.uniform(lo, hi) for k, (lo, hi) in self.mismatch.items()}
        for key in self.actuator_factors:
            self.actuator_factors[key][b] = factors.pop(key)
        return factors

    def _sample_plant(self, b: int, rng: np.random.Generator) -> None:
        if not self.mismatch:
            return
        factors = self._draw_factors(b, rng)
        self._plants[b] = self._make_model(self._plant_base.scaled(**factors))
        if self.control_period is not None:
            self.control_period.set_plant(b, self._plants[b])  # type: ignore[arg-type]

    def _plant_step(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, n_steps: int,
                    rows: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance the rows (all if ``rows is None``) of ``(q, qd)`` under ``tau``; the other
        rows (sub-envs waiting for their autoreset) are returned unchanged with status 0."""
        if self._shared_plant is not None:
            if rows is None or rows.size == self.B:
                return self._shared_plant.step(q, qd, tau, self.physics_dt, n_steps)
            # the kernel integrates each row on its own: a subset gives the same bits
            q, qd = q.copy(), qd.copy()
            status = np.zeros(self.B, dtype=np.int64)
            if rows.size:
                q[rows], qd[rows], status[rows] = self._shared_plant.step(
                    q[rows], qd[rows], tau[rows], self.physics_dt, n_steps)
            return q, qd, status
        q, qd = q.copy(), qd.copy()
        status = np.zeros(self.B, dtype=np.int64)
        for b in (range(self.B) if rows is None else rows):
            q[b], qd[b], status[b] = self._plants[b].step(q[b], qd[b], tau[b], self.physics_dt,
                                                          n_steps)
        return q, qd, status

    def _physics(self, cmd: np.ndarray, active: np.ndarray | None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Apply the physical command for one control period: ``(applied, status)``."""
        if self.control_period is not None:  # state and pressures advance in place
            if self.pneumatic is None:
                return self.control_period.run(self.q, self.qd, cmd, self.physics_dt,
                                               self.n_substeps, active)
            lag = self.actuator_factors.get("time_constant")
            return self.control_period.run(
                self.q, self.qd, cmd, self.physics_dt, self.n_substeps, active, self.pressure,
                self.actuator_factors.get("force_gain"),
                None if lag is None else self.pneumatic.params.time_constant * lag[:, :, None])
        if self.pneumatic is None:
            rows = None if active is None else np.flatnonzero(active)
            q, qd, status = self._plant_step(self.q, self.qd, cmd, self.n_substeps, rows)
            applied = cmd
        else:
            q, qd, applied, status = self._pneumatic_reference(cmd, active)
        if active is None:
            self.q, self.qd = q, qd
        else:
            self.q[active], self.qd[active] = q[active], qd[active]
        return applied, status

    def _pneumatic_reference(self, cmd: np.ndarray, active: np.ndarray | None
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The pneumatic control period from Python, one plant step per physics step
        (:meth:`PneumaticActuation.substeps`): the path of plants the compiled period does
        not run (the Appendix D model) and the reference it is tested against
        (``tests/test_pneumatic_compiled.py``). Updates the pressures; returns
        ``(q, qd, applied, status)``."""
        rows = None if active is None else np.flatnonzero(active)
        act = self.pneumatic
        p_cmd = act.pressures(act.allocate(self.q, cmd))
        gain = self.actuator_factors.get("force_gain")
        if gain is not None:  # the regulators deliver gain x the pressure asked for
            p_cmd = np.minimum(p_cmd * gain[:, :, None], act.params.p_max)
        lag = self.actuator_factors.get("time_constant")
        q, qd, p, applied, status = act.substeps(
            lambda q, qd, tau: self._plant_step(q, qd, tau, 1, rows), self.q, self.qd,
            self.pressure, p_cmd, self.physics_dt, self.n_substeps,
            None if lag is None else act.params.time_constant * lag[:, :, None])
        if active is None:
            self.pressure = p
        else:
            self.pressure[active] = p[active]
        return q, qd, applied, status


__all__ = ["PlantSide"]
