"""Pneumatic actuation of the planar PCC arm: three extensor actuators per section.

Geometry (docs/MODEL.md section 3): actuator ``j`` of a section sits at angle ``psi_j`` around
the cross-section, at radius ``d`` from the backbone, ``psi = 0, 2pi/3, 4pi/3`` with
``psi = 0`` in the bending plane on the +X side; its length is ``l_j = s (1 - k d cos psi_j)``.
By virtual work, actuator forces ``f`` (pushing, ``f_j >= 0``) produce the generalized forces

    tau_section = A(q)^T f,    A = dl/d(s, k),  rows  [1 - k d cos psi_j,  -s d cos psi_j].

Extensor muscles only push, so the model's rest shape ``s0`` is taken to be the shape at a
bias pressure ``p_bias`` in every actuator; forces act relative to the bias force
``f_bias = area * p_bias``: ``tau = A(q)^T (f - f_bias)``, zero at the bias for every ``q``
(``sum_j cos psi_j = 0``, so ``A^T f_bias = [3 f_bias, 0]``). Commanding a section shorter
than ``s0`` lowers its pressures below the bias.

Force allocation: the generalized forces asked for are mapped to forces in ``[0, f_max]``
by bounded least squares, ``min || W (A^T f - tau - A^T f_bias) ||`` with ``W`` the inverse
force limits. In the plane the two actuators at ``+-120 deg`` act identically, so the
3-force problem reduces exactly to two unknowns ``(f_0, f_1 + f_2)`` (split evenly, the
minimum-norm choice) with box bounds, solved in closed form (unconstrained solution if it is
feasible, else the best of the four box edges): exact, batched, no iterations. When ``tau``
is feasible it is reproduced exactly.

Pressure dynamics: ``dp/dt = (p_cmd - p) / T`` per actuator (first-order lag of valve, hose
and bladder volume), integrated exactly; over one physics step the force uses the step's
mean pressure.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from octarm_gym.model.params import ValueEquality

COS_PSI = np.cos(np.array([0.0, 2.0 * np.pi / 3.0, 4.0 * np.pi / 3.0]))


@dataclass(frozen=True, eq=False)
class PneumaticParams(ValueEquality):
    """Per-section actuator constants: ``radius`` d [m], ``area`` [m^2]; pressure limit
    ``p_max`` and bias ``p_bias`` [Pa]; lag ``time_constant`` [s]. Compared by value."""

    radius: np.ndarray
    area: np.ndarray
    p_max: float
    p_bias: float
    time_constant: float

    def __post_init__(self) -> None:
        for name in ("radius", "area"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @classmethod
    def from_dict(cls, data: dict, n_sections: int) -> PneumaticParams:
        radius = np.broadcast_to(np.asarray(data["radius"], float), (n_sections,)).copy()
        area = np.broadcast_to(np.asarray(data["area"], float), (n_sections,)).copy()
        p = cls(radius, area, float(data["p_max"]), float(data["p_bias"]),
                float(data["time_constant"]))
        if np.any(radius <= 0) or np.any(area <= 0):
            raise ValueError(f"pneumatic radius and area must be > 0, got {radius}, {area}")
        if not 0 <= p.p_bias <= p.p_max or p.p_max <= 0:
            raise ValueError(f"pneumatic pressures need 0 <= p_bias <= p_max, p_max > 0, got "
                             f"p_bias={p.p_bias}, p_max={p.p_max}")
        if not p.time_constant > 0:
            raise ValueError(f"pneumatic time_constant must be > 0, got {p.time_constant}")
        return p

    @property
    def f_max(self) -> np.ndarray:
        """Largest actuator force per section [N], ``(n,)``."""
        return self.area * self.p_max

    @property
    def f_bias(self) -> np.ndarray:
        """Actuator force at the bias pressure [N], ``(n,)``."""
        return self.area * self.p_bias


class PneumaticActuation:
    """Batched force map and allocation for ``n`` sections (``q (..., 2n)``, forces ``(..., n, 3)``)."""

    def __init__(self, params: PneumaticParams, tau_max: np.ndarray) -> None:
        self.params = params
        self.n = params.radius.shape[0]
        self._w = 1.0 / np.asarray(tau_max, float).reshape(self.n, 2)  # residual weights

    def moment_arms(self, q: np.ndarray) -> np.ndarray:
        """``A = dl/d(s, k)`` per section, ``(..., n, 3, 2)``."""
        q = np.asarray(q, float)
        s, k = q[..., 0::2, None], q[..., 1::2, None]
        dc = self.params.radius[:, None] * COS_PSI
        return np.stack([1.0 - k * dc, -s * dc], axis=-1)

    def actuator_lengths(self, q: np.ndarray) -> np.ndarray:
        """``l_j = s (1 - k d cos psi_j)``, ``(..., n, 3)``."""
        q = np.asarray(q, float)
        s, k = q[..., 0::2, None], q[..., 1::2, None]
        return s * (1.0 - k * self.params.radius[:, None] * COS_PSI)

    def generalized_forces(self, q: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """``tau = A(q)^T (f - f_bias)``, ``(..., 2n)``."""
        df = np.asarray(forces, float) - self.params.f_bias[:, None]
        tau = np.einsum("...njc,...nj->...nc", self.moment_arms(q), df)
        return tau.reshape(tau.shape[:-2] + (2 * self.n,))

    def section_loads(self, forces: np.ndarray) -> np.ndarray:
        """Net axial force ``f = sum_j (f_j - f_bias)`` [N] and bending moment
        ``M = -d sum_j cos psi_j (f_j - f_bias)`` [N*m] per section, ``(..., n, 2)``: the
        loads whose generalized forces ``(f + k M, s M)`` equal ``A(q)^T (f - f_bias)``
        for every ``q`` (see :func:`octarm_gym.model.dynamics.section_load_forces`)."""
        df = np.asarray(forces, float) - self.params.f_bias[:, None]
        moment = -self.params.radius * np.einsum("...nj,j->...n", df, COS_PSI)
        return np.stack([df.sum(axis=-1), moment], axis=-1)

    def allocate(self, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forces ``f (..., n, 3)`` in ``[0, f_max]`` that best produce ``tau (..., 2n)``."""
        q, tau = np.broadcast_arrays(np.asarray(q, float), np.asarray(tau, float))
        p = self.params
        d, F = p.radius, p.f_max
        s, k = q[..., 0::2], q[..., 1::2]
        sd, kd = s * d, k * d
        # reduced problem in x = (a, c) = (f0, f1 + f2): M x = b
        m00, m01, m10, m11 = 1.0 - kd, 1.0 + 0.5 * kd, -sd, 0.5 * sd
        b0 = tau[..., 0::2] + 3.0 * p.f_bias
        b1 = tau[..., 1::2]
        det = m00 * m11 - m01 * m10  # = 1.5 s d > 0
        a_u = (m11 * b0 - m01 * b1) / det
        c_u = (m00 * b1 - m10 * b0) / det
        # weighted normal equations G x = h of min |W (M x - b)|^2
        w0, w1 = self._w[:, 0] ** 2, self._w[:, 1] ** 2
        g_aa = w0 * m00 ** 2 + w1 * m10 ** 2
        g_ac = w0 * m00 * m01 + w1 * m10 * m11
        g_cc = w0 * m01 ** 2 + w1 * m11 ** 2
        h_a = w0 * m00 * b0 + w1 * m10 * b1
        h_c = w0 * m01 * b0 + w1 * m11 * b1

        def objective(a, c):
            return g_aa * a * a + 2 * g_ac * a * c + g_cc * c * c - 2 * (h_a * a + h_c * c)

        C = 2.0 * F
        cands = []
        for a_fix in (0.0, 1.0):
            a = np.broadcast_to(a_fix * F, a_u.shape)
            cands.append((a, np.clip((h_c - g_ac * a) / g_cc, 0.0, C)))
        for c_fix in (0.0, 1.0):
            c = np.broadcast_to(c_fix * C, a_u.shape)
            cands.append((np.clip((h_a - g_ac * c) / g_aa, 0.0, F), c))
        best_a, best_c = cands[0]
        best = objective(best_a, best_c)
        for a, c in cands[1:]:
            val = objective(a, c)
            better = val < best
            best = np.where(better, val, best)
            best_a, best_c = np.where(better, a, best_a), np.where(better, c, best_c)
        feasible = (a_u >= 0) & (a_u <= F) & (c_u >= 0) & (c_u <= C)
        a = np.where(feasible, a_u, best_a)
        c = np.where(feasible, c_u, best_c)
        return np.stack([a, 0.5 * c, 0.5 * c], axis=-1)

    # ---------------------------------------------------------------- pressures
    def pressures(self, forces: np.ndarray) -> np.ndarray:
        """``p = f / area`` [Pa], ``(..., n, 3)``."""
        return np.asarray(forces, float) / self.params.area[:, None]

    def forces(self, pressures: np.ndarray) -> np.ndarray:
        """``f = area * p`` [N], ``(..., n, 3)``."""
        return np.asarray(pressures, float) * self.params.area[:, None]

    def lag_coefficients(self, dt: float, time_constant: np.ndarray | None = None
                         ) -> tuple[np.ndarray, np.ndarray]:
        """``(e, m)``: over a step ``dt`` under a constant command ``p_cmd``,
        ``p_end = p_cmd + (p - p_cmd) e`` and the step's mean ``p_cmd + (p - p_cmd) m``
        (``time_constant``: per-actuator lags broadcasting with ``p``; None: the params')."""
        T = np.asarray(self.params.time_constant if time_constant is None else time_constant,
                       float)
        e = np.exp(-dt / T)
        return e, (1.0 - e) * T / dt

    def substeps(self, step: Callable, q: np.ndarray, qd: np.ndarray, p: np.ndarray,
                 p_cmd: np.ndarray, dt: float, n_steps: int,
                 time_constant: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Advance ``n_steps`` physics steps of ``dt`` under a constant pressure command.

        ``step(q, qd, tau) -> (q, qd, status)`` advances the plant (rows ``(B, 2n)``) by one
        physics step; each step's force uses the step's mean lagged pressure. A row whose
        status turns non-zero keeps its last state and status. ``p, p_cmd (B, n, 3)``.
        ``time_constant``: per-actuator lags (e.g. ``(B, n, 1)``; None: the params').
        Returns ``(q, qd, p, mean tau over the steps, status)``.
        """
        e, m = self.lag_coefficients(dt, time_constant)
        status = np.zeros(q.shape[0], dtype=np.int64)
        applied = np.zeros_like(q)
        for _ in range(n_steps):
            tau = self.generalized_forces(q, self.forces(p_cmd + (p - p_cmd) * m))
            q1, qd1, st = step(q, qd, tau)
            dead = status != 0
            if dead.any():
                q1[dead], qd1[dead] = q[dead], qd[dead]
                st[dead] = status[dead]
            q, qd, status = q1, qd1, st
            p = p_cmd + (p - p_cmd) * e
            applied += tau
        return q, qd, p, applied / max(n_steps, 1), status


__all__ = ["COS_PSI", "PneumaticParams", "PneumaticActuation"]
