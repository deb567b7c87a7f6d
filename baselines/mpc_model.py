"""The planar PCC model of docs/MODEL.md section 3 written once in CasADi, for the MPC baseline.

The same Lagrangian and the same Gauss-Legendre quadrature in the material coordinate ``u``
as the compiled reference kernel ``PlanarPCC(params, n_nodes=N)`` (tested equal to it to
1e-12, including ``k = 0``), but symbolic: only the positions and the energies are written
out, everything else is CasADi's algorithmic differentiation (exact derivatives for the
solver)::

    p_i(u) = P_{i-1} + R(Theta_{i-1}) u s_i F(u k_i s_i),  F(a) = ((1 - cos a)/a, sin a/a)
                                                                 thesis (2.5), (2.7), (2.12)
    T = 1/2 sum_i m_i int (|dp_i/dt|^2 + (r_i^2/4) (dTheta_i/dt)^2) du,   V = V_elastic + V_gravity
    M qd = dT/dqd,   M qdd + [d(M qd)/dq qd - dT/dq + dV/dq + D qd] = tau    thesis (3.3)

the bracket being ``h = C qd + G + B + E + D qd``. ``F`` has a series branch near ``a = 0``
(exact and finite at ``k = 0``). Common subexpressions are merged (``casadi.cse``) before
each derivative: the solver's Jacobians are about half as long.
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

from octarm_gym.model.dynamics import gauss_legendre_unit
from octarm_gym.model.params import PlanarParams

__all__ = ["shape_function", "planar_energies", "PlanarModelCasadi"]

# Below |a| < 0.05 a 4-term series (truncation < 1e-16); above it the closed form written
# without cancellation, 1 - cos a = 2 sin^2(a/2): its derivatives to the third order lose at
# most ~eps/|a|^3 < 2e-12 (the solver's exact Hessian differentiates F three times).
_SERIES_BRANCH = 0.05
_SERIES_TERMS = 4
# F(a) = (a * sum c1_j a^2j, sum c2_j a^2j): (1 - cos a)/a and sin a / a as power series
_C1 = [(-1.0) ** j / math.factorial(2 * j + 2) for j in range(_SERIES_TERMS)]
_C2 = [(-1.0) ** j / math.factorial(2 * j + 1) for j in range(_SERIES_TERMS)]


def _horner(coeffs: list[float], x: Any) -> Any:
    acc: Any = 0.0
    for c in reversed(coeffs):
        acc = acc * x + c
    return acc


def shape_function(a: Any) -> tuple[Any, Any]:
    """``F(a) = ((1 - cos a)/a, sin a/a)`` as CasADi expressions, exact at ``a = 0``: the
    closed form is evaluated at a safe argument inside the series branch, so neither the value
    nor any derivative is ever 0/0."""
    small = ca.fabs(a) < _SERIES_BRANCH
    x = a * a
    safe = ca.if_else(small, 1.0, a)
    half_sin, half_cos = ca.sin(0.5 * safe), ca.cos(0.5 * safe)
    closed = (2.0 * half_sin * half_sin / safe, 2.0 * half_sin * half_cos / safe)
    series = (a * _horner(_C1, x), _horner(_C2, x))
    return ca.if_else(small, series[0], closed[0]), ca.if_else(small, series[1], closed[1])


def planar_energies(params: PlanarParams, n_nodes: int, q: Any, qd: Any) -> tuple[Any, Any]:
    """Kinetic and potential energy ``(T, V)`` of the arm (docs/MODEL.md 3) as CasADi SX
    expressions of the ``(2n,)`` columns ``q, qd``, with the quadrature of the kernel::

        T = 1/2 sum_i m_i int (|J qd|^2 + (r_i^2/4) (j_th qd)^2) du
        V = sum_i [1/2 ke_i (s_i - s0_i)^2 + 1/2 (kb_i/s0_i) (s_i k_i)^2] - sum_i m_i int g . p du
    """
    p = params
    nodes, weights = gauss_legendre_unit(n_nodes)
    g = ca.DM(np.asarray(p.gravity, dtype=float))
    T: Any = 0.0
    V: Any = 0.0
    base = ca.DM.zeros(2, 1)
    theta: Any = 0.0  # Theta_{i-1}, the tangent angle at the section's base
    for i in range(p.n_sections):
        s, k = q[2 * i], q[2 * i + 1]
        rotation = ca.vertcat(ca.horzcat(ca.cos(theta), ca.sin(theta)),
                              ca.horzcat(-ca.sin(theta), ca.cos(theta)))
        rot = float(p.radius[i]) ** 2 / 4.0
        for u, w in zip(nodes, weights):
            f1, f2 = shape_function(float(u) * k * s)
            pos = base + rotation @ (float(u) * s * ca.vertcat(f1, f2))
            vel = ca.jtimes(pos, q, qd)
            wm = float(w) * float(p.mass[i])
            T += 0.5 * wm * ca.dot(vel, vel)
            V -= wm * ca.dot(g, pos)
            if rot > 0.0:
                T += 0.5 * wm * rot * ca.jtimes(theta + float(u) * k * s, q, qd) ** 2
        f1, f2 = shape_function(k * s)
        base = base + rotation @ (s * ca.vertcat(f1, f2))
        theta = theta + k * s
        cb = float(p.kb[i]) / float(p.s0[i])
        V += 0.5 * float(p.ke[i]) * (s - float(p.s0[i])) ** 2 + 0.5 * cb * (s * k) ** 2
    return T, V


class PlanarModelCasadi:
    """The CasADi functions of one arm, all derived from :func:`planar_energies`:

    - ``momentum(q, qd) = dT/dqd = M(q) qd``;
    - ``force(q, qd) = dT/dq - dV/dq - D qd``: with it the Euler-Lagrange equations read
      ``d/dt momentum = force + tau``;
    - ``terms(q, qd) -> (M, h)`` of thesis (3.3), ``M = d momentum / d qd`` and
      ``h = (d momentum / dq) qd - force`` (``= C qd + G + B + E + D qd``);
    - ``inverse_dynamics(q, qd, qdd) = M qdd + h`` and
      ``forward_dynamics(q, qd, tau) = M^-1 (tau - h)``.

    Args:
        params: the arm (a baseline passes its env's ``nominal_model.params``).
        n_nodes: Gauss-Legendre nodes per section, as ``PlanarPCC(n_nodes=...)``.
    """

    def __init__(self, params: PlanarParams, n_nodes: int = 4) -> None:
        self.params = params
        self.n_nodes = int(n_nodes)
        self.n_dof = n = params.n_dof
        q, qd, qdd, tau = (ca.SX.sym(name, n) for name in ("q", "qd", "qdd", "tau"))
        # common subexpressions merged before each derivative: about a third fewer operations
        T, V = (ca.cse(e) for e in planar_energies(params, self.n_nodes, q, qd))
        momentum = ca.cse(ca.gradient(T, qd))
        force = ca.cse(ca.gradient(T, q) - ca.gradient(V, q)
                       - ca.DM(np.asarray(params.damping)) * qd)
        M = ca.jacobian(momentum, qd)
        h = ca.jtimes(momentum, q, qd) - force
        self.momentum = ca.Function("momentum", [q, qd], [momentum], ["q", "qd"], ["p"])
        self.force = ca.Function("force", [q, qd], [force], ["q", "qd"], ["f"])
        self.terms = ca.Function("terms", [q, qd], [M, h], ["q", "qd"], ["M", "h"])
        self.inverse_dynamics = ca.Function("inverse_dynamics", [q, qd, qdd], [M @ qdd + h],
                                            ["q", "qd", "qdd"], ["tau"])
        self.forward_dynamics = ca.Function("forward_dynamics", [q, qd, tau],
                                            [ca.solve(M, tau - h)], ["q", "qd", "tau"], ["qdd"])
