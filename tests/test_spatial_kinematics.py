"""Spatial PCC kinematics against the thesis (2.13), (2.15), (2.19)-(2.21), Appendix C."""

from __future__ import annotations

import numpy as np
import pytest

from octarm_gym.model.spatial_kinematics import (
    arc_functions,
    from_curvature_vector,
    spatial_backbone,
    spatial_frames,
    spatial_jacobian,
    spatial_jacobian_dot,
    spatial_section_tips,
    spatial_tip,
    to_curvature_vector,
)

BASES = ["upright", "inverted"]
FLIP = np.diag([1.0, -1.0, -1.0])


def random_q(rng: np.random.Generator, n: int, batch: int, kmax: float = 6.0) -> np.ndarray:
    q = np.empty((batch, 3 * n))
    q[:, 0::3] = rng.uniform(0.2, 0.6, (batch, n))
    q[:, 1::3] = rng.uniform(-kmax, kmax, (batch, n))
    q[:, 2::3] = rng.uniform(-np.pi, np.pi, (batch, n))
    return q


def near_straight_q(rng: np.random.Generator, n: int = 3) -> np.ndarray:
    """Configurations with curvatures exactly 0 and within 1e-8 of 0."""
    q = random_q(rng, n, 8)
    q[0, 1::3] = 0.0
    q[1, 1::3] = [1e-9, -1e-8, 3e-12][:n]
    q[2, 1] = 0.0
    q[3, 4 if n > 1 else 1] = -1e-9
    q[4, 1::3] = [0.0, 2.0, -1e-10][:n]
    return q


def fd_jacobian(q: np.ndarray, base: str, h: float = 1e-6) -> np.ndarray:
    cols = [
        (spatial_tip(q + h * e, base) - spatial_tip(q - h * e, base)) / (2 * h)
        for e in np.eye(q.shape[-1])
    ]
    return np.stack(cols, axis=-1)


# ------------------------------------------------------------------ Jacobians
@pytest.mark.parametrize("base", BASES)
@pytest.mark.parametrize("n", [1, 2, 3])
def test_jacobian_matches_finite_differences(base: str, n: int) -> None:
    rng = np.random.default_rng(10 + n)
    q = np.concatenate([random_q(rng, n, 20), near_straight_q(rng, n)])
    J = spatial_jacobian(q, base)
    assert J.shape == (q.shape[0], 3, 3 * n)
    np.testing.assert_allclose(J, fd_jacobian(q, base), rtol=0, atol=2e-9)


@pytest.mark.parametrize("base", BASES)
@pytest.mark.parametrize("n", [1, 2, 3])
def test_jacobian_dot_matches_finite_differences(base: str, n: int) -> None:
    rng = np.random.default_rng(20 + n)
    q = np.concatenate([random_q(rng, n, 20), near_straight_q(rng, n)])
    qd = rng.normal(size=q.shape)
    h = 1e-6
    fd = (spatial_jacobian(q + h * qd, base) - spatial_jacobian(q - h * qd, base)) / (2 * h)
    Jd = spatial_jacobian_dot(q, qd, base)
    assert Jd.shape == fd.shape
    np.testing.assert_allclose(Jd, fd, rtol=0, atol=1e-8)


def test_jacobian_dot_is_linear_in_qd() -> None:
    rng = np.random.default_rng(3)
    q = random_q(rng, 3, 5)
    a, b = rng.normal(size=q.shape), rng.normal(size=q.shape)
    lhs = spatial_jacobian_dot(q, 2.0 * a - b)
    np.testing.assert_allclose(lhs, 2 * spatial_jacobian_dot(q, a) - spatial_jacobian_dot(q, b),
                               atol=1e-12)
    np.testing.assert_array_equal(spatial_jacobian_dot(q, 0 * a), 0.0)


# ------------------------------------------------------------------ thesis closed forms
def closed_form_2_20(q: np.ndarray, printed: bool = False) -> np.ndarray:
    """Thesis (2.20); ``printed=True`` keeps the misprinted last terms of X and Y."""
    s1, k1, p1, s2, k2, p2 = np.moveaxis(q, -1, 0)
    c1, sn1, c2, sn2 = np.cos(k1 * s1), np.sin(k1 * s1), np.cos(k2 * s2), np.sin(k2 * s2)
    cp1, sp1, cp2, sp2 = np.cos(p1), np.sin(p1), np.cos(p2), np.sin(p2)
    lastx, lasty = (cp2, sp2) if printed else (cp1, sp1)
    X = (cp1 / k1 - c1 * cp1 / k1 + c1 * cp1 * cp2 / k2 - c1 * c2 * cp1 * cp2 / k2
         - sp1 * sp2 / k2 + c2 * sp1 * sp2 / k2 + sn1 * sn2 * lastx / k2)
    Y = (sp1 / k1 - c1 * sp1 / k1 + c1 * sp1 * cp2 / k2 - c1 * c2 * sp1 * cp2 / k2
         + cp1 * sp2 / k2 - c2 * cp1 * sp2 / k2 + sn1 * sn2 * lasty / k2)
    Z = sn1 / k1 - sn1 * cp2 / k2 + sn1 * c2 * cp2 / k2 + c1 * sn2 / k2
    return np.stack([X, Y, Z], axis=-1)


def test_two_sections_equal_closed_form_2_20() -> None:
    rng = np.random.default_rng(4)
    q = random_q(rng, 2, 200)
    q[:, 1::3] = np.sign(q[:, 1::3]) * rng.uniform(0.5, 6.0, (200, 2))  # (2.20) has 1/k
    np.testing.assert_allclose(spatial_tip(q), closed_form_2_20(q), rtol=0, atol=1e-12)


def test_printed_2_20_has_the_phi_typo() -> None:
    """Documented erratum: the printed last X, Y terms use phi2 where (2.19) gives phi1."""
    q = np.array([0.4, 3.0, np.pi / 2, 0.3, 4.0, 0.0])  # the whole arm in the Y-Z plane
    tip = spatial_tip(q)
    assert abs(tip[0]) < 1e-15
    assert abs(closed_form_2_20(q, printed=True)[0]) > 1e-2
    np.testing.assert_allclose(closed_form_2_20(q), tip, atol=1e-15)


def test_single_section_is_2_15() -> None:
    rng = np.random.default_rng(5)
    q = random_q(rng, 1, 50)
    q[:, 1] = rng.uniform(0.5, 6.0, 50)
    s, k, phi = q.T
    th = k * s
    ref = np.stack([np.cos(phi) * (1 - np.cos(th)), np.sin(phi) * (1 - np.cos(th)),
                    np.sin(th)], -1) / k[:, None]
    np.testing.assert_allclose(spatial_tip(q), ref, atol=1e-13)


def test_planar_special_case_is_2_13() -> None:
    rng = np.random.default_rng(6)
    q = random_q(rng, 2, 100)
    q[:, 2::3] = 0.0
    q[:, 1::3] = np.sign(q[:, 1::3]) * rng.uniform(0.5, 6.0, (100, 2))
    s1, k1, _, s2, k2, _ = q.T
    t1, t2 = k1 * s1, k2 * s2
    X = (1 / k1 - np.cos(t1) / k1 + np.cos(t1) / k2 - np.cos(t1) * np.cos(t2) / k2
         + np.sin(t1) * np.sin(t2) / k2)
    Z = (np.sin(t1) / k1 - np.sin(t1) / k2 + np.sin(t1) * np.cos(t2) / k2
         + np.cos(t1) * np.sin(t2) / k2)
    tip = spatial_tip(q)
    np.testing.assert_array_equal(tip[:, 1], 0.0)
    np.testing.assert_allclose(tip[:, [0, 2]], np.stack([X, Z], -1), atol=1e-12)


def test_three_section_planar_chain_2_12() -> None:
    """phi = 0: the planar recursion (2.12) with cumulative bend angles."""
    rng = np.random.default_rng(7)
    q = random_q(rng, 3, 30)
    q[:, 2::3] = 0.0
    P, ang = np.zeros((30, 2)), np.zeros(30)
    for i in range(3):
        s, k = q[:, 3 * i], q[:, 3 * i + 1]
        th = k * s
        loc = np.stack([(1 - np.cos(th)) / k, np.sin(th) / k], -1)
        R = np.array([[np.cos(ang), np.sin(ang)], [-np.sin(ang), np.cos(ang)]])  # (2, 2, B)
        P = P + np.einsum("ijb,bj->bi", R, loc)
        ang = ang + th
    np.testing.assert_allclose(spatial_tip(q)[:, [0, 2]], P, atol=1e-12)


def test_appendix_c_single_section_jacobian_and_orthogonality() -> None:
    rng = np.random.default_rng(8)
    q = np.concatenate([random_q(rng, 1, 100), near_straight_q(rng, 1)])
    J = spatial_jacobian(q)
    Js, Jk, Jp = J[..., 0], J[..., 1], J[..., 2]
    np.testing.assert_allclose(np.einsum("bi,bi->b", Jk, Jp), 0.0, atol=1e-15)
    np.testing.assert_allclose(np.einsum("bi,bi->b", Js, Jp), 0.0, atol=1e-15)
    s, k, phi = q.T
    th = k * s
    # App. C (25) and (27); (26) with the "-1" the printed X, Y entries drop.
    np.testing.assert_allclose(Js, np.stack([np.sin(th) * np.cos(phi), np.sin(th) * np.sin(phi),
                                             np.cos(th)], -1), atol=1e-15)
    big = np.abs(k) > 0.5
    kb, tb, pb = k[big], th[big], phi[big]
    dxk = (np.cos(tb) + tb * np.sin(tb) - 1) / kb**2
    dzk = (tb * np.cos(tb) - np.sin(tb)) / kb**2
    ref_k = np.stack([np.cos(pb) * dxk, np.sin(pb) * dxk, dzk], -1)
    np.testing.assert_allclose(Jk[big], ref_k, atol=1e-13)
    ref_p = np.stack([-np.sin(pb), np.cos(pb), 0 * pb], -1) * ((1 - np.cos(tb)) / kb)[:, None]
    np.testing.assert_allclose(Jp[big], ref_p, atol=1e-13)
    # the phi column vanishes for a straight single section (docs/MODEL.md section 3)
    np.testing.assert_array_equal(Jp[k == 0], 0.0)


# ------------------------------------------------------------------ k = 0
def test_arc_functions_against_high_precision() -> None:
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 40
    ths = [0.0, 1e-12, 1e-6, 1e-3, 0.05, 0.2, 0.4999999, 0.5, 0.5000001, 0.8, 2.0, 3.1, -0.3, -2.5]
    got = np.array(arc_functions(np.array(ths), order=2))

    def f1(x):
        return (1 - mp.cos(x)) / x if x != 0 else mp.mpf(0)

    def f2(x):
        return mp.sin(x) / x if x != 0 else mp.mpf(1)

    for j, th in enumerate(ths):
        t = mp.mpf(th) if th != 0 else mp.mpf("1e-25")
        ref = [f1(t), f2(t), mp.diff(f1, t), mp.diff(f2, t), mp.diff(f1, t, 2), mp.diff(f2, t, 2)]
        np.testing.assert_allclose(got[:, j], np.array([float(r) for r in ref]), rtol=0,
                                   atol=1e-15, err_msg=f"th = {th}")


def test_finite_and_continuous_through_zero_curvature() -> None:
    rng = np.random.default_rng(9)
    for base in BASES:
        q0 = random_q(rng, 3, 10)
        q0[:, 1::3] = 0.0
        qd = rng.normal(size=q0.shape)
        funcs = {
            "tip": lambda q, b=base: spatial_tip(q, b),
            "J": lambda q, b=base: spatial_jacobian(q, b),
            "Jdot": lambda q, b=base, v=qd: spatial_jacobian_dot(q, v, b),
            "backbone": lambda q, b=base: spatial_backbone(q, 7, b),
        }
        for name, f in funcs.items():
            f0 = f(q0)
            assert np.all(np.isfinite(f0)), name
            for i in range(3):
                e = np.zeros(9)
                e[3 * i + 1] = 1e-9
                fp, fm = f(q0 + e), f(q0 - e)
                # no jump and no kink: the symmetric second difference is O(dk^2)
                np.testing.assert_allclose(fp + fm - 2 * f0, 0.0, atol=1e-14, err_msg=name)
                np.testing.assert_allclose(fp, f0, atol=1e-8, err_msg=name)
        # first-order Taylor through k = 0 with the analytic k columns
        J0 = spatial_jacobian(q0, base)
        for i in range(3):
            e = np.zeros(9)
            e[3 * i + 1] = 1e-9
            np.testing.assert_allclose(spatial_tip(q0 + e, base),
                                       spatial_tip(q0, base) + 1e-9 * J0[..., 3 * i + 1],
                                       atol=1e-15)


def test_straight_arm_points_along_the_base_axis() -> None:
    q = np.array([0.3, 0.0, 0.7, 0.2, 0.0, -1.0, 0.4, 0.0, 2.0])
    np.testing.assert_allclose(spatial_tip(q), [0, 0, 0.9], atol=1e-15)
    np.testing.assert_allclose(spatial_tip(q, "inverted"), [0, 0, -0.9], atol=1e-15)
    R, _ = spatial_frames(q)
    np.testing.assert_allclose(R[-1] @ [0, 0, 1], [0, 0, 1], atol=1e-15)


# ------------------------------------------------------------------ shapes, batching, frames
def test_batch_matches_single_and_any_leading_shape() -> None:
    rng = np.random.default_rng(11)
    q = random_q(rng, 3, 6)
    qd = rng.normal(size=q.shape)
    for f in (spatial_tip, spatial_section_tips, spatial_jacobian, spatial_backbone):
        batch = f(q)
        np.testing.assert_allclose(batch, np.stack([f(qi) for qi in q]), atol=1e-15)
        np.testing.assert_allclose(f(q.reshape(2, 3, 9)), batch.reshape((2, 3) + batch.shape[1:]),
                                   atol=1e-15)
    Jd = spatial_jacobian_dot(q, qd)
    single = [spatial_jacobian_dot(a, b) for a, b in zip(q, qd, strict=True)]
    np.testing.assert_allclose(Jd, np.stack(single), atol=1e-15)
    assert spatial_tip(q[0]).shape == (3,)
    assert spatial_jacobian(q[0]).shape == (3, 9)
    R, P = spatial_frames(q[0])
    assert R.shape == (3, 3, 3) and P.shape == (3, 3)


def test_frames_are_rotations_and_tangent_is_the_arc_direction() -> None:
    rng = np.random.default_rng(12)
    q = random_q(rng, 3, 10)
    R, P = spatial_frames(q)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)
    np.testing.assert_allclose(P, spatial_section_tips(q), atol=0)
    # the frame's z axis is the backbone tangent at each section tip
    pps = 2000
    pts = spatial_backbone(q, pps)
    for i in range(3):
        tangent = (pts[:, (i + 1) * pps] - pts[:, (i + 1) * pps - 1])
        tangent /= np.linalg.norm(tangent, axis=-1, keepdims=True)
        np.testing.assert_allclose(tangent, R[:, i, :, 2], atol=1e-3)
    # d tip / d s_n is the tip tangent (App. C (25))
    np.testing.assert_allclose(spatial_jacobian(q)[..., 6], R[:, 2, :, 2], atol=1e-14)


@pytest.mark.parametrize("base", BASES)
def test_backbone_endpoints_and_section_tips(base: str) -> None:
    rng = np.random.default_rng(13)
    q = np.concatenate([random_q(rng, 3, 10), near_straight_q(rng)])
    pps = 9
    pts = spatial_backbone(q, pps, base)
    assert pts.shape == (q.shape[0], 3 * pps + 1, 3)
    np.testing.assert_array_equal(pts[:, 0], 0.0)
    np.testing.assert_allclose(pts[:, -1], spatial_tip(q, base), atol=1e-15)
    np.testing.assert_allclose(pts[:, pps::pps], spatial_section_tips(q, base), atol=1e-15)


def test_backbone_arc_length_converges_to_s() -> None:
    rng = np.random.default_rng(14)
    q = random_q(rng, 3, 5, kmax=8.0)
    errs = []
    for pps in (25, 100, 400):
        pts = spatial_backbone(q, pps)
        seg = np.linalg.norm(np.diff(pts, axis=-2), axis=-1).reshape(5, 3, pps).sum(-1)
        errs.append(np.abs(seg - q[:, 0::3]).max())
        assert np.all(seg <= q[:, 0::3] + 1e-12)  # chords are shorter than the arc
    assert errs[-1] < 1e-5
    assert errs[1] < errs[0] / 10 and errs[2] < errs[1] / 10  # second-order convergence


def test_inverted_base_mirrors_upright() -> None:
    rng = np.random.default_rng(15)
    q = random_q(rng, 3, 10)
    qd = rng.normal(size=q.shape)
    np.testing.assert_allclose(spatial_tip(q, "inverted"), spatial_tip(q) @ FLIP, atol=1e-15)
    np.testing.assert_allclose(spatial_jacobian(q, "inverted"), FLIP @ spatial_jacobian(q),
                               atol=1e-15)
    np.testing.assert_allclose(spatial_jacobian_dot(q, qd, "inverted"),
                               FLIP @ spatial_jacobian_dot(q, qd), atol=1e-15)
    np.testing.assert_allclose(spatial_backbone(q, 5, "inverted"), spatial_backbone(q, 5) @ FLIP,
                               atol=1e-15)
    Ru, _ = spatial_frames(q)
    Ri, _ = spatial_frames(q, "inverted")
    np.testing.assert_allclose(Ri, FLIP @ Ru, atol=1e-15)
    # the inverted arm hangs: below the base while the total bend stays under pi/2
    qs = q.copy()
    qs[:, 1::3] = 0.5  # total bend < 0.9 rad < pi/2
    assert np.all(spatial_backbone(qs, 5, "inverted")[:, 1:, 2] < 0)


# ------------------------------------------------------------------ curvature vector
def test_curvature_vector_round_trip_and_shape() -> None:
    rng = np.random.default_rng(16)
    s, kx, ky = rng.uniform(0.2, 0.5, (2, 4, 3)), rng.normal(size=(2, 4, 3)), rng.normal(
        size=(2, 4, 3))
    kx[0, 0, 1] = ky[0, 0, 1] = 0.0
    for absolute in (True, False):
        q = from_curvature_vector(s, kx, ky, absolute=absolute)
        assert q.shape == (2, 4, 9)
        assert np.all(q[..., 1::3] >= 0)
        back = to_curvature_vector(q, absolute=absolute)
        for a, b in zip(back, (s, kx, ky), strict=True):
            np.testing.assert_allclose(a, b, atol=1e-14)


def test_curvature_vector_determines_the_shape() -> None:
    """(s, kx, ky) with absolute angles: same shape for (k, phi) and (-k, phi + pi), k = 0."""
    rng = np.random.default_rng(17)
    q = random_q(rng, 3, 20)
    q[:3, 1] = 0.0  # straight first section: its phi still twists the downstream frames
    q2 = from_curvature_vector(*to_curvature_vector(q))
    np.testing.assert_allclose(spatial_backbone(q2, 6), spatial_backbone(q, 6), atol=1e-14)
    # the tip is continuous in (kx, ky) at the origin, from every direction
    s = np.full(3, 0.3)
    kx1 = 1e-9 * np.cos(np.linspace(0, 2 * np.pi, 7))[:, None] * [1, 0, 0]
    ky1 = 1e-9 * np.sin(np.linspace(0, 2 * np.pi, 7))[:, None] * [1, 0, 0]
    other_kx, other_ky = np.array([0, 2.0, -1.0]), np.array([0, 1.0, 3.0])
    tips = spatial_tip(from_curvature_vector(s, kx1 + other_kx, ky1 + other_ky))
    np.testing.assert_allclose(tips, np.broadcast_to(tips[0], tips.shape), rtol=0, atol=1e-9)


# ------------------------------------------------------------------ bad inputs
def test_bad_inputs_raise() -> None:
    with pytest.raises(ValueError, match=r"\(\.\.\., 3n\).*\(2, 5\)"):
        spatial_tip(np.zeros((2, 5)))
    with pytest.raises(ValueError, match="3n"):
        spatial_jacobian(np.zeros(0))
    with pytest.raises(ValueError, match="3n"):
        spatial_tip(1.0)
    with pytest.raises(ValueError, match=r"unknown base 'sideways'.*upright.*inverted"):
        spatial_tip(np.zeros(3), base="sideways")
    with pytest.raises(ValueError, match="unknown base"):
        spatial_backbone(np.zeros(3), base="down")
    with pytest.raises(ValueError, match="same last dimension"):
        spatial_jacobian_dot(np.zeros(6), np.zeros(9))
    with pytest.raises(ValueError, match="points_per_section"):
        spatial_backbone(np.zeros(3), points_per_section=0)
