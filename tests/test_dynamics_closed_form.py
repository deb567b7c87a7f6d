"""Closed-form planar PCC kernel (the default) against the Gauss-Legendre reference kernel.

The reference runs with 48 nodes per section: 8 nodes are accurate to only ~1e-10 relative
(``test_quadrature_converges``), 48 nodes to roundoff (48 and 96 nodes differ by < 1e-13).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from octarm_gym.model import _pcc_closed_form as CF
from octarm_gym.model.dynamics import PlanarPCC, section_load_forces


def _states(rng: np.random.Generator, params, size: int) -> np.ndarray:
    """Lengths within the limits; per section a bend angle ``th = k s`` that is random in
    ``[-2 pi, 2 pi]``, exactly 0, tiny (~1e-9), or at the series branch of the kernel."""
    s = rng.uniform(params.s_min, params.s_max, size=(size, params.n_sections))
    kind = rng.integers(0, 4, size=s.shape)
    th = np.select([kind == 0, kind == 1, kind == 2],
                   [rng.uniform(-2 * np.pi, 2 * np.pi, s.shape), np.zeros(s.shape),
                    1e-9 * rng.normal(size=s.shape)],
                   rng.choice([-1.0, 1.0], s.shape) * (CF._PHI_BRANCH + 1e-3 * rng.normal(size=s.shape)))
    return np.stack([s, th / s], axis=-1).reshape(size, -1)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    """Largest per-row error relative to the row's largest reference entry."""
    a, b = a.reshape(b.shape[0], -1), b.reshape(b.shape[0], -1)
    return float((np.abs(a - b).max(axis=1) / np.abs(b).max(axis=1)).max())


@pytest.fixture(scope="module", params=["default", "gravity_rotary_damping"])
def models(request, params):
    if request.param != "default":
        params = params.replace(gravity=[1.5, -9.81], radius=[0.05, 0.04, 0.03],
                                damping_s=[1.0, 2.0, 3.0], damping_k=[0.01, 0.02, 0.03])
    return params, PlanarPCC(params), PlanarPCC(params, n_nodes=48)


def test_kernel_selection(params):
    assert PlanarPCC(params).kernel == "closed_form" and PlanarPCC(params).n_nodes is None
    assert PlanarPCC(params, n_nodes=8).kernel == "quadrature"


def test_terms_agree_with_quadrature_reference(models):
    """M, C, C qd, G, B + E and h to 1e-12 relative, including k = 0, tiny k, |th| <= 2 pi."""
    params, cf, ref = models
    rng = np.random.default_rng(0)
    Q = _states(rng, params, 400)
    QD = rng.normal(size=Q.shape)
    a, b = cf._terms(Q, QD, want_c=True), ref._terms(Q, QD, want_c=True)
    for name in ("M", "C", "G", "h"):
        if name == "G" and not np.any(params.gravity):
            np.testing.assert_array_equal(a.G, 0.0)
            continue
        assert _rel(getattr(a, name), getattr(b, name)) < 1e-12, name
    np.testing.assert_allclose(a.B + a.E, b.B + b.E, rtol=1e-14, atol=0)
    assert _rel(np.einsum("bij,bj->bi", a.C, QD), np.einsum("bij,bj->bi", b.C, QD)) < 1e-12


def test_energies_and_dynamics_agree_with_quadrature_reference(models):
    params, cf, ref = models
    rng = np.random.default_rng(1)
    Q = _states(rng, params, 400)
    QD = rng.normal(size=Q.shape)
    TAU = rng.normal(size=Q.shape) * params.tau_max
    assert _rel(cf.kinetic_energy(Q, QD), ref.kinetic_energy(Q, QD)) < 1e-12
    assert _rel(cf.potential_energy(Q), ref.potential_energy(Q)) < 1e-12
    qdd = cf.forward_dynamics(Q, QD, TAU)
    # qdd itself is as close as cond(M) (up to ~1e7 here) allows: the 48- and 96-node
    # references differ from each other by ~3e-12; the backward error is at roundoff
    assert _rel(qdd, ref.forward_dynamics(Q, QD, TAU)) < 2e-11
    t = ref.terms(Q, QD)
    scale = (np.abs(t.M).max(axis=(1, 2)) * np.abs(qdd).max(axis=1) + np.abs(t.h).max(axis=1)
             + np.abs(TAU).max(axis=1))  # backward error: |M| |qdd| + |h| + |tau|
    assert (np.abs(ref.inverse_dynamics(Q, QD, qdd) - TAU).max(axis=1) / scale).max() < 1e-14
    QDD = rng.normal(size=Q.shape)
    assert _rel(cf.inverse_dynamics(Q, QD, QDD), ref.inverse_dynamics(Q, QD, QDD)) < 1e-12


def test_coriolis_is_symmetric_in_its_two_rates(arm, params):
    """``C(q, x) y = C(q, y) x`` (Christoffel form; ``Jdot y`` is the Hessian of ``p`` on
    ``(x, y)``), a property the kernel's bilinear sweep must reproduce."""
    rng = np.random.default_rng(2)
    Q = _states(rng, params, 50)
    X, Y = rng.normal(size=Q.shape), rng.normal(size=Q.shape)
    cx = np.einsum("bij,bj->bi", arm.coriolis_matrix(Q, X), Y)
    cy = np.einsum("bij,bj->bi", arm.coriolis_matrix(Q, Y), X)
    assert _rel(cx, cy) < 1e-13


def test_phi_functions_match_their_series():
    """``phi_p(i th) = sum_j (i th)^j / (j + p)!`` on both sides of the kernel's series branch."""
    b = CF._PHI_BRANCH
    for th in (0.0, 1e-12, -1e-6, 0.7, -1.5, b - 1e-12, b + 1e-12, -b - 1e-12, -3.5, 4.0):
        got = CF.phi_functions(th)
        for p, value in enumerate(got):
            terms = [(1j * th) ** j / math.factorial(j + p) for j in range(60)]
            ref = complex(math.fsum(t.real for t in terms), math.fsum(t.imag for t in terms))
            assert abs(value - ref) * math.factorial(p) < 1e-14, (th, p)


def test_fast_paths_and_parallel_batches_are_bitwise_the_batch_kernel(arm, params):
    rng = np.random.default_rng(3)
    Q = _states(rng, params, 300)
    QD, TAU = rng.normal(size=Q.shape), rng.normal(size=Q.shape)
    qdd = np.empty_like(Q)
    CF.forward_dynamics_batch(Q, QD, TAU, arm._pk, qdd)
    par = np.empty_like(Q)
    CF.forward_dynamics_parallel(Q, QD, TAU, arm._pk, par, 3)
    np.testing.assert_array_equal(par, qdd)
    np.testing.assert_array_equal(arm.forward_dynamics(Q[7], QD[7], TAU[7]), qdd[7])
    np.testing.assert_array_equal(arm.inverse_dynamics(Q[7], QD[7], qdd[7]),
                                  arm.inverse_dynamics(Q[7:8], QD[7:8], qdd[7:8])[0])
    loads = rng.normal(size=(len(Q), 20, 3, 2))
    serial = [Q.copy(), QD.copy(), np.zeros(len(Q), np.int64), np.empty_like(Q)]
    CF.integrate_rows(serial[0], serial[1], TAU, loads, arm._pk, 1e-3, 20, 0, serial[2],
                      serial[3], 0, len(Q), CF.workspace(6), np.empty((6, 6)))
    parallel = [Q.copy(), QD.copy(), np.zeros(len(Q), np.int64), np.empty_like(Q)]
    CF.integrate_parallel(parallel[0], parallel[1], TAU, loads, arm._pk, 1e-3, 20, 0,
                          parallel[2], parallel[3], 2)
    for a, b in zip(serial, parallel):
        np.testing.assert_array_equal(a, b)
    assert serial[2].any() and not serial[2].all()  # both frozen and moving rows compared


def test_terms_is_one_evaluation_of_every_accessor(params):
    arm = PlanarPCC(params.replace(gravity=[0.0, -9.81], damping_s=[1.0, 1.0, 1.0]))
    rng = np.random.default_rng(4)
    Q = _states(rng, params, 20).reshape(4, 5, 6)
    QD = rng.normal(size=Q.shape)
    t = arm.terms(Q, QD, coriolis=True)
    assert t.M.shape == (4, 5, 6, 6) and t.h.shape == (4, 5, 6) and t.C.shape == (4, 5, 6, 6)
    np.testing.assert_array_equal(t.M, arm.mass_matrix(Q))
    np.testing.assert_array_equal(t.C, arm.coriolis_matrix(Q, QD))
    np.testing.assert_array_equal(t.h, arm.nonlinear_forces(Q, QD))
    h = (np.einsum("...ij,...j->...i", t.C, QD) + arm.gravity(Q) + arm.elastic_forces(Q)
         + arm.damping_forces(QD))
    np.testing.assert_allclose(t.h, h, rtol=1e-12, atol=1e-12 * np.abs(h).max())
    assert arm.terms(Q, QD).C is None


@pytest.mark.parametrize("n_nodes", [None, 8])
def test_step_loaded_is_a_zero_order_hold_of_the_load_forces(params, n_nodes):
    """One call of ``step_loaded`` = one ``step`` per physics step with the loads' forces at
    that step's initial configuration (bit for bit), and it reports their mean."""
    arm = PlanarPCC(params, n_nodes=n_nodes)
    rng = np.random.default_rng(5)
    Q = _states(rng, params, 4)
    Q[:, 1::2] = np.clip(Q[:, 1::2], -5.0, 5.0)
    QD = rng.normal(size=Q.shape)
    tau = rng.normal(size=Q.shape)
    loads = 5.0 * rng.normal(size=(4, 10, 3, 2))
    q, qd, status, applied = arm.step_loaded(Q, QD, loads, dt=1e-3, tau=tau)
    q_ref, qd_ref, total = Q, QD, np.zeros_like(Q)
    for j in range(10):
        tau_j = tau + section_load_forces(q_ref, loads[:, j])
        total += tau_j
        q_ref, qd_ref, st = arm.step(q_ref, qd_ref, tau_j, dt=1e-3)
        assert not st.any()
    np.testing.assert_array_equal(q, q_ref)
    np.testing.assert_array_equal(qd, qd_ref)
    np.testing.assert_allclose(applied, total / 10, rtol=1e-13, atol=1e-13)
    assert not status.any() and np.abs(q - Q).max() > 1e-4


def test_section_loads_reproduce_the_actuator_map(params):
    """``tau = A(q)^T (f - f_bias)`` of the three extensors = the forces of their net axial
    force and bending moment."""
    from octarm_gym.model.actuation import PneumaticActuation, PneumaticParams

    act = PneumaticActuation(PneumaticParams.from_dict(
        {"radius": 0.03, "area": 1e-3, "p_max": 4e5, "p_bias": 1e5, "time_constant": 0.05}, 3),
        params.tau_max)
    rng = np.random.default_rng(6)
    q = _states(rng, params, 30)
    F = rng.uniform(0.0, 400.0, size=(30, 3, 3))
    df = F - act.params.f_bias[:, None]
    tau = np.einsum("bnjc,bnj->bnc", act.moment_arms(q), df).reshape(30, 6)
    np.testing.assert_allclose(section_load_forces(q, act.section_loads(F)), tau,
                               rtol=1e-12, atol=1e-10)
