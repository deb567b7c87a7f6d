"""Compiled kernels of the spatial PCC model (docs/MODEL.md section 3) in curvature-vector coordinates.

Section ``i`` has the coordinates ``(s_i, kx_i, ky_i)``: its length and its curvature vector
in its base frame (the tip frame of section ``i - 1``, propagated without torsion). The point
at material coordinate ``u`` sits at arc length ``l = u s``; with ``rho = l (-ky, kx, 0)``
(the rotation vector, ``|rho| = a = l k`` the bend angle) and ``x = a^2``,

    R(u) = exp([rho]x) = c0 I + c1 [rho]x + c2 rho rho^T         (Rz(Phi) Ry(a) Rz(-Phi))
    d(u) = int_0^l R e_z = (l^2 c2 kx, l^2 c2 ky, l c1)            thesis (2.5), (2.7), (2.15)

with the Stumpff functions ``c_j(x) = sum_m (-x)^m / (2m + j)!`` (``c0 = cos a``,
``c1 = sin a / a``, ``c2 = (1 - cos a)/a^2``). Everything is a polynomial in ``(l, kx, ky)``
times functions of ``x``, so the model is analytic, exact and finite at ``k = 0``; the
derivatives use ``dc_j/dx = -(c_{j+1} - j c_{j+2})/2`` (no division by ``x`` anywhere). The
planar kernel's ``F(a) = ((1 - cos a)/a, sin a/a)`` (:mod:`._pcc_kernels`) is ``(a c2, c1)``;
the regularity in the curvature *vector* needs the functions of ``a^2`` and their derivatives,
which is why they are evaluated here.

World assembly is the planar kernel's rigid-body trick in 3-D: changing section ``j``'s
coordinate ``c`` moves its tip by ``A_c`` and rotates everything downstream about the tip by
``W_c`` (world vectors), so a downstream point ``p`` has the Jacobian column
``A_c + W_c x (p - P_j)``, and ``Jdot`` follows by the product rule.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from octarm_gym.model._pcc_kernels import cholesky_solve
from octarm_gym.model.integrator import in_chunks, no_load_forces, row_loop

_STUMPFF_BRANCH = 4.0   # x = a^2 below: series for c5, c6 and the downward recursion
_STUMPFF_TERMS = 11     # truncation error < 1e-19 at x < 4


def _stumpff_coefficients() -> np.ndarray:
    """Coefficients in ``x`` of ``c5(x)`` and ``c6(x)``."""
    f = math.factorial
    return np.array([[(-1.0) ** m / f(2 * m + j) for m in range(_STUMPFF_TERMS)] for j in (5, 6)])


_SC = _stumpff_coefficients()


@njit(cache=True, inline="always")
def stumpff(x: float) -> tuple[float, float, float, float, float, float, float]:
    """``c0 .. c6`` at ``x = a^2 >= 0``: below the branch, series for ``c5, c6`` and
    ``c_j = 1/j! - x c_{j+2}`` downward (stable for small ``x``); above it, ``cos``, ``sin``
    and ``c_{j+2} = (1/j! - c_j)/x`` upward (stable for large ``x``)."""
    if x < _STUMPFF_BRANCH:
        c5 = 0.0
        c6 = 0.0
        for m in range(_STUMPFF_TERMS - 1, -1, -1):
            c5 = c5 * x + _SC[0, m]
            c6 = c6 * x + _SC[1, m]
        c4 = 1.0 / 24.0 - x * c6
        c3 = 1.0 / 6.0 - x * c5
        c2 = 0.5 - x * c4
        c1 = 1.0 - x * c3
        c0 = 1.0 - x * c2
        return c0, c1, c2, c3, c4, c5, c6
    a = math.sqrt(x)
    c0 = math.cos(a)
    c1 = math.sin(a) / a
    c2 = (1.0 - c0) / x
    c3 = (1.0 - c1) / x
    c4 = (0.5 - c2) / x
    c5 = (1.0 / 6.0 - c3) / x
    c6 = (1.0 / 24.0 - c4) / x
    return c0, c1, c2, c3, c4, c5, c6


@njit(cache=True, inline="always")
def local_section(s: float, kx: float, ky: float, sd: float, kxd: float, kyd: float, u: float,
                  d: np.ndarray, Dd: np.ndarray, Ddd: np.ndarray, w: np.ndarray, wd: np.ndarray,
                  Rl: np.ndarray, t: np.ndarray) -> None:
    """Geometry of the point ``u`` of one section in the section's base frame.

    Fills the offset ``d`` (3,), its partials ``Dd[:, c] = dd/dq_c`` (``c`` = s, kx, ky) and
    their time derivatives ``Ddd``, the angular Jacobian ``w[:, c]`` (``dR/dq_c R^T = [w_c]x``)
    and ``wd``, the rotation ``Rl`` (3, 3) and the tangent ``t = R e_z``.
    """
    l = u * s
    ld = u * sd
    k2 = kx * kx + ky * ky
    x = l * l * k2
    xd = 2.0 * l * ld * k2 + 2.0 * l * l * (kx * kxd + ky * kyd)
    c0, c1, c2, c3, c4, c5, c6 = stumpff(x)
    c0p = -0.5 * c1
    c1p = -0.5 * (c2 - c3)
    c2p = -0.5 * (c3 - 2.0 * c4)
    c3p = -0.5 * (c4 - 3.0 * c5)
    c4p = -0.5 * (c5 - 4.0 * c6)
    c1pp = -0.5 * (c2p - c3p)
    c2pp = -0.5 * (c3p - 2.0 * c4p)
    l2 = l * l
    l3 = l2 * l
    # offset and tangent
    d[0] = l2 * c2 * kx
    d[1] = l2 * c2 * ky
    d[2] = l * c1
    t[0] = l * c1 * kx
    t[1] = l * c1 * ky
    t[2] = c0
    # column s: dd/ds = u t; d/dt of t
    g = ld * c1 + l * c1p * xd
    Dd[0, 0] = u * t[0]
    Dd[1, 0] = u * t[1]
    Dd[2, 0] = u * t[2]
    Ddd[0, 0] = u * (g * kx + l * c1 * kxd)
    Ddd[1, 0] = u * (g * ky + l * c1 * kyd)
    Ddd[2, 0] = u * c0p * xd
    # columns kx, ky: xy = A delta + E kappa_a kappa_b, z = F kappa_a
    A = l2 * c2
    Ad = 2.0 * l * ld * c2 + l2 * c2p * xd
    E = 2.0 * l2 * l2 * c2p
    Ed = 8.0 * l3 * ld * c2p + 2.0 * l2 * l2 * c2pp * xd
    F = 2.0 * l3 * c1p
    Fd = 6.0 * l2 * ld * c1p + 2.0 * l3 * c1pp * xd
    kap0 = kx
    kap1 = ky
    kapd0 = kxd
    kapd1 = kyd
    for a_ in range(2):
        ka = kap0 if a_ == 0 else kap1
        kad = kapd0 if a_ == 0 else kapd1
        col = 1 + a_
        Dd[0, col] = E * ka * kap0 + (A if a_ == 0 else 0.0)
        Dd[1, col] = E * ka * kap1 + (A if a_ == 1 else 0.0)
        Dd[2, col] = F * ka
        Ddd[0, col] = Ed * ka * kap0 + E * (kad * kap0 + ka * kapd0) + (Ad if a_ == 0 else 0.0)
        Ddd[1, col] = Ed * ka * kap1 + E * (kad * kap1 + ka * kapd1) + (Ad if a_ == 1 else 0.0)
        Ddd[2, col] = Fd * ka + F * kad
    # angular Jacobian: w_s = u n, n = (-ky, kx, 0); w_ka = l m_a + l^2 c2 b_a e_z + l^3 c3 b_a kappa
    # with m_x = e_y, m_y = -e_x, b_x = -ky, b_y = kx
    w[0, 0] = -u * ky
    w[1, 0] = u * kx
    w[2, 0] = 0.0
    wd[0, 0] = -u * kyd
    wd[1, 0] = u * kxd
    wd[2, 0] = 0.0
    P2 = l2 * c2
    P2d = 2.0 * l * ld * c2 + l2 * c2p * xd
    P3 = l3 * c3
    P3d = 3.0 * l2 * ld * c3 + l3 * c3p * xd
    for a_ in range(2):
        col = 1 + a_
        if a_ == 0:
            mx, my, b, bd = 0.0, 1.0, -ky, -kyd
        else:
            mx, my, b, bd = -1.0, 0.0, kx, kxd
        w[0, col] = l * mx + P3 * b * kx
        w[1, col] = l * my + P3 * b * ky
        w[2, col] = P2 * b
        wd[0, col] = ld * mx + (P3d * b + P3 * bd) * kx + P3 * b * kxd
        wd[1, col] = ld * my + (P3d * b + P3 * bd) * ky + P3 * b * kyd
        wd[2, col] = P2d * b + P2 * bd
    # R = c0 I + c1 [rho]x + c2 rho rho^T
    r0 = -l * ky
    r1 = l * kx
    Rl[0, 0] = c0 + c2 * r0 * r0
    Rl[0, 1] = c2 * r0 * r1
    Rl[0, 2] = c1 * r1
    Rl[1, 0] = c2 * r1 * r0
    Rl[1, 1] = c0 + c2 * r1 * r1
    Rl[1, 2] = -c1 * r0
    Rl[2, 0] = -c1 * r1
    Rl[2, 1] = c1 * r0
    Rl[2, 2] = c0


@njit(cache=True, inline="always")
def _rot(R: np.ndarray, v0: float, v1: float, v2: float) -> tuple[float, float, float]:
    return (R[0, 0] * v0 + R[0, 1] * v1 + R[0, 2] * v2,
            R[1, 0] * v0 + R[1, 1] * v1 + R[1, 2] * v2,
            R[2, 0] * v0 + R[2, 1] * v1 + R[2, 2] * v2)


@njit(cache=True, inline="always")
def _cross(a0: float, a1: float, a2: float, b0: float, b1: float, b2: float
           ) -> tuple[float, float, float]:
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, inline="always")
def point_terms(q, qd, i, u, P, V, R, Om, TA, TAd, TW, TWd, SB, d, Dd, Ddd, w, wd, Rl, t,
                jac, jacd, pva, jw, jwd, ot, full, rot) -> None:
    """Position ``pva[0]``, velocity ``pva[1]``, Jacobian ``jac (3, 3n)`` and the bias
    acceleration ``pva[2] = Jdot qd`` of the point ``u`` of section ``i``; with ``full`` also
    ``jacd = Jdot``, with ``rot`` also the angular Jacobian ``jw`` of the frame at the point,
    its derivative ``jwd``, the frame's angular velocity ``ot[0]`` and the world tangent
    ``ot[1]``.

    Needs the frames ``P .. SB`` of the sections ``< i`` (:func:`section_frames`; index
    ``j + 1`` of ``P, V, R, Om`` is the tip of section ``j``, index 0 the base) and the local
    scratch ``d .. t`` (:func:`local_section`). Inlined, with the arrays passed one by one:
    a call, or unpacking a tuple of arrays, per quadrature node costs more than its arithmetic
    (and fewer than 30 arguments: Python passes more as ``*args``, which numba cannot inline)."""
    ndof = q.shape[0]
    b = 3 * i
    local_section(q[b], q[b + 1], q[b + 2], qd[b], qd[b + 1], qd[b + 2], u,
                  d, Dd, Ddd, w, wd, Rl, t)
    Rb = R[i]
    o0, o1, o2 = Om[i, 0], Om[i, 1], Om[i, 2]
    x0, x1, x2 = _rot(Rb, d[0], d[1], d[2])
    pva[0, 0] = P[i, 0] + x0
    pva[0, 1] = P[i, 1] + x1
    pva[0, 2] = P[i, 2] + x2
    vo0 = 0.0  # own velocity and own d/dt(dd/dq) qd (local frame)
    vo1 = 0.0
    vo2 = 0.0
    lo0 = Ddd[0, 0] * qd[b] + Ddd[0, 1] * qd[b + 1] + Ddd[0, 2] * qd[b + 2]
    lo1 = Ddd[1, 0] * qd[b] + Ddd[1, 1] * qd[b + 1] + Ddd[1, 2] * qd[b + 2]
    lo2 = Ddd[2, 0] * qd[b] + Ddd[2, 1] * qd[b + 1] + Ddd[2, 2] * qd[b + 2]
    for c in range(3):
        j0, j1, j2 = _rot(Rb, Dd[0, c], Dd[1, c], Dd[2, c])
        jac[0, b + c] = j0
        jac[1, b + c] = j1
        jac[2, b + c] = j2
        vo0 += j0 * qd[b + c]
        vo1 += j1 * qd[b + c]
        vo2 += j2 * qd[b + c]
        if full:
            e0, e1, e2 = _rot(Rb, Ddd[0, c], Ddd[1, c], Ddd[2, c])
            f0, f1, f2 = _cross(o0, o1, o2, j0, j1, j2)
            jacd[0, b + c] = f0 + e0
            jacd[1, b + c] = f1 + e1
            jacd[2, b + c] = f2 + e2
    # own part of Jdot qd: Om_base x v_own + R_base (d/dt dd/dq) qd
    f0, f1, f2 = _cross(o0, o1, o2, vo0, vo1, vo2)
    e0, e1, e2 = _rot(Rb, lo0, lo1, lo2)
    pva[2, 0] = f0 + e0
    pva[2, 1] = f1 + e1
    pva[2, 2] = f2 + e2
    pva[1, 0] = vo0
    pva[1, 1] = vo1
    pva[1, 2] = vo2
    for j in range(i):
        r0 = pva[0, 0] - P[j + 1, 0]
        r1 = pva[0, 1] - P[j + 1, 1]
        r2 = pva[0, 2] - P[j + 1, 2]
        for c in range(3):
            g0, g1, g2 = _cross(TW[j, 0, c], TW[j, 1, c], TW[j, 2, c], r0, r1, r2)
            j0 = TA[j, 0, c] + g0
            j1 = TA[j, 1, c] + g1
            j2 = TA[j, 2, c] + g2
            jac[0, 3 * j + c] = j0
            jac[1, 3 * j + c] = j1
            jac[2, 3 * j + c] = j2
            pva[1, 0] += j0 * qd[3 * j + c]
            pva[1, 1] += j1 * qd[3 * j + c]
            pva[1, 2] += j2 * qd[3 * j + c]
    for c in range(b + 3, ndof):
        for a in range(3):
            jac[a, c] = 0.0
            if full:
                jacd[a, c] = 0.0
    for j in range(i):
        r0 = pva[0, 0] - P[j + 1, 0]
        r1 = pva[0, 1] - P[j + 1, 1]
        r2 = pva[0, 2] - P[j + 1, 2]
        v0 = pva[1, 0] - V[j + 1, 0]
        v1 = pva[1, 1] - V[j + 1, 1]
        v2 = pva[1, 2] - V[j + 1, 2]
        # upstream part of Jdot qd: sum_c qd_c (TAd_c + TWd_c x r + TW_c x dv)
        g0, g1, g2 = _cross(SB[j, 0, 1], SB[j, 1, 1], SB[j, 2, 1], r0, r1, r2)
        h0, h1, h2 = _cross(SB[j, 0, 2], SB[j, 1, 2], SB[j, 2, 2], v0, v1, v2)
        pva[2, 0] += SB[j, 0, 0] + g0 + h0
        pva[2, 1] += SB[j, 1, 0] + g1 + h1
        pva[2, 2] += SB[j, 2, 0] + g2 + h2
        if full:
            for c in range(3):
                g0, g1, g2 = _cross(TWd[j, 0, c], TWd[j, 1, c], TWd[j, 2, c], r0, r1, r2)
                h0, h1, h2 = _cross(TW[j, 0, c], TW[j, 1, c], TW[j, 2, c], v0, v1, v2)
                jacd[0, 3 * j + c] = TAd[j, 0, c] + g0 + h0
                jacd[1, 3 * j + c] = TAd[j, 1, c] + g1 + h1
                jacd[2, 3 * j + c] = TAd[j, 2, c] + g2 + h2
    if not rot:
        return
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    for c in range(3):
        j0, j1, j2 = _rot(Rb, w[0, c], w[1, c], w[2, c])
        e0, e1, e2 = _rot(Rb, wd[0, c], wd[1, c], wd[2, c])
        f0, f1, f2 = _cross(o0, o1, o2, j0, j1, j2)
        jw[0, b + c] = j0
        jw[1, b + c] = j1
        jw[2, b + c] = j2
        jwd[0, b + c] = f0 + e0
        jwd[1, b + c] = f1 + e1
        jwd[2, b + c] = f2 + e2
        a0 += j0 * qd[b + c]
        a1 += j1 * qd[b + c]
        a2 += j2 * qd[b + c]
    ot[0, 0] = o0 + a0
    ot[0, 1] = o1 + a1
    ot[0, 2] = o2 + a2
    for j in range(i):
        for c in range(3):
            for a in range(3):
                jw[a, 3 * j + c] = TW[j, a, c]
                jwd[a, 3 * j + c] = TWd[j, a, c]
    for c in range(b + 3, ndof):
        for a in range(3):
            jw[a, c] = 0.0
            jwd[a, c] = 0.0
    ot[1, 0], ot[1, 1], ot[1, 2] = _rot(Rb, t[0], t[1], t[2])


@njit(cache=True)
def section_frames(q, qd, fr, loc, pt) -> None:
    """Fill the frames ``fr = (P, V, R, Om, TA, TAd, TW, TWd, SB)``: tip positions
    ``P (n+1, 3)``, velocities, rotations ``R (n+1, 3, 3)``, angular velocities ``Om`` (index 0
    = base), each tip's own position and angular Jacobian columns ``TA, TW (n, 3, 3)`` with
    their time derivatives, and their products with the section's rates ``SB[j] = (TAd qd,
    TWd qd, TW qd)`` (for the bias accelerations downstream); thesis (2.21), torsion-free."""
    P, V, R, Om, TA, TAd, TW, TWd, SB = fr
    d, Dd, Ddd, w, wd, Rl, t = loc
    jac, jacd, pva, jw, jwd, ot = pt
    n = q.shape[0] // 3
    for a in range(3):
        P[0, a] = 0.0
        V[0, a] = 0.0
        Om[0, a] = 0.0
        for c in range(3):
            R[0, a, c] = 1.0 if a == c else 0.0
    for i in range(n):
        point_terms(q, qd, i, 1.0, P, V, R, Om, TA, TAd, TW, TWd, SB, d, Dd, Ddd, w, wd, Rl, t,
                    jac, jacd, pva, jw, jwd, ot, True, True)
        for a in range(3):
            P[i + 1, a] = pva[0, a]
            V[i + 1, a] = pva[1, a]
            Om[i + 1, a] = ot[0, a]
            for k in range(3):
                SB[i, a, k] = 0.0
            for c in range(3):
                TA[i, a, c] = jac[a, 3 * i + c]
                TAd[i, a, c] = jacd[a, 3 * i + c]
                TW[i, a, c] = jw[a, 3 * i + c]
                TWd[i, a, c] = jwd[a, 3 * i + c]
                SB[i, a, 0] += TAd[i, a, c] * qd[3 * i + c]
                SB[i, a, 1] += TWd[i, a, c] * qd[3 * i + c]
                SB[i, a, 2] += TW[i, a, c] * qd[3 * i + c]
                R[i + 1, a, c] = R[i, a, 0] * Rl[0, c] + R[i, a, 1] * Rl[1, c] + R[i, a, 2] * Rl[2, c]


@njit(cache=True)
def alloc(n: int):
    """Workspace ``(frames, local, point, scratch)`` for an ``n``-section arm."""
    ndof = 3 * n
    fr = (np.zeros((n + 1, 3)), np.zeros((n + 1, 3)), np.zeros((n + 1, 3, 3)), np.zeros((n + 1, 3)),
          np.zeros((n, 3, 3)), np.zeros((n, 3, 3)), np.zeros((n, 3, 3)), np.zeros((n, 3, 3)),
          np.zeros((n, 3, 3)))
    loc = (np.zeros(3), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)),
           np.zeros((3, 3)), np.zeros(3))
    pt = (np.zeros((3, ndof)), np.zeros((3, ndof)), np.zeros((3, 3)), np.zeros((3, ndof)),
          np.zeros((3, ndof)), np.zeros((2, 3)))
    sc = (np.zeros((ndof, ndof)), np.zeros(ndof), np.zeros(ndof), np.zeros(ndof),
          np.zeros((ndof, ndof)), np.zeros(ndof), np.zeros(ndof), np.zeros((0, 0)))
    return fr, loc, pt, sc


@njit(cache=True)
def section_integrals(q, qd, mass, inertia, gravity, nodes, weights, M, h, G, C, want_c, ws) -> float:
    """The Gauss-Legendre integrals over every section's ``u``: ``M``, ``h = C qd + G`` (with
    ``C qd = sum m int J^T (Jdot qd) du`` per node), ``G = -sum m int J^T g du``, and, if
    ``want_c``, the matrix ``C = sum m int J^T Jdot du`` (so ``Mdot - 2C`` is skew, thesis
    Remark 3); returns the gravitational potential ``-sum m int g . p du``.

    Rotary inertia (``inertia[i] = r_i^2/4``): the cross-section is a disk with the world
    inertia ``I_w = m (r^2/4)(I + t t^T)`` (``t`` the tangent) and the angular velocity
    ``Om = Jw qd`` of the frame at the point: ``M += Jw^T I_w Jw``,
    ``C += Jw^T I_w Jwdot + Jw^T [Om]x I_w Jw``, ``C qd += Jw^T (I_w Jwdot qd + Om x I_w Om)``.
    """
    fr, loc, pt, _ = ws
    P, V, R, Om, TA, TAd, TW, TWd, SB = fr
    d, Dd, Ddd, w, wd, Rl, t = loc
    jac, jacd, pva, jw, jwd, ot = pt
    pos, ab, om, tw = pva[0], pva[2], ot[0], ot[1]
    ndof = q.shape[0]
    n = ndof // 3
    for r in range(ndof):
        h[r] = 0.0
        G[r] = 0.0
        for c in range(ndof):
            M[r, c] = 0.0
            if want_c:
                C[r, c] = 0.0
    section_frames(q, qd, fr, loc, pt)
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    v_grav = 0.0
    for i in range(n):
        ncol = 3 * (i + 1)
        rot = inertia[i] > 0.0
        for p in range(nodes.shape[0]):
            wgt = weights[p] * mass[i]
            point_terms(q, qd, i, nodes[p], P, V, R, Om, TA, TAd, TW, TWd, SB, d, Dd, Ddd, w, wd,
                        Rl, t, jac, jacd, pva, jw, jwd, ot, want_c, rot)
            v_grav -= wgt * (gx * pos[0] + gy * pos[1] + gz * pos[2])
            bx = ab[0]
            by = ab[1]
            bz = ab[2]
            for r in range(ncol):
                j0 = wgt * jac[0, r]
                j1 = wgt * jac[1, r]
                j2 = wgt * jac[2, r]
                gr = j0 * gx + j1 * gy + j2 * gz
                G[r] -= gr
                h[r] += j0 * bx + j1 * by + j2 * bz - gr
                for c in range(r, ncol):
                    M[r, c] += j0 * jac[0, c] + j1 * jac[1, c] + j2 * jac[2, c]
                if want_c:
                    for c in range(ncol):
                        C[r, c] += j0 * jacd[0, c] + j1 * jacd[1, c] + j2 * jacd[2, c]
            if rot:
                _rotary(wgt * inertia[i], ncol, qd, jw, jwd, om, tw, M, h, C, want_c)
    for r in range(ndof):
        for c in range(r):
            M[r, c] = M[c, r]
    return v_grav


@njit(cache=True, inline="always")
def _rotary(wr, ncol, qd, jw, jwd, om, tw, M, h, C, want_c) -> None:
    """Add one node's rotary-inertia terms (weight ``wr = w m r^2/4``) to ``M`` (upper
    triangle), ``h`` and, if ``want_c``, ``C``; see :func:`section_integrals`."""
    al0 = 0.0
    al1 = 0.0
    al2 = 0.0
    for c in range(ncol):
        al0 += jwd[0, c] * qd[c]
        al1 += jwd[1, c] * qd[c]
        al2 += jwd[2, c] * qd[c]
    ta = tw[0] * al0 + tw[1] * al1 + tw[2] * al2
    to = tw[0] * om[0] + tw[1] * om[1] + tw[2] * om[2]
    y0, y1, y2 = _cross(om[0], om[1], om[2], tw[0], tw[1], tw[2])
    z0 = al0 + tw[0] * ta + to * y0   # (I_w Jwdot qd + Om x I_w Om) / wr
    z1 = al1 + tw[1] * ta + to * y1
    z2 = al2 + tw[2] * ta + to * y2
    for r in range(ncol):
        h[r] += wr * (jw[0, r] * z0 + jw[1, r] * z1 + jw[2, r] * z2)
        tr = jw[0, r] * tw[0] + jw[1, r] * tw[1] + jw[2, r] * tw[2]
        for c in range(r, ncol):
            tc = jw[0, c] * tw[0] + jw[1, c] * tw[1] + jw[2, c] * tw[2]
            M[r, c] += wr * (jw[0, r] * jw[0, c] + jw[1, r] * jw[1, c] + jw[2, r] * jw[2, c]
                             + tr * tc)
        if want_c:
            for c in range(ncol):
                tc = jw[0, c] * tw[0] + jw[1, c] * tw[1] + jw[2, c] * tw[2]
                tdc = jwd[0, c] * tw[0] + jwd[1, c] * tw[1] + jwd[2, c] * tw[2]
                # Om x (Jw_c + t (t . Jw_c))
                y0, y1, y2 = _cross(om[0], om[1], om[2], jw[0, c] + tw[0] * tc,
                                    jw[1, c] + tw[1] * tc, jw[2, c] + tw[2] * tc)
                C[r, c] += wr * (jw[0, r] * jwd[0, c] + jw[1, r] * jwd[1, c]
                                 + jw[2, r] * jwd[2, c] + tr * tdc
                                 + jw[0, r] * y0 + jw[1, r] * y1 + jw[2, r] * y2)


@njit(cache=True)
def elastic_terms(q, ke, kb, s0, B, E) -> float:
    """Bending ``B`` and extension ``E``, the gradient of
    ``V_e = sum 1/2 ke (s - s0)^2 + 1/2 (kb/s0) s^2 (kx^2 + ky^2)`` (docs/MODEL.md 3); returns ``V_e``."""
    n = q.shape[0] // 3
    v = 0.0
    for i in range(n):
        s = q[3 * i]
        kx = q[3 * i + 1]
        ky = q[3 * i + 2]
        c = kb[i] / s0[i]
        ds = s - s0[i]
        k2 = kx * kx + ky * ky
        E[3 * i] = ke[i] * ds
        E[3 * i + 1] = 0.0
        E[3 * i + 2] = 0.0
        B[3 * i] = c * s * k2
        B[3 * i + 1] = c * s * s * kx
        B[3 * i + 2] = c * s * s * ky
        v += 0.5 * ke[i] * ds * ds + 0.5 * c * s * s * k2
    return v


@njit(cache=True)
def accel(q, qd, tau, args, ws, qdd) -> bool:
    """``qdd = M^-1 (tau - C qd - G - B - E - D qd)``, thesis (3.3); False if ``M`` is not PD.
    ``args = (mass, inertia, gravity, ke, kb, s0, damping, nodes, weights)``."""
    mass, inertia, gravity, ke, kb, s0, damping, nodes, weights = args
    M, h, Bv, Ev, L, rhs, G, C = ws[3]
    section_integrals(q, qd, mass, inertia, gravity, nodes, weights, M, h, G, C, False, ws)
    elastic_terms(q, ke, kb, s0, Bv, Ev)
    for r in range(q.shape[0]):
        rhs[r] = tau[r] - h[r] - Bv[r] - Ev[r] - damping[r] * qd[r]
    return cholesky_solve(M, rhs, L, qdd)


@njit(cache=True, _nrt=False)  # type: ignore[call-overload]
def integrate_rows(Q, QD, TAU, L, args, dt, n_steps, method, status, APP, lo, hi, ws, X) -> None:
    """RK4 / semi-implicit Euler of the spatial model on rows ``lo..hi``: the ``row_loop`` of
    :mod:`octarm_gym.model.integrator` with :func:`accel` (``ws``: :func:`workspace`)."""
    row_loop(accel, no_load_forces, Q, QD, TAU, L, args, dt, n_steps, method, status, APP, lo, hi, ws, X)


@njit(cache=True)
def forward_dynamics_batch(Q, QD, TAU, args, QDD) -> None:
    """Batched forward dynamics (``args`` as :func:`accel`); rows whose ``M`` is not PD get
    NaN accelerations."""
    ws = alloc(Q.shape[1] // 3)
    for b in range(Q.shape[0]):
        if not accel(Q[b], QD[b], TAU[b], args, ws, QDD[b]):
            QDD[b, :] = np.nan


@njit(cache=True)
def terms_batch(Q, QD, mass, inertia, gravity, ke, kb, s0, nodes, weights, want_c,
                Mo, Ho, Co, Go, Bo, Eo, Vg, Ve) -> None:
    """Batched ``M``, ``h = C qd + G``, ``C`` (if ``want_c``), ``G, B, E`` and the potentials
    (gravity, elastic)."""
    ws = alloc(Q.shape[1] // 3)
    for b in range(Q.shape[0]):
        Vg[b] = section_integrals(Q[b], QD[b], mass, inertia, gravity, nodes, weights, Mo[b],
                                  Ho[b], Go[b], Co[b if want_c else 0], want_c, ws)
        Ve[b] = elastic_terms(Q[b], ke, kb, s0, Bo[b], Eo[b])


@njit(cache=True)
def points_batch(Q, QD, sections, us, pos, jac, jac_dot, omega, jac_w) -> None:
    """Batched positions ``(B, P, 3)``, Jacobians ``(B, P, 3, 3n)``, their time derivatives,
    frame angular velocities ``(B, P, 3)`` and angular Jacobians ``(B, P, 3, 3n)`` of the
    points ``(sections[p], us[p])``."""
    ws = alloc(Q.shape[1] // 3)
    fr, loc, pt, _ = ws
    P, V, R, Om, TA, TAd, TW, TWd, SB = fr
    d, Dd, Ddd, w, wd, Rl, t = loc
    jc, jcd, pva, jw, jwd, ot = pt
    for b in range(Q.shape[0]):
        section_frames(Q[b], QD[b], fr, loc, pt)
        for p in range(sections.shape[0]):
            point_terms(Q[b], QD[b], sections[p], us[p], P, V, R, Om, TA, TAd, TW, TWd, SB, d,
                        Dd, Ddd, w, wd, Rl, t, jc, jcd, pva, jw, jwd, ot, True, True)
            jac[b, p] = jc
            jac_dot[b, p] = jcd
            pos[b, p] = pva[0]
            omega[b, p] = ot[0]
            jac_w[b, p] = jw


@njit(cache=True)
def frames_batch(Q, P, R) -> None:
    """Batched tip positions ``P (B, n, 3)`` and tip rotations ``R (B, n, 3, 3)``."""
    ws = alloc(Q.shape[1] // 3)
    fr, loc, pt, _ = ws
    zero = np.zeros(Q.shape[1])
    for b in range(Q.shape[0]):
        section_frames(Q[b], zero, fr, loc, pt)
        P[b] = fr[0][1:]
        R[b] = fr[2][1:]


@njit(cache=True)
def workspace(ndof: int):
    """The workspace of :func:`accel` for ``ndof = 3n``."""
    return alloc(ndof // 3)


@njit(cache=True, parallel=True)
def integrate_parallel(Q, QD, TAU, L, args, dt, n_steps, method, status, APP, n_chunks) -> None:
    """:func:`integrate_rows` over ``n_chunks`` row blocks on numba threads."""
    in_chunks(integrate_rows, workspace, Q, QD, TAU, L, args, dt, n_steps, method, status, APP,
              n_chunks)
