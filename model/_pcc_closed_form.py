"""Closed-form section integrals of the planar PCC Lagrangian (docs/MODEL.md section 3), compiled.

The same model as the Gauss-Legendre kernels of :mod:`._pcc_kernels` (which stay the reference
this module is tested against), with the integrals over each section's material coordinate
``u`` done exactly. Complex notation: a point ``(X, Z)`` of the plane is ``w = Z + iX``, so
the rotation ``R(a)`` of thesis (2.12) is the product with ``e^{ia}`` and the base tangent is
``1``. The point ``u`` of section ``i`` (length ``s``, curvature ``k``, bend ``th = k s``) is

    p(u) = P + e^{i Theta0} s psi(u),     psi(u) = int_0^u e^{i th v} dv        thesis (2.5), (2.7)

with ``P``, ``Theta0`` the upstream tip and tangent angle. Its velocity, in the section's base
frame, is ``V + w1 psi(u) + w2 chi(u)`` with ``w1 = sd + i s Omega``, ``w2 = i s thd``
(``V`` the base velocity, ``Omega = dTheta0/dt``, ``chi(u) = int_0^u v e^{i th v} dv``): the
section moves as a rigid body plus its own two rates. Every integral of ``J^T J`` and of
``J^T (Jdot y)`` over ``u`` is therefore a fixed combination of eleven functions of ``th``
(values at the tip and integrals over ``u`` of ``psi``, ``chi``, ``eta = int v^2 e^{ithv}``
and their products), and each of them is an exact sum of the functions
``phi_p(z) = sum_j z^j/(j+p)!`` at ``z = +-i th`` (derived symbolically, see
:func:`section_moments`): one sin/cos per section, no division by ``th``, exact at ``k = 0``.

``C`` is the matrix of thesis (3.3) with ``C = sum m int J^T Jdot du`` (docs/MODEL.md 3). Since
``Jdot y = d2p/dq2 [qd, y]`` is symmetric in ``(qd, y)``, ``C(q, qd) y`` is one sweep of the
bilinear form; ``C qd`` is the velocity-product force of a Newton-Euler-like recursion.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from octarm_gym.model._pcc_kernels import section_loads
from octarm_gym.model.integrator import in_chunks, row_loop

# packed per-section parameters, one row per section (see :func:`pack_params`)
P_MASS, P_ROT, P_KE, P_KB, P_S0, P_DS, P_DK, P_GX, P_GZ = range(9)
N_PACKED = 9

_PHI_MAX = 6          # highest phi_p the moments need
_PHI_BRANCH = 2.0     # |th| below: series for phi_6 and downward recursion; above: upward
_PHI_TERMS = 9        # terms in th^2 of each (real, imaginary) series; phi_p error < 4e-15/p!


def _phi_series() -> tuple[np.ndarray, np.ndarray]:
    """Coefficients in ``x = -th^2`` of ``Re phi_6(i th) = sum_m x^m / (2m+6)!`` and of
    ``Im phi_6(i th) / th = sum_m x^m / (2m+7)!``."""
    f = math.factorial
    re = np.array([1.0 / f(2 * m + _PHI_MAX) for m in range(_PHI_TERMS)])
    im = np.array([1.0 / f(2 * m + _PHI_MAX + 1) for m in range(_PHI_TERMS)])
    return re, im


_PHI_RE, _PHI_IM = _phi_series()
_INV_FACT = np.array([1.0 / math.factorial(p) for p in range(_PHI_MAX + 1)])


def pack_params(mass: np.ndarray, radius: np.ndarray, ke: np.ndarray, kb: np.ndarray,
                s0: np.ndarray, damping_s: np.ndarray, damping_k: np.ndarray,
                gravity: np.ndarray) -> np.ndarray:
    """All model parameters as one ``(n, N_PACKED)`` array: mass, rotary inertia per mass
    ``r^2/4``, ``ke``, the bending coefficient ``kb/s0``, ``s0``, damping on ``s`` and ``k``,
    gravity ``(gX, gZ)`` (repeated on every row)."""
    n = np.asarray(mass).shape[0]
    pk = np.empty((n, N_PACKED))
    pk[:, P_MASS] = mass
    pk[:, P_ROT] = np.asarray(radius) ** 2 / 4.0
    pk[:, P_KE] = ke
    pk[:, P_KB] = np.asarray(kb) / np.asarray(s0)
    pk[:, P_S0] = s0
    pk[:, P_DS] = damping_s
    pk[:, P_DK] = damping_k
    pk[:, P_GX] = gravity[0]
    pk[:, P_GZ] = gravity[1]
    return pk


@njit(cache=True, inline="always")
def phi_functions(th: float) -> tuple[complex, complex, complex, complex, complex, complex,
                                      complex]:
    """``phi_0 .. phi_6`` at ``z = i th``; ``phi_0 = e^z``, ``phi_{p+1} = (phi_p - 1/p!)/z``.

    Below ``|th| = 2`` the series of ``phi_6`` and the stable downward recursion
    ``phi_p = z phi_{p+1} + 1/p!``; above, the upward recursion from ``e^{i th}``."""
    if abs(th) < _PHI_BRANCH:
        x = -th * th
        re = 0.0
        im = 0.0
        for m in range(_PHI_TERMS - 1, -1, -1):
            re = re * x + _PHI_RE[m]
            im = im * x + _PHI_IM[m]
        p6 = complex(re, th * im)
        z = complex(0.0, th)
        p5 = z * p6 + _INV_FACT[5]
        p4 = z * p5 + _INV_FACT[4]
        p3 = z * p4 + _INV_FACT[3]
        p2 = z * p3 + _INV_FACT[2]
        p1 = z * p2 + 1.0
        return z * p1 + 1.0, p1, p2, p3, p4, p5, p6
    iz = complex(0.0, -1.0 / th)  # 1/z
    p0 = complex(math.cos(th), math.sin(th))
    p1 = (p0 - 1.0) * iz
    p2 = (p1 - 1.0) * iz
    p3 = (p2 - _INV_FACT[2]) * iz
    p4 = (p3 - _INV_FACT[3]) * iz
    p5 = (p4 - _INV_FACT[4]) * iz
    p6 = (p5 - _INV_FACT[5]) * iz
    return p0, p1, p2, p3, p4, p5, p6


@njit(cache=True, inline="always")
def section_moments(th: float):
    """``e^{i th}`` and the eleven section functions of the module docstring (``z = i th``,
    ``conj``: ``z -> -z``): tip values ``psi(1), chi(1), eta(1)``; integrals over ``u`` of ``psi, chi, eta``;
    ``int |psi|^2``, ``int |chi|^2`` (real); ``K = int conj(psi) chi``,
    ``L1 = int conj(psi) eta``, ``L2 = int conj(chi) eta``. Each is an exact sum of
    ``phi_p(z)`` and ``phi_p(-z) = conj(phi_p(z))`` (found with sympy by writing the
    integrals as ``e^{+-z}`` times Laurent polynomials in ``z``)."""
    p0, p1, p2, p3, p4, p5, p6 = phi_functions(th)
    q5 = p5.conjugate()
    psi1 = p1
    chi1 = p1 - p2
    eta1 = p1 - 2.0 * p2 + 2.0 * p3
    Psi1 = p2
    X1 = p2 - 2.0 * p3
    H1 = p2 - 4.0 * p3 + 6.0 * p4
    Psi2 = 2.0 * p3.real
    X2 = 2.0 * (p4.real - 2.0 * p5.real)
    K = p3 - 2.0 * p4 + p4.conjugate()
    L1 = p3 - 4.0 * p4 + 6.0 * p5 + 2.0 * q5
    L2 = p4 - 4.0 * p5 + 6.0 * p6 + 2.0 * q5 - 4.0 * p6.conjugate()
    return p0, psi1, chi1, eta1, Psi1, X1, H1, Psi2, X2, K, L1, L2


@njit(cache=True, inline="always")
def elastic_section(s: float, k: float, p: np.ndarray) -> tuple[float, float, float, float]:
    """Extension force ``E_s``, bending forces ``B_s, B_k`` and elastic energy of one section
    with packed parameters ``p``: the gradient of ``1/2 ke (s - s0)^2 + 1/2 (kb/s0) (s k)^2``
    (docs/MODEL.md 3, thesis (3.3))."""
    c = p[P_KB]
    ds = s - p[P_S0]
    return (p[P_KE] * ds, c * s * k * k, c * s * s * k,
            0.5 * p[P_KE] * ds * ds + 0.5 * c * (s * k) ** 2)


@njit(cache=True)
def sweep(q: np.ndarray, x: np.ndarray, y: np.ndarray, pk: np.ndarray, mode: int,
          M: np.ndarray, h: np.ndarray, G: np.ndarray, J: np.ndarray) -> float:
    """One pass base -> tip over the sections.

    ``mode`` 0: ``M`` and ``h = C(q, x) x + G + B + E + D x``, all but ``M qdd`` (what the
    forward and inverse dynamics need; ``y`` unused). ``mode`` 1: ``M``, ``h = C(q, x) y``
    and ``G`` apart. ``mode`` 2: only ``h = C(q, x) y``. Returns the gravitational potential (modes 0 and 1).

    Section ``i`` moves with the body rates ``xi = (V, Omega, sd, thd)`` (base velocity in the
    base frame, base angular rate, own rates). Its kinetic energy is ``m/2 xi^T S xi``
    with ``S`` from the moments (docs/MODEL.md 3, rotary inertia included), and a field of
    local accelerations ``A + B psi + C chi + D eta`` does the virtual work
    ``Re(conj(dV) fV) + dOmega (s Im f1 + tO) + ds Re f1 + dth (s Im f2 + tT)``. ``J (3, 2n)``
    is workspace: rows ``Re, Im`` of the Jacobian of the section base's position (in the
    base frame) and tangent angle, columns ``< 2i``; ``Jdot y`` enters through the base's
    bilinear Hessians ``HP``, ``HO`` carried along. ``h``, ``G``, ``M`` are overwritten
    (``G`` in mode 1, ``M`` in modes 0 and 1)."""
    ndof = q.shape[0]
    n = ndof // 2
    want_M = mode < 2
    for r in range(ndof):
        h[r] = 0.0
        if mode == 1:
            G[r] = 0.0
        if want_M:
            for c in range(ndof):
                M[r, c] = 0.0
    g = complex(pk[0, P_GZ], pk[0, P_GX])
    P = complex(0.0, 0.0)            # base point of the section (world)
    E0 = complex(1.0, 0.0)           # e^{i Theta0}
    HP = complex(0.0, 0.0)           # d2P/dq2 [x, y], base frame
    Ox = 0.0                         # dTheta0/dq . x, . y
    Oy = 0.0
    HO = 0.0                         # d2Theta0/dq2 [x, y]
    v_grav = 0.0
    for i in range(n):
        own = 2 * i
        s = q[own]
        k = q[own + 1]
        m = pk[i, P_MASS]
        rho = pk[i, P_ROT]
        ez, psi1, chi1, eta1, Psi1, X1, H1, Psi2, X2, K, L1, L2 = section_moments(k * s)
        cPsi1 = Psi1.conjugate()
        cX1 = X1.conjugate()
        cK = K.conjugate()
        is_ = complex(0.0, s)
        # ---------------------------------------------------------- mass matrix m Phi^T S Phi
        if want_M:
            sa = s * Psi1.real
            sb = s * Psi1.imag
            S_OO = s * s * Psi2 + rho          # S entries (Omega, Omega), (Omega, th), ...
            S_OT = s * s * K.real + 0.5 * rho
            S_TT = s * s * X2 + rho / 3.0
            S_ST = -s * K.imag
            # upstream (V, Omega) parts of S Phi for the own columns s and k
            us0 = Psi1.real - k * s * X1.imag
            us1 = Psi1.imag + k * s * X1.real
            us2 = k * S_OT
            uk0 = -s * s * X1.imag
            uk1 = s * s * X1.real
            uk2 = s * S_OT
            for c in range(own):
                vr = J[0, c]
                vi = J[1, c]
                oc = J[2, c]
                t0 = m * (vr - sb * oc)
                t1 = m * (vi + sa * oc)
                t2 = m * (sa * vi - sb * vr + S_OO * oc)
                for r in range(c + 1):
                    M[r, c] += J[0, r] * t0 + J[1, r] * t1 + J[2, r] * t2
                M[c, own] += m * (vr * us0 + vi * us1 + oc * us2)
                M[c, own + 1] += m * (vr * uk0 + vi * uk1 + oc * uk2)
            M[own, own] += m * (Psi2 + k * (2.0 * S_ST + k * S_TT))
            M[own, own + 1] += m * s * (S_ST + k * S_TT)
            M[own + 1, own + 1] += m * s * s * S_TT
        # ---------------------------------------------------------- velocity products
        sx = x[own]
        kx = x[own + 1]
        if mode == 0:
            sy = sx
            ky = kx
        else:
            sy = y[own]
            ky = y[own + 1]
        tx = k * sx + s * kx      # dth/dq . x
        ty = k * sy + s * ky
        Hth = sx * ky + kx * sy   # d2th/dq2 [x, y]
        # local acceleration HP + B psi + C chi + D eta of the bilinear form (the Jdot term)
        B = complex(-s * Ox * Oy, Ox * sy + Oy * sx + s * HO)
        Cc = complex(-s * (Ox * ty + Oy * tx), sx * ty + sy * tx + s * Hth)
        D = -s * tx * ty
        gl = E0.conjugate() * g   # gravity in the base frame
        A = HP - gl if mode == 0 else HP  # mode 0: gravity folded in, a uniform field -g
        fV = A + B * Psi1 + Cc * X1 + D * H1
        f1 = A * cPsi1 + B * Psi2 + Cc * K + D * L1
        f2 = A * cX1 + B * cK + Cc * X2 + D * L2
        wO = s * f1.imag + rho * (HO + 0.5 * Hth)
        wT = s * f2.imag + rho * (0.5 * HO + Hth / 3.0)
        for r in range(own):
            h[r] += m * (J[0, r] * fV.real + J[1, r] * fV.imag + J[2, r] * wO)
        h[own] += m * (f1.real + k * wT)
        h[own + 1] += m * s * wT
        if mode == 0:  # elastic and damping forces: h is all of C qd + G + B + E + D qd
            Es, Bs, Bk, _ = elastic_section(s, k, pk[i])
            h[own] += Es + Bs + pk[i, P_DS] * sx
            h[own + 1] += Bk + pk[i, P_DK] * kx
        if mode == 1:
            g1 = gl * cPsi1
            g2 = gl * cX1
            for r in range(own):
                G[r] -= m * (J[0, r] * gl.real + J[1, r] * gl.imag + J[2, r] * s * g1.imag)
            G[own] -= m * (g1.real + k * s * g2.imag)
            G[own + 1] -= m * s * s * g2.imag
        if mode < 2:
            cm = (P + E0 * (s * Psi1)) * g.conjugate()  # V_g = -m Re(conj(g) int p du)
            v_grav -= m * cm.real
        # ---------------------------------------------------------- to the section's tip
        if i < n - 1:
            cez = ez.conjugate()  # into the next section's base frame
            HP = cez * (HP + B * psi1 + Cc * chi1 + D * eta1)
            rot = is_ * psi1
            for c in range(own):
                jp = cez * (complex(J[0, c], J[1, c]) + rot * J[2, c])
                J[0, c] = jp.real
                J[1, c] = jp.imag
            jp = cez * (psi1 + is_ * k * chi1)
            J[0, own] = jp.real
            J[1, own] = jp.imag
            jp = cez * (is_ * s * chi1)
            J[0, own + 1] = jp.real
            J[1, own + 1] = jp.imag
            J[2, own] = k
            J[2, own + 1] = s
            Ox += tx
            Oy += ty
            HO += Hth
            P += E0 * (s * psi1)
            E0 *= ez
    if want_M:
        for r in range(ndof):
            for c in range(r):
                M[r, c] = M[c, r]
    return v_grav


@njit(cache=True)
def _ldl6(A: np.ndarray, b: np.ndarray, out: np.ndarray) -> bool:
    """:func:`ldl_solve` unrolled for 6 DOF (three sections): straight-line code lets the
    CPU overlap the pivots' dependency chains (written by a loop over the same formulas)."""
    d0 = A[0, 0]
    if not d0 > 0.0:
        return False
    r0 = 1.0 / d0
    w1_0 = A[1, 0]
    l1_0 = w1_0 * r0
    d1 = A[1, 1] - l1_0 * w1_0
    if not d1 > 0.0:
        return False
    r1 = 1.0 / d1
    w2_0 = A[2, 0]
    l2_0 = w2_0 * r0
    w2_1 = A[2, 1] - l2_0 * w1_0
    l2_1 = w2_1 * r1
    d2 = A[2, 2] - l2_0 * w2_0 - l2_1 * w2_1
    if not d2 > 0.0:
        return False
    r2 = 1.0 / d2
    w3_0 = A[3, 0]
    l3_0 = w3_0 * r0
    w3_1 = A[3, 1] - l3_0 * w1_0
    l3_1 = w3_1 * r1
    w3_2 = A[3, 2] - l3_0 * w2_0 - l3_1 * w2_1
    l3_2 = w3_2 * r2
    d3 = A[3, 3] - l3_0 * w3_0 - l3_1 * w3_1 - l3_2 * w3_2
    if not d3 > 0.0:
        return False
    r3 = 1.0 / d3
    w4_0 = A[4, 0]
    l4_0 = w4_0 * r0
    w4_1 = A[4, 1] - l4_0 * w1_0
    l4_1 = w4_1 * r1
    w4_2 = A[4, 2] - l4_0 * w2_0 - l4_1 * w2_1
    l4_2 = w4_2 * r2
    w4_3 = A[4, 3] - l4_0 * w3_0 - l4_1 * w3_1 - l4_2 * w3_2
    l4_3 = w4_3 * r3
    d4 = A[4, 4] - l4_0 * w4_0 - l4_1 * w4_1 - l4_2 * w4_2 - l4_3 * w4_3
    if not d4 > 0.0:
        return False
    r4 = 1.0 / d4
    w5_0 = A[5, 0]
    l5_0 = w5_0 * r0
    w5_1 = A[5, 1] - l5_0 * w1_0
    l5_1 = w5_1 * r1
    w5_2 = A[5, 2] - l5_0 * w2_0 - l5_1 * w2_1
    l5_2 = w5_2 * r2
    w5_3 = A[5, 3] - l5_0 * w3_0 - l5_1 * w3_1 - l5_2 * w3_2
    l5_3 = w5_3 * r3
    w5_4 = A[5, 4] - l5_0 * w4_0 - l5_1 * w4_1 - l5_2 * w4_2 - l5_3 * w4_3
    l5_4 = w5_4 * r4
    d5 = A[5, 5] - l5_0 * w5_0 - l5_1 * w5_1 - l5_2 * w5_2 - l5_3 * w5_3 - l5_4 * w5_4
    if not d5 > 0.0:
        return False
    r5 = 1.0 / d5
    y0 = b[0]
    y1 = b[1] - l1_0 * y0
    y2 = b[2] - l2_0 * y0 - l2_1 * y1
    y3 = b[3] - l3_0 * y0 - l3_1 * y1 - l3_2 * y2
    y4 = b[4] - l4_0 * y0 - l4_1 * y1 - l4_2 * y2 - l4_3 * y3
    y5 = b[5] - l5_0 * y0 - l5_1 * y1 - l5_2 * y2 - l5_3 * y3 - l5_4 * y4
    x5 = y5 * r5
    out[5] = x5
    x4 = y4 * r4 - l5_4 * x5
    out[4] = x4
    x3 = y3 * r3 - l4_3 * x4 - l5_3 * x5
    out[3] = x3
    x2 = y2 * r2 - l3_2 * x3 - l4_2 * x4 - l5_2 * x5
    out[2] = x2
    x1 = y1 * r1 - l2_1 * x2 - l3_1 * x3 - l4_1 * x4 - l5_1 * x5
    out[1] = x1
    x0 = y0 * r0 - l1_0 * x1 - l2_0 * x2 - l3_0 * x3 - l4_0 * x4 - l5_0 * x5
    out[0] = x0
    return True



@njit(cache=True)
def ldl_solve(A: np.ndarray, b: np.ndarray, W: np.ndarray, out: np.ndarray) -> bool:
    """Solve ``A x = b`` for symmetric positive definite ``A`` by ``A = L D L^T`` (returns
    False if ``A`` is not PD). Reads the lower triangle of ``A``; ``W (n, n)`` is workspace:
    ``L`` below its diagonal, ``L D`` (transposed) above it, ``1/D`` on it. No square
    roots and one division per pivot (:func:`_ldl6` is the 6-DOF fast path)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(i):
            acc = A[i, j]
            for k in range(j):
                acc -= W[i, k] * W[k, j]
            W[j, i] = acc               # (L D)[i, j]
            W[i, j] = acc * W[j, j]     # L[i, j]
        d = A[i, i]
        for k in range(i):
            d -= W[i, k] * W[k, i]
        if not d > 0.0:
            return False
        W[i, i] = 1.0 / d
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= W[i, k] * out[k]
        out[i] = acc
    for i in range(n):
        out[i] *= W[i, i]
    for i in range(n - 1, -1, -1):
        acc = out[i]
        for k in range(i + 1, n):
            acc -= W[k, i] * out[k]
        out[i] = acc
    return True


# ---------------------------------------------------------------------------- one state
@njit(cache=True)
def alloc(n_dof: int, n_extra: int = 0):
    """Workspace of one state in one allocation: ``M (2n, 2n), h, G, J (3, 2n), W (2n, 2n)``
    and ``n_extra`` more vectors ``X (n_extra, 2n)``."""
    n = n_dof
    buf = np.empty(2 * n * n + (5 + n_extra) * n)
    M = buf[:n * n].reshape((n, n))
    W = buf[n * n:2 * n * n].reshape((n, n))
    h = buf[2 * n * n:2 * n * n + n]
    G = buf[2 * n * n + n:2 * n * n + 2 * n]
    J = buf[2 * n * n + 2 * n:2 * n * n + 5 * n].reshape((3, n))
    X = buf[2 * n * n + 5 * n:].reshape((n_extra, n))
    return M, h, G, J, W, X


@njit(cache=True, inline="always")
def workspace(n_dof: int):
    """The workspace ``(M, h, J, W)`` of :func:`accel` (from :func:`alloc`)."""
    M, h, G, J, W, _ = alloc(n_dof)
    return M, h, J, W


@njit(cache=True, inline="always")
def accel(q, qd, tau, pk, ws, qdd) -> bool:
    """``qdd = M^-1 (tau - C qd - G - B - E - D qd)``, thesis (3.3), on the workspace ``ws``
    of :func:`workspace`. Returns False if ``M`` is not positive definite (a degenerate state,
    e.g. ``s <= 0``). Inlined where it is called (a compiled call with ten array arguments
    costs about as much as the solve)."""
    M, h, J, W = ws
    sweep(q, qd, qd, pk, 0, M, h, h, J)
    for r in range(q.shape[0]):
        h[r] = tau[r] - h[r]
    return _ldl6(M, h, qdd) if q.shape[0] == 6 else ldl_solve(M, h, W, qdd)


@njit(cache=True, _nrt=False)  # type: ignore[call-overload]
def integrate_rows(Q, QD, TAU, L, pk, dt, n_steps, method, status, APP, lo, hi, ws, X) -> None:
    """RK4 / semi-implicit Euler of the closed-form kernel on rows ``lo..hi``: the ``row_loop`` of
    :mod:`octarm_gym.model.integrator` with :func:`accel` (``ws``: :func:`workspace`)."""
    row_loop(accel, section_loads, Q, QD, TAU, L, pk, dt, n_steps, method, status, APP, lo, hi, ws, X)


@njit(cache=True)
def forward_dynamics_one(q: np.ndarray, qd: np.ndarray, tau: np.ndarray,
                         pk: np.ndarray) -> np.ndarray:
    """Accelerations of one state ``(2n,)``; NaN if ``M`` is not positive definite."""
    M, h, G, J, W, _ = alloc(q.shape[0])
    qdd = np.empty(q.shape[0])
    if not accel(q, qd, tau, pk, (M, h, J, W), qdd):
        qdd[:] = np.nan
    return qdd


@njit(cache=True, inline="always")
def _inverse(q, qd, qdd, pk, M, h, J, tau) -> None:
    """``tau = M qdd + C qd + G + B + E + D qd`` of one state, thesis (3.3)."""
    sweep(q, qd, qd, pk, 0, M, h, h, J)
    n_dof = q.shape[0]
    for r in range(n_dof):
        acc = h[r]
        for c in range(n_dof):
            acc += M[r, c] * qdd[c]
        tau[r] = acc


@njit(cache=True)
def inverse_dynamics_one(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                         pk: np.ndarray) -> np.ndarray:
    """Generalized forces of one state ``(2n,)``, thesis (3.3)."""
    M, h, G, J, W, _ = alloc(q.shape[0])
    tau = np.empty(q.shape[0])
    _inverse(q, qd, qdd, pk, M, h, J, tau)
    return tau


# ---------------------------------------------------------------------------- batches
@njit(cache=True)
def _fd_rows(Q, QD, TAU, pk, QDD, lo, hi) -> None:
    ndof = Q.shape[1]
    M, h, G, J, W, _ = alloc(ndof)
    for b in range(lo, hi):
        qd = QD[b]
        sweep(Q[b], qd, qd, pk, 0, M, h, h, J)  # = accel(...), inlined by hand
        for r in range(ndof):
            h[r] = TAU[b, r] - h[r]
        if not (_ldl6(M, h, QDD[b]) if ndof == 6 else ldl_solve(M, h, W, QDD[b])):
            QDD[b, :] = np.nan


@njit(cache=True)
def forward_dynamics_batch(Q, QD, TAU, pk, QDD) -> None:
    """Batched forward dynamics ``(B, 2n)``; rows whose ``M`` is not PD get NaN."""
    _fd_rows(Q, QD, TAU, pk, QDD, 0, Q.shape[0])


@njit(cache=True, parallel=True)
def forward_dynamics_parallel(Q, QD, TAU, pk, QDD, n_chunks) -> None:
    """:func:`forward_dynamics_batch` over ``n_chunks`` contiguous row blocks in parallel."""
    B = Q.shape[0]
    for c in prange(n_chunks):
        _fd_rows(Q, QD, TAU, pk, QDD, c * B // n_chunks, (c + 1) * B // n_chunks)


@njit(cache=True)
def inverse_dynamics_batch(Q, QD, QDD, pk, TAU) -> None:
    """Batched inverse dynamics ``(B, 2n)``, thesis (3.3)."""
    M, h, G, J, W, _ = alloc(Q.shape[1])
    for b in range(Q.shape[0]):
        _inverse(Q[b], QD[b], QDD[b], pk, M, h, J, TAU[b])


@njit(cache=True, parallel=True)
def integrate_parallel(Q, QD, TAU, L, pk, dt, n_steps, method, status, APP, n_chunks) -> None:
    """:func:`integrate_rows` over ``n_chunks`` row blocks on numba threads."""
    in_chunks(integrate_rows, workspace, Q, QD, TAU, L, pk, dt, n_steps, method, status, APP,
              n_chunks)


@njit(cache=True)
def terms_batch(Q, QD, pk, want_C, Mo, Co, Vo, So) -> None:
    """Every term of a batch: ``Mo (B, 2n, 2n)``; ``Vo (B, 5, 2n)`` = rows ``h`` (all of
    ``C qd + G + B + E + D qd``), ``C qd``, ``G``, ``B``, ``E``; ``So (B, 2)`` = the
    gravitational and elastic potentials; ``Co (B, 2n, 2n)`` the matrix ``C`` if ``want_C``
    (column ``c`` is ``C e_c``, one bilinear sweep each)."""
    ndof = Q.shape[1]
    M, h, G, J, W, _ = alloc(ndof)
    e = np.zeros(ndof)
    for b in range(Q.shape[0]):
        q = Q[b]
        qd = QD[b]
        So[b, 0] = sweep(q, qd, qd, pk, 1, Mo[b], Vo[b, 1], Vo[b, 2], J)
        v_el = 0.0
        for i in range(ndof // 2):
            Es, Bs, Bk, Vi = elastic_section(q[2 * i], q[2 * i + 1], pk[i])
            Vo[b, 3, 2 * i] = Bs
            Vo[b, 3, 2 * i + 1] = Bk
            Vo[b, 4, 2 * i] = Es
            Vo[b, 4, 2 * i + 1] = 0.0
            v_el += Vi
        So[b, 1] = v_el
        for i in range(ndof // 2):
            for r in (2 * i, 2 * i + 1):
                d = pk[i, P_DS] if r == 2 * i else pk[i, P_DK]
                Vo[b, 0, r] = Vo[b, 1, r] + Vo[b, 2, r] + Vo[b, 3, r] + Vo[b, 4, r] + d * qd[r]
        if want_C:
            for c in range(ndof):
                e[c] = 1.0
                sweep(q, qd, e, pk, 2, M, h, G, J)
                e[c] = 0.0
                for r in range(ndof):
                    Co[b, r, c] = h[r]
