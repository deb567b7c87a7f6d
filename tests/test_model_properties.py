"""Physics properties of every arm model, written once: the integrators reproduce the saved
outputs of the code before they were merged into one (``tests/data/model_integrators.npz``),
energy is conserved without damping and forcing, damping dissipates it, semi-implicit Euler is
first order, divergence is flagged and not raised, bad inputs raise clear errors."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from octarm_gym.model.appendix_d import AppendixDModel
from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.model.integrator import STATUS_DEGENERATE, STATUS_NONFINITE, STATUS_OK
from octarm_gym.model.params import default_params
from octarm_gym.model.spatial_dynamics import SpatialPCC

DATA = Path(__file__).with_name("data")
sys.path.insert(0, str(DATA))
import make_model_integrators as fixture  # noqa: E402

METHODS = ("rk4", "semi_implicit_euler")


@pytest.fixture(scope="module")
def saved():
    with np.load(DATA / "model_integrators.npz") as d:
        return {k: d[k] for k in d.files}


@pytest.fixture(scope="module")
def fixture_models():
    return fixture.models()


def _same(actual, expected):
    """Bitwise, or within 1e-14 relative (NaN where NaN)."""
    np.testing.assert_allclose(actual, expected, rtol=1e-14, atol=0)


@pytest.mark.parametrize("name", ["closed_form", "quadrature", "spatial", "appendix_d"])
@pytest.mark.parametrize("method", METHODS)
def test_integrators_reproduce_the_saved_outputs(saved, fixture_models, name, method):
    model = fixture_models[name]
    Q, QD, TAU = (saved[f"{name}/{k}"] for k in ("Q", "QD", "TAU"))
    q, qd, status = model.step(Q, QD, TAU, dt=fixture.DT, n_steps=fixture.N_STEPS, method=method)
    np.testing.assert_array_equal(status, saved[f"{name}/{method}/status"])
    _same(q, saved[f"{name}/{method}/q"])
    _same(qd, saved[f"{name}/{method}/qd"])
    assert set(status.tolist()) >= {STATUS_OK, STATUS_NONFINITE, STATUS_DEGENERATE}
    if name == "closed_form" or name == "quadrature":
        q, qd, status, app = model.step_loaded(Q, QD, saved[f"{name}/{method}/loads"],
                                               dt=fixture.DT, method=method, tau=TAU)
        for key, val in zip(("q", "qd", "applied"), (q, qd, app)):
            _same(val, saved[f"{name}/{method}/loaded_{key}"])
        np.testing.assert_array_equal(status, saved[f"{name}/{method}/loaded_status"])
    if method == "rk4":
        _same(model.forward_dynamics(Q[:12], QD[:12], TAU[:12]), saved[f"{name}/qdd"])


# ------------------------------------------------------------------ the physics, every model
MODELS = ("closed_form", "quadrature", "spatial", "appendix_d")
# a moving state of each model's coordinates: planar [s, k] x 3, spatial [s, kx, ky] x 3
PLANAR_Q0 = np.array([0.35, 1.0, 0.35, 2.0, 0.4, 3.0])
PLANAR_QD0 = np.array([0.05, 0.5, -0.05, 1.0, 0.05, -1.0])
SPATIAL_Q0 = np.array([0.35, 1.0, 0.4, 0.35, -1.5, 1.2, 0.4, 2.0, -2.2])
SPATIAL_QD0 = np.array([0.05, 0.5, -0.3, -0.05, 1.0, 0.6, 0.05, -1.0, 0.8])


def make_model(name: str, gravity: bool = True, rotary: bool = False, damped: bool = False):
    """One of :data:`MODELS`, undamped unless ``damped`` (then ``d_s = 5``, ``d_k = 0.05``).
    The Appendix D model has no bending (its printed bending is not a gradient, so no energy
    is conserved with it) and solves with its indefinite ``M`` (``require_pd=False``)."""
    p = default_params().replace(damping_s=[5.0 * damped] * 3, damping_k=[0.05 * damped] * 3)
    if rotary:
        p = p.replace(radius=[0.05, 0.04, 0.03])
    g = -9.81 if gravity else 0.0
    if name == "spatial":
        return SpatialPCC(p, gravity=np.array([0.8, -2.0, g]) if gravity else np.zeros(3))
    if name == "appendix_d":
        return AppendixDModel(p, g=-g, bending_stiffness=np.zeros(3), require_pd=False)
    p = p.replace(gravity=[0.0, g])
    return PlanarPCC(p) if name == "closed_form" else PlanarPCC(p, n_nodes=8)


def initial_state(model) -> tuple[np.ndarray, np.ndarray]:
    if model.n_dof == 9:
        return SPATIAL_Q0.copy(), SPATIAL_QD0.copy()
    return PLANAR_Q0.copy(), PLANAR_QD0.copy()


def horizon(name: str, seconds: float) -> float:
    """The numpy Appendix D model integrates a tenth of the time (it is ~1000x slower)."""
    return seconds / 10 if name == "appendix_d" else seconds


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize("gravity, rotary", [(False, False), (True, True)])
def test_energy_conserved_unforced_undamped(name, gravity, rotary):
    """RK4 at 0.1 ms: relative energy drift < 1e-6 over 1 s (docs/MODEL.md 3); < 1e-8 for the
    spatial model."""
    model = make_model(name, gravity, rotary)
    q0, qd0 = initial_state(model)
    e0 = model.energy(q0, qd0)
    n_steps = round(horizon(name, 1.0) / 1e-4)
    q, qd, status = model.step(q0, qd0, np.zeros_like(q0), dt=1e-4, n_steps=n_steps)
    assert status == STATUS_OK
    assert np.linalg.norm(q - q0) > 1e-3  # it really moved
    assert abs(model.energy(q, qd) - e0) / abs(e0) < (1e-8 if name == "spatial" else 1e-6)


@pytest.mark.parametrize("name", MODELS)
def test_damping_dissipates(name):
    model = make_model(name, damped=True)
    q0, qd0 = initial_state(model)
    np.testing.assert_array_equal(model.damping_forces(qd0), qd0 * model._damping)
    assert np.all(model._damping > 0)
    # the energy falls all along: the power of the damping forces is -qd^T D qd < 0
    es = [model.energy(q0, qd0)]
    for _ in range(5):
        q0, qd0, status = model.step(q0, qd0, np.zeros_like(q0), dt=1e-3,
                                     n_steps=round(horizon(name, 0.4) / 1e-3))
        assert status == STATUS_OK
        es.append(model.energy(q0, qd0))
    assert np.all(np.diff(es) < 0)


@pytest.mark.parametrize("name", MODELS)
def test_semi_implicit_euler_is_first_order(name):
    """The energy error of semi-implicit Euler shrinks linearly with dt (10x smaller, ~10x less)."""
    model = make_model(name)
    q0, qd0 = initial_state(model)
    e0 = model.energy(q0, qd0)
    errs = []
    for dt in (1e-4, 1e-5):
        q, qd, status = model.step(q0, qd0, np.zeros_like(q0), dt=dt,
                                   n_steps=round(horizon(name, 0.2) / dt),
                                   method="semi_implicit_euler")
        assert status == STATUS_OK
        errs.append(abs(model.energy(q, qd) - e0) / abs(e0))
    assert errs[0] < 3e-2
    assert 5 < errs[0] / errs[1] < 20


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize("method", METHODS)
def test_divergence_is_flagged_not_raised(name, method):
    """A negative length (soon no positive definite M; outside Appendix D's domain) is
    degenerate, a NaN input non-finite (that row is not advanced); a failing row keeps its last
    finite state, the others go on."""
    model = make_model(name)
    q0, qd0 = initial_state(model)
    bad = q0.copy()
    bad[model.n_dof // 3] = -0.01   # the second section's length
    Q = np.stack([q0, bad, q0])
    QD = np.stack([qd0, qd0, qd0])
    QD[2, 0] = np.nan
    q, qd, status = model.step(Q, QD, np.zeros(model.n_dof), dt=1e-3, n_steps=10, method=method)
    assert status.tolist() == [STATUS_OK, STATUS_DEGENERATE, STATUS_NONFINITE]
    assert np.all(np.isfinite(q[:2])) and np.all(np.isfinite(qd[:2]))
    np.testing.assert_array_equal(q[2], Q[2])
    np.testing.assert_array_equal(qd[2], QD[2])
    np.testing.assert_array_equal(q[0], model.step(q0, qd0, np.zeros(model.n_dof), dt=1e-3,
                                                   n_steps=10, method=method)[0])


@pytest.mark.parametrize("name", MODELS)
def test_bad_inputs_raise_clear_errors(name):
    model = make_model(name)
    q0, qd0 = initial_state(model)
    n, zero = model.n_dof, np.zeros(model.n_dof)
    with pytest.raises(ValueError, match="method must be one of"):
        model.step(q0, qd0, zero, method="euler")
    with pytest.raises(ValueError, match="dt must be a positive number"):
        model.step(q0, qd0, zero, dt=0.0)
    with pytest.raises(ValueError, match="n_steps must be >= 0"):
        model.step(q0, qd0, zero, n_steps=-1)
    with pytest.raises(ValueError, match=rf"q must have shape \(\.\.\., {n}\)"):
        model.mass_matrix(np.zeros(n - 1))
    with pytest.raises(ValueError, match=rf"tau must have shape \(\.\.\., {n}\)"):
        model.forward_dynamics(q0, qd0, np.zeros(n + 1))
    with pytest.raises(ValueError, match="batch shapes do not broadcast"):
        model.step(np.stack([q0, q0]), np.stack([qd0] * 3), zero)
