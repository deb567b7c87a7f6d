"""Planar kinematics, thesis (2.5), (2.7), (2.12): closed forms, Jacobians, k = 0."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_planar_q

from octarm_gym.model.planar_kinematics import (
    planar_backbone,
    planar_jacobian,
    planar_jacobian_dot,
    planar_section_tips,
    planar_tip,
)


def closed_form_two_section(q):
    """Thesis (2.13), valid for non-zero curvatures."""
    s1, k1, s2, k2 = q
    t1, t2 = s1 * k1, s2 * k2
    X = (1 / k1 - np.cos(t1) / k1 + np.cos(t1) / k2 - np.cos(t1) * np.cos(t2) / k2
         + np.sin(t1) * np.sin(t2) / k2)
    Z = (np.sin(t1) / k1 - np.sin(t1) / k2 + np.sin(t1) * np.cos(t2) / k2
         + np.cos(t1) * np.sin(t2) / k2)
    return np.array([X, Z])


def fd_jacobian(f, q, h=1e-6):
    cols = []
    for i in range(q.shape[-1]):
        e = np.zeros_like(q)
        e[i] = h
        cols.append((f(q + e) - f(q - e)) / (2 * h))
    return np.stack(cols, axis=-1)


def test_single_section_matches_thesis_2_5_2_7():
    s, k = 0.4, 2.5
    th = s * k
    tip = planar_tip(np.array([s, k]))
    np.testing.assert_allclose(tip, [(1 - np.cos(th)) / k, np.sin(th) / k], rtol=1e-14)


def test_two_section_matches_closed_form_2_13():
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = np.array([rng.uniform(0.2, 0.6), rng.uniform(0.5, 6) * rng.choice([-1, 1]),
                      rng.uniform(0.2, 0.6), rng.uniform(0.5, 6) * rng.choice([-1, 1])])
        np.testing.assert_allclose(planar_tip(q), closed_form_two_section(q), atol=1e-13)


def test_straight_arm_is_exact_at_zero_curvature(params):
    q = params.q_rest
    np.testing.assert_array_equal(planar_tip(q), [0.0, params.s0.sum()])
    J = planar_jacobian(q)
    assert np.all(np.isfinite(J))
    # d tip / d s_i = +Z for a straight arm; d tip / d k_i = (s_i^2/2 + s_i * downstream) X
    np.testing.assert_allclose(J[:, 0::2], [[0, 0, 0], [1, 1, 1]], atol=1e-15)
    s = params.s0
    downstream = np.array([s[1] + s[2], s[2], 0.0])
    np.testing.assert_allclose(J[0, 1::2], s**2 / 2 + s * downstream, rtol=1e-14)


@pytest.mark.parametrize("k_scale", [0.6, 1e-8, 0.0])
def test_jacobian_matches_finite_differences(params, k_scale):
    rng = np.random.default_rng(1)
    for q in random_planar_q(rng, params, size=10, k_scale=1.0):
        q = q.copy()
        q[1::2] *= k_scale
        for base in ("upright", "inverted"):
            J = planar_jacobian(q, base=base)
            Jfd = fd_jacobian(lambda x, b=base: planar_tip(x, base=b), q)
            np.testing.assert_allclose(J, Jfd, atol=1e-8)


@pytest.mark.parametrize("k_scale", [0.6, 1e-8])
def test_jacobian_dot_matches_finite_differences(params, k_scale):
    rng = np.random.default_rng(2)
    for q in random_planar_q(rng, params, size=10):
        q = q.copy()
        q[1::2] *= k_scale
        qd = rng.normal(size=q.shape)
        h = 1e-6
        Jd_fd = (planar_jacobian(q + h * qd) - planar_jacobian(q - h * qd)) / (2 * h)
        np.testing.assert_allclose(planar_jacobian_dot(q, qd), Jd_fd, atol=1e-7)


def test_continuity_through_zero_curvature():
    base = np.array([0.38, 0.0, 0.34, 1.5, 0.38, 0.0])
    for eps in (1e-9, -1e-9, 1e-5):
        q = base.copy()
        q[1::2] += eps
        np.testing.assert_allclose(planar_tip(q), planar_tip(base), atol=2 * abs(eps))
        np.testing.assert_allclose(planar_jacobian(q), planar_jacobian(base), atol=2 * abs(eps))


def test_series_branch_boundary_is_smooth():
    """Values just inside and outside the series branch (|k s| = 0.5) agree."""
    for th in (0.5 - 1e-12, 0.5 + 1e-12):
        q = np.array([0.5, th / 0.5])
        a, b = planar_jacobian_dot(q, np.array([0.3, 1.1])), planar_jacobian_dot(
            np.array([0.5, 1.0]), np.array([0.3, 1.1]))
        np.testing.assert_allclose(a, b, atol=1e-10)


def test_batch_and_single_agree(params):
    rng = np.random.default_rng(3)
    Q = random_planar_q(rng, params, size=7).reshape(7, 6)
    QD = rng.normal(size=Q.shape)
    batch = planar_jacobian_dot(Q.reshape(7, 1, 6), QD.reshape(7, 1, 6))
    assert batch.shape == (7, 1, 2, 6)
    for i in range(7):
        np.testing.assert_array_equal(batch[i, 0], planar_jacobian_dot(Q[i], QD[i]))
        np.testing.assert_array_equal(planar_section_tips(Q)[i], planar_section_tips(Q[i]))


def test_backbone_endpoints_and_length(params):
    q = np.array([0.35, 1.0, 0.35, 2.0, 0.4, 3.0])
    pts = planar_backbone(q, points_per_section=400)
    np.testing.assert_array_equal(pts[0], [0, 0])
    np.testing.assert_allclose(pts[-1], planar_tip(q), atol=1e-15)
    length = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
    np.testing.assert_allclose(length, q[0::2].sum(), rtol=1e-5)


def test_inverted_base_mirrors_z():
    q = np.array([0.35, 1.0, 0.35, -2.0])
    up, down = planar_tip(q), planar_tip(q, base="inverted")
    np.testing.assert_allclose(down, [up[0], -up[1]])


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="2n"):
        planar_tip(np.zeros(5))
    with pytest.raises(ValueError, match="base must be one of"):
        planar_tip(np.zeros(4), base="sideways")
    with pytest.raises(ValueError, match="broadcast"):
        planar_jacobian_dot(np.zeros((3, 4)), np.zeros((2, 4)))
