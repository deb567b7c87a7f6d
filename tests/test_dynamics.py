"""Planar PCC Lagrangian (docs/MODEL.md 3): structure, energy, round trips, quadrature."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_planar_q

from octarm_gym.model.dynamics import PlanarPCC, gauss_legendre_unit
from octarm_gym.model.params import PlanarParams
from octarm_gym.model.planar_kinematics import planar_points


def fd(f, q, direction, h=1e-6):
    return (f(q + h * direction) - f(q - h * direction)) / (2 * h)


def test_mass_matrix_symmetric_positive_definite(arm, params):
    rng = np.random.default_rng(0)
    M = arm.mass_matrix(random_planar_q(rng, params, size=50, k_scale=1.0))
    np.testing.assert_allclose(M, np.swapaxes(M, -1, -2), atol=1e-15)
    assert np.all(np.linalg.eigvalsh(M) > 0)


def test_mass_matrix_of_straight_section_is_analytic():
    """One straight section: M_ss = m/3, M_kk = m s^4/20 (integrals of u^2 and (u^2 s^2/2)^2)."""
    p = PlanarParams(mass=[2.0], s0=[0.4], ke=[1.0], kb=[1.0], damping_s=[0], damping_k=[0],
                     radius=[0], s_min=[0.1], s_max=[1.0], k_max=[10], tau_s_max=[1],
                     tau_k_max=[1])
    M = PlanarPCC(p).mass_matrix(np.array([0.5, 0.0]))
    np.testing.assert_allclose(M, [[2.0 / 3, 0.0], [0.0, 2.0 * 0.5**4 / 20]], atol=1e-15)


def test_kinetic_energy_matches_finite_difference_velocities(arm, params):
    """T = 1/2 qd^T M qd equals 1/2 sum m int |dp/dt|^2 with dp/dt from finite differences of
    positions alone (an independent check of M)."""
    rng = np.random.default_rng(1)
    u, w = gauss_legendre_unit(40)
    n = params.n_sections
    secs = np.repeat(np.arange(n), u.size)
    for q in random_planar_q(rng, params, size=5, k_scale=1.0):
        qd = rng.normal(size=q.shape)
        pos = lambda x: planar_points(x, secs, np.tile(u, n))[0]  # noqa: E731
        v = fd(pos, q, qd).reshape(n, u.size, 2)
        T_ref = 0.5 * np.sum(params.mass[:, None] * w[None, :] * np.sum(v**2, axis=-1))
        np.testing.assert_allclose(arm.kinetic_energy(q, qd), T_ref, rtol=1e-8)


def test_skew_symmetry_mdot_minus_2c(arm, params):
    """thesis (3.4): xi^T (Mdot - 2C) xi = 0, Mdot from finite differences along qd."""
    rng = np.random.default_rng(2)
    for q in random_planar_q(rng, params, size=10, k_scale=1.0):
        qd = rng.normal(size=q.shape)
        Mdot = fd(arm.mass_matrix, q, qd)
        S = Mdot - 2 * arm.coriolis_matrix(q, qd)
        np.testing.assert_allclose(S, -S.T, atol=1e-7)
        xi = rng.normal(size=q.shape)
        assert abs(xi @ S @ xi) < 1e-7 * (1 + np.abs(S).max())


def test_coriolis_equals_christoffel_form(arm, params):
    """C qd from Christoffel symbols of finite-difference dM/dq (independent of Jdot)."""
    rng = np.random.default_rng(3)
    n = params.n_dof
    for q in random_planar_q(rng, params, size=5, k_scale=1.0):
        qd = rng.normal(size=n)
        dM = np.stack([fd(arm.mass_matrix, q, np.eye(n)[k]) for k in range(n)], axis=-1)
        # (C qd)_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) qd_j qd_k
        ref = np.einsum("ijk,j,k->i", dM, qd, qd) - 0.5 * np.einsum("jki,j,k->i", dM, qd, qd)
        np.testing.assert_allclose(arm.coriolis_matrix(q, qd) @ qd, ref, atol=1e-6)


def test_potential_forces_are_gradients(params):
    arm = PlanarPCC(params.replace(gravity=[1.5, -9.81]))
    rng = np.random.default_rng(4)
    n = params.n_dof
    for q in random_planar_q(rng, params, size=5, k_scale=1.0):
        grad = np.array([fd(arm.potential_energy, q, np.eye(n)[k]) for k in range(n)])
        np.testing.assert_allclose(arm.gravity(q) + arm.elastic_forces(q), grad, atol=1e-7)
        np.testing.assert_allclose(arm.bending_forces(q) + arm.extension_forces(q),
                                   arm.elastic_forces(q))


def test_elastic_forces_vanish_at_rest(arm, params):
    np.testing.assert_array_equal(arm.elastic_forces(params.q_rest), np.zeros(params.n_dof))


# ------------------------------------------------------------------ closed-form statics
# docs/MODEL.md 3: V_i = 1/2 ke (s - s0)^2 + 1/2 (kb/s0) (s k)^2. Couples C_j at the section tips do
# the work W = sum_j C_j Theta_j, Theta_j = sum_{i<=j} s_i k_i (the tangent angle at tip j);
# their generalized forces are tau = dW/dq, written out here by hand, never from the model's
# potential: dW/ds_i = k_i M_i, dW/dk_i = s_i M_i, M_i = sum_{j>=i} C_j. A static equilibrium
# is B(q) + E(q) = tau(q) (no gravity, at rest). With tip couples C_j = kb_j k_j - kb_{j+1} k_{j+1}
# (C_n = kb_n k_n), M_i = kb_i k_i and the arm rests at s = s0 with the curvatures k exactly;
# one section under a pure end couple C rests at s = s0, k = C/kb.
def _couple_forces(q: np.ndarray, couples: np.ndarray) -> np.ndarray:
    moment = np.cumsum(np.asarray(couples, float)[::-1])[::-1]  # M_i = sum_{j>=i} C_j
    tau = np.empty_like(q)
    tau[0::2] = q[1::2] * moment  # dW/ds_i = k_i M_i
    tau[1::2] = q[0::2] * moment  # dW/dk_i = s_i M_i
    return tau


def _tip_couples(kb: np.ndarray, k: np.ndarray) -> np.ndarray:
    """``C_j = kb_j k_j - kb_{j+1} k_{j+1}``, ``C_n = kb_n k_n``."""
    m = kb * k
    return m - np.append(m[1:], 0.0)


def _static_solve(residual, q0: np.ndarray, iterations: int = 30) -> np.ndarray:
    """Newton's method on ``residual(q) = 0`` with a central-difference Jacobian."""
    q = q0.copy()
    eye = np.eye(q.size)
    for _ in range(iterations):
        r = residual(q)
        if np.max(np.abs(r)) < 1e-13:
            break
        jac = np.stack([fd(residual, q, e, h=1e-7) for e in eye], axis=1)
        q = q - np.linalg.solve(jac, r)
    return q


def _one_section(kb: float = 2.5, s0: float = 0.4, ke: float = 800.0) -> PlanarParams:
    return PlanarParams(mass=[1.0], s0=[s0], ke=[ke], kb=[kb], damping_s=[0], damping_k=[0],
                        radius=[0], s_min=[0.1], s_max=[1.0], k_max=[20], tau_s_max=[1],
                        tau_k_max=[1])


@pytest.mark.parametrize("couple", [1.7, -4.0, 9.0])
def test_one_section_under_an_end_couple_rests_at_s0_and_k_equal_c_over_kb(couple):
    p = _one_section()
    arm = PlanarPCC(p)
    q_eq = np.array([p.s0[0], couple / p.kb[0]])
    tau = _couple_forces(q_eq, [couple])
    np.testing.assert_allclose(arm.elastic_forces(q_eq), tau, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(arm.forward_dynamics(q_eq, np.zeros(2), tau), 0.0, atol=1e-10)
    q = _static_solve(lambda x: arm.elastic_forces(x) - _couple_forces(x, [couple]),
                      q_eq + [0.05, -0.8])
    np.testing.assert_allclose(q, q_eq, rtol=0, atol=1e-11)


def test_three_sections_under_tip_couples_rest_at_s0_with_the_curvatures(params):
    arm = PlanarPCC(params.replace(gravity=[0.0, 0.0]))
    k = np.array([2.0, -3.0, 4.5])
    couples = _tip_couples(params.kb, k)
    q_eq = np.stack([params.s0, k], axis=-1).reshape(-1)
    tau = _couple_forces(q_eq, couples)
    np.testing.assert_allclose(arm.elastic_forces(q_eq), tau, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(arm.forward_dynamics(q_eq, np.zeros(6), tau), 0.0, atol=1e-9)
    start = q_eq + np.array([0.03, 0.5, -0.02, -0.7, 0.04, 0.9])
    q = _static_solve(lambda x: arm.elastic_forces(x) - _couple_forces(x, couples), start)
    np.testing.assert_allclose(q, q_eq, rtol=0, atol=1e-11)


def test_the_closed_form_statics_tell_other_bending_energies_apart():
    """The check is not vacuous: EI s k^2/2 or EI k^2/2 (other common forms) stretch or bend
    the section away from (s0, C/kb) under the same couple."""
    p = _one_section()
    kb, s0, ke, couple = p.kb[0], p.s0[0], p.ke[0], 1.7
    alternatives = {  # gradients (dV/ds, dV/dk) of 1/2 ke (s - s0)^2 + the bending term
        "kb s k^2 / 2": lambda s, k: (ke * (s - s0) + 0.5 * kb * k * k, kb * s * k),
        "kb k^2 / 2": lambda s, k: (ke * (s - s0), kb * k),
    }
    q_eq = np.array([s0, couple / kb])
    for name, grad in alternatives.items():
        def residual(x, g=grad):
            return np.array(g(*x)) - _couple_forces(x, [couple])
        assert np.max(np.abs(residual(q_eq))) > 1e-3, name
        q = _static_solve(residual, q_eq)
        assert np.max(np.abs(q - q_eq)) > 1e-4, name


def test_skew_symmetry_with_rotary_inertia(params):
    arm = PlanarPCC(params.replace(radius=[0.05, 0.04, 0.03]))
    q0 = np.array([0.35, 1.0, 0.35, 2.0, 0.4, 3.0])
    qd0 = np.array([0.05, 0.5, -0.05, 1.0, 0.05, -1.0])
    skew = fd(arm.mass_matrix, q0, qd0) - 2 * arm.coriolis_matrix(q0, qd0)
    np.testing.assert_allclose(skew, -skew.T, atol=1e-7)


def test_inverse_forward_dynamics_round_trip(arm, params):
    rng = np.random.default_rng(5)
    Q = random_planar_q(rng, params, size=20, k_scale=1.0)
    QD = rng.normal(size=Q.shape)
    TAU = rng.normal(size=Q.shape) * params.tau_max
    QDD = arm.forward_dynamics(Q, QD, TAU)
    np.testing.assert_allclose(arm.inverse_dynamics(Q, QD, QDD), TAU, rtol=1e-9, atol=1e-9)
    # and equals the explicit formula M^-1 (tau - h)
    ref = np.linalg.solve(arm.mass_matrix(Q), (TAU - arm.nonlinear_forces(Q, QD))[..., None])
    np.testing.assert_allclose(QDD, ref[..., 0], rtol=1e-8, atol=1e-6)


def test_batch_and_single_agree(arm, params):
    rng = np.random.default_rng(6)
    Q = random_planar_q(rng, params, size=6).reshape(2, 3, 6)
    QD = rng.normal(size=Q.shape)
    TAU = rng.normal(size=Q.shape)
    batch = arm.forward_dynamics(Q, QD, TAU)
    assert batch.shape == (2, 3, 6)
    for idx in np.ndindex(2, 3):
        np.testing.assert_array_equal(batch[idx], arm.forward_dynamics(Q[idx], QD[idx], TAU[idx]))
        np.testing.assert_array_equal(arm.mass_matrix(Q)[idx], arm.mass_matrix(Q[idx]))
    # broadcasting a single tau over a batch of states
    np.testing.assert_allclose(arm.forward_dynamics(Q, QD, TAU[0, 0]),
                               arm.forward_dynamics(Q, QD, np.broadcast_to(TAU[0, 0], Q.shape)))


def test_quadrature_converges(params):
    """8 nodes per section already agree with a 48-node reference to ~1e-10 (relative)."""
    ref, coarse = PlanarPCC(params, n_nodes=48), PlanarPCC(params, n_nodes=8)
    rng = np.random.default_rng(7)
    Q = random_planar_q(rng, params, size=20, k_scale=1.0)
    QD = rng.normal(size=Q.shape)
    err8 = np.abs(coarse.mass_matrix(Q) - ref.mass_matrix(Q)).max() / np.abs(ref.mass_matrix(Q)).max()
    errs = [np.abs(PlanarPCC(params, n_nodes=m).coriolis_matrix(Q, QD)
                   - ref.coriolis_matrix(Q, QD)).max() for m in (2, 4, 8)]
    assert err8 < 1e-10
    assert errs[0] > errs[1] > errs[2]


def test_continuity_through_zero_curvature(arm):
    q0 = np.array([0.38, 0.0, 0.34, 0.0, 0.38, 0.0])
    qd = np.array([0.1, 1.0, -0.1, 2.0, 0.1, -1.0])
    for eps in (1e-9, -1e-9):
        q = q0 + eps * np.array([0, 1, 0, 1, 0, 1])
        np.testing.assert_allclose(arm.mass_matrix(q), arm.mass_matrix(q0), atol=1e-9)
        # Lipschitz through k = 0 (a 1/k term would blow up here)
        change = arm.forward_dynamics(q, qd, np.zeros(6)) - arm.forward_dynamics(q0, qd, np.zeros(6))
        assert np.abs(change).max() < 1e4 * abs(eps)
    assert np.all(np.isfinite(arm.forward_dynamics(q0, qd, np.zeros(6))))


def test_bad_parameters_raise_clear_errors(params):
    with pytest.raises(ValueError, match=r"sections\[1\]\.mass must be > 0"):
        params.replace(mass=[1.0, -0.5, 1.0])
    with pytest.raises(ValueError, match=r"sections\[0\]\.s0"):
        params.replace(s0=[-0.38, 0.34, 0.38])
    with pytest.raises(ValueError, match="shape"):
        params.replace(ke=[1.0, 2.0])
    with pytest.raises(ValueError, match="unknown parameter"):
        params.replace(stiffness=[1, 2, 3])
    with pytest.raises(ValueError, match="unknown key"):
        PlanarParams.from_dict({"sections": [], "gravty": [0, 0]})
