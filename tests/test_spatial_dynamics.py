"""Spatial PCC Lagrangian in curvature-vector coordinates (docs/MODEL.md 3): structure, energy,
finite differences, k = 0, the planar reduction, rotation invariance, conversions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from octarm_gym.model import _spatial_kernels as S
from octarm_gym.model.dynamics import PlanarPCC, gauss_legendre_unit
from octarm_gym.model.params import PlanarParams
from octarm_gym.model.planar_kinematics import planar_points
from octarm_gym.model.spatial_dynamics import (
    SpatialPCC,
    from_thesis,
    rotate_about_base,
    to_thesis,
)
from octarm_gym.model.spatial_kinematics import spatial_backbone, spatial_tip

PLANE = np.array([0, 1, 3, 4, 6, 7])      # (s, kx) of each section: the planar coordinates
OUT = np.array([2, 5, 8])                 # ky of each section
ROTARY = dict(radius=[0.05, 0.04, 0.03])


def fd(f, x, direction, h=1e-6):
    return (f(x + h * direction) - f(x - h * direction)) / (2 * h)


def random_x(rng, params, size, k_scale=0.6):
    """Random spatial configurations ``(size, 3n)``: lengths in the limits, curvature vectors
    of random direction with ``|k| <= k_scale k_max``."""
    n = params.n_sections
    s = rng.uniform(params.s_min, params.s_max, size=(size, n))
    k = rng.uniform(0, 1, size=(size, n)) * params.k_max * k_scale
    a = rng.uniform(-np.pi, np.pi, size=(size, n))
    return np.stack([s, k * np.cos(a), k * np.sin(a)], axis=-1).reshape(size, 3 * n)


def embed(q: np.ndarray) -> np.ndarray:
    """Planar ``[s, k, ...]`` -> spatial ``[s, k, 0, ...]``."""
    x = np.zeros(q.shape[:-1] + (q.shape[-1] // 2 * 3,))
    x[..., 0::3], x[..., 1::3] = q[..., 0::2], q[..., 1::2]
    return x


@pytest.fixture(scope="module")
def sarm(params):
    return SpatialPCC(params)


@pytest.fixture(scope="module")
def sarm_rot(params):
    return SpatialPCC(params.replace(**ROTARY), gravity=[0.8, -2.0, -9.81])


# ------------------------------------------------------------------ structure
def test_stumpff_functions_match_their_closed_forms():
    x = np.array([0.0, 1e-12, 1e-4, 0.3, 3.99999, 4.0, 4.00001, 9.0, 30.0])
    for xi in x:
        c = np.array(S.stumpff(xi))
        a = math.sqrt(xi)
        exact = [sum((-xi) ** m / math.factorial(2 * m + j) for m in range(40)) for j in range(7)]
        if xi > 1:  # the series in float is inaccurate there; closed forms instead
            exact[:3] = [math.cos(a), math.sin(a) / a, (1 - math.cos(a)) / xi]
        np.testing.assert_allclose(c[:3], exact[:3], rtol=1e-14, atol=1e-16)
        np.testing.assert_allclose(c, exact, rtol=1e-9 if xi > 1 else 1e-14, atol=1e-15)


def test_mass_matrix_symmetric_positive_definite(sarm, sarm_rot, params):
    rng = np.random.default_rng(0)
    X = random_x(rng, params, 50, k_scale=1.0)
    X[:5, 1:3] = 0.0  # straight first sections
    for arm in (sarm, sarm_rot):
        M = arm.mass_matrix(X)
        np.testing.assert_allclose(M, np.swapaxes(M, -1, -2), atol=1e-15)
        assert np.all(np.linalg.eigvalsh(M) > 0)


def test_straight_section_mass_matrix_is_analytic():
    """One straight section: M_ss = m/3, M_kxkx = M_kyky = m s^4/20, no coupling."""
    p = PlanarParams(mass=[2.0], s0=[0.4], ke=[1.0], kb=[1.0], damping_s=[0], damping_k=[0],
                     radius=[0], s_min=[0.1], s_max=[1.0], k_max=[10], tau_s_max=[1],
                     tau_k_max=[1])
    M = SpatialPCC(p).mass_matrix(np.array([0.5, 0.0, 0.0]))
    np.testing.assert_allclose(M, np.diag([2.0 / 3, 2.0 * 0.5**4 / 20, 2.0 * 0.5**4 / 20]),
                               atol=1e-15)


def test_point_jacobians_and_their_derivatives_match_finite_differences(sarm, params):
    rng = np.random.default_rng(1)
    n = params.n_sections
    secs, us = np.repeat(np.arange(n), 3), np.tile([0.0, 0.37, 1.0], n)
    for x in random_x(rng, params, 4, k_scale=1.0):
        xd = rng.normal(size=x.shape)
        pts = sarm.points(x, secs, us, xd)
        pos = lambda y: sarm.points(y, secs, us)["pos"]  # noqa: E731
        jac = lambda y: sarm.points(y, secs, us)["jac"]  # noqa: E731
        for k, e in enumerate(np.eye(x.size)):
            np.testing.assert_allclose(pts["jac"][..., k], fd(pos, x, e), atol=1e-8)
        np.testing.assert_allclose(pts["jac_dot"], fd(jac, x, xd), atol=1e-7)
        np.testing.assert_allclose(pts["jac"] @ xd, fd(pos, x, xd), atol=1e-8)


def test_frame_angular_velocity_matches_finite_differences(sarm, params):
    """``[omega]x = Rdot R^T`` at every section tip, from finite differences of the frames;
    the frames are rotations and the tip tangent is the backbone's derivative."""
    rng = np.random.default_rng(2)
    n = params.n_sections
    for x in random_x(rng, params, 4, k_scale=1.0):
        xd = rng.normal(size=x.shape)
        R, P = sarm.frames(x)
        np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape),
                                   atol=1e-14)
        Rdot = fd(lambda y: sarm.frames(y)[0], x, xd)
        W = Rdot @ np.swapaxes(R, -1, -2)
        omega = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=-1)
        pts = sarm.points(x, np.arange(n), np.ones(n), xd)
        np.testing.assert_allclose(pts["omega"], omega, atol=1e-8)
        np.testing.assert_allclose(pts["jac_w"] @ xd, omega, atol=1e-8)
        # the tip frame's z axis is the backbone tangent d pos / d l
        eps = 1e-6
        lo = sarm.points(x, [n - 1], [1 - eps])["pos"][0]
        hi = sarm.points(x, [n - 1], [1.0])["pos"][0]
        np.testing.assert_allclose((hi - lo) / (eps * x[3 * (n - 1)]), R[-1, :, 2], atol=1e-5)
        np.testing.assert_allclose(P[-1], hi, atol=1e-15)


def test_kinetic_energy_matches_finite_difference_velocities(sarm, params):
    """T = 1/2 qd^T M qd equals 1/2 sum m int |dp/dt|^2 with dp/dt from finite differences of
    positions alone (an independent check of M)."""
    rng = np.random.default_rng(3)
    u, w = gauss_legendre_unit(40)
    n = params.n_sections
    secs, us = np.repeat(np.arange(n), u.size), np.tile(u, n)
    for x in random_x(rng, params, 4, k_scale=1.0):
        xd = rng.normal(size=x.shape)
        v = fd(lambda y: sarm.points(y, secs, us)["pos"], x, xd).reshape(n, u.size, 3)
        T_ref = 0.5 * np.sum(params.mass[:, None] * w[None, :] * np.sum(v**2, axis=-1))
        np.testing.assert_allclose(sarm.kinetic_energy(x, xd), T_ref, rtol=1e-8)


def test_rotary_kinetic_energy_is_the_disk_energy(params):
    """With rotary inertia, T - T_translation = 1/2 sum m int Om^T (r^2/4)(I + t t^T) Om du,
    Om and t from the frames at the points (finite differences of positions for t)."""
    p = params.replace(**ROTARY)
    arm, bare = SpatialPCC(p), SpatialPCC(params)
    u, w = gauss_legendre_unit(12)
    n = params.n_sections
    secs, us = np.repeat(np.arange(n), u.size), np.tile(u, n)
    rng = np.random.default_rng(4)
    for x in random_x(rng, params, 3, k_scale=1.0):
        xd = rng.normal(size=x.shape)
        om = arm.points(x, secs, us, xd)["omega"].reshape(n, u.size, 3)
        ds = np.repeat(x[0::3], u.size)
        t = (arm.points(x, secs, us + 1e-7)["pos"] - arm.points(x, secs, us - 1e-7)["pos"])
        t = (t / (2e-7 * ds[:, None])).reshape(n, u.size, 3)
        dens = np.einsum("nui,nui->nu", om, om) + np.einsum("nui,nui->nu", om, t) ** 2
        T_rot = 0.5 * np.sum((p.mass * p.radius**2 / 4)[:, None] * w[None, :] * dens)
        np.testing.assert_allclose(arm.kinetic_energy(x, xd) - bare.kinetic_energy(x, xd), T_rot,
                                   rtol=1e-7)


@pytest.mark.parametrize("rotary", [False, True])
def test_skew_symmetry_mdot_minus_2c(params, rotary):
    """thesis (3.4): Mdot - 2C skew, Mdot from finite differences along xd."""
    arm = SpatialPCC(params.replace(**ROTARY) if rotary else params)
    rng = np.random.default_rng(5)
    for x in random_x(rng, params, 6, k_scale=1.0):
        xd = rng.normal(size=x.shape)
        Sk = fd(arm.mass_matrix, x, xd) - 2 * arm.coriolis_matrix(x, xd)
        np.testing.assert_allclose(Sk, -Sk.T, atol=1e-7)
        xi = rng.normal(size=x.shape)
        assert abs(xi @ Sk @ xi) < 1e-7 * (1 + np.abs(Sk).max())


@pytest.mark.parametrize("rotary", [False, True])
def test_coriolis_equals_christoffel_form(params, rotary):
    """C xd from Christoffel symbols of finite-difference dM/dx (independent of Jdot)."""
    arm = SpatialPCC(params.replace(**ROTARY) if rotary else params)
    rng = np.random.default_rng(6)
    n = arm.n_dof
    for x in random_x(rng, params, 3, k_scale=1.0):
        xd = rng.normal(size=n)
        dM = np.stack([fd(arm.mass_matrix, x, np.eye(n)[k]) for k in range(n)], axis=-1)
        ref = np.einsum("ijk,j,k->i", dM, xd, xd) - 0.5 * np.einsum("jki,j,k->i", dM, xd, xd)
        np.testing.assert_allclose(arm.coriolis_matrix(x, xd) @ xd, ref, atol=1e-6)
        h = arm.nonlinear_forces(x, xd) - arm.gravity(x) - arm.elastic_forces(x)
        np.testing.assert_allclose(h, ref, atol=1e-6)


def test_potential_forces_are_gradients(sarm_rot, params):
    rng = np.random.default_rng(7)
    n = sarm_rot.n_dof
    for x in random_x(rng, params, 4, k_scale=1.0):
        grad = np.array([fd(sarm_rot.potential_energy, x, np.eye(n)[k]) for k in range(n)])
        np.testing.assert_allclose(sarm_rot.gravity(x) + sarm_rot.elastic_forces(x), grad, atol=1e-7)
    np.testing.assert_array_equal(sarm_rot.elastic_forces(sarm_rot.q_rest), np.zeros(n))


X0 = np.array([0.35, 1.0, 0.4, 0.35, -1.5, 1.2, 0.4, 2.0, -2.2])
XD0 = np.array([0.05, 0.5, -0.3, -0.05, 1.0, 0.6, 0.05, -1.0, 0.8])


# ------------------------------------------------------------------ k = 0
def test_exact_and_finite_at_and_near_zero_curvature(sarm_rot):
    x0 = np.array([0.38, 0.0, 0.0, 0.34, 0.0, 0.0, 0.38, 0.0, 0.0])
    xd = np.array([0.1, 1.0, -0.5, -0.1, 2.0, 0.7, 0.1, -1.0, 0.3])
    tau = np.zeros(9)
    a0 = sarm_rot.forward_dynamics(x0, xd, tau)
    M0, C0 = sarm_rot.mass_matrix(x0), sarm_rot.coriolis_matrix(x0, xd)
    assert np.all(np.isfinite(a0)) and np.all(np.isfinite(C0))
    assert np.all(np.linalg.eigvalsh(M0) > 1e-6 * np.abs(M0).max())  # regular at k = 0
    rng = np.random.default_rng(8)
    for eps in (1e-12, 1e-9, 1e-7):
        d = np.zeros(9)
        d[np.r_[1, 2, 4, 5, 7, 8]] = rng.normal(size=6)
        x = x0 + eps * d
        # Lipschitz through k = 0 in every direction of the curvature vectors
        assert np.abs(sarm_rot.mass_matrix(x) - M0).max() < 10 * eps
        assert np.abs(sarm_rot.coriolis_matrix(x, xd) - C0).max() < 100 * eps
        # the accelerations move linearly with eps (slope ~1.5e4: M is ill-conditioned), no 1/k
        assert np.abs(sarm_rot.forward_dynamics(x, xd, tau) - a0).max() < 1e5 * eps


# ------------------------------------------------------------------ planar reduction
def test_ky_zero_reproduces_the_planar_model_for_every_method(params):
    """ky = 0 (and its rate 0), gravity in the X-Z plane: every method equals PlanarPCC's on the
    (s, kx) coordinates to rounding (the planar Gauss-Legendre kernel with the same nodes), the
    ky rows and columns decouple, and a trajectory stays planar. The planar closed-form
    default agrees to the quadrature's accuracy."""
    p = params.replace(gravity=[1.5, -9.81], damping_s=[0.5] * 3, damping_k=[0.01] * 3, **ROTARY)
    pl, sp = PlanarPCC(p, n_nodes=8), SpatialPCC(p, n_nodes=8)
    rng = np.random.default_rng(9)
    n = p.n_sections
    s = rng.uniform(p.s_min, p.s_max, size=(8, n))
    k = rng.uniform(-1, 1, size=(8, n)) * p.k_max
    q = np.stack([s, k], axis=-1).reshape(8, 2 * n)
    q[0, 1::2] = 0.0  # and the straight arm
    qd, tau = rng.normal(size=q.shape), rng.normal(size=q.shape)
    x, xd, xt = embed(q), embed(qd), embed(tau)
    tol = dict(rtol=1e-12, atol=1e-13)
    M, C = sp.mass_matrix(x), sp.coriolis_matrix(x, xd)
    np.testing.assert_allclose(M[:, PLANE][:, :, PLANE], pl.mass_matrix(q), **tol)
    np.testing.assert_allclose(C[:, PLANE][:, :, PLANE], pl.coriolis_matrix(q, qd), **tol)
    np.testing.assert_array_equal(M[:, PLANE][:, :, OUT], 0.0)
    np.testing.assert_array_equal(C[:, PLANE][:, :, OUT], 0.0)
    np.testing.assert_array_equal(C[:, OUT][:, :, PLANE], 0.0)
    for name in ("gravity", "bending_forces", "extension_forces", "elastic_forces",
                 "potential_energy"):
        a, b = getattr(sp, name)(x), getattr(pl, name)(q)
        if a.ndim > 1:
            np.testing.assert_array_equal(a[:, OUT], 0.0)
            a = a[:, PLANE]
        np.testing.assert_allclose(a, b, **tol, err_msg=name)
    terms, pterms = sp.terms(x, xd, coriolis=True), pl.terms(q, qd, coriolis=True)
    np.testing.assert_allclose(terms.h[:, PLANE], pterms.h, **tol)
    np.testing.assert_allclose(terms.C, C, rtol=0, atol=0)
    np.testing.assert_allclose(PlanarPCC(p).mass_matrix(q), M[:, PLANE][:, :, PLANE], rtol=0,
                               atol=1e-9 * np.abs(M).max())
    for name in ("nonlinear_forces", "kinetic_energy", "energy"):
        a, b = getattr(sp, name)(x, xd), getattr(pl, name)(q, qd)
        np.testing.assert_allclose(a[:, PLANE] if a.ndim > 1 else a, b, **tol, err_msg=name)
    np.testing.assert_allclose(sp.damping_forces(xd)[:, PLANE], pl.damping_forces(qd), **tol)
    acc = sp.forward_dynamics(x, xd, xt)
    np.testing.assert_allclose(acc[:, PLANE], pl.forward_dynamics(q, qd, tau), rtol=1e-10,
                               atol=1e-10 * np.abs(acc).max())
    np.testing.assert_array_equal(acc[:, OUT], 0.0)
    qdd = rng.normal(size=q.shape)
    np.testing.assert_allclose(sp.inverse_dynamics(x, xd, embed(qdd))[:, PLANE],
                               pl.inverse_dynamics(q, qd, qdd), **tol)
    # material points: positions and Jacobians in the X-Z plane
    secs, us = np.repeat(np.arange(n), 2), np.tile([0.3, 1.0], n)
    pts = sp.points(x, secs, us, xd)
    ppos, pjac, pjd = planar_points(q, secs, us, qd)
    np.testing.assert_allclose(pts["pos"][..., [0, 2]], ppos, **tol)
    np.testing.assert_array_equal(pts["pos"][..., 1], 0.0)
    np.testing.assert_allclose(pts["jac"][..., [0, 2], :][..., PLANE], pjac, **tol)
    np.testing.assert_allclose(pts["jac_dot"][..., [0, 2], :][..., PLANE], pjd, **tol)
    # a trajectory, both integrators
    q0 = np.array([[0.35, 1.0, 0.35, 2.0, 0.4, 3.0], [0.4, -2.0, 0.3, 4.0, 0.45, -5.0]])
    qd0 = np.array([[0.05, 0.5, -0.05, 1.0, 0.05, -1.0], [0.0, -1.0, 0.1, 0.5, 0.0, 2.0]])
    tau0 = np.array([[1.0, 0.2, -2.0, 0.1, 0.5, -0.05], [0.0] * 6])
    for method in ("rk4", "semi_implicit_euler"):
        xs, xds, st = sp.step(embed(q0), embed(qd0), embed(tau0), dt=1e-3, n_steps=300, method=method)
        qs, qds, st_p = pl.step(q0, qd0, tau0, dt=1e-3, n_steps=300, method=method)
        assert np.all(st == 0) and np.all(st_p == 0)
        assert np.abs(qs - q0).max() > 0.1
        np.testing.assert_allclose(xs[:, PLANE], qs, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(xds[:, PLANE], qds, rtol=1e-9, atol=1e-8)
        np.testing.assert_array_equal(xs[:, OUT], 0.0)


# ------------------------------------------------------------------ symmetry, conversions
def test_rotating_the_arm_about_the_base_axis_changes_no_energy(params):
    """Gravity along the base axis: T, V, and the dynamics are equivariant under turning every
    curvature vector (and rate) by the same angle; the tip turns with it."""
    arm = SpatialPCC(params.replace(**ROTARY), gravity=[0.0, 0.0, -9.81])
    rng = np.random.default_rng(10)
    X = random_x(rng, params, 5, k_scale=1.0)
    XD = rng.normal(size=X.shape)
    for angle in (0.3, -2.0, np.pi):
        Xr, XDr = rotate_about_base(X, angle), rotate_about_base(XD, angle)
        np.testing.assert_allclose(arm.kinetic_energy(Xr, XDr), arm.kinetic_energy(X, XD),
                                   rtol=1e-12)
        np.testing.assert_allclose(arm.potential_energy(Xr), arm.potential_energy(X), rtol=1e-12)
        np.testing.assert_allclose(arm.forward_dynamics(Xr, XDr, np.zeros(9)),
                                   rotate_about_base(arm.forward_dynamics(X, XD, np.zeros(9)), angle),
                                   rtol=1e-9, atol=1e-9)
        c, s = np.cos(angle), np.sin(angle)
        Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        np.testing.assert_allclose(arm.tip(Xr), arm.tip(X) @ Rz.T, atol=1e-14)
    # off-axis gravity does see the rotation (the check is not vacuous)
    tilted = SpatialPCC(params, gravity=[3.0, 0.0, -9.81])
    change = tilted.potential_energy(rotate_about_base(X, 1.0)) - tilted.potential_energy(X)
    assert np.abs(change).max() > 1e-3


def test_conversions_round_trip_and_keep_the_shape(sarm, params):
    rng = np.random.default_rng(11)
    X = random_x(rng, params, 20, k_scale=1.0)
    X[0, 3:5] = 0.0  # a straight middle section
    np.testing.assert_allclose(from_thesis(to_thesis(X)), X, rtol=1e-14, atol=1e-15)
    q = to_thesis(X)
    np.testing.assert_allclose(to_thesis(from_thesis(q)), q, rtol=1e-13, atol=1e-14)
    assert np.all(q[:, 1::3] >= 0)
    # the thesis chain (2.19), (2.21) with relative phi and the model give the same points
    np.testing.assert_allclose(sarm.tip(X), spatial_tip(q), atol=1e-14)
    np.testing.assert_allclose(sarm.backbone(X, 7), spatial_backbone(q, 7), atol=1e-14)
    # arbitrary thesis coordinates (negative k, phi beyond pi): same shape after a round trip
    q_any = q.copy()
    q_any[:, 1::3] *= rng.choice([-1, 1], size=(20, 3))
    q_any[:, 2::3] += rng.choice([-2, 0, 2], size=(20, 3)) * np.pi
    np.testing.assert_allclose(spatial_tip(to_thesis(from_thesis(q_any))), spatial_tip(q_any), atol=1e-13)


# ------------------------------------------------------------------ batching, errors
def test_batch_and_single_agree(sarm, params):
    rng = np.random.default_rng(12)
    X = random_x(rng, params, 6).reshape(2, 3, 9)
    XD, TAU = rng.normal(size=X.shape), rng.normal(size=X.shape)
    batch = sarm.forward_dynamics(X, XD, TAU)
    assert batch.shape == (2, 3, 9)
    assert sarm.coriolis_matrix(X, XD).shape == (2, 3, 9, 9)
    for idx in np.ndindex(2, 3):
        np.testing.assert_array_equal(batch[idx], sarm.forward_dynamics(X[idx], XD[idx], TAU[idx]))
        np.testing.assert_array_equal(sarm.mass_matrix(X)[idx], sarm.mass_matrix(X[idx]))
    np.testing.assert_allclose(sarm.forward_dynamics(X, XD, TAU[0, 0]),
                               sarm.forward_dynamics(X, XD, np.broadcast_to(TAU[0, 0], X.shape)))
    xs, _, st = sarm.step(X, XD, TAU, dt=1e-3, n_steps=3)
    assert xs.shape == (2, 3, 9) and st.shape == (2, 3)
    np.testing.assert_array_equal(xs[1, 2], sarm.step(X[1, 2], XD[1, 2], TAU[1, 2], 1e-3, 3)[0])


def test_inverse_forward_dynamics_round_trip(sarm_rot, params):
    rng = np.random.default_rng(13)
    X = random_x(rng, params, 20, k_scale=1.0)
    XD, TAU = rng.normal(size=X.shape), rng.normal(size=X.shape) * 10
    QDD = sarm_rot.forward_dynamics(X, XD, TAU)
    np.testing.assert_allclose(sarm_rot.inverse_dynamics(X, XD, QDD), TAU, rtol=1e-9, atol=1e-8)


def test_quadrature_converges(params):
    """8 nodes per section agree with a 48-node reference to ~1e-10 (relative) for bend angles
    up to about 4 rad per section."""
    ref, coarse = SpatialPCC(params, n_nodes=48), SpatialPCC(params, n_nodes=8)
    rng = np.random.default_rng(14)
    X = random_x(rng, params, 20, k_scale=0.6)
    XD = rng.normal(size=X.shape)
    Mref = ref.mass_matrix(X)
    assert np.abs(coarse.mass_matrix(X) - Mref).max() / np.abs(Mref).max() < 1e-10
    errs = [np.abs(SpatialPCC(params, n_nodes=m).coriolis_matrix(X, XD)
                   - ref.coriolis_matrix(X, XD)).max() for m in (2, 4, 8)]
    assert errs[0] > errs[1] > errs[2]


def test_a_collapsed_section_has_no_accelerations(sarm):
    collapsed = X0 * np.r_[1, 1, 1, 0, 1, 1, 1, 1, 1]  # s2 = 0: M is singular
    assert np.all(np.isnan(sarm.forward_dynamics(collapsed, np.zeros(9), np.zeros(9))))


def test_bad_inputs_raise_clear_errors(params):
    with pytest.raises(ValueError, match="gravity must be a finite 3-vector"):
        SpatialPCC(params, gravity=[0.0, -9.81])
    arm = SpatialPCC(params)
    with pytest.raises(ValueError, match="section indices"):
        arm.points(arm.q_rest, [3], [0.5])
    with pytest.raises(ValueError, match=r"\(\.\.\., 3n\)"):
        to_thesis(np.zeros(4))
