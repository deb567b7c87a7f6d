"""Spatial n-section PCC forward kinematics, thesis (2.15), (2.19), (2.21) (docs/MODEL.md section 2).

Configuration ``q = [s1, k1, phi1, s2, k2, phi2, ...]`` (thesis (3.2)), shape ``(..., 3n)``.
The chain is the thesis's, with *relative* bending-plane angles (no ``Rz(-phi)`` after a
section): ``R_0 = I``, ``P_0 = 0``,

    P_i = P_{i-1} + R_{i-1} Rz(phi_i) a(s_i, k_i),    R_i = R_{i-1} Rz(phi_i) Ry(th_i),

with ``th_i = k_i s_i`` and the local arc ``a(s, k) = s [(1 - cos th)/th, 0, sin th/th]``
(thesis (2.5), (2.7), (2.14)). Everything is exact and finite at ``k = 0`` (series
branches near ``th = 0``, shared with the planar kernels; nothing is divided by ``k``).

``base="upright"``: initial tangent +Z. ``base="inverted"``: the base rotated by pi about
X (thesis Figure 4.1 right), i.e. ``world = diag(1, -1, -1) @ point``.

The printed closed form (2.20) has a typo in its last X and Y terms: it reads
``sin th1 sin th2 cos phi2`` and ``... sin phi2`` where the chain (2.19) gives
``cos phi1`` and ``sin phi1`` (with ``phi1 = pi/2, phi2 = 0`` the arm lies in the Y-Z
plane, yet the printed X is ``sin th1 sin th2 / k2``). The chain (2.19) is implemented.
"""

from __future__ import annotations

import numpy as np

from octarm_gym.model import _pcc_kernels as K

BASES = ("upright", "inverted")
_BASE_MATRIX = {"upright": np.eye(3), "inverted": np.diag([1.0, -1.0, -1.0])}


# ---------------------------------------------------------------- arc functions
def arc_functions(th: np.ndarray, order: int = 0) -> tuple[np.ndarray, ...]:
    """``(f1, f2)`` (order 0), plus ``(f1', f2')`` (order 1) and ``(f1'', f2'')`` (order 2).

    ``f1 = (1 - cos th)/th``, ``f2 = sin th / th`` (thesis (2.5), (2.7) times ``k/th``),
    exact and finite at ``th = 0``: the planar kernels' shape functions
    (:func:`octarm_gym.model._pcc_kernels.shape_functions`, a Taylor series below
    ``|th| < 0.5``), evaluated elementwise; each output has the shape of ``th``.
    """
    th = np.asarray(th, dtype=float)
    out = np.empty((6,) + th.shape)
    K.shape_functions_batch(np.ascontiguousarray(th).reshape(-1), out.reshape(6, -1))
    return tuple(out[: 2 * (int(order) + 1)])


# ---------------------------------------------------------------- input handling
def _check_base(base: str) -> np.ndarray:
    if base not in _BASE_MATRIX:
        raise ValueError(f"unknown base {base!r}; allowed values are {list(BASES)}")
    return _BASE_MATRIX[base]


def _as_q(q: np.ndarray, name: str = "q") -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.ndim == 0 or q.shape[-1] == 0 or q.shape[-1] % 3 != 0:
        raise ValueError(
            f"spatial {name} must have shape (..., 3n) with n >= 1 sections "
            f"([s, k, phi] per section), got shape {q.shape}"
        )
    return q


def _split(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = q.shape[-1] // 3
    q3 = q.reshape(q.shape[:-1] + (n, 3))
    return q3[..., 0], q3[..., 1], q3[..., 2]


# ---------------------------------------------------------------- per-section transforms
def _rz(phi: np.ndarray, d: int = 0) -> np.ndarray:
    """``Rz(phi)`` (thesis (2.14)) or its ``d``-th derivative, shape ``(..., 3, 3)``."""
    c, s = np.cos(phi), np.sin(phi)
    z, o = np.zeros_like(phi), np.ones_like(phi)
    rows = {
        0: [[c, -s, z], [s, c, z], [z, z, o]],
        1: [[-s, -c, z], [c, -s, z], [z, z, z]],
        2: [[-c, s, z], [-s, -c, z], [z, z, z]],
    }[d]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def _ry(th: np.ndarray, d: int = 0) -> np.ndarray:
    """``Ry(th)`` (thesis (2.19)) or its ``d``-th derivative, shape ``(..., 3, 3)``."""
    c, s = np.cos(th), np.sin(th)
    z, o = np.zeros_like(th), np.ones_like(th)
    rows = {
        0: [[c, z, s], [z, o, z], [-s, z, c]],
        1: [[-s, z, c], [z, z, z], [-c, z, -s]],
        2: [[-c, z, -s], [z, z, z], [s, z, -c]],
    }[d]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def _vec_xz(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    return np.stack([x, np.zeros_like(x), z], axis=-1)


def _hom(rot: np.ndarray, trans: np.ndarray, one: float) -> np.ndarray:
    """4x4 homogeneous matrix ``[[rot, trans], [0, one]]`` (one = 0 for derivatives)."""
    out = np.zeros(rot.shape[:-2] + (4, 4))
    out[..., :3, :3] = rot
    out[..., :3, 3] = trans
    out[..., 3, 3] = one
    return out


def _section_transforms(q: np.ndarray, order: int) -> tuple[np.ndarray, ...]:
    """Per-section ``T_i = [[Rz Ry, Rz a], [0, 1]]`` (thesis (2.19)) and its derivatives.

    Returns ``T (..., n, 4, 4)``; with order >= 1 also ``dT (..., n, 3, 4, 4)`` (d/ds, d/dk,
    d/dphi); with order 2 also ``ddT (..., n, 3, 3, 4, 4)``.
    """
    s, k, phi = _split(q)
    th = k * s
    f = arc_functions(th, order)
    rz0, ry0 = _rz(phi), _ry(th)
    a = _vec_xz(s * f[0], s * f[1])
    T = _hom(rz0 @ ry0, np.einsum("...ij,...j->...i", rz0, a), 1.0)
    if order == 0:
        return (T,)

    def rv(r: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.einsum("...ij,...j->...i", r, v)

    rz1, ry1 = _rz(phi, 1), _ry(th, 1)
    sn, cs = np.sin(th), np.cos(th)
    a_s = _vec_xz(sn, cs)
    a_k = _vec_xz(s**2 * f[2], s**2 * f[3])
    kk, ss = k[..., None, None], s[..., None, None]
    rz_ry1 = rz0 @ ry1
    d_rot = [kk * rz_ry1, ss * rz_ry1, rz1 @ ry0]
    d_tr = [rv(rz0, a_s), rv(rz0, a_k), rv(rz1, a)]
    dT = np.stack([_hom(r, t, 0.0) for r, t in zip(d_rot, d_tr, strict=True)], axis=-3)
    if order == 1:
        return T, dT

    rz2, ry2 = _rz(phi, 2), _ry(th, 2)
    rz_ry2, rz1_ry1 = rz0 @ ry2, rz1 @ ry1
    a_ss = _vec_xz(k * cs, -k * sn)
    a_sk = _vec_xz(s * cs, -s * sn)
    a_kk = _vec_xz(s**3 * f[4], s**3 * f[5])
    dd = {
        (0, 0): (kk**2 * rz_ry2, rv(rz0, a_ss)),
        (0, 1): (kk * ss * rz_ry2 + rz_ry1, rv(rz0, a_sk)),
        (1, 1): (ss**2 * rz_ry2, rv(rz0, a_kk)),
        (0, 2): (kk * rz1_ry1, rv(rz1, a_s)),
        (1, 2): (ss * rz1_ry1, rv(rz1, a_k)),
        (2, 2): (rz2 @ ry0, rv(rz2, a)),
    }
    ddT = np.zeros(T.shape[:-2] + (3, 3, 4, 4))
    for (i, j), (r, t) in dd.items():
        ddT[..., i, j, :, :] = ddT[..., j, i, :, :] = _hom(r, t, 0.0)
    return T, dT, ddT


def _prefix(T: np.ndarray) -> list[np.ndarray]:
    """``A_0 = I``, ``A_i = A_{i-1} T_i``: the world frame at each section's base/tip, (2.21)."""
    A = [np.broadcast_to(np.eye(4), T.shape[:-3] + (4, 4))]
    for i in range(T.shape[-3]):
        A.append(A[-1] @ T[..., i, :, :])
    return A


def _suffix_points(T: np.ndarray) -> list[np.ndarray]:
    """``h_i``: the tip seen from section i's tip frame (homogeneous); ``h_{i-1} = T_i h_i``."""
    n = T.shape[-3]
    h = [np.empty(0)] * (n + 1)
    h[n] = np.broadcast_to(np.array([0.0, 0.0, 0.0, 1.0]), T.shape[:-3] + (4,))
    for i in range(n, 0, -1):
        h[i - 1] = np.einsum("...ij,...j->...i", T[..., i - 1, :, :], h[i])
    return h


# ---------------------------------------------------------------- public API
def spatial_frames(q: np.ndarray, base: str = "upright") -> tuple[np.ndarray, np.ndarray]:
    """World frame at each section's tip, thesis (2.21): ``R (..., n, 3, 3)``, ``P (..., n, 3)``."""
    B = _check_base(base)
    (T,) = _section_transforms(_as_q(q), order=0)
    A = np.stack(_prefix(T)[1:], axis=-3)
    return B @ A[..., :3, :3], np.einsum("ij,...j->...i", B, A[..., :3, 3])


def spatial_section_tips(q: np.ndarray, base: str = "upright") -> np.ndarray:
    """Tip position of every section, shape ``(..., n, 3)`` (thesis (2.15), (2.21))."""
    return spatial_frames(q, base)[1]


def spatial_tip(q: np.ndarray, base: str = "upright") -> np.ndarray:
    """Tip position of the arm, shape ``(..., 3)`` (thesis (2.20) for n = 2, (2.21))."""
    return spatial_frames(q, base)[1][..., -1, :]


def spatial_backbone(
    q: np.ndarray, points_per_section: int = 20, base: str = "upright"
) -> np.ndarray:
    """Points along the arcs from the base to the tip, shape ``(..., n*pps + 1, 3)``.

    Section i is sampled at local arc lengths ``l = u s_i``, ``u = 1/pps, ..., 1``:
    ``P_{i-1} + R_{i-1} Rz(phi_i) a(l, k_i)`` (thesis (2.15), (2.21)); point 0 is the base.
    """
    if int(points_per_section) != points_per_section or points_per_section < 1:
        raise ValueError(f"points_per_section must be an integer >= 1, got {points_per_section!r}")
    pps = int(points_per_section)
    B = _check_base(base)
    q = _as_q(q)
    s, k, phi = _split(q)
    (T,) = _section_transforms(q, order=0)
    A = _prefix(T)
    u = np.arange(1, pps + 1) / pps
    pts = [np.zeros(q.shape[:-1] + (1, 3))]
    for i in range(s.shape[-1]):
        l = s[..., i, None] * u  # (..., pps)
        f1, f2 = arc_functions(k[..., i, None] * l)
        x, z = l * f1, l * f2
        c, sp = np.cos(phi[..., i, None]), np.sin(phi[..., i, None])
        local = np.stack([c * x, sp * x, z], axis=-1)  # Rz(phi_i) a(l, k_i)
        Ai = A[i][..., None, :, :]
        pts.append(Ai[..., :3, 3] + np.einsum("...ij,...j->...i", Ai[..., :3, :3], local))
    return np.einsum("ij,...j->...i", B, np.concatenate(pts, axis=-2))


def spatial_jacobian(q: np.ndarray, base: str = "upright") -> np.ndarray:
    """Analytic tip Jacobian ``d tip / d q``, shape ``(..., 3, 3n)`` (thesis (3.1), App. C).

    Column ``(i, j)``: ``A_{i-1} (dT_i/dq_ij) h_i`` with ``A`` the frames before section i
    and ``h_i`` the tip seen from section i's tip frame.
    """
    B = _check_base(base)
    q = _as_q(q)
    T, dT = _section_transforms(q, order=1)
    A, h = _prefix(T), _suffix_points(T)
    cols = [
        np.einsum("...ab,...jbc,...c->...aj", A[i], dT[..., i, :, :, :], h[i + 1])
        for i in range(T.shape[-3])
    ]
    J = np.concatenate(cols, axis=-1)[..., :3, :]
    return np.einsum("ij,...jk->...ik", B, J)


def spatial_jacobian_dot(q: np.ndarray, qd: np.ndarray, base: str = "upright") -> np.ndarray:
    """Analytic ``dJ/dt = sum_l (dJ/dq_l) qd_l``, shape ``(..., 3, 3n)``.

    Product rule on ``A_{i-1} dT_ij h_i`` with ``Adot_i = Adot_{i-1} T_i + A_{i-1} Tdot_i``,
    ``hdot_{i-1} = Tdot_i h_i + T_i hdot_i`` and the exact second derivatives of ``T_i``.
    """
    B = _check_base(base)
    q, qd = _as_q(q), _as_q(qd, "qd")
    if q.shape[-1] != qd.shape[-1]:
        raise ValueError(
            f"q and qd must have the same last dimension, got shapes {q.shape} and {qd.shape}"
        )
    q, qd = np.broadcast_arrays(q, qd)
    T, dT, ddT = _section_transforms(q, order=2)
    n = T.shape[-3]
    qd3 = qd.reshape(qd.shape[:-1] + (n, 3))
    Tdot = np.einsum("...njab,...nj->...nab", dT, qd3)
    dTdot = np.einsum("...njlab,...nl->...njab", ddT, qd3)
    A, h = _prefix(T), _suffix_points(T)
    Adot = [np.zeros_like(A[0])]
    for i in range(n):
        Adot.append(Adot[i] @ T[..., i, :, :] + A[i] @ Tdot[..., i, :, :])
    hdot = [np.zeros_like(h[n])] * (n + 1)
    for i in range(n, 0, -1):
        hdot[i - 1] = np.einsum("...ab,...b->...a", Tdot[..., i - 1, :, :], h[i]) + np.einsum(
            "...ab,...b->...a", T[..., i - 1, :, :], hdot[i]
        )
    cols = []
    for i in range(n):
        d, dd = dT[..., i, :, :, :], dTdot[..., i, :, :, :]
        cols.append(
            np.einsum("...ab,...jbc,...c->...aj", Adot[i], d, h[i + 1])
            + np.einsum("...ab,...jbc,...c->...aj", A[i], dd, h[i + 1])
            + np.einsum("...ab,...jbc,...c->...aj", A[i], d, hdot[i + 1])
        )
    Jd = np.concatenate(cols, axis=-1)[..., :3, :]
    return np.einsum("ij,...jk->...ik", B, Jd)


def to_curvature_vector(
    q: np.ndarray, absolute: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(s, kx, ky)`` per section, each ``(..., n)``: ``kx = k cos Phi``, ``ky = k sin Phi``.

    docs/MODEL.md section 3: coordinates in which the spatial model is regular at ``k = 0``.
    With ``absolute=True`` (default) ``Phi_i = phi_1 + ... + phi_i`` is the bending-plane
    angle of the torsion-free composition ``Rz(Phi) Ry(th) Rz(-Phi)`` (docs/MODEL.md section 2),
    so ``(s, kx, ky)`` determines the shape and the tip is a smooth function of it.
    ``absolute=False`` uses the thesis's relative ``phi_i`` literally; those coordinates do
    not determine the shape downstream of a section whose ``k`` changes sign or vanishes.
    """
    s, k, phi = _split(_as_q(q))
    ang = np.cumsum(phi, axis=-1) if absolute else phi
    return s.copy(), k * np.cos(ang), k * np.sin(ang)


def from_curvature_vector(
    s: np.ndarray, kx: np.ndarray, ky: np.ndarray, absolute: bool = True
) -> np.ndarray:
    """Inverse of :func:`to_curvature_vector`: ``q (..., 3n)`` with ``k = |(kx, ky)| >= 0``.

    ``Phi_i = atan2(ky_i, kx_i)`` (``0`` for a straight section); with ``absolute=True``
    the thesis's relative angles are ``phi_i = Phi_i - Phi_{i-1}`` (``Phi_0 = 0``).
    """
    s, kx, ky = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (s, kx, ky)))
    if s.ndim == 0:
        raise ValueError("s, kx, ky must have shape (..., n) with n >= 1 sections, got scalars")
    ang = np.arctan2(ky, kx)
    if absolute:
        ang = np.diff(ang, axis=-1, prepend=0.0)
    q = np.stack([s, np.hypot(kx, ky), ang], axis=-1)
    return q.reshape(q.shape[:-2] + (3 * s.shape[-1],))
