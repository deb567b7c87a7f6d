"""Closed-form section integrals of the spatial PCC Lagrangian (docs/MODEL.md section 3), compiled.

The model of :mod:`._spatial_kernels` (the Gauss-Legendre reference this module is tested
against) in the same curvature-vector coordinates ``(s, kx, ky)``, with the integrals over
each section's material coordinate ``u`` done exactly. As in the planar closed form
(:mod:`._pcc_closed_form`), a section moves as a rigid body (its base frame: angular velocity
``Omega``, bias accelerations ``A``, ``alpha``) plus its own three rates, so every integral of
``J^T J`` and of ``J^T (Jdot qd)`` over ``u`` is a fixed combination of functions of the bend
angle ``th = s |k|``.

The section is rotationally symmetric about its base tangent: in the *bending frame*, the
base frame turned about ``z`` by ``Phi = atan2(ky, kx)``, its curvature vector is ``(|k|, 0)``
and its rates are ``(sd, kn, kb)`` (the curvature rate along and across the bending
direction). There the section integrals were derived once with sympy from the exact geometry
of :func:`._spatial_kernels.local_section` (offset, its first and second partials, the angular
Jacobian, the tangent), taken at ``ky = 0`` after differentiating: each integrand is a sum of
``u^n e^{i j th u}`` (``j = 0, +-1, +-2``) times Laurent polynomials in ``th``; integrated over
``u`` and rewritten with ``e^{jz} z^-p = j^p phi_p(jz) + (polar part)`` (``z = i th``; the polar
parts cancel), each is a polynomial in ``th`` and the Stumpff functions ``c_p(th^2)``,
``c_p(4 th^2)`` (``phi_p(i w) = c_p(w^2) + i w c_{p+1}(w^2)``): no division by ``th``, exact at
``k = 0``, one sin/cos pair per section and argument. The generated expressions are
:func:`section_geometry` and :func:`section_rates`; :func:`sweep` turns each section's
inputs into its bending frame, adds its terms and carries the frames to its tip
(torsion-free, thesis (2.21)). The direction ``(kx, ky)/|k|`` is exact in floating point for
any ``|k| > 0``, and at ``k = 0`` every term is independent of it.

``C qd`` is the velocity-product force of the recursion (:func:`section_rates`); the matrix
``C`` of thesis (3.3) (``C = sum m int J^T Jdot du`` plus the rotary terms of
:func:`._spatial_kernels._rotary`, so that ``Mdot - 2C`` is skew) is one sweep of the bilinear
form ``C(q, x) y`` per column (:func:`section_rates_bilinear`, the same derivation with two
velocities).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from octarm_gym.model._pcc_closed_form import ldl_solve
from octarm_gym.model.integrator import in_chunks, no_load_forces, row_loop

# packed per-section parameters, one row per section (see :func:`pack_params`)
P_MASS, P_ROT, P_KE, P_KB, P_S0, P_DS, P_DK, P_GX, P_GY, P_GZ = range(10)
N_PACKED = 10

_X_BRANCH = 16.0    # x = w^2 below: series for c7, c8 and downward recursion; above: upward
_TERMS = 13         # series terms of c7, c8 (truncation < 1e-19 relative at x < 16)


def _series_coefficients() -> np.ndarray:
    """Coefficients in ``x`` of ``c7(x)`` and ``c8(x)``."""
    f = math.factorial
    return np.array([[(-1.0) ** m / f(2 * m + j) for m in range(_TERMS)] for j in (7, 8)])


_SC = _series_coefficients()


def pack_params(mass: np.ndarray, radius: np.ndarray, ke: np.ndarray, kb: np.ndarray,
                s0: np.ndarray, damping_s: np.ndarray, damping_k: np.ndarray,
                gravity: np.ndarray) -> np.ndarray:
    """All model parameters as one ``(n, N_PACKED)`` array: mass, rotary inertia per mass
    ``r^2/4``, ``ke``, the bending coefficient ``kb/s0``, ``s0``, damping on ``s`` and on both
    curvatures, gravity ``(gX, gY, gZ)`` (repeated on every row)."""
    n = np.asarray(mass).shape[0]
    pk = np.empty((n, N_PACKED))
    pk[:, P_MASS] = mass
    pk[:, P_ROT] = np.asarray(radius) ** 2 / 4.0
    pk[:, P_KE] = ke
    pk[:, P_KB] = np.asarray(kb) / np.asarray(s0)
    pk[:, P_S0] = s0
    pk[:, P_DS] = damping_s
    pk[:, P_DK] = damping_k
    pk[:, P_GX:P_GZ + 1] = np.asarray(gravity, dtype=float)
    return pk


@njit(cache=True, inline="always", error_model="numpy")
def stumpff9(x: float) -> tuple[float, float, float, float, float, float, float, float, float]:
    """``c0 .. c8`` at ``x = w^2 >= 0``: below the branch the series of ``c7, c8`` and
    ``c_j = 1/j! - x c_{j+2}`` downward; above, ``cos``, ``sin`` and ``c_{j+2} = (1/j! - c_j)/x``
    upward (each direction is stable where it is used)."""
    if x < _X_BRANCH:
        c7 = 0.0
        c8 = 0.0
        for m in range(_TERMS - 1, -1, -1):
            c7 = c7 * x + _SC[0, m]
            c8 = c8 * x + _SC[1, m]
        c6 = 1.0 / 720.0 - x * c8
        c5 = 1.0 / 120.0 - x * c7
        c4 = 1.0 / 24.0 - x * c6
        c3 = 1.0 / 6.0 - x * c5
        c2 = 0.5 - x * c4
        c1 = 1.0 - x * c3
        c0 = 1.0 - x * c2
        return c0, c1, c2, c3, c4, c5, c6, c7, c8
    w = math.sqrt(x)
    r = 1.0 / x
    c0 = math.cos(w)
    c1 = math.sin(w) / w
    c2 = (1.0 - c0) * r
    c3 = (1.0 - c1) * r
    c4 = (0.5 - c2) * r
    c5 = (1.0 / 6.0 - c3) * r
    c6 = (1.0 / 24.0 - c4) * r
    c7 = (1.0 / 120.0 - c5) * r
    c8 = (1.0 / 720.0 - c6) * r
    return c0, c1, c2, c3, c4, c5, c6, c7, c8


@njit(cache=True, inline="always", error_model="numpy")
def section_geometry(s, th, rr, C1, C2):
    """The rate-free terms of one section in its bending frame (generated; ``C1[p] =
    c_p(th^2)``, ``C2[p] = c_p(4 th^2)``, ``rr`` the rotary inertia per mass ``r^2/4``), per unit
    mass: ``Id = int d du`` and ``ID = int dd/d(s, kn, kb) du`` (nonzero entries), the blocks
    ``SOO, SOD, SDD`` of the kinetic metric in the body rates ``(V, Omega, sd, kn, kb)``
    (rotary inertia included; ``SVV = I``, ``SVO = -[Id]x``, ``SVD = ID``), and at the tip the
    offset ``d1``, its partials ``D1`` and the angular Jacobian ``W1``. Names: row then column."""
    x0 = C1[3]*s
    x1 = C1[2] - C1[3]
    x2 = s**2
    x3 = 2*C1[3]
    x4 = C1[3]*x2
    x5 = C1[2]*s
    x6 = C1[1] - C1[2]
    x7 = th*x2
    x8 = (3/2)*rr
    x9 = (1/2)*rr
    x10 = C2[1]*x9
    x11 = 2*x2
    x12 = C2[3]*x11
    x13 = C1[4]*x2
    x14 = 4*x2
    x15 = C2[4]*x14
    x16 = x2*x3
    x17 = 1/s
    x18 = -x13
    x19 = C1[5]*x2
    x20 = -x19
    x21 = -C2[3]*rr + C2[5]*x14 + x20
    x22 = (1/3)*rr
    x23 = th*x5
    x24 = C1[1]*s
    Id0 = th*x0
    ID00 = th*x1
    ID01 = x2*(C1[2] - x3)
    ID12 = x4
    Id2 = x5
    ID20 = x6
    ID21 = x7*(-C1[3] + 2*C1[4])
    SOO00 = -x10 + x12 + x8
    SOO02 = th*(C2[2]*rr + x13 - x15)
    SOO11 = rr + x16
    SOO22 = x10 - x12 + x16 + x8
    SOD10 = th*(-C1[4]*s + x0 + x17*x9)
    SOD11 = s*(x18 + x4 + x9)
    SOD02 = s*(-2*C1[2]*rr + C2[2]*rr - x15 - x18)
    SOD22 = 2*s*th*(C1[3]*rr + x21)
    SDD00 = (1/3)*rr*th**2/x2 + 1/3
    SDD01 = th*(x13 + x20 + x22)
    SDD11 = x2*(2*C1[4]*x2 - 4*x19 + x22)
    SDD22 = x11*(rr*x3 + x21)
    d10 = x23
    D100 = C1[1]*th
    D101 = x2*x6
    W102 = -x24
    W110 = th*x17
    W111 = s
    D112 = C1[2]*x2
    d12 = x24
    D120 = C1[0]
    D121 = -x1*x7
    W122 = x23
    return (Id0, ID00, ID01, ID12, Id2, ID20, ID21, SOO00, SOO02, SOO11, SOO22, SOD10, SOD11, SOD02,
            SOD22, SDD00, SDD01, SDD11, SDD22, d10, D100, D101, W102, W110, W111, D112, d12, D120,
            D121, W122)


@njit(cache=True, inline="always", error_model="numpy")
def section_rates(s, th, rr, sd, kn, kb, o0, o1, o2, al0, al1, al2, C1, C2):
    """The velocity-product terms of one section in its bending frame (generated; arguments
    as :func:`section_geometry`, own rates ``(sd, kn, kb)``, base angular velocity ``o`` and
    bias angular acceleration ``al``), per unit mass: the virtual work of the bias
    accelerations ``alpha x d + Omega x (Omega x d) + 2 Omega x delta + Ddot qd`` (and the
    rotary ``I alpha_u + omega x I omega``) on the body rates, ``fV, fO, fD``; at the tip the
    own bias acceleration ``H1 = d2 d1/dq2 [qd, qd]`` and the frame's ``Wd1 = Wdot qd``. The
    base acceleration ``A`` enters linearly (through ``Id``, ``ID``) and is added by the caller."""
    x0 = C1[2]*s
    x1 = C1[1]*sd
    x2 = 2*o1
    x3 = C1[2]*sd
    x4 = x2*x3
    x5 = o2*x0
    x6 = 2*s
    x7 = kn*x6
    x8 = kn*sd
    x9 = 4*x8
    x10 = C1[3]*s
    x11 = s**2
    x12 = 2*x11
    x13 = C1[3]*x12
    x14 = kb*o2
    x15 = o1**2
    x16 = x10*x15
    x17 = o2**2
    x18 = x10*x17
    x19 = sd**2
    x20 = 1/s
    x21 = x19*x20
    x22 = C1[1]*x21
    x23 = kn*x11
    x24 = th*x23
    x25 = C1[3]*x24
    x26 = C1[4]*x24
    x27 = 4*x26
    x28 = 2*C1[2]
    x29 = kn**2
    x30 = s**3
    x31 = x29*x30
    x32 = C1[3]*x31
    x33 = th*x32
    x34 = 2*th
    x35 = C1[3]*x34
    x36 = kb**2
    x37 = x30*x36
    x38 = C1[4]*x37
    x39 = th*x38
    x40 = C1[4]*x31
    x41 = 4*th
    x42 = C1[5]*th
    x43 = 6*x42
    x44 = 2*o0
    x45 = x1*x44
    x46 = al0*x0
    x47 = th*x10
    x48 = kb*sd
    x49 = 2*x48
    x50 = o2*x34
    x51 = o2*sd
    x52 = x35*x51
    x53 = o0*o1
    x54 = x23*x28
    x55 = C1[3]*x23
    x56 = C1[4]*x30
    x57 = kb*kn
    x58 = kn*x30
    x59 = x43*x58
    x60 = o0**2
    x61 = x0*x15
    x62 = C1[2]*x31
    x63 = C1[3]*x37
    x64 = x2*x23
    x65 = 2*x8
    x66 = C1[4]*s
    x67 = th*x66
    x68 = C1[3]*x11
    x69 = x44*x68
    x70 = o0*o2
    x71 = al1*x47 - kb*x69 - x47*x70
    x72 = (3/2)*rr
    x73 = (1/2)*rr
    x74 = C2[1]*x73
    x75 = o1*o2
    x76 = x73*x75
    x77 = rr*x48
    x78 = al2*th
    x79 = C2[2]*rr
    x80 = 2*kb
    x81 = rr*x80
    x82 = C2[2]*x77
    x83 = C2[2]*s
    x84 = sd*x44
    x85 = C2[3]*s
    x86 = kn*o2
    x87 = s*x86
    x88 = C2[1]*rr
    x89 = th*x79
    x90 = C2[3]*x12
    x91 = C1[4]*x11
    x92 = rr*x83
    x93 = x41*x51
    x94 = C2[4]*s
    x95 = 2*x56
    x96 = 4*x11
    x97 = x48*x96
    x98 = 4*x30
    x99 = C2[3]*x98
    x100 = C2[3]*x11*x2
    x101 = C2[4]*x96
    x102 = C2[4]*x30
    x103 = 12*x102
    x104 = th*x91
    x105 = kb*rr
    x106 = x105*x2
    x107 = kn*x44
    x108 = th*x107
    x109 = rr*x85
    x110 = s**4
    x111 = th*x110
    x112 = x111*x57
    x113 = o0*x73
    x114 = sd*x113
    x115 = C2[0]*x20
    x116 = o0*sd
    x117 = x20*x74
    x118 = 8*x102
    x119 = kn*o0
    x120 = th*x119
    x121 = th*x11
    x122 = 4*x121
    x123 = C2[4]*x122
    x124 = 16*C2[5]
    x125 = 24*C2[5]
    x126 = x125*x30
    x127 = th*x20
    x128 = x127*x51
    x129 = 6*x105
    x130 = x20*x89
    x131 = C2[3]*rr
    x132 = 4*x131*x24
    x133 = al1*rr
    x134 = th*x19
    x135 = rr*x8
    x136 = C1[3]*x134
    x137 = al1*x11
    x138 = C1[3]*x137
    x139 = 2*x134
    x140 = C1[4]*x139
    x141 = x111*x29
    x142 = th*x60
    x143 = x111*x36
    x144 = C1[6]*x141
    x145 = sd*x2
    x146 = x10*x145
    x147 = x9*x91
    x148 = C1[5]*x141
    x149 = kn*x56
    x150 = kb*o0
    x151 = th*x17
    x152 = x70*x88
    x153 = C2[3]*x96
    x154 = th*x150
    x155 = x154*x30
    x156 = rr*x36
    x157 = x12*x156
    x158 = C1[4]*th
    x159 = 2*x14
    x160 = kb*x44
    x161 = rr*x160
    x162 = x41*x85
    x163 = rr*x150
    x164 = (16*C2[6]*x143 + x101*x142 - x101*x151 - x118*x14 - x123*x156 - x124*x155 + x14*x95 -
            x142*x79 + x151*x79 + x151*x91 - x152 + x153*x70 + x157*x158 + x159*x92 - x161*x47 +
            x162*x163 - x5*x81)
    x165 = 2*x51
    x166 = kn*s
    x167 = x116*x41
    x168 = o0*x2
    x169 = kn*x110
    x170 = C1[4]*x98
    x171 = kb*x169
    x172 = C2[4]*al0
    x173 = 8*C2[4]
    x174 = kn*x50
    x175 = x12*x48
    x176 = x23*x79
    x177 = x121*x48
    x178 = th*x86
    x179 = 8*C2[5]
    x180 = 4*x37
    x181 = 2*x40
    x182 = 2*C1[5]
    x183 = (1/2)*x133
    x184 = 2*x156
    x185 = (1/4)*x20
    x186 = x17*x185
    x187 = C2[0]*rr
    x188 = x185*x60
    x189 = x121*x14
    x190 = C2[4]*x70
    x191 = rr*x14
    x192 = x12*x14
    x193 = (2/3)*x135
    x194 = 12*x11
    x195 = C2[5]*x194
    x196 = 10*C1[7]
    x197 = x14*x30
    x198 = 3*C1[5]
    x199 = 2*rr
    x200 = x14*x199
    x201 = x30*x42
    x202 = 48*C2[6]
    x203 = x110*x86
    x204 = 2*C1[4]
    x205 = s**5
    x206 = th*x57
    x207 = x205*x206
    x208 = C1[0]*sd
    x209 = th*x1
    fV0 = (al1*x0 + o0*x5 + o1*x27 - th*x16 - th*x18 - th*x21*x28 + th*x22 - x0*x9 + x1*x2 + x1*x7
           + x10*x9 - x13*x14 - x2*x25 + x21*x35 - x31*x43 - x33 + 3*x37*x42 - x39 - x4 + x40*x41)
    fV1 = (al2*x47 + kb*x59 - o0*x27 + o1*x5 + o2*x54 - 4*o2*x55 + x0*x49 - x10*x49 + x25*x44 +
           x3*x44 + x3*x50 - x34*x56*x57 - x45 - x46 + x47*x53 - x52)
    fV2 = (C1[0]*x19*x20 + 2*C1[2]*x19*x20 - C1[2]*x64 + 4*C1[3]*kn*o1*x11 + 4*C1[3]*kn*s*sd*th +
           2*C1[3]*o1*sd*th + 4*C1[3]*x29*x30 + 2*C1[4]*x30*x36 - th*x0*x65 - th*x4 - x0*x60 -
           2*x22 - 6*x40 - x61 - x62 - x63 - x67*x9 - x71)
    fO0 = (4*C1[6]*x112 + C2[1]*x76 + C2[1]*x77 - C2[3]*x97 + 12*C2[4]*x105*x24 + C2[4]*x97 -
           80*C2[6]*x112 + al0*x72 - al0*x74 + al0*x90 - kb*x132 - o2*x100 - x1*x81 - x101*x78 +
           x103*x86 + x104*x53 + x106*x47 - x108*x109 + x108*x92 + x112*x124 - x114*x115 +
           x116*x117 - x118*x120 + x120*x126 - x123*x53 - x128*x73 + x128*x88 - x129*x26 -
           x130*x51 + x25*x81 + x3*x81 - x48*x73 + x53*x89 - x73*x87 + x76 + x78*x79 + x78*x91 -
           x82 + x83*x84 - x84*x85 - x85*x93 - x86*x92 - x86*x95 - x86*x99 + x87*x88 + x93*x94)
    fO1 = (C1[2]*x11*x65 + C1[2]*x134 - C1[4]*x141 - C1[5]*x143 + o1*x59 - o2*x69 - th*x149*x2 +
           x0*x145 + x133 + x135 - 2*x136 + 2*x138 + x140 - x142*x91 - 4*x144 - x146 + x147 +
           4*x148 + x150*x42*x98 + x164 - x68*x9)
    fO2 = (C1[3]*x44*x58 + C1[4]*al0*x121 - C1[4]*x169*x80 + 10*C1[5]*x171 + C2[3]*x34*x77 +
           C2[4]*x122*x75 - 40*C2[5]*x171 + al0*x89 + al2*x13 + al2*x72 + al2*x74 - al2*x90 +
           6*kb*x131*x23 - o0*x100 + o0*x166*x88 - o1*x113 + 2*sd*x5 + x0*x106 - x10*x165 +
           x103*x119 - x104*x75 + x105*x3*x34 + x105*x54 + x109*x174 + x113*x166 + x114*x127 +
           x115*x51*x73 + x116*x127*x88 - x116*x130 - x117*x51 + x118*x178 - x119*x170 - x119*x92
           - x119*x99 - x122*x172 - x126*x178 - x129*x55 - x149*x50 - x158*x175 - x165*x83 +
           x165*x85 - x167*x85 + x167*x94 + x168*x68 + x171*x173 + x173*x177 - x174*x92 + x175*x42
           - x176*x80 - x177*x179 + x30*x43*x86 - x34*x82 - x35*x77 + x47*x84 + x53*x74 - x67*x84
           - x75*x89)
    fD0 = (C1[1]*x161 - C1[2]*x161 + C1[4]*x64 - C2[4]*x180 + C2[5]*x180 - al1*x67 - kb*x113 +
           (1/3)*s*x156 - s*x190*x41 - th*x191*x28 - x0*x17 - x0*x184 + x10*x184 - x101*x150 -
           x127*x152 + x127*x183 + x127*x193 + x130*x70 - x131*x14*x34 + x150*x153 + x150*x79 -
           x150*x88 + x156*x83 - x156*x85 + x158*x192 + x159*x89 + x16 + x160*x91 + x162*x70 +
           x17*x83 - x17*x85 - x173*x189 + x179*x189 + x18 - x181 + x182*x31 - x182*x37 -
           x186*x187 + x186*x88 + x187*x188 - x188*x88 + x191*x35 - x192*x42 - x2*x55 + 2*x38 -
           x60*x83 + x60*x85 - x61 + x67*x70 + x71)
    fD1 = (s*(-C1[4]*x137 + C1[5]*x11*x9 + C1[5]*x139 - 6*C1[5]*x197 - 3*C1[6]*x143 -
           C1[6]*x154*x98 + 7*C1[7]*x143 + C2[5]*x122*x156 - 48*C2[7]*x143 + x10*x200 + x104*x15 -
           x11*x151*x198 - x121*x15*x198 + x125*x197 + x131*x142 - x131*x151 + x136 + x138 - x140
           - x141*x196 - x142*x195 + 6*x144 - x145*x66 + x146 - x147 - x148 + x151*x195 +
           x155*x202 - x157*x42 + x160*x201 + x161*x67 - x163*x41*x94 + x164 + x183 - x190*x194 +
           x193 - x200*x85 + x65*x68 - x68*x70 + x70*x79 + 3*x70*x91))
    fD2 = (4*C1[2]*kb*rr*s*sd + 2*C1[2]*kn*o2*rr*x11 + 2*C1[2]*o0*rr*sd + 2*C1[2]*o2*rr*sd*th +
           2*C1[3]*al2*rr*s*th + 2*C1[3]*kn*o0*rr*th*x11 + 2*C1[3]*o0*sd*x11 + C1[4]*al0*x30 +
           12*C1[5]*kb*kn*rr*th*x30 + 2*C1[5]*kb*sd*x30 + 6*C1[5]*kn*o2*x110 +
           2*C1[5]*o2*sd*th*x11 - C1[5]*x107*x111 + 2*C1[6]*kb*kn*th*x205 + 4*C1[6]*kn*o0*th*x110
           + C2[1]*o0*rr*sd + C2[2]*al0*rr*s + 2*C2[3]*kb*rr*s*sd + 2*C2[3]*kn*o2*rr*x11 +
           2*C2[3]*o2*rr*sd*th + 8*C2[4]*kb*kn*rr*th*x30 + 8*C2[4]*kb*sd*x30 +
           4*C2[4]*kn*o0*rr*th*x11 + 8*C2[4]*kn*o2*x110 + 4*C2[4]*o0*sd*x11 + 4*C2[4]*o1*o2*x30 +
           8*C2[4]*o2*sd*th*x11 + 8*C2[5]*al2*th*x30 + 16*C2[5]*kn*o0*th*x110 +
           8*C2[5]*o0*o1*th*x30 - 32*C2[6]*x207 + 160*C2[7]*kb*kn*th*x205 + (1/2)*o0*rr*sd -
           o0*x132 - 2*o2*x176 - o2*x199*x55 - rr*x170*x206 - rr*x26*x44 - rr*x45 - rr*x52 -
           th*x105*x125*x58 - th*x109*x168 - 4*x10*x77 - x111*x119*x202 - x116*x153 - x116*x79 -
           x12*x158*x51 - x121*x179*x51 - x125*x203 - x165*x89 - x168*x201 - x172*x98 -
           x179*x30*x48 - x182*x30*x78 - x196*x207 - x199*x46 - x199*x78*x85 - x203*x204 - x49*x56
           - x56*x75 - x75*x92 - 2*x77*x83 - x84*x91)
    H10 = C1[0]*th*x21 - th*x181 - th*x62 - th*x63 + x208*x7 + 2*x33 + 2*x39
    Wd10 = kb*(C1[2]*kn*th*x11 - sd - x208 - 2*x25)
    H11 = kb*x6*(x1 + x204*x24 - x25)
    Wd11 = C1[3]*x121*x36 + x65
    H12 = -C1[1]*x31 + 2*C1[2]*x29*x30 - C1[2]*x37 - th**2*x22 - x209*x7 - 2*x32 + x63
    Wd12 = kb*(C1[1]*x23 + x209 - x54)
    return (fV0, fV1, fV2, fO0, fO1, fO2, fD0, fD1, fD2, H10, Wd10, H11, Wd11, H12, Wd12)


@njit(cache=True, inline="always", error_model="numpy")
def section_rates_bilinear(s, th, rr, sd, kn, kb, o0, o1, o2, sdy, kny, kby, oy0, oy1, oy2,
                           al0, al1, al2, C1, C2):
    """:func:`section_rates` as the bilinear form of ``C(q, x) y`` (generated from the same
    derivation): rates ``x`` = ``(sd, kn, kb)``, base angular velocity ``o``; ``y`` =
    ``(sdy, kny, kby)``, ``oy``; ``al = Jwdot(x) y`` of the base. The point terms are
    ``Jdot(x) y = alpha x d + Omega_y x (Omega_x x d) + Omega_x x delta_y + Omega_y x delta_x +
    d2d/dq2 [x, y]`` and the rotary ``I Jwdot(x) y + omega_x x I omega_y`` (the matrix ``C`` of
    :func:`._spatial_kernels.section_integrals`); ``y = x`` gives :func:`section_rates`."""
    x0 = o1*sdy
    x1 = oy1*sd
    x2 = C1[2]*s
    x3 = C1[2]*x0
    x4 = C1[2]*x1
    x5 = kn*sdy
    x6 = C1[1]*s
    x7 = x5*x6
    x8 = kny*sd
    x9 = x6*x8
    x10 = oy2*x2
    x11 = 2*x2
    x12 = C1[3]*s
    x13 = 2*x12
    x14 = o1*oy1
    x15 = x12*x14
    x16 = o2*oy2
    x17 = x12*x16
    x18 = s**2
    x19 = C1[3]*x18
    x20 = kb*oy2
    x21 = kby*x19
    x22 = 1/s
    x23 = sd*sdy
    x24 = x22*x23
    x25 = C1[1]*x24
    x26 = C1[2]*th
    x27 = 2*x24
    x28 = C1[3]*th
    x29 = s**3
    x30 = kn*x29
    x31 = kny*x30
    x32 = x28*x31
    x33 = kn*oy1
    x34 = x19*x33
    x35 = kny*o1
    x36 = x19*x35
    x37 = kb*kby
    x38 = C1[4]*x29
    x39 = th*x38
    x40 = x37*x39
    x41 = kn*kny
    x42 = x39*x41
    x43 = C1[4]*x18
    x44 = x33*x43
    x45 = 2*th
    x46 = x35*x43
    x47 = th*x37
    x48 = C1[5]*x29
    x49 = 3*x48
    x50 = C1[5]*th
    x51 = o0*sdy
    x52 = oy0*sd
    x53 = C1[2]*x52
    x54 = C1[1]*x51
    x55 = al0*x2
    x56 = kb*sdy
    x57 = kby*sd
    x58 = o1*x10
    x59 = o2*sdy
    x60 = oy2*sd
    x61 = x26*x60
    x62 = al2*th
    x63 = x12*x56
    x64 = x12*x57
    x65 = x28*x59
    x66 = th*x12
    x67 = o1*oy0
    x68 = x66*x67
    x69 = C1[2]*x18
    x70 = kn*oy2
    x71 = x69*x70
    x72 = kny*x69
    x73 = 2*x19
    x74 = kny*o2
    x75 = th*x19
    x76 = kn*oy0
    x77 = x75*x76
    x78 = kny*o0
    x79 = kb*kny
    x80 = x39*x79
    x81 = kby*kn
    x82 = x39*x81
    x83 = 2*x43
    x84 = th*x83
    x85 = th*x79
    x86 = kby*x30
    x87 = 3*x50
    x88 = o0*oy0
    x89 = x14*x2
    x90 = C1[3]*x29
    x91 = x37*x90
    x92 = x38*x41
    x93 = th*x2
    x94 = C1[4]*th
    x95 = s*x94
    x96 = 2*x95
    x97 = al1*th
    x98 = kb*oy0
    x99 = o2*oy0
    x100 = -o0*x21 + x12*x97 - x19*x98 - x66*x99
    x101 = (3/2)*rr
    x102 = (1/2)*rr
    x103 = C2[1]*x102
    x104 = rr*x56
    x105 = (3/4)*rr
    x106 = oy2*x101
    x107 = oy1*rr
    x108 = C1[1]*x56
    x109 = C2[2]*rr
    x110 = C2[2]*s
    x111 = C1[1]*x57
    x112 = 3*rr
    x113 = C1[2]*x112
    x114 = (1/2)*x104
    x115 = o1*oy2
    x116 = C2[2]*x102
    x117 = C2[3]*s
    x118 = s*x105
    x119 = (5/4)*rr
    x120 = s*x119
    x121 = th*x67
    x122 = al0*x18
    x123 = 2*C2[3]
    x124 = s*x103
    x125 = x102*x110
    x126 = s*th
    x127 = x123*x126
    x128 = 2*C2[4]
    x129 = x126*x128
    x130 = s*x109
    x131 = th*x76
    x132 = th*x78
    x133 = x38*x70
    x134 = o2*x38
    x135 = kny*x134
    x136 = x123*x18
    x137 = x123*x29
    x138 = 4*C2[4]
    x139 = x138*x18
    x140 = x18*x56
    x141 = x18*x57
    x142 = 6*C2[4]
    x143 = x29*x70
    x144 = x142*x29
    x145 = kb*x107
    x146 = kby*o1
    x147 = rr*x117
    x148 = s**4
    x149 = x148*x79
    x150 = C1[6]*x45
    x151 = x148*x81
    x152 = (1/4)*rr*x22
    x153 = C2[0]*x152
    x154 = C2[1]*x152
    x155 = oy0*x30
    x156 = th*x138
    x157 = x138*x29
    x158 = 8*C2[5]
    x159 = th*x149
    x160 = th*x151
    x161 = 12*C2[5]
    x162 = th*x161
    x163 = x161*x29
    x164 = 40*C2[6]
    x165 = th*x22
    x166 = x165*x59
    x167 = x165*x60
    x168 = x75*x79
    x169 = th*x21
    x170 = kn*x169
    x171 = th*x43
    x172 = rr*x171
    x173 = rr*x136
    x174 = th*x81
    x175 = x142*x18
    x176 = rr*x85
    x177 = x18*x81
    x178 = al1*rr
    x179 = al1*x18
    x180 = C1[3]*x179
    x181 = oy0*x101
    x182 = x0*x12
    x183 = x1*x12
    x184 = x23*x28
    x185 = x5*x83
    x186 = x8*x83
    x187 = 2*x23
    x188 = x187*x94
    x189 = x148*x41
    x190 = th*x88
    x191 = C1[5]*x148
    x192 = th*x189
    x193 = C1[6]*x192
    x194 = 2*x48
    x195 = th*x194
    x196 = kby*o0
    x197 = th*x49
    x198 = x189*x50
    x199 = kby*o2
    x200 = o0*oy2
    x201 = x103*x200
    x202 = x103*x99
    x203 = th*x16
    x204 = th*x158*x29
    x205 = x112*x2
    x206 = x148*x47
    x207 = 16*C2[6]
    x208 = rr*x98
    x209 = rr*x47
    x210 = x112*x196
    x211 = rr*x196
    x212 = (kb*rr*x10 + kby*x134 - x109*x190 + x109*x203 + x127*x208 + x127*x211 + x130*x199 +
            x130*x20 + x136*x200 + x136*x99 + x139*x190 - x139*x203 - x139*x209 - x157*x199 -
            x157*x20 - x196*x204 - x199*x205 + x20*x38 - x201 - x202 + x203*x43 - x204*x98 +
            x206*x207 + x208*x66 + x209*x83 - x210*x66)
    x213 = C2[3]*th
    x214 = rr*x213
    x215 = x112*x57
    x216 = th*x109
    x217 = th*x70
    x218 = th*x74
    x219 = C1[4]*x148
    x220 = 2*x38
    x221 = 5*x191
    x222 = 20*C2[5]
    x223 = kb*x72
    x224 = x69*x81
    x225 = x109*x18
    x226 = C2[3]*x112
    x227 = th*x139
    x228 = 4*C2[5]
    x229 = th*x228
    x230 = x105*x52
    x231 = x116*x51
    x232 = x116*x52
    x233 = (1/2)*x178
    x234 = C1[4]*s
    x235 = x128*x18
    x236 = 2*C1[5]
    x237 = x29*x37
    x238 = (1/3)*rr
    x239 = rr*x20
    x240 = x18*x50
    x241 = x112*x199
    x242 = rr*x37
    x243 = x18*x229
    x244 = x105*x200
    x245 = x238*x5
    x246 = x238*x8
    x247 = x105*x99
    x248 = x116*x200
    x249 = x116*x99
    x250 = x18*x236
    x251 = th*x48
    x252 = C2[3]*rr
    x253 = x161*x18
    x254 = x150*x29
    x255 = 24*C2[6]
    x256 = th*x255*x29
    x257 = 2*rr
    x258 = rr*s*x123
    x259 = x228*x29
    x260 = x148*x161
    x261 = th*x191
    x262 = s**5
    x263 = 5*C1[7]
    x264 = x207*x262
    x265 = x148*x255
    x266 = C1[0]*s
    fV0 = (C1[1]*x0 + C1[1]*x1 + al1*x2 + o0*x10 - o2*x21 - th*x15 - th*x17 + th*x25 - th*x34 -
           th*x36 - x11*x5 - x11*x8 + x13*x5 + x13*x8 - x19*x20 - x26*x27 + x27*x28 - x3 -
           6*x31*x50 - x32 - x4 - x40 + 4*x42 + x44*x45 + x45*x46 + x47*x49 + x7 + x9)
    fV1 = (-C1[1]*x52 + C1[2]*x51 + o2*x72 + x12*x62 + x2*x56 + x2*x57 + x26*x59 - x28*x60 +
           x49*x85 + x53 - x54 - x55 + x58 + x61 - x63 - x64 - x65 + x68 - x70*x73 + x71 - x73*x74
           + x75*x78 - x76*x84 + x77 - x78*x84 - x80 - x82 + x86*x87)
    fV2 = (C1[0]*sd*sdy*x22 + 2*C1[2]*sd*sdy*x22 - C1[2]*x31 + 4*C1[3]*kn*kny*x29 +
           2*C1[3]*kn*oy1*x18 + 2*C1[3]*kn*s*sdy*th + 2*C1[3]*kny*o1*x18 + 2*C1[3]*kny*s*sd*th +
           C1[3]*o1*sdy*th + C1[3]*oy1*sd*th + 2*C1[4]*kb*kby*x29 - o1*x72 - th*x3 - th*x4 - x100
           - x2*x88 - 2*x25 - x33*x69 - x5*x93 - x5*x96 - x8*x93 - x8*x96 - x89 - x91 - 6*x92)
    fO0 = (-C1[2]*x104 + C2[1]*x114 - C2[2]*x114 + al0*x101 - al0*x103 + o1*x106 - o2*x107 +
           rr*th*x142*x177 + rr*x108 - rr*x168 + x103*x115 + x103*x166 + x103*x167 + x103*x57 -
           5/4*x104 + x105*x167 + x105*x57 + x109*x121 + x109*x62 + x110*x51 + x110*x52 -
           x111*x112 + x112*x146*x66 + x112*x170 + x113*x57 - x115*x136 - x116*x166 - x116*x167 -
           x116*x57 - x117*x51 - x117*x52 + x118*x70 - x119*x166 - x120*x74 - x121*x139 + x121*x43
           + x122*x123 + x124*x70 + x124*x74 - x125*x70 - x125*x74 - x127*x59 - x127*x60 +
           x128*x140 + x128*x141 + x129*x59 + x129*x60 + x130*x131 + x130*x132 - x131*x147 -
           x132*x147 - x132*x157 + x132*x163 - x133 - x135 - x136*x56 - x136*x57 - x137*x70 -
           x137*x74 - x139*x62 + x142*x143 + x144*x74 - x145*x66 + x149*x150 + x150*x151 -
           x153*x51 - x153*x52 + x154*x51 + x154*x52 - x155*x156 + x155*x162 + x158*x159 +
           x158*x160 - x159*x164 - x160*x164 - x172*x79 - 5*x172*x81 - x173*x174 - x173*x85 +
           x175*x176 + x43*x62)
    fO1 = (-o0*x106 + o2*x181 + oy1*x30*x87 + x0*x2 + x1*x2 + x102*x5 + x102*x8 + x178 + 2*x180 -
           x182 - x183 - 2*x184 + x185 + x186 + x188 - x189*x94 - x190*x43 - x191*x47 - 4*x193 +
           x195*x196 + x195*x98 + x197*x35 + 4*x198 + x212 + x23*x26 - x33*x39 - x35*x39 + x5*x69
           - x5*x73 + x69*x8 - x73*x8 - x73*x99)
    fO2 = (C1[3]*x155 - C2[2]*th*x104 + al0*th*x109 + al2*x101 + al2*x103 - al2*x136 + al2*x73 -
           5*kn*rr*x21 + o0*x107 - o1*x181 - rr*x19*x79 - rr*x223 + sd*x10 - th*x133 - th*x135 +
           x103*x165*x51 + x103*x165*x52 + x103*x67 + x104*x213 - x104*x26 + x104*x28 - x109*x177
           - x110*x59 - x110*x60 + x112*x224 - x115*x171 - x115*x216 + x115*x227 + x117*x59 +
           x117*x60 - x118*x76 + x119*x165*x51 - x12*x59 - x12*x60 + x120*x78 - x122*x156 +
           x122*x94 - x123*x155 + x124*x76 + x124*x78 - x125*x76 - x125*x78 - x127*x51 - x127*x52
           + x129*x51 + x129*x52 - x130*x217 - x130*x218 - x136*x67 - x137*x78 + x138*x149 +
           x138*x151 - x140*x229 + x140*x50 - x141*x229 + x141*x50 + x142*x155 - x143*x162 +
           x144*x78 - x145*x2 + x146*x205 + x147*x217 + x147*x218 - x149*x222 - x151*x222 +
           x153*x59 + x153*x60 - x154*x59 - x154*x60 + x157*x217 + x157*x218 - x163*x218 -
           x165*x230 - x165*x231 - x165*x232 - x171*x56 - x171*x57 + x177*x226 + x18*x226*x79 +
           x197*x70 + x197*x74 + x2*x59 + x214*x57 + x215*x26 - x215*x28 - x216*x57 - x219*x79 -
           x219*x81 - x220*x76 - x220*x78 + x221*x79 + x221*x81 - x225*x79 + x227*x56 + x227*x57 +
           x51*x66 - x51*x95 + x52*x66 - x52*x95 + x67*x73 + x78*x90)
    fD0 = (-C1[1]*x208 + C1[1]*x210 + C1[2]*x208 - o2*x10 + s*x238*x37 + x100 - x103*x196 -
           x103*x98 + x105*x98 - x11*x242 + x110*x16 - x110*x88 - x113*x196 + x116*x196 + x116*x98
           - x117*x16 + x117*x88 - x119*x196 + x127*x200 + x127*x99 - x129*x200 - x129*x99 +
           x13*x242 + x130*x37 + x136*x196 + x136*x98 - x147*x37 + x15 - x153*x16 + x153*x88 +
           x154*x16 - x154*x88 - x157*x37 - x165*x201 - x165*x202 + x165*x233 - x165*x244 +
           x165*x245 + x165*x246 + x165*x247 + x165*x248 + x165*x249 + x17 + x171*x199 + x171*x20
           - x194*x37 - x196*x235 + x196*x43 - x199*x214 + x199*x216 - x199*x227 - x199*x240 +
           x199*x243 - x20*x214 + x20*x216 - x20*x227 - x20*x240 + x20*x243 + x220*x37 + x228*x237
           - x234*x97 - x235*x98 + x236*x31 + x239*x26 - x239*x28 - x241*x26 + x241*x28 - x34 -
           x36 + x43*x98 + x44 + x46 - x89 - 2*x92 + x95*x99)
    fD1 = (s*(-C1[4]*x179 - 3*C1[5]*x18*x203 - 3*C1[6]*x206 - 10*C1[7]*x192 + 7*C1[7]*x206 -
           48*C2[7]*x206 - x0*x234 - x1*x234 - x117*x239 - x12*x239 + x12*x241 - x129*x208 -
           x129*x211 + x14*x171 - 3*x14*x240 - x147*x199 + x163*x199 + x163*x20 - x175*x200 -
           x175*x99 + x18*x209*x228 + x180 + x182 + x183 + x184 - x185 - x186 + x187*x50 - x188 +
           x19*x5 + x19*x8 - x19*x99 + x190*x252 - x190*x253 + 6*x193 + x196*x251 - x196*x254 +
           x196*x256 - x198 - x199*x49 - x20*x49 + x200*x43 - x203*x252 + x203*x253 - x208*x95 -
           x209*x250 + x210*x95 + x212 + x233 - x244 + x245 + x246 + x247 + x248 + x249 + x250*x5
           + x250*x8 + x251*x98 - x254*x98 + x256*x98 + x83*x99))
    fD2 = (C1[1]*oy0*rr*sd + 2*C1[2]*kb*rr*s*sdy + 2*C1[2]*kby*rr*s*sd + 3*C1[2]*kny*o2*rr*x18 +
           3*C1[2]*o0*rr*sdy + C1[2]*o2*oy1*rr*s + 3*C1[2]*o2*rr*sdy*th + 2*C1[3]*al2*rr*s*th +
           C1[3]*kn*oy2*rr*x18 + 3*C1[3]*kny*o0*rr*th*x18 + C1[3]*o0*oy1*rr*s*th +
           C1[3]*o0*sdy*x18 + C1[3]*oy0*sd*x18 + C1[3]*oy2*rr*sd*th + C1[4]*al0*x29 +
           C1[4]*kn*oy0*rr*th*x18 + 6*C1[5]*kb*kny*rr*th*x29 + C1[5]*kb*sdy*x29 +
           6*C1[5]*kby*kn*rr*th*x29 + C1[5]*kby*sd*x29 + 3*C1[5]*kn*oy2*x148 + 3*C1[5]*kny*o2*x148
           + C1[5]*o2*sdy*th*x18 + C1[5]*oy2*sd*th*x18 + C1[6]*kb*kny*th*x262 +
           C1[6]*kby*kn*th*x262 + 2*C1[6]*kn*oy0*th*x148 + 2*C1[6]*kny*o0*th*x148 +
           (1/2)*C2[1]*o0*rr*sdy + (1/2)*C2[1]*oy0*rr*sd + C2[2]*al0*rr*s + C2[3]*kb*rr*s*sdy +
           C2[3]*kby*rr*s*sd + C2[3]*kn*oy2*rr*x18 + C2[3]*kny*o2*rr*x18 + C2[3]*o2*rr*sdy*th +
           C2[3]*oy2*rr*sd*th + 4*C2[4]*kb*kny*rr*th*x29 + 4*C2[4]*kb*sdy*x29 +
           4*C2[4]*kby*kn*rr*th*x29 + 4*C2[4]*kby*sd*x29 + 2*C2[4]*kn*oy0*rr*th*x18 +
           4*C2[4]*kn*oy2*x148 + 2*C2[4]*kny*o0*rr*th*x18 + 4*C2[4]*kny*o2*x148 +
           2*C2[4]*o0*sdy*x18 + 4*C2[4]*o1*oy2*x29 + 4*C2[4]*o2*sdy*th*x18 + 2*C2[4]*oy0*sd*x18 +
           4*C2[4]*oy2*sd*th*x18 + 8*C2[5]*al2*th*x29 + 8*C2[5]*kn*oy0*th*x148 +
           8*C2[5]*kny*o0*th*x148 + 8*C2[5]*o1*oy0*th*x29 + 80*C2[7]*kb*kny*th*x262 +
           80*C2[7]*kby*kn*th*x262 - al0*x157 + (5/4)*o0*rr*sdy - rr*x162*x86 - rr*x53 - rr*x58 -
           rr*x61 - rr*x68 - rr*x71 - rr*x77 - x104*x110 - x112*x171*x78 - x112*x19*x74 - x112*x54
           - x112*x65 - x115*x130 - x115*x38 - x121*x194 - x121*x258 - x130*x57 - x131*x173 -
           x131*x265 - x132*x173 - x132*x265 - x136*x51 - x136*x52 - x163*x176 - x171*x59 -
           x171*x60 - x174*x262*x263 - x174*x264 - x194*x62 - x216*x59 - x216*x60 - x219*x70 -
           x219*x74 - x225*x70 - x225*x74 - x230 - x231 - x232 - x243*x59 - x243*x60 - x257*x55 -
           x257*x63 - x257*x64 - x257*x80 - x257*x82 - x258*x62 - x259*x56 - x259*x57 - x260*x70 -
           x260*x74 - x261*x76 - x261*x78 - x262*x263*x85 - x264*x85 - x38*x56 - x38*x57 - x43*x51
           - x43*x52)
    H10 = C1[0]*th*x24 - x237*x28 - x26*x31 + x266*x5 + x266*x8 + 2*x32 + 2*x40 - 2*x42
    Wd10 = -C1[0]*x57 + C1[2]*kby*kn*th*x18 - x168 - x170 - x56
    H11 = s*(x108 + x111 - x168 - x170 + x174*x83 + x83*x85)
    Wd11 = kb*x169 + x5 + x8
    H12 = (-C1[1]*x31 + 2*C1[2]*kn*kny*x29 - C1[2]*x237 - 2*C1[3]*x31 - th**2*x25 - th*x7 - th*x9
           + x91)
    Wd12 = C1[1]*x177 + th*x111 - x223 - x224
    return (fV0, fV1, fV2, fO0, fO1, fO2, fD0, fD1, fD2, H10, Wd10, H11, Wd11, H12, Wd12)


@njit(cache=True, inline="always", error_model="numpy")
def _to_bend(J, col, c, sn) -> None:
    """Column ``col`` of ``J (3, .)`` turned by ``Rz(-Phi)`` (``c, sn = cos, sin Phi``)."""
    x = J[0, col]
    y = J[1, col]
    J[0, col] = c * x + sn * y
    J[1, col] = c * y - sn * x


@njit(cache=True, inline="always", error_model="numpy")
def _to_tip(J, col, c, sn, ct, st) -> None:
    """Column ``col`` of ``J (3, .)`` from bending-frame to tip-frame components:
    ``Rz(Phi) Ry(-th)`` (``ct, st = cos, sin th``)."""
    x = ct * J[0, col] - st * J[2, col]
    y = J[1, col]
    J[2, col] = st * J[0, col] + ct * J[2, col]
    J[0, col] = c * x - sn * y
    J[1, col] = sn * x + c * y


@njit(cache=True, inline="always", error_model="numpy")
def sweep(q: np.ndarray, x: np.ndarray, y: np.ndarray, pk: np.ndarray, mode: int,
          M: np.ndarray, h: np.ndarray, G: np.ndarray, JV: np.ndarray, JO: np.ndarray,
          F: np.ndarray) -> float:
    """One pass base -> tip over the sections.

    ``mode`` 0: ``M`` and ``h = C(q, x) x + G + B + E + D x`` (all but ``M qdd``; ``y``
    unused); 1: ``M``, ``h = C(q, x) x`` and ``G`` apart; 2: only ``h = C(q, x) y`` (the
    bilinear form, :func:`section_rates_bilinear`). Returns the gravitational potential
    (modes 0 and 1).

    ``JV, JO (3, 3n)`` are workspace: the Jacobians of the section base's velocity and angular
    velocity in its base frame (columns ``< 3i``); ``F (3, 4)`` the base's angular velocity
    ``Omega_x``, its bias accelerations ``A = Jdot(x) y``, ``alpha = Jwdot(x) y`` and
    ``Omega_y`` (columns), carried along and turned into each section's bending frame.
    Section ``i`` adds ``m Phi^T S Phi`` to ``M`` and ``m Phi^T f`` to ``h``, with
    ``Phi`` its body-rate Jacobian and ``S``, ``f`` from :func:`section_geometry`,
    :func:`section_rates`."""
    ndof = q.shape[0]
    n = ndof // 3
    want_M = mode < 2
    for r in range(ndof):
        h[r] = 0.0
        if mode == 1:
            G[r] = 0.0
        if want_M:
            for c in range(ndof):
                M[r, c] = 0.0
    if mode < 2:
        y = x
    for a in range(3):
        for b in range(4):
            F[a, b] = 0.0
    gx, gy, gz = pk[0, P_GX], pk[0, P_GY], pk[0, P_GZ]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    p0, p1, p2 = 0.0, 0.0, 0.0
    v_grav = 0.0
    for i in range(n):
        own = 3 * i
        s = q[own]
        kx = q[own + 1]
        ky = q[own + 2]
        k = math.hypot(kx, ky)
        if k > 0.0:
            c = kx / k
            sn = ky / k
        else:
            c = 1.0  # type: ignore[assignment]
            sn = 0.0
        th = s * k
        sd = x[own]
        kn = c * x[own + 1] + sn * x[own + 2]
        kb = c * x[own + 2] - sn * x[own + 1]
        sdy = y[own]
        kny = c * y[own + 1] + sn * y[own + 2]
        kby = c * y[own + 2] - sn * y[own + 1]
        m = pk[i, P_MASS]
        rr = pk[i, P_ROT]
        C1 = stumpff9(th * th)
        C2 = stumpff9(4.0 * th * th)
        (Id0, ID00, ID01, ID12, Id2, ID20, ID21, SOO00, SOO02, SOO11, SOO22, SOD10, SOD11, SOD02,
         SOD22, SDD00, SDD01, SDD11, SDD22, d10, D100, D101, W102, W110, W111, D112, d12, D120,
         D121, W122) = section_geometry(s, th, rr, C1, C2)
        # ------------------------------------------------ into the bending frame
        for col in range(own):
            _to_bend(JV, col, c, sn)
            _to_bend(JO, col, c, sn)
        for col in range(4):
            _to_bend(F, col, c, sn)
        o0, o1, o2 = F[0, 0], F[1, 0], F[2, 0]
        oy0, oy1, oy2 = F[0, 3], F[1, 3], F[2, 3]
        A0, A1, A2 = F[0, 1], F[1, 1], F[2, 1]
        al0, al1, al2 = F[0, 2], F[1, 2], F[2, 2]
        # world axes of the bending frame (columns of R Rz(Phi)) and gravity in it
        b00, b10, b20 = c * r00 + sn * r01, c * r10 + sn * r11, c * r20 + sn * r21
        b01, b11, b21 = c * r01 - sn * r00, c * r11 - sn * r10, c * r21 - sn * r20
        b02, b12, b22 = r02, r12, r22
        g0 = b00 * gx + b10 * gy + b20 * gz
        g1 = b01 * gx + b11 * gy + b21 * gz
        g2 = b02 * gx + b12 * gy + b22 * gz
        # own columns in the body rates (sd, kn, kb):
        # e0 = (1, 0, 0), e1 = (0, c, -sn), e2 = (0, sn, c)
        # ID e_j, SOD e_j
        if want_M:
            u0v0, u0v1, u0v2 = ID00, 0.0, ID20
            u1v0, u1v1, u1v2 = c * ID01, -sn * ID12, c * ID21
            u2v0, u2v1, u2v2 = sn * ID01, c * ID12, sn * ID21
            u0w0, u0w1, u0w2 = 0.0, SOD10, 0.0
            u1w0, u1w1, u1w2 = -sn * SOD02, c * SOD11, -sn * SOD22
            u2w0, u2w1, u2w2 = c * SOD02, sn * SOD11, c * SOD22
            for c2 in range(own):
                v0, v1, v2 = JV[0, c2], JV[1, c2], JV[2, c2]
                w0, w1, w2 = JO[0, c2], JO[1, c2], JO[2, c2]
                tv0 = v0 + w1 * Id2
                tv1 = v1 + w2 * Id0 - w0 * Id2
                tv2 = v2 - w1 * Id0
                tw0 = -Id2 * v1 + SOO00 * w0 + SOO02 * w2
                tw1 = Id2 * v0 - Id0 * v2 + SOO11 * w1
                tw2 = Id0 * v1 + SOO02 * w0 + SOO22 * w2
                for c1 in range(c2 + 1):
                    M[c1, c2] += m * (JV[0, c1] * tv0 + JV[1, c1] * tv1 + JV[2, c1] * tv2
                                      + JO[0, c1] * tw0 + JO[1, c1] * tw1 + JO[2, c1] * tw2)
                M[c2, own] += m * (v0 * u0v0 + v1 * u0v1 + v2 * u0v2
                                   + w0 * u0w0 + w1 * u0w1 + w2 * u0w2)
                M[c2, own + 1] += m * (v0 * u1v0 + v1 * u1v1 + v2 * u1v2
                                       + w0 * u1w0 + w1 * u1w1 + w2 * u1w2)
                M[c2, own + 2] += m * (v0 * u2v0 + v1 * u2v1 + v2 * u2v2
                                       + w0 * u2w0 + w1 * u2w1 + w2 * u2w2)
            M[own, own] += m * SDD00
            M[own, own + 1] += m * c * SDD01
            M[own, own + 2] += m * sn * SDD01
            M[own + 1, own + 1] += m * (c * c * SDD11 + sn * sn * SDD22)
            M[own + 1, own + 2] += m * c * sn * (SDD11 - SDD22)
            M[own + 2, own + 2] += m * (sn * sn * SDD11 + c * c * SDD22)
        # ------------------------------------------------ velocity products (and gravity)
        if mode < 2:
            (fV0, fV1, fV2, fO0, fO1, fO2, fD0, fD1, fD2, H10, Wd10, H11, Wd11, H12,
             Wd12) = section_rates(s, th, rr, sd, kn, kb, o0, o1, o2, al0, al1, al2, C1, C2)
        else:
            (fV0, fV1, fV2, fO0, fO1, fO2, fD0, fD1, fD2, H10, Wd10, H11, Wd11, H12,
             Wd12) = section_rates_bilinear(s, th, rr, sd, kn, kb, o0, o1, o2, sdy, kny, kby,
                                            oy0, oy1, oy2, al0, al1, al2, C1, C2)
        if mode == 0:  # gravity folded in: a uniform field -g
            a0, a1, a2 = A0 - g0, A1 - g1, A2 - g2
        else:
            a0, a1, a2 = A0, A1, A2
        fV0 += a0
        fV1 += a1
        fV2 += a2
        fO0 -= Id2 * a1
        fO1 += Id2 * a0 - Id0 * a2
        fO2 += Id0 * a1
        fD0 += ID00 * a0 + ID20 * a2
        fD1 += ID01 * a0 + ID21 * a2
        fD2 += ID12 * a1
        for col in range(own):
            h[col] += m * (JV[0, col] * fV0 + JV[1, col] * fV1 + JV[2, col] * fV2
                           + JO[0, col] * fO0 + JO[1, col] * fO1 + JO[2, col] * fO2)
        h[own] += m * fD0
        h[own + 1] += m * (c * fD1 - sn * fD2)
        h[own + 2] += m * (sn * fD1 + c * fD2)
        if mode == 0:  # elastic and damping forces
            cb = pk[i, P_KB]
            h[own] += pk[i, P_KE] * (s - pk[i, P_S0]) + cb * s * k * k + pk[i, P_DS] * x[own]
            h[own + 1] += cb * s * s * kx + pk[i, P_DK] * x[own + 1]
            h[own + 2] += cb * s * s * ky + pk[i, P_DK] * x[own + 2]
        if mode == 1:
            e0, e1, e2 = -Id2 * g1, Id2 * g0 - Id0 * g2, Id0 * g1
            for col in range(own):
                G[col] -= m * (JV[0, col] * g0 + JV[1, col] * g1 + JV[2, col] * g2
                               + JO[0, col] * e0 + JO[1, col] * e1 + JO[2, col] * e2)
            y1 = ID01 * g0 + ID21 * g2
            y2 = ID12 * g1
            G[own] -= m * (ID00 * g0 + ID20 * g2)
            G[own + 1] -= m * (c * y1 - sn * y2)
            G[own + 2] -= m * (sn * y1 + c * y2)
        if mode < 2:
            v_grav -= m * (gx * p0 + gy * p1 + gz * p2 + g0 * Id0 + g2 * Id2)
        # ------------------------------------------------ to the section's tip
        if i < n - 1:
            ct = C1[0]
            st = th * C1[1]
            for col in range(own):  # upstream columns: the tip moves with the base frame
                w0, w1, w2 = JO[0, col], JO[1, col], JO[2, col]
                JV[0, col] += w1 * d12
                JV[1, col] += w2 * d10 - w0 * d12
                JV[2, col] -= w1 * d10
            JV[0, own], JV[1, own], JV[2, own] = D100, 0.0, D120
            JV[0, own + 1], JV[1, own + 1], JV[2, own + 1] = c * D101, -sn * D112, c * D121
            JV[0, own + 2], JV[1, own + 2], JV[2, own + 2] = sn * D101, c * D112, sn * D121
            JO[0, own], JO[1, own], JO[2, own] = 0.0, W110, 0.0
            JO[0, own + 1], JO[1, own + 1], JO[2, own + 1] = -sn * W102, c * W111, -sn * W122
            JO[0, own + 2], JO[1, own + 2], JO[2, own + 2] = c * W102, sn * W111, c * W122
            # own tip velocity and angular velocity of x and y (D1 x, W1 x)
            dx0, dx1, dx2 = D100 * sd + D101 * kn, D112 * kb, D120 * sd + D121 * kn
            wx0, wx1, wx2 = W102 * kb, W110 * sd + W111 * kn, W122 * kb
            dy0, dy1, dy2 = D100 * sdy + D101 * kny, D112 * kby, D120 * sdy + D121 * kny
            wy0, wy1, wy2 = W102 * kby, W110 * sdy + W111 * kny, W122 * kby
            # A + alpha x d1 + Om_y x (Om_x x d1) + Om_x x D1 y + Om_y x D1 x + H1
            e0, e1, e2 = o1 * d12, o2 * d10 - o0 * d12, -o1 * d10  # Om_x x d1
            F[0, 1] = (A0 + al1 * d12 + (oy1 * e2 - oy2 * e1) + (o1 * dy2 - o2 * dy1)
                       + (oy1 * dx2 - oy2 * dx1) + H10)
            F[1, 1] = (A1 + al2 * d10 - al0 * d12 + (oy2 * e0 - oy0 * e2) + (o2 * dy0 - o0 * dy2)
                       + (oy2 * dx0 - oy0 * dx2) + H11)
            F[2, 1] = (A2 - al1 * d10 + (oy0 * e1 - oy1 * e0) + (o0 * dy1 - o1 * dy0)
                       + (oy0 * dx1 - oy1 * dx0) + H12)
            # alpha + Om_x x W1 y + Wdot1(x) y
            F[0, 2] = al0 + (o1 * wy2 - o2 * wy1) + Wd10
            F[1, 2] = al1 + (o2 * wy0 - o0 * wy2) + Wd11
            F[2, 2] = al2 + (o0 * wy1 - o1 * wy0) + Wd12
            F[0, 0] = o0 + wx0
            F[1, 0] = o1 + wx1
            F[2, 0] = o2 + wx2
            F[0, 3] = oy0 + wy0
            F[1, 3] = oy1 + wy1
            F[2, 3] = oy2 + wy2
            for col in range(own + 3):
                _to_tip(JV, col, c, sn, ct, st)
                _to_tip(JO, col, c, sn, ct, st)
            for col in range(4):
                _to_tip(F, col, c, sn, ct, st)
            p0 += b00 * d10 + b02 * d12
            p1 += b10 * d10 + b12 * d12
            p2 += b20 * d10 + b22 * d12
            # R <- R Rz(Phi) Ry(th) Rz(-Phi)
            t00, t10, t20 = ct * b00 - st * b02, ct * b10 - st * b12, ct * b20 - st * b22
            r02, r12, r22 = st * b00 + ct * b02, st * b10 + ct * b12, st * b20 + ct * b22
            r00, r10, r20 = c * t00 - sn * b01, c * t10 - sn * b11, c * t20 - sn * b21
            r01, r11, r21 = sn * t00 + c * b01, sn * t10 + c * b11, sn * t20 + c * b21
    if want_M:
        for r in range(ndof):
            for c_ in range(r):
                M[r, c_] = M[c_, r]
    return v_grav


# ---------------------------------------------------------------------------- drivers
def _unrolled_ldl(n: int):
    """:func:`._pcc_closed_form.ldl_solve` for a fixed ``n`` in straight-line code, its source
    written by a loop over the same formulas (the CPU overlaps the pivots' dependency chains):
    ``ldl(A, b, out) -> bool`` solves ``A x = b`` for a symmetric positive definite ``A`` (its
    lower triangle), False if ``A`` is not PD."""
    src = ["def ldl(A, b, out):"]
    for i in range(n):
        for j in range(i):
            src.append(f"    w{i}_{j} = A[{i}, {j}]"
                       + "".join(f" - l{i}_{k} * w{j}_{k}" for k in range(j)))
            src.append(f"    l{i}_{j} = w{i}_{j} * r{j}")
        src.append(f"    d{i} = A[{i}, {i}]" + "".join(f" - l{i}_{k} * w{i}_{k}" for k in range(i)))
        src += [f"    if not d{i} > 0.0:", "        return False", f"    r{i} = 1.0 / d{i}"]
    for i in range(n):
        src.append(f"    y{i} = b[{i}]" + "".join(f" - l{i}_{k} * y{k}" for k in range(i)))
    for i in range(n - 1, -1, -1):
        src.append(f"    out[{i}] = x{i} = y{i} * r{i}"
                   + "".join(f" - l{k}_{i} * x{k}" for k in range(i + 1, n)))
    src.append("    return True")
    namespace: dict = {}
    exec(compile("\n".join(src), f"<ldl{n}>", "exec"), namespace)  # noqa: S102 - our own source
    return njit(inline="always", error_model="numpy")(namespace["ldl"])


_ldl9 = _unrolled_ldl(9)  # three sections


@njit(cache=True, error_model="numpy")
def workspace(n_dof: int):
    """Workspace of one state in one allocation: ``M (3n, 3n)``, ``h, G (3n)``, ``JV, JO
    (3, 3n)``, ``F (3, 4)``, the factorization's ``W (3n, 3n)`` and a vector ``(3n)``."""
    n = n_dof
    buf = np.empty(2 * n * n + 9 * n + 12)
    M = buf[:n * n].reshape((n, n))
    W = buf[n * n:2 * n * n].reshape((n, n))
    o = 2 * n * n
    h = buf[o:o + n]
    G = buf[o + n:o + 2 * n]
    v = buf[o + 2 * n:o + 3 * n]
    JV = buf[o + 3 * n:o + 6 * n].reshape((3, n))
    JO = buf[o + 6 * n:o + 9 * n].reshape((3, n))
    F = buf[o + 9 * n:o + 9 * n + 12].reshape((3, 4))
    return M, h, G, JV, JO, F, W, v


@njit(cache=True, inline="always", error_model="numpy")
def accel(q, qd, tau, pk, ws, qdd) -> bool:
    """``qdd = M^-1 (tau - C qd - G - B - E - D qd)``, thesis (3.3), on the workspace of
    :func:`workspace`; False if ``M`` is not positive definite (a degenerate state)."""
    M, h, G, JV, JO, F, W, rhs = ws
    sweep(q, qd, qd, pk, 0, M, h, G, JV, JO, F)
    for r in range(q.shape[0]):
        rhs[r] = tau[r] - h[r]
    return _ldl9(M, rhs, qdd) if q.shape[0] == 9 else ldl_solve(M, rhs, W, qdd)


@njit(cache=True, error_model="numpy")
def forward_dynamics_one(q: np.ndarray, qd: np.ndarray, tau: np.ndarray,
                         pk: np.ndarray) -> np.ndarray:
    """Accelerations of one state ``(3n,)``; NaN if ``M`` is not positive definite."""
    ws = workspace(q.shape[0])
    qdd = np.empty(q.shape[0])
    if not accel(q, qd, tau, pk, ws, qdd):
        qdd[:] = np.nan
    return qdd


@njit(cache=True, error_model="numpy")
def _fd_rows(Q, QD, TAU, pk, QDD, lo, hi) -> None:
    ws = workspace(Q.shape[1])
    for b in range(lo, hi):
        if not accel(Q[b], QD[b], TAU[b], pk, ws, QDD[b]):
            QDD[b, :] = np.nan


@njit(cache=True, error_model="numpy")
def forward_dynamics_batch(Q, QD, TAU, pk, QDD) -> None:
    """Batched forward dynamics ``(B, 3n)``; rows whose ``M`` is not PD get NaN."""
    _fd_rows(Q, QD, TAU, pk, QDD, 0, Q.shape[0])


@njit(cache=True, parallel=True, error_model="numpy")
def forward_dynamics_parallel(Q, QD, TAU, pk, QDD, n_chunks) -> None:
    """:func:`forward_dynamics_batch` over ``n_chunks`` contiguous row blocks in parallel."""
    B = Q.shape[0]
    for c in prange(n_chunks):
        _fd_rows(Q, QD, TAU, pk, QDD, c * B // n_chunks, (c + 1) * B // n_chunks)


@njit(cache=True, error_model="numpy")
def terms_batch(Q, QD, pk, want_c, Mo, Ho, Co, Go, Bo, Eo, Vg, Ve) -> None:
    """Batched ``M``, ``h = C qd + G + B + E + D qd``, ``G``, ``B``, ``E``, the potentials
    (gravity, elastic) and, if ``want_c``, the matrix ``C`` (column ``c`` is ``C e_c``, one
    bilinear sweep each)."""
    ndof = Q.shape[1]
    M, h, G, JV, JO, F, W, e = workspace(ndof)
    e[:] = 0.0
    for b in range(Q.shape[0]):
        q = Q[b]
        qd = QD[b]
        Vg[b] = sweep(q, qd, qd, pk, 1, Mo[b], h, Go[b], JV, JO, F)
        v_el = 0.0
        for i in range(ndof // 3):
            s, kx, ky = q[3 * i], q[3 * i + 1], q[3 * i + 2]
            cb = pk[i, P_KB]
            ds = s - pk[i, P_S0]
            k2 = kx * kx + ky * ky
            Eo[b, 3 * i] = pk[i, P_KE] * ds
            Eo[b, 3 * i + 1] = 0.0
            Eo[b, 3 * i + 2] = 0.0
            Bo[b, 3 * i] = cb * s * k2
            Bo[b, 3 * i + 1] = cb * s * s * kx
            Bo[b, 3 * i + 2] = cb * s * s * ky
            v_el += 0.5 * pk[i, P_KE] * ds * ds + 0.5 * cb * s * s * k2
            for r in range(3 * i, 3 * i + 3):
                d = pk[i, P_DS] if r == 3 * i else pk[i, P_DK]
                Ho[b, r] = h[r] + Go[b, r] + Bo[b, r] + Eo[b, r] + d * qd[r]
        Ve[b] = v_el
        if want_c:
            for c in range(ndof):
                e[c] = 1.0
                sweep(q, qd, e, pk, 2, M, h, G, JV, JO, F)
                e[c] = 0.0
                for r in range(ndof):
                    Co[b, r, c] = h[r]


@njit(cache=True, _nrt=False, error_model="numpy")  # type: ignore[call-overload]
def integrate_rows(Q, QD, TAU, L, pk, dt, n_steps, method, status, APP, lo, hi, ws, X) -> None:
    """RK4 / semi-implicit Euler of the closed-form kernel on rows ``lo..hi``: the ``row_loop`` of
    :mod:`octarm_gym.model.integrator` with :func:`accel` (``ws``: :func:`workspace`)."""
    row_loop(accel, no_load_forces, Q, QD, TAU, L, pk, dt, n_steps, method, status, APP, lo, hi, ws, X)


@njit(cache=True, parallel=True, error_model="numpy")
def integrate_parallel(Q, QD, TAU, L, pk, dt, n_steps, method, status, APP, n_chunks) -> None:
    """:func:`integrate_rows` over ``n_chunks`` row blocks on numba threads."""
    in_chunks(integrate_rows, workspace, Q, QD, TAU, L, pk, dt, n_steps, method, status, APP,
              n_chunks)
