"""Actuator-aware commands: a bounded lead that compensates the known pressure lag.

A pneumatic arm (``actuation="pneumatic"`` in the simulator, the rig) delivers a generalized
force command ``u`` through the regulators' first-order pressure lag ``T``
(:mod:`octarm_gym.model.actuation`): held over a control period ``dt`` the delivered force
moves as ``f[k+1] = e f[k] + (1 - e) u[k]``, ``e = exp(-dt / T)``. A controller designed for
ideal forces (every force-commanding baseline) then sees its command ``T`` late.

:class:`LagCompensator` replaces the force ``tau`` a controller asks for by the command that
makes the *nominal* lag deliver a faster-lagged copy of it::

    g[k+1] = e_f g[k] + (1 - e_f) tau[k]          the target: tau through a lag T / lead_bound
    u[k]   = (g[k+1] - e f[k]) / (1 - e)          the inverse of the nominal lag T
    f[k+1] = e f[k] + (1 - e) clip(u[k])          the lag model (sees the limited command)

In continuous time this is the lead ``(T s + 1) / (T s / lead_bound + 1)``: unit gain at low
frequency, at most ``lead_bound`` at high frequency (a step of ``tau`` moves ``u`` by at most
``(1 - e_f) / (1 - e) <= lead_bound`` times the step), so measurement noise is amplified by a
bounded factor; the lag model sees the command after the action limits, so saturation winds
nothing up. ``T`` is the nominal actuator's (the env's task config, or the rig calibration),
never the plant's. With ``T = 0`` (ideal force actuation) no compensator is built and the
command passes unchanged, bit for bit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from octarm_gym.config import load_yaml

__all__ = ["LagCompensator", "make_compensator", "nominal_time_constant"]


def nominal_time_constant(env: Any) -> float:
    """The pressure lag ``T`` [s] of the actuator model the env tells a controller, 0 for
    ideal generalized forces.

    The simulator's ``actuation`` (``"torque"``: 0) and its task config's ``pneumatic:``
    block (which an identified model file updates); a hardware env (the rig or its emulator,
    always pneumatic) has no ``config``: its calibration's ``pneumatic`` block over the
    packaged task block. The plant's own (hidden) lag is never read.
    """
    u = getattr(env, "unwrapped", env)
    if getattr(u, "actuation", "pneumatic") == "torque":
        return 0.0
    config = getattr(u, "config", None)
    if isinstance(config, dict) and "pneumatic" in config:
        return float(config["pneumatic"]["time_constant"])
    block = dict(load_yaml("tasks/common.yaml")["pneumatic"])
    cal = getattr(u, "cal", None)
    if cal is not None and hasattr(cal, "pneumatic_block"):
        block = dict(cal.pneumatic_block(block))
    return float(block["time_constant"])


class LagCompensator:
    """The bounded lead of the module docstring on commands ``(B, n)``.

    Args:
        time_constant: the nominal lag ``T`` [s], > 0.
        control_dt: the control period [s], > 0.
        lead_bound: the high-frequency gain bound (``T / T_f``), >= 1.
        limit: the command limits ``(n,)`` (the action scale) the lag model clips to.
    """

    def __init__(self, time_constant: float, control_dt: float, lead_bound: float,
                 limit: np.ndarray) -> None:
        if not (time_constant > 0 and control_dt > 0):
            raise ValueError(f"LagCompensator needs time_constant > 0 and control_dt > 0, got "
                             f"{time_constant!r}, {control_dt!r}")
        if not lead_bound >= 1:
            raise ValueError(f"lead_bound must be >= 1, got {lead_bound!r}")
        self.time_constant = float(time_constant)
        self.lead_bound = float(lead_bound)
        self.e = math.exp(-control_dt / self.time_constant)
        self.e_f = math.exp(-control_dt * self.lead_bound / self.time_constant)
        self.limit = np.asarray(limit, dtype=float)
        self._g: np.ndarray | None = None  # target (T / lead_bound lag of tau)
        self._f: np.ndarray | None = None  # the nominal lag's delivered force

    def reset(self, rows: np.ndarray | None = None) -> None:
        """Forget the filter state (all rows, or the rows where ``rows`` is True)."""
        if rows is None or self._g is None:
            self._g = self._f = None
            return
        rows = np.asarray(rows, dtype=bool).reshape(-1)
        if rows.shape[0] != self._g.shape[0]:
            self._g = self._f = None
            return
        assert self._f is not None
        self._g[rows] = np.nan  # re-initialised at the next call
        self._f[rows] = np.nan

    def __call__(self, tau: np.ndarray) -> np.ndarray:
        """The compensated command ``u (B, n)`` for the asked-for forces ``tau (B, n)``."""
        tau = np.asarray(tau, dtype=float)
        if self._g is None or self._g.shape != tau.shape:
            self._g, self._f = tau.copy(), tau.copy()  # start at steady state
        assert self._f is not None
        fresh = np.isnan(self._g)
        if fresh.any():
            self._g[fresh] = tau[fresh]
            self._f[fresh] = tau[fresh]
        g = self.e_f * self._g + (1.0 - self.e_f) * tau
        u = (g - self.e * self._f) / (1.0 - self.e)
        bad = ~np.isfinite(u)
        if bad.any():  # a non-finite ask: pass it on (the base maps it to 0), keep the state
            u = np.where(bad, tau, u)
            g = np.where(bad, self._g, g)
        applied = np.clip(np.where(np.isfinite(u), u, 0.0), -self.limit, self.limit)
        self._f = self.e * self._f + (1.0 - self.e) * applied
        self._g = g
        return u


def make_compensator(env: Any, control_dt: float, lead_bound: float, limit: np.ndarray
                     ) -> LagCompensator | None:
    """The :class:`LagCompensator` of ``env``'s nominal lag, None when that lag is 0 (ideal
    forces); a ValueError for a ``lead_bound`` that is not a number >= 1."""
    if not (isinstance(lead_bound, (int, float)) and math.isfinite(lead_bound)
            and lead_bound >= 1):
        raise ValueError(f"lead_bound must be a number >= 1, got {lead_bound!r}")
    lag = nominal_time_constant(env)
    return LagCompensator(lag, control_dt, float(lead_bound), limit) if lag > 0 else None
