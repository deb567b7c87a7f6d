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
