"""Compiled kernels of the planar PCC model (docs/MODEL.md section 3), shared by kinematics and dynamics.

One routine, :func:`point_terms`, gives the world position, the Jacobian and its time
derivative of any material point ``u in [0, 1]`` of section ``i`` of a planar
constant-curvature arm. Kinematics evaluates it at section tips and along the backbone;
dynamics evaluates it at Gauss-Legendre nodes and integrates ``J^T J`` and ``J^T Jdot``.

Geometry, thesis (2.5), (2.7), (2.12): the point sits at local arc length ``l = u*s_i`` and
local angle ``a = u*k_i*s_i``; its offset from the section base is ``l * F(a)`` with
``F(a) = ((1 - cos a)/a, sin a/a)``, rotated by ``R(Theta_{i-1})``, ``Theta_j = sum k s``.
``F``, ``F'``, ``F''`` use a series branch for ``|a| < 0.5``, so everything is exact and
finite at ``k = 0``. Derivatives use the rigid-body trick: changing section j's variables
moves its tip ``P_j`` and rotates everything downstream about ``P_j`` by
``dTheta_j = k_j ds_j + s_j dk_j``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from octarm_gym.model.integrator import STATUS_DEGENERATE, STATUS_NONFINITE, STATUS_OK, in_chunks, row_loop  # noqa: F401 - the status codes, re-exported

_SERIES_BRANCH = 0.5
_NT = 9  # series terms: truncation error < 1e-18 at |a| < 0.5


def _series_coefficients() -> np.ndarray:
    """Coefficients (in powers of a) of F, F', F'' as polynomials in x = a^2 (see module doc)."""
    c = np.zeros((6, _NT))
    f = math.factorial
    for j in range(_NT):
        sign = (-1.0) ** j
        c[0, j] = sign / f(2 * j + 2)                      # f1 / a
        c[1, j] = sign / f(2 * j + 1)                      # f2
        c[2, j] = sign * (2 * j + 1) / f(2 * j + 2)        # f1'
        jj = j + 1
        sign1 = (-1.0) ** jj
        c[3, j] = sign1 * (2 * jj) / f(2 * jj + 1)                    # f2' / a
        c[4, j] = sign1 * (2 * jj + 1) * (2 * jj) / f(2 * jj + 2)     # f1'' / a
        c[5, j] = sign1 * (2 * jj) * (2 * jj - 1) / f(2 * jj + 1)     # f2''
    return c


_C = _series_coefficients()


@njit(cache=True, inline="always")
def _horner(row: int, x: float) -> float:
    acc = 0.0
    for j in range(_NT - 1, -1, -1):
        acc = acc * x + _C[row, j]
    return acc


@njit(cache=True, inline="always")
def shape_functions(a: float) -> tuple[float, float, float, float, float, float]:
    """``f1, f2, f1', f2', f1'', f2''`` of ``F(a) = ((1-cos a)/a, sin a/a)``, exact at 0."""
    if abs(a) < _SERIES_BRANCH:
        x = a * a
        return (a * _horner(0, x), _horner(1, x), _horner(2, x),
                a * _horner(3, x), a * _horner(4, x), _horner(5, x))
    ca = math.cos(a)
    sa = math.sin(a)
    a2 = a * a
    a3 = a2 * a
    return ((1.0 - ca) / a, sa / a, (a * sa - 1.0 + ca) / a2, (a * ca - sa) / a2,
            (a2 * ca - 2.0 * a * sa + 2.0 - 2.0 * ca) / a3,
            (-a2 * sa - 2.0 * a * ca + 2.0 * sa) / a3)


@njit(cache=True)
def shape_functions_batch(a: np.ndarray, out: np.ndarray) -> None:
    """:func:`shape_functions` of every ``a[p]`` (1-D) into ``out[:, p]`` (``(6, P)``): the one
    implementation that the numpy kinematics (``spatial_kinematics.arc_functions``) also use."""
    for p in range(a.shape[0]):
        f1, f2, g1, g2, h1, h2 = shape_functions(a[p])
        out[0, p] = f1
        out[1, p] = f2
        out[2, p] = g1
        out[3, p] = g2
        out[4, p] = h1
        out[5, p] = h2


@njit(cache=True)
def section_frames(q: np.ndarray, qd: np.ndarray, tips: np.ndarray, tip_vel: np.ndarray,
                   theta: np.ndarray, theta_dot: np.ndarray,
                   tip_jac: np.ndarray, tip_jac_dot: np.ndarray) -> None:
    """Fill the tips ``P_i`` (n, 2), their velocities, ``Theta_i``, ``dTheta_i/dt`` (n,),
    and the tip Jacobians ``(n, 2, 2n)`` and their time derivatives, thesis (2.12)."""
    n = q.shape[0] // 2
    for i in range(n):
        point_terms(q, qd, i, 1.0, tips, tip_vel, theta, theta_dot, tip_jac, tip_jac_dot,
                    tip_jac[i], tip_jac_dot[i], tips[i], tip_vel[i])
        s = q[2 * i]
        k = q[2 * i + 1]
        prev = theta[i - 1] if i > 0 else 0.0
        prev_d = theta_dot[i - 1] if i > 0 else 0.0
        theta[i] = prev + k * s
        theta_dot[i] = prev_d + qd[2 * i + 1] * s + k * qd[2 * i]


@njit(cache=True, inline="always")
def point_terms(q: np.ndarray, qd: np.ndarray, i: int, u: float,
                tips: np.ndarray, tip_vel: np.ndarray, theta: np.ndarray, theta_dot: np.ndarray,
                tip_jac: np.ndarray, tip_jac_dot: np.ndarray,
                jac: np.ndarray, jac_dot: np.ndarray, pos: np.ndarray, vel: np.ndarray) -> None:
    """Position ``pos`` (2,), velocity ``vel``, Jacobian ``jac`` (2, 2n) and ``jac_dot`` of the
    point at material coordinate ``u`` of section ``i``. Needs the frames of sections ``< i``
    (``section_frames``): the own columns of each upstream tip Jacobian, ``T_j`` and
    ``W_j = R(Theta_{j-1}) s_j^2 F'(k_j s_j)``, are reused for every downstream point."""
    ndof = q.shape[0]
    for r in range(2):
        for c in range(2 * (i + 1), ndof):
            jac[r, c] = 0.0
            jac_dot[r, c] = 0.0
    s = q[2 * i]
    k = q[2 * i + 1]
    sd = qd[2 * i]
    kd = qd[2 * i + 1]
    if i > 0:
        th0d = theta_dot[i - 1]
        p0x = tips[i - 1, 0]
        p0z = tips[i - 1, 1]
        # T_{i-1} = (sin Theta_{i-1}, cos Theta_{i-1}) is the upstream tip's own s column
        s0 = tip_jac[i - 1, 0, 2 * i - 2]
        c0 = tip_jac[i - 1, 1, 2 * i - 2]
    else:
        th0d = 0.0
        p0x = 0.0
        p0z = 0.0
        s0 = 0.0
        c0 = 1.0
    a = u * k * s
    ad = u * (kd * s + k * sd)
    l = u * s
    ld = u * sd
    f1, f2, g1, g2, h1, h2 = shape_functions(a)
    sa = a * f2        # sin a
    ca = 1.0 - a * f1  # cos a
    # offset R(th0) l F(a); R(t)(x, z) = (c x + s z, -s x + c z)
    ox = l * f1
    oz = l * f2
    pos[0] = p0x + c0 * ox + s0 * oz
    pos[1] = p0z - s0 * ox + c0 * oz
    # own columns: d/ds = u T(th0 + a), d/dk = R(th0) l^2 F'(a)
    tx = s0 * ca + c0 * sa   # sin(th0 + a)
    tz = c0 * ca - s0 * sa   # cos(th0 + a)
    jac[0, 2 * i] = u * tx
    jac[1, 2 * i] = u * tz
    wx = l * l * g1
    wz = l * l * g2
    rwx = c0 * wx + s0 * wz
    rwz = -s0 * wx + c0 * wz
    jac[0, 2 * i + 1] = rwx
    jac[1, 2 * i + 1] = rwz
    # upstream columns: ds_j -> T_j + k_j E(x - P_j), dk_j -> W_j + s_j E(x - P_j),
    # with E(v) = (v_z, -v_x) the derivative of the planar rotation
    for j in range(i):
        sj = q[2 * j]
        kj = q[2 * j + 1]
        dx = pos[0] - tips[j, 0]
        dz = pos[1] - tips[j, 1]
        jac[0, 2 * j] = tip_jac[j, 0, 2 * j] + kj * dz
        jac[1, 2 * j] = tip_jac[j, 1, 2 * j] - kj * dx
        jac[0, 2 * j + 1] = tip_jac[j, 0, 2 * j + 1] + sj * dz
        jac[1, 2 * j + 1] = tip_jac[j, 1, 2 * j + 1] - sj * dx
    # velocity of the point
    vx_ = 0.0
    vz_ = 0.0
    for c in range(2 * (i + 1)):
        vx_ += jac[0, c] * qd[c]
        vz_ += jac[1, c] * qd[c]
    vel[0] = vx_
    vel[1] = vz_
    # time derivatives of the own columns
    tha = th0d + ad
    jac_dot[0, 2 * i] = u * tz * tha
    jac_dot[1, 2 * i] = -u * tx * tha
    # d/dt [R(th0) l^2 F'(a)] = th0d E R(..) + R(th0)(2 l ld F'(a) + l^2 F''(a) ad)
    wdx = 2.0 * l * ld * g1 + l * l * h1 * ad
    wdz = 2.0 * l * ld * g2 + l * l * h2 * ad
    jac_dot[0, 2 * i + 1] = th0d * rwz + c0 * wdx + s0 * wdz
    jac_dot[1, 2 * i + 1] = -th0d * rwx - s0 * wdx + c0 * wdz
    # upstream: d/dt [T_j + k_j E(x - P_j)] = Tdot_j + kd_j E(x - P_j) + k_j E(v - V_j), same for W_j
    for j in range(i):
        sj = q[2 * j]
        kj = q[2 * j + 1]
        sjd = qd[2 * j]
        kjd = qd[2 * j + 1]
        dx = pos[0] - tips[j, 0]
        dz = pos[1] - tips[j, 1]
        dvx = vel[0] - tip_vel[j, 0]
        dvz = vel[1] - tip_vel[j, 1]
        jac_dot[0, 2 * j] = tip_jac_dot[j, 0, 2 * j] + kjd * dz + kj * dvz
        jac_dot[1, 2 * j] = tip_jac_dot[j, 1, 2 * j] - kjd * dx - kj * dvx
        jac_dot[0, 2 * j + 1] = tip_jac_dot[j, 0, 2 * j + 1] + sjd * dz + sj * dvz
        jac_dot[1, 2 * j + 1] = tip_jac_dot[j, 1, 2 * j + 1] - sjd * dx - sj * dvx


@njit(cache=True)
def points_batch(Q: np.ndarray, QD: np.ndarray, sections: np.ndarray, us: np.ndarray,
                 pos: np.ndarray, jac: np.ndarray, jac_dot: np.ndarray) -> None:
    """Batched positions ``(B, P, 2)``, Jacobians ``(B, P, 2, 2n)`` and their derivatives of the
    points ``(sections[p], us[p])``."""
    B, ndof = Q.shape
    n = ndof // 2
    tips = np.empty((n, 2))
    tip_vel = np.empty((n, 2))
    theta = np.empty(n)
    theta_dot = np.empty(n)
    tjac = np.empty((n, 2, ndof))
    tjacd = np.empty((n, 2, ndof))
    vel = np.empty(2)
    for b in range(B):
        section_frames(Q[b], QD[b], tips, tip_vel, theta, theta_dot, tjac, tjacd)
        for p in range(sections.shape[0]):
            point_terms(Q[b], QD[b], sections[p], us[p], tips, tip_vel, theta, theta_dot,
                        tjac, tjacd, jac[b, p], jac_dot[b, p], pos[b, p], vel)


@njit(cache=True)
def lagrangian_terms(q: np.ndarray, qd: np.ndarray, mass: np.ndarray, inertia: np.ndarray,
                     gravity: np.ndarray, nodes: np.ndarray, weights: np.ndarray,
                     M: np.ndarray, C: np.ndarray, G: np.ndarray,
                     tips: np.ndarray, tip_vel: np.ndarray, theta: np.ndarray,
                     theta_dot: np.ndarray, tjac: np.ndarray, tjacd: np.ndarray,
                     jac: np.ndarray, jac_dot: np.ndarray, pos: np.ndarray,
                     vel: np.ndarray) -> float:
    """Fill ``M``, ``C`` (thesis (3.3), Remark 3: ``Mdot - 2C`` skew) and ``G`` by
    Gauss-Legendre quadrature over ``u``; return the gravitational potential.

    ``M = sum_i m_i int (J^T J + (r_i^2/4) j_th^T j_th) du``, ``C`` likewise with ``Jdot``,
    ``G = -sum_i m_i int J^T g du``; ``inertia[i] = r_i^2/4`` (rotary inertia, docs/MODEL.md 3).
    """
    ndof = q.shape[0]
    n = ndof // 2
    for r in range(ndof):
        G[r] = 0.0
        for c in range(ndof):
            M[r, c] = 0.0
            C[r, c] = 0.0
    section_frames(q, qd, tips, tip_vel, theta, theta_dot, tjac, tjacd)
    gx = gravity[0]
    gz = gravity[1]
    v_grav = 0.0
    for i in range(n):
        m = mass[i]
        ncol = 2 * (i + 1)
        rot = inertia[i]
        for p in range(nodes.shape[0]):
            u = nodes[p]
            w = weights[p] * m
            point_terms(q, qd, i, u, tips, tip_vel, theta, theta_dot, tjac, tjacd, jac, jac_dot,
                        pos, vel)
            v_grav -= w * (gx * pos[0] + gz * pos[1])
            for r in range(ncol):
                j0 = jac[0, r]
                j1 = jac[1, r]
                G[r] -= w * (j0 * gx + j1 * gz)
                for c in range(ncol):
                    M[r, c] += w * (j0 * jac[0, c] + j1 * jac[1, c])
                    C[r, c] += w * (j0 * jac_dot[0, c] + j1 * jac_dot[1, c])
            if rot > 0.0:
                # tangent angle Theta_i(u) = Theta_{i-1} + u k_i s_i: gradient j_th, rate j_th_dot
                wr = w * rot
                for r in range(ncol):
                    jr, jrd = _angle_grad(q, qd, i, u, r)
                    for c in range(ncol):
                        jc, jcd = _angle_grad(q, qd, i, u, c)
                        M[r, c] += wr * jr * jc
                        C[r, c] += wr * jr * jcd
    return v_grav


@njit(cache=True, inline="always")
def _angle_grad(q: np.ndarray, qd: np.ndarray, i: int, u: float, col: int) -> tuple[float, float]:
    """d Theta_i(u) / d q_col and its time derivative."""
    j = col // 2
    f = u if j == i else 1.0
    if col % 2 == 0:  # s_j column: k_j
        return f * q[2 * j + 1], f * qd[2 * j + 1]
    return f * q[2 * j], f * qd[2 * j]


@njit(cache=True)
def mass_and_bias(q: np.ndarray, qd: np.ndarray, mass: np.ndarray, inertia: np.ndarray,
                  gravity: np.ndarray, nodes: np.ndarray, weights: np.ndarray,
                  M: np.ndarray, h: np.ndarray,
                  tips: np.ndarray, tip_vel: np.ndarray, theta: np.ndarray,
                  theta_dot: np.ndarray, tjac: np.ndarray, tjacd: np.ndarray,
                  jac: np.ndarray, jac_dot: np.ndarray, pos: np.ndarray, vel: np.ndarray) -> None:
    """``M`` and ``h = C qd + G`` for the forward dynamics: the same integrals as
    :func:`lagrangian_terms`, with ``C qd = sum m int J^T (Jdot qd) du`` formed per node
    (O(n) instead of O(n^2)) and only the upper triangle of ``M`` accumulated."""
    ndof = q.shape[0]
    n = ndof // 2
    for r in range(ndof):
        h[r] = 0.0
        for c in range(r, ndof):
            M[r, c] = 0.0
    section_frames(q, qd, tips, tip_vel, theta, theta_dot, tjac, tjacd)
    gx = gravity[0]
    gz = gravity[1]
    for i in range(n):
        m = mass[i]
        ncol = 2 * (i + 1)
        rot = inertia[i]
        for p in range(nodes.shape[0]):
            u = nodes[p]
            w = weights[p] * m
            point_terms(q, qd, i, u, tips, tip_vel, theta, theta_dot, tjac, tjacd, jac, jac_dot,
                        pos, vel)
            bx = -gx
            bz = -gz
            for c in range(ncol):
                bx += jac_dot[0, c] * qd[c]
                bz += jac_dot[1, c] * qd[c]
            for r in range(ncol):
                j0 = w * jac[0, r]
                j1 = w * jac[1, r]
                h[r] += j0 * bx + j1 * bz
                for c in range(r, ncol):
                    M[r, c] += j0 * jac[0, c] + j1 * jac[1, c]
            if rot > 0.0:
                wr = w * rot
                om = 0.0
                for c in range(ncol):
                    _, jcd = _angle_grad(q, qd, i, u, c)
                    om += jcd * qd[c]
                for r in range(ncol):
                    jr, _ = _angle_grad(q, qd, i, u, r)
                    h[r] += wr * jr * om
                    for c in range(r, ncol):
                        jc, _ = _angle_grad(q, qd, i, u, c)
                        M[r, c] += wr * jr * jc
    for r in range(ndof):
        for c in range(r):
            M[r, c] = M[c, r]


@njit(cache=True)
def elastic_terms(q: np.ndarray, ke: np.ndarray, kb: np.ndarray, s0: np.ndarray,
                  B: np.ndarray, E: np.ndarray) -> float:
    """Bending ``B`` and extension ``E`` forces, the gradient of
    ``V_e = sum 1/2 ke (s - s0)^2 + 1/2 (kb/s0) (s k)^2`` (docs/MODEL.md 3); returns ``V_e``."""
    n = q.shape[0] // 2
    v = 0.0
    for i in range(n):
        s = q[2 * i]
        k = q[2 * i + 1]
        c = kb[i] / s0[i]
        ds = s - s0[i]
        E[2 * i] = ke[i] * ds
        E[2 * i + 1] = 0.0
        B[2 * i] = c * s * k * k
        B[2 * i + 1] = c * s * s * k
        v += 0.5 * ke[i] * ds * ds + 0.5 * c * (s * k) ** 2
    return v


@njit(cache=True)
def cholesky_solve(A: np.ndarray, b: np.ndarray, L: np.ndarray, out: np.ndarray) -> bool:
    """Solve ``A x = b`` for symmetric positive definite ``A`` (returns False if not PD)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(i + 1):
            acc = A[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            if i == j:
                if not acc > 0.0:
                    return False
                L[i, i] = math.sqrt(acc)
            else:
                L[i, j] = acc / L[j, j]
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= L[i, k] * out[k]
        out[i] = acc / L[i, i]
    for i in range(n - 1, -1, -1):
        acc = out[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * out[k]
        out[i] = acc / L[i, i]
    return True




@njit(cache=True)
def _alloc(n: int):
    ndof = 2 * n
    return (np.empty((ndof, ndof)), np.empty((ndof, ndof)), np.empty(ndof),
            np.empty((n, 2)), np.empty((n, 2)), np.empty(n), np.empty(n),
            np.empty((n, 2, ndof)), np.empty((n, 2, ndof)), np.empty((2, ndof)),
            np.empty((2, ndof)), np.empty(2), np.empty(2), np.empty(ndof), np.empty(ndof),
            np.empty((ndof, ndof)), np.empty(ndof))


@njit(cache=True)
def _accel(q, qd, tau, mass, inertia, gravity, ke, kb, s0, damping, nodes, weights, ws,
           qdd) -> bool:
    """``qdd = M^-1 (tau - C qd - G - B - E - D qd)``, thesis (3.3). Returns False if ``M``
    is not positive definite (a degenerate state)."""
    (M, C, G, tips, tip_vel, theta, theta_dot, tjac, tjacd, jac, jac_dot, pos, vel,
     Bv, Ev, L, rhs) = ws
    mass_and_bias(q, qd, mass, inertia, gravity, nodes, weights, M, G, tips, tip_vel,
                  theta, theta_dot, tjac, tjacd, jac, jac_dot, pos, vel)
    elastic_terms(q, ke, kb, s0, Bv, Ev)
    ndof = q.shape[0]
    for r in range(ndof):
        rhs[r] = tau[r] - G[r] - Bv[r] - Ev[r] - damping[r] * qd[r]
    return cholesky_solve(M, rhs, L, qdd)


@njit(cache=True)
def forward_dynamics_batch(Q, QD, TAU, mass, inertia, gravity, ke, kb, s0, damping, nodes,
                           weights, QDD) -> None:
    """Batched forward dynamics; rows whose ``M`` is not PD get NaN accelerations."""
    B, ndof = Q.shape
    ws = _alloc(ndof // 2)
    for b in range(B):
        if not _accel(Q[b], QD[b], TAU[b], mass, inertia, gravity, ke, kb, s0, damping,
                      nodes, weights, ws, QDD[b]):
            QDD[b, :] = np.nan


@njit(cache=True)
def terms_batch(Q, QD, mass, inertia, gravity, ke, kb, s0, nodes, weights,
                Mo, Co, Go, Bo, Eo, Vg, Ve) -> None:
    """Batched ``M, C, G, B, E`` and the potentials (gravity, elastic)."""
    B, ndof = Q.shape
    ws = _alloc(ndof // 2)
    (M, C, G, tips, tip_vel, theta, theta_dot, tjac, tjacd, jac, jac_dot, pos, vel,
     Bv, Ev, L, rhs) = ws
    for b in range(B):
        Vg[b] = lagrangian_terms(Q[b], QD[b], mass, inertia, gravity, nodes, weights,
                                 Mo[b], Co[b], Go[b], tips, tip_vel, theta, theta_dot,
                                 tjac, tjacd, jac, jac_dot, pos, vel)
        Ve[b] = elastic_terms(Q[b], ke, kb, s0, Bo[b], Eo[b])


@njit(cache=True)
def workspace(ndof: int):
    """The workspace of :func:`accel_state` for ``ndof = 2n``."""
    return _alloc(ndof // 2)


@njit(cache=True, inline="always")
def accel_state(q, qd, tau, args, ws, qdd) -> bool:
    """:func:`_accel` with the model arguments ``args = (mass, inertia, gravity, ke, kb, s0,
    damping, nodes, weights)``: the acceleration function of the integrator."""
    mass, inertia, gravity, ke, kb, s0, damping, nodes, weights = args
    return _accel(q, qd, tau, mass, inertia, gravity, ke, kb, s0, damping, nodes, weights, ws,
                  qdd)


@njit(cache=True, _nrt=False)  # type: ignore[call-overload]
def integrate_rows(Q, QD, TAU, L, args, dt, n_steps, method, status, APP, lo, hi, ws, X) -> None:
    """RK4 / semi-implicit Euler of the reference kernel on rows ``lo..hi``: the ``row_loop`` of
    :mod:`octarm_gym.model.integrator` with :func:`accel_state` (``ws``: :func:`workspace`)."""
    row_loop(accel_state, section_loads, Q, QD, TAU, L, args, dt, n_steps, method, status, APP, lo, hi, ws, X)


@njit(cache=True, inline="always")
def section_loads(q, tau, loads, out) -> None:
    """``out = tau`` plus the generalized forces of per-section loads ``(n, 2)``: an axial
    force ``f`` and a bending moment ``M`` on the bend angle ``th = k s`` do the virtual work
    ``f ds + M dth``, so ``tau_s += f + k M``, ``tau_k += s M`` (the compiled twin of
    :func:`octarm_gym.model.dynamics.section_load_forces`)."""
    for i in range(loads.shape[0]):
        f = loads[i, 0]
        m = loads[i, 1]
        out[2 * i] = tau[2 * i] + (f + q[2 * i + 1] * m)
        out[2 * i + 1] = tau[2 * i + 1] + q[2 * i] * m


@njit(cache=True, parallel=True)
def integrate_parallel(Q, QD, TAU, L, args, dt, n_steps, method, status, APP, n_chunks) -> None:
    """:func:`integrate_rows` over ``n_chunks`` row blocks on numba threads."""
    in_chunks(integrate_rows, workspace, Q, QD, TAU, L, args, dt, n_steps, method, status, APP,
              n_chunks)
