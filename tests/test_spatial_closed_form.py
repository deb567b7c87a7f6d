"""Closed-form spatial PCC kernel (model/_spatial_closed_form.py) against the Gauss-Legendre
reference (model/_spatial_kernels.py) and the planar closed form.

The reference runs with 30 nodes per section: the quadrature converges spectrally, and 30 and
48 nodes differ by ~1e-15 relative on the strongly bent states used here (bend angles up to
the limits, ~7 rad, whose products oscillate at twice that).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from octarm_gym.model import _spatial_closed_form as SCF
from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.model.spatial_dynamics import SpatialPCC

PLANE = np.array([0, 1, 3, 4, 6, 7])      # (s, kx) of each section: the planar coordinates
OUT = np.array([2, 5, 8])                 # ky of each section
TINY = (1e-12, 1e-9, 1e-6, 1e-3)


def _pack(arm: SpatialPCC) -> np.ndarray:
    p = arm.params
    return SCF.pack_params(p.mass, p.radius, p.ke, p.kb, p.s0, p.damping_s, p.damping_k,
                           arm.gravity_vector)


def _closed_terms(arm: SpatialPCC, Q: np.ndarray, QD: np.ndarray,
                  want_c: bool = True) -> dict[str, np.ndarray]:
    B, n = Q.shape
    out = {"M": np.empty((B, n, n)), "h": np.empty((B, n)), "C": np.empty((B, n, n)),
           "G": np.empty((B, n)), "B": np.empty((B, n)), "E": np.empty((B, n)),
           "V_gravity": np.empty(B), "V_elastic": np.empty(B)}
    SCF.terms_batch(Q, QD, _pack(arm), want_c, out["M"], out["h"], out["C"], out["G"],
                    out["B"], out["E"], out["V_gravity"], out["V_elastic"])
    return out


def _states(rng: np.random.Generator, params, size: int) -> np.ndarray:
    """Lengths within the limits, curvature vectors of random direction; per section ``|k|``
    uniform up to ``k_max`` (strongly bent), exactly 0, or one of :data:`TINY`."""
    n = params.n_sections
    s = rng.uniform(params.s_min, params.s_max, size=(size, n))
    kind = rng.integers(0, 3, size=s.shape)
    k = np.select([kind == 0, kind == 1],
                  [rng.uniform(0, 1, s.shape) * params.k_max, np.zeros(s.shape)],
                  rng.choice(TINY, s.shape))
    a = rng.uniform(-np.pi, np.pi, size=s.shape)
    return np.stack([s, k * np.cos(a), k * np.sin(a)], axis=-1).reshape(size, 3 * n)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    """Largest per-row error relative to the row's largest reference entry."""
    a, b = a.reshape(b.shape[0], -1), b.reshape(b.shape[0], -1)
    return float((np.abs(a - b).max(axis=1) / np.abs(b).max(axis=1)).max())


@pytest.fixture(scope="module", params=["default", "gravity_rotary_damping"])
def arms(request, params):
    g = None
    if request.param != "default":
        params = params.replace(radius=[0.05, 0.04, 0.03], damping_s=[1.0, 2.0, 3.0],
                                damping_k=[0.01, 0.02, 0.03])
        g = [0.8, -2.0, -9.81]
    return SpatialPCC(params, gravity=g, n_nodes=30), SpatialPCC(params, gravity=g, n_nodes=48)


def test_stumpff_functions_across_the_branch():
    for x in (0.0, 1e-24, 1e-6, 0.5, 15.999999, 16.0, 16.000001, 50.0, 200.0):
        w = math.sqrt(x)
        exact = [sum((-x) ** m / math.factorial(2 * m + j) for m in range(80)) for j in range(9)]
        if x > 1:  # the float series cancels there; the closed forms of c0..c2 instead
            exact[:3] = [math.cos(w), math.sin(w) / w, (1 - math.cos(w)) / x]
        got = np.array(SCF.stumpff9(x))
        np.testing.assert_allclose(got[:3], exact[:3], rtol=1e-14, atol=1e-16)
        if x <= 1:
            np.testing.assert_allclose(got, exact, rtol=1e-14)
    assert SCF.stumpff9(0.0) == tuple(1.0 / math.factorial(j) for j in range(9))


def test_reference_has_converged(arms, params):
    ref30, ref48 = arms
    rng = np.random.default_rng(0)
    Q = _states(rng, params, 50)
    QD = rng.normal(size=Q.shape)
    a, b = ref30._compute(Q, QD, False), ref48._compute(Q, QD, False)
    assert _rel(a["M"], b["M"]) < 1e-14 and _rel(a["h"], b["h"]) < 1e-14


def test_terms_agree_with_the_quadrature_reference(arms, params):
    """M, C, h = C qd + G + B + E + D qd, G, B, E and both potentials to 1e-12 relative on random
    states: strongly bent, k = 0 exactly and |k| in 1e-12 .. 1e-3, any bending direction."""
    ref = arms[0]
    rng = np.random.default_rng(1)
    Q = _states(rng, params, 400)
    QD = rng.normal(size=Q.shape)
    a, b = _closed_terms(ref, Q, QD), ref._compute(Q, QD, True)
    for name in ("M", "h", "C"):
        assert _rel(a[name], b[name]) < 1e-12, name
    if np.any(ref.gravity_vector):
        assert _rel(a["G"], b["G"]) < 1e-12
        assert np.abs(a["V_gravity"] - b["V_gravity"]).max() < 1e-12 * np.abs(b["V_gravity"]).max()
    else:
        np.testing.assert_array_equal(a["G"], 0.0)
        np.testing.assert_array_equal(a["V_gravity"], 0.0)
    for name in ("B", "E", "V_elastic"):
        np.testing.assert_allclose(a[name], b[name], rtol=1e-14, atol=0, err_msg=name)
    # the velocity-product part alone (h less G, B, E, D qd) at the same accuracy
    rest = ("G", "B", "E")
    ca = a["h"] - sum(a[k] for k in rest) - QD * ref.damping
    cb = b["h"] - sum(b[k] for k in rest) - QD * ref.damping
    assert _rel(ca, cb) < 1e-12
    assert _rel(np.einsum("bij,bj->bi", a["C"], QD), cb) < 1e-12


@pytest.mark.parametrize("k", (0.0,) + TINY)
def test_straight_and_nearly_straight_sections(arms, params, k):
    """Every section at |k| = k (random directions; 0 exactly): the reference to 1e-12, and
    Lipschitz through k = 0 with no 1/k anywhere."""
    ref = arms[0]
    rng = np.random.default_rng(2)
    n = params.n_sections
    s = rng.uniform(params.s_min, params.s_max, size=(20, n))
    a = rng.uniform(-np.pi, np.pi, size=s.shape)
    Q = np.stack([s, k * np.cos(a), k * np.sin(a)], axis=-1).reshape(20, 3 * n)
    QD = rng.normal(size=Q.shape)
    got, want = _closed_terms(ref, Q, QD), ref._compute(Q, QD, True)
    for name in ("M", "h", "C"):
        assert _rel(got[name], want[name]) < 1e-12, name
    Q0 = Q.copy()
    Q0[:, 1::3] = Q0[:, 2::3] = 0.0
    straight = _closed_terms(ref, Q0, QD)
    scale = np.abs(straight["M"]).max() + np.abs(straight["h"]).max()
    assert np.abs(got["M"] - straight["M"]).max() <= 10 * (k + 1e-15) * scale
    assert np.abs(got["h"] - straight["h"]).max() <= 100 * (k + 1e-15) * scale
    assert np.abs(got["C"] - straight["C"]).max() <= 100 * (k + 1e-15) * scale
    if k == 0.0:  # exact at k = 0: no branch or direction left in the result
        for name in ("M", "h", "C"):
            np.testing.assert_array_equal(got[name], straight[name])


def test_forward_dynamics_agree_with_the_reference(arms, params):
    ref = arms[0]
    pk = _pack(ref)
    rng = np.random.default_rng(3)
    Q = _states(rng, params, 300)
    QD = rng.normal(size=Q.shape)
    TAU = rng.normal(size=Q.shape) * ref.tau_max
    qdd = np.empty_like(Q)
    SCF.forward_dynamics_batch(Q, QD, TAU, pk, qdd)
    # qdd is as close as cond(M) allows; the backward error is at roundoff
    assert _rel(qdd, ref.forward_dynamics(Q, QD, TAU)) < 1e-10
    t = ref.terms(Q, QD)
    scale = (np.abs(t.M).max(axis=(1, 2)) * np.abs(qdd).max(axis=1) + np.abs(t.h).max(axis=1)
             + np.abs(TAU).max(axis=1))
    assert (np.abs(ref.inverse_dynamics(Q, QD, qdd) - TAU).max(axis=1) / scale).max() < 1e-13
    par = np.empty_like(Q)
    SCF.forward_dynamics_parallel(Q, QD, TAU, pk, par, 3)
    np.testing.assert_array_equal(par, qdd)
    for b in (0, 7, 299):
        np.testing.assert_array_equal(SCF.forward_dynamics_one(Q[b], QD[b], TAU[b], pk), qdd[b])


def test_degenerate_states_give_nan(params):
    """A section of zero length has a singular M: NaN accelerations, as the reference."""
    ref = SpatialPCC(params, n_nodes=30)
    q = np.array([0.38, 1.0, 0.0, 0.0, 0.0, 0.0, 0.38, 0.0, 2.0])  # second section s = 0
    for qd in (np.zeros(9), np.ones(9)):
        assert np.all(np.isnan(SCF.forward_dynamics_one(q, qd, np.zeros(9), _pack(ref))))
        assert np.all(np.isnan(ref.forward_dynamics(q, qd, np.zeros(9))))


def test_ky_zero_is_the_planar_closed_form(params):
    """ky = 0 with its rate 0 and gravity in the X-Z plane: M, C, h, G, the potentials and qdd on
    the planar DOFs equal PlanarPCC's closed form; the ky rows and columns decouple."""
    p = params.replace(gravity=[1.5, -9.81], damping_s=[0.5] * 3, damping_k=[0.01] * 3,
                       radius=[0.05, 0.04, 0.03])
    planar, spatial = PlanarPCC(p), SpatialPCC(p, n_nodes=8)
    rng = np.random.default_rng(4)
    n = p.n_sections
    s = rng.uniform(p.s_min, p.s_max, size=(50, n))
    k = rng.uniform(-1, 1, size=(50, n)) * p.k_max
    k[:5] = 0.0
    k[5:10] = rng.choice(TINY, size=(5, n)) * rng.choice([-1.0, 1.0], size=(5, n))
    q = np.stack([s, k], axis=-1).reshape(50, 2 * n)
    qd, tau = rng.normal(size=q.shape), rng.normal(size=q.shape)
    x, xd, xt = (np.zeros((50, 3 * n)) for _ in range(3))
    x[:, PLANE], xd[:, PLANE], xt[:, PLANE] = q, qd, tau
    got = _closed_terms(spatial, x, xd)
    want = planar._terms(q, qd)
    assert _rel(got["M"][:, PLANE][:, :, PLANE], want.M) < 1e-13
    np.testing.assert_array_equal(got["M"][:, PLANE][:, :, OUT], 0.0)
    assert _rel(got["C"][:, PLANE][:, :, PLANE], planar.coriolis_matrix(q, qd)) < 1e-13
    np.testing.assert_array_equal(got["C"][:, PLANE][:, :, OUT], 0.0)
    np.testing.assert_array_equal(got["C"][:, OUT][:, :, PLANE], 0.0)
    for name in ("h", "G", "B", "E"):
        ref = getattr(want, name)
        np.testing.assert_allclose(got[name][:, PLANE], ref, rtol=1e-13,
                                   atol=1e-13 * np.abs(ref).max(), err_msg=name)
        np.testing.assert_array_equal(got[name][:, OUT], 0.0)
    np.testing.assert_allclose(got["V_gravity"], want.V_gravity, rtol=1e-13)
    np.testing.assert_allclose(got["V_elastic"], want.V_elastic, rtol=1e-14)
    qdd = np.empty_like(x)
    SCF.forward_dynamics_batch(x, xd, xt, _pack(spatial), qdd)
    assert _rel(qdd[:, PLANE], planar.forward_dynamics(q, qd, tau)) < 1e-11
    np.testing.assert_array_equal(qdd[:, OUT], 0.0)


def test_spatial_pcc_uses_the_closed_form_by_default(params):
    """SpatialPCC() runs this kernel (n_nodes=None), SpatialPCC(n_nodes=N) the quadrature; the
    public methods and the integrator agree with the 30-node reference."""
    p = params.replace(radius=[0.05, 0.04, 0.03])
    arm, ref = SpatialPCC(p, gravity=[0.8, -2.0, -9.81]), SpatialPCC(p, gravity=[0.8, -2.0, -9.81],
                                                                      n_nodes=30)
    assert arm.n_nodes is None and ref.n_nodes == 30
    rng = np.random.default_rng(5)
    Q = _states(rng, params, 6)
    QD, TAU = rng.normal(size=Q.shape), rng.normal(size=Q.shape)
    np.testing.assert_array_equal(arm.mass_matrix(Q), _closed_terms(arm, Q, QD)["M"])
    assert _rel(arm.coriolis_matrix(Q, QD), ref.coriolis_matrix(Q, QD)) < 1e-12
    np.testing.assert_array_equal(arm.forward_dynamics(Q[0], QD[0], TAU[0]),
                                  SCF.forward_dynamics_one(Q[0], QD[0], TAU[0], _pack(arm)))
    for method in ("rk4", "semi_implicit_euler"):
        a = arm.step(Q, QD, TAU, dt=1e-3, n_steps=50, method=method)
        b = ref.step(Q, QD, TAU, dt=1e-3, n_steps=50, method=method)
        np.testing.assert_array_equal(a[2], b[2])
        assert np.abs(a[0] - Q).max() > 1e-3  # it moved
        np.testing.assert_allclose(a[0], b[0], rtol=0, atol=1e-10)
        np.testing.assert_allclose(a[1], b[1], rtol=0, atol=1e-8)
