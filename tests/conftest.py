"""Shared fixtures: random configurations inside the default arm's limits; a fake display."""

from __future__ import annotations

import os

import numpy as np
import pytest

from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.model.params import default_params

_MISSING = object()
# the rig key of the tests (the calibration's auth.key_env; subprocesses inherit it): a fixture
# key, never a real rig's
TEST_RIG_KEY = "6f637461726d2d746573742d6b65792d" * 2
os.environ["OCTARM_RIG_KEY"] = TEST_RIG_KEY


@pytest.fixture
def fake_display():
    """pyplot on Agg with its canvas posing as an interactive one (a "dummy video driver"):
    ``render_mode="human"`` then runs its window path (blit, event pump) on a machine without a
    display, instead of refusing to start."""
    import matplotlib
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    name = "required_interactive_framework"
    own = vars(FigureCanvasAgg).get(name, _MISSING)
    previous = matplotlib.get_backend()
    plt.switch_backend("agg")
    setattr(FigureCanvasAgg, name, "test")
    try:
        yield
    finally:  # restore before switching back (a "test" framework cannot be loaded)
        if own is _MISSING:
            delattr(FigureCanvasAgg, name)
        else:
            setattr(FigureCanvasAgg, name, own)
        plt.switch_backend(previous)


@pytest.fixture(scope="session")
def params():
    return default_params()


@pytest.fixture(scope="session")
def arm(params):
    return PlanarPCC(params)


def random_planar_q(rng: np.random.Generator, params, size=None, k_scale: float = 0.6):
    """Random configurations (..., 2n) with lengths in [s_min, s_max] and |k| <= k_scale*k_max."""
    n = params.n_sections
    shape = (() if size is None else (size,)) + (n,)
    s = rng.uniform(params.s_min, params.s_max, size=shape)
    k = rng.uniform(-1, 1, size=shape) * params.k_max * k_scale
    return np.stack([s, k], axis=-1).reshape(shape[:-1] + (2 * n,))
