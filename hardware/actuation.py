"""The actuation chain of the rig: generalized forces -> 9 actuator forces -> pressures ->
regulator voltages, and back.

The force map and the allocation are :class:`octarm_gym.model.actuation.PneumaticActuation`,
the one implementation the simulator's ``actuation="pneumatic"`` mode uses (virtual work,
``tau = A(q)^T (f - f_bias)``, bounded least-squares allocation, thesis rig of 3.4: three
actuator groups per section). This module only adds the regulators' calibration
(``p = offset + gain * v`` per channel) and the channel order of the wire protocol
(``c = 3 * section + j``, i.e. ``(n, 3)`` flattened row-major).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from octarm_gym.hardware.calibration import Calibration
from octarm_gym.model.actuation import PneumaticActuation, PneumaticParams
from octarm_gym.model.params import PlanarParams


class ActuationChain:
    """Generalized forces <-> regulator voltages for a planar ``n``-section arm.

    Args:
        calibration: the rig's calibration (regulators; optional pneumatic overrides).
        params: the nominal arm parameters (``tau_max`` weights the allocation).
        task_pneumatic: the task's ``pneumatic`` block (``configs/tasks/common.yaml``).
    """

    def __init__(self, calibration: Calibration, params: PlanarParams,
                 task_pneumatic: Mapping[str, Any]) -> None:
        self.cal = calibration
        self.reg = calibration.regulators
        self.n = params.n_sections
        block = calibration.pneumatic_block(task_pneumatic)
        self.pneumatic = PneumaticActuation(PneumaticParams.from_dict(block, self.n),
                                            params.tau_max)
        self.p_max = self.pneumatic.params.p_max
        self.bias_voltages = self.reg.voltages(np.full(3 * self.n, self.pneumatic.params.p_bias))
        self.bias_voltages.setflags(write=False)
        if np.any(self.bias_voltages < self.reg.v_min) or np.any(self.bias_voltages > self.reg.v_max):
            raise ValueError(f"the bias pressure {self.pneumatic.params.p_bias:g} Pa needs "
                             f"voltages {self.bias_voltages.round(3).tolist()} outside the "
                             f"regulators' [v_min, v_max]")

    @property
    def radius(self) -> np.ndarray:
        return self.pneumatic.params.radius

    def pressures_for(self, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Pressures ``(..., 9)`` [Pa] that best produce ``tau (..., 2n)`` at ``q``."""
        act = self.pneumatic
        p = act.pressures(act.allocate(q, tau))
        return p.reshape(p.shape[:-2] + (3 * self.n,))

    def voltages_for(self, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Regulator voltages ``(..., 9)`` for ``tau`` at ``q`` (not yet limited)."""
        return self.reg.voltages(self.pressures_for(q, tau))

    def pressures(self, voltages: np.ndarray) -> np.ndarray:
        """The regulators' pressures ``(..., 9)`` for ``voltages``, within ``[0, p_max]``."""
        return np.clip(self.reg.pressures(voltages), 0.0, self.p_max)

    def generalized_forces(self, q: np.ndarray, voltages: np.ndarray) -> np.ndarray:
        """``tau (..., 2n)`` the voltages produce at ``q`` once the pressures settle."""
        p = self.pressures(voltages)
        act = self.pneumatic
        return act.generalized_forces(q, act.forces(p.reshape(p.shape[:-1] + (self.n, 3))))


__all__ = ["ActuationChain"]
