"""The printed Appendix D model (docs/MODEL.md 4): what must hold of its transcription, and the
documented ways in which the print itself fails."""

from __future__ import annotations

import numpy as np
import pytest

from octarm_gym.model.appendix_d import (
    ENTRIES,
    FROM_THESIS,
    TO_THESIS,
    V_PRINTED,
    AppendixDModel,
    bending_terms,
    gravity_phi,
    gravity_terms,
    k_entries,
)
from octarm_gym.model.dynamics import PlanarPCC

Q0 = np.array([0.35, 1.0, 0.35, 2.0, 0.4, 3.0])


def random_q(rng, params, size, k_low=0.5):
    """Random configurations ``(size, 6)`` with ``k_low <= |k| <= k_max/2``."""
    s = rng.uniform(params.s_min, params.s_max, size=(size, 3))
    k = rng.uniform(k_low, 0.5 * params.k_max, size=(size, 3)) * rng.choice([-1, 1], size=(size, 3))
    return np.stack([s, k], axis=-1).reshape(size, 6)


@pytest.fixture(scope="module")
def ad(params):
    return AppendixDModel(params, require_pd=False)


# ------------------------------------------------------------------ the transcription
def test_the_v_table_names_only_printed_entries_and_every_equation():
    assert sorted(V_PRINTED) == [f"{i}{j}" for i in range(1, 7) for j in range(1, 7)]
    for text in V_PRINTED.values():
        for term in text.split():
            assert term[0] in "+-" and term[1:].split("/")[0] in ENTRIES, term
    assert sum(len(t.split()) for t in V_PRINTED.values()) == 243  # the partials in (76)-(111)


def test_printed_v_is_the_lagrangian_coriolis_of_the_printed_k(ad, params):
    """With M_aa = 2 K_aa (the K are kinetic-energy coefficients), (76)-(111) are exactly the
    centripetal-Coriolis terms of Lagrange's equations for the printed K and Mdot - 2V is
    skew. A wrong entry (one depending on a variable its V terms do not differentiate by) or a
    wrong V term breaks this."""
    rng = np.random.default_rng(0)
    Q = random_q(rng, params, 20)
    QD = rng.normal(size=Q.shape)
    V = ad.coriolis_matrix(Q, QD)
    np.testing.assert_allclose(np.einsum("bij,bj->bi", V, QD), ad.lagrangian_coriolis(Q, QD),
                               rtol=1e-10, atol=1e-12 * np.abs(V).max())
    S = ad.mass_matrix_dot(Q, QD) - 2 * V
    assert np.abs(S + np.swapaxes(S, -1, -2)).max() < 1e-12 * np.abs(S).max()
    # mass_matrix_dot (complex step) agrees with finite differences of the mass matrix
    h = 1e-6
    fd = (ad.mass_matrix(Q + h * QD) - ad.mass_matrix(Q - h * QD)) / (2 * h)
    np.testing.assert_allclose(ad.mass_matrix_dot(Q, QD), fd, rtol=1e-5, atol=1e-7 * np.abs(fd).max())


def test_the_literal_matrix_reading_breaks_the_skew_property(params):
    """M_ab = K_ab for all entries: Mdot - 2V is far from skew (the reading is not neutral)."""
    lit = AppendixDModel(params, reading="matrix")
    rng = np.random.default_rng(1)
    Q = random_q(rng, params, 5)
    QD = rng.normal(size=Q.shape)
    S = lit.mass_matrix_dot(Q, QD) - 2 * lit.coriolis_matrix(Q, QD)
    assert np.abs(S + np.swapaxes(S, -1, -2)).max() > 1e-2 * np.abs(S).max()


def test_entries_scale_with_one_unit_each_except_k_k1k1(params):
    """Lengths x lambda, curvatures / lambda, m fixed: every printed entry but K_k1k1 scales as
    lambda^(2 + number of k indices) (s-s, s-k, k-k: lambda^2, ^3, ^4, where a kinetic energy
    needs lambda^0, ^2, ^4); K_k1k1 (44) mixes r1/k1 (lambda^2) with lambda^5 terms."""
    rng = np.random.default_rng(2)
    for q in random_q(rng, params, 4):
        qt = q[TO_THESIS]
        for lam in (2.0, 3.0):
            scaled = np.r_[lam * qt[:3], qt[3:] / lam]
            a, b = k_entries(*qt, 1.0), k_entries(*scaled, 1.0)
            for e in ENTRIES:
                p = 2 + e.count("k")
                if e == "k1k1":
                    assert abs(b[e] / a[e] - lam ** p) > 1e-3 * lam ** p
                else:
                    np.testing.assert_allclose(b[e] / a[e], lam ** p, rtol=1e-9, err_msg=e)


def test_limits_at_zero_curvature_are_finite_but_for_three_printed_entries():
    """The kinetic energy of any smooth backbone is bounded at k = 0: 18 printed entries tend to
    finite limits, K_s2k1 ~ 1/k^3, K_k1k1 ~ 1/k^2, K_k1k2 ~ 1/k^4 do not (the print is wrong
    there; 50-digit arithmetic, so it is not cancellation)."""
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 60
    s = [mp.mpf("0.35"), mp.mpf("0.35"), mp.mpf("0.4")]
    vals = [k_entries(*s, *[mp.mpf(eps) * d for d in (1, 2, 3)], mp.mpf(1), sin=mp.sin, cos=mp.cos)
            for eps in ("1e-4", "1e-5")]
    growth = {e: float(abs(vals[1][e] / vals[0][e])) for e in ENTRIES}
    blow_up = {"s2k1": 1e3, "k1k1": 1e2, "k1k2": 1e4}
    for e, g in growth.items():
        if e in blow_up:
            np.testing.assert_allclose(g, blow_up[e], rtol=1e-3, err_msg=e)
        else:
            assert g < 1.0 + 1e-6, (e, g)   # constant, or -> 0 like k (the s-k entries)


def test_double_precision_is_accurate_above_min_curvature(params):
    """Against 50-digit arithmetic: relative error < 1e-7 per entry for |k| >= min_curvature."""
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 50
    model = AppendixDModel(params)
    rng = np.random.default_rng(3)
    for q in random_q(rng, params, 6, k_low=model.min_curvature):
        q[1::2] = np.sign(q[1::2]) * np.minimum(np.abs(q[1::2]), rng.uniform(0.1, 0.2, 3))
        qt = q[TO_THESIS]
        Kd = k_entries(*qt, 2.5)
        Km = k_entries(*[mp.mpf(float(x)) for x in qt], mp.mpf("2.5"), sin=mp.sin, cos=mp.cos)
        for e in ENTRIES:
            assert abs(Kd[e] - float(Km[e])) <= 1e-7 * abs(float(Km[e])), e


def test_gravity_is_the_gradient_of_its_printed_potential():
    """(112)-(117) with d read as s: G = grad (m g Phi / s) (complex-step gradient)."""
    rng = np.random.default_rng(4)
    m, g = 2.5, 9.81
    for _ in range(5):
        qt = np.r_[rng.uniform(0.25, 0.5, 3), rng.uniform(0.5, 4, 3) * rng.choice([-1, 1], 3)]
        grad = [np.imag(m * g * gravity_phi(*(qt + 1e-30j * e)) / np.sum(qt[:3] + 1e-30j * e[:3]))
                / 1e-30 for e in np.eye(6)]
        np.testing.assert_allclose(gravity_terms(*qt, m, g), grad, rtol=1e-12, atol=1e-12)


def test_extension_matches_planar_and_bending_does_not(params):
    """E (124)-(127) is PlanarPCC's extension force exactly (docs/MODEL.md 3). The printed bending
    terms are not a gradient (dB1/dk1 != dB4/ds1) and B1 = kb1 pi^2/2 at zero curvature, where
    PlanarPCC's bending forces vanish (docs/MODEL.md 4)."""
    model, pcc = AppendixDModel(params), PlanarPCC(params)
    rng = np.random.default_rng(5)
    Q = random_q(rng, params, 10)
    np.testing.assert_array_equal(model.extension_forces(Q), pcc.extension_forces(Q))
    kb = model.bending_stiffness
    qt = Q[0][TO_THESIS]
    h = 1e-6
    dB1_dk1 = (bending_terms(*(qt + h * np.eye(6)[3]), kb)[0]
               - bending_terms(*(qt - h * np.eye(6)[3]), kb)[0]) / (2 * h)
    dB4_ds1 = (bending_terms(*(qt + h * np.eye(6)[0]), kb)[3]
               - bending_terms(*(qt - h * np.eye(6)[0]), kb)[3]) / (2 * h)
    assert abs(dB1_dk1 - dB4_ds1) > 0.1 * abs(dB4_ds1)
    straight = np.r_[qt[:3], 0.0, 0.0, 0.0]
    np.testing.assert_allclose(bending_terms(*straight, kb)[0], 0.5 * kb[0] * np.pi ** 2, rtol=1e-14)
    np.testing.assert_array_equal(pcc.bending_forces(params.q_rest), 0.0)


# ------------------------------------------------------------------ the interface
def test_thesis_ordering_is_converted_at_the_interface(params):
    model = AppendixDModel(params)
    K = k_entries(*Q0[TO_THESIS], model.mass)
    M = model.mass_matrix(Q0)
    np.testing.assert_allclose(M[0, 0], 2 * K["s1s1"], rtol=1e-15)    # kinetic reading
    np.testing.assert_allclose(M[1, 1], 2 * K["k1k1"], rtol=1e-14)
    np.testing.assert_allclose(M[0, 1], K["s1k1"], rtol=1e-14)
    np.testing.assert_allclose(M[2, 1], K["s2k1"], rtol=1e-14)
    np.testing.assert_allclose(M[5, 2], K["s2k3"], rtol=1e-14)
    np.testing.assert_array_equal(np.arange(6)[TO_THESIS][FROM_THESIS], np.arange(6))
    assert model.mass_matrix(np.stack([Q0, Q0]).reshape(1, 2, 6)).shape == (1, 2, 6, 6)


def test_finite_away_from_zero_and_inverse_forward_round_trip(ad, params):
    rng = np.random.default_rng(6)
    Q = random_q(rng, params, 20)
    QD = rng.normal(size=Q.shape)
    for name in ("mass_matrix", "gravity", "bending_forces", "extension_forces", "potential_energy"):
        assert np.all(np.isfinite(getattr(ad, name)(Q))), name
    assert np.all(np.isfinite(ad.coriolis_matrix(Q, QD)))
    TAU = rng.normal(size=Q.shape)
    QDD = ad.forward_dynamics(Q, QD, TAU)
    np.testing.assert_allclose(ad.inverse_dynamics(Q, QD, QDD), TAU, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(ad.nonlinear_forces(Q, QD),
                               ad.terms(Q, QD, coriolis=True).h, rtol=1e-14)


def test_not_defined_near_zero_curvature(params):
    model = AppendixDModel(params)
    near = Q0 * np.r_[1, 1, 1, 0.01, 1, 1]   # k2 = 0.02 < min_curvature
    for call in (lambda: model.mass_matrix(near), lambda: model.gravity(near),
                 lambda: model.forward_dynamics(near, np.zeros(6), np.zeros(6))):
        with pytest.raises(ValueError, match="not defined at or near k = 0"):
            call()
    # the integrators flag such a row instead of raising, and keep the other rows going
    lu = AppendixDModel(params, require_pd=False)
    q, _, status = lu.step(np.stack([Q0, near]), np.zeros((2, 6)), np.zeros((2, 6)), 1e-4, 2)
    assert status.tolist() == [0, 2]
    np.testing.assert_array_equal(q[1], near)


def test_indefinite_mass_matrix_is_flagged_like_planar_pcc(params):
    """The printed M is not positive definite at the start of (3.24): with require_pd (the
    PlanarPCC semantics) the accelerations are NaN and the integrator reports degenerate."""
    model = AppendixDModel(params)
    assert np.linalg.eigvalsh(model.mass_matrix(Q0))[0] < 0
    assert np.all(np.isnan(model.forward_dynamics(Q0, np.zeros(6), np.zeros(6))))
    _, _, status = model.step(Q0, np.zeros(6), np.zeros(6))
    assert status == 2
    lu = AppendixDModel(params, require_pd=False)
    assert np.all(np.isfinite(lu.forward_dynamics(Q0, np.zeros(6), np.zeros(6))))


def test_bad_arguments_raise_clear_errors(params):
    with pytest.raises(ValueError, match="reading must be one of"):
        AppendixDModel(params, reading="literal")
    with pytest.raises(ValueError, match="3 sections"):
        AppendixDModel(params.replace(**{k: getattr(params, k)[:2] for k in (
            "mass", "s0", "ke", "kb", "damping_s", "damping_k", "radius", "s_min", "s_max",
            "k_max", "tau_s_max", "tau_k_max")}))
    with pytest.raises(ValueError, match="min_curvature"):
        AppendixDModel(params, min_curvature=0.0)
