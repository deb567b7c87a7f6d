"""What the envs do with bad input: non-finite and wrong-shape actions, ``render_mode="human"``
without a window; and that the vector env's autoreset does not integrate waiting sub-envs."""

from __future__ import annotations

import gymnasium as gym
import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest

import octarm_gym  # noqa: F401

TRACKING = "OctArm/ConfigTracking-v0"
ENV_IDS = (TRACKING, "OctArm/SelfMotion-v0", "OctArm/Teleop-v0")


def _step_fresh(env_id: str, action: np.ndarray):
    env = gym.make(env_id)
    env.reset(seed=3)
    return env.step(action)


# ---------------------------------------------------------------- non-finite actions
@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize(("bad", "same_as"), [(np.inf, 1.0), (-np.inf, -1.0), (np.nan, 0.0)],
                         ids=["+inf", "-inf", "nan"])
def test_infinite_actions_saturate_and_nan_acts_as_zero(env_id, bad, same_as):
    obs, reward, term, trunc, info = _step_fresh(env_id, np.full(6, bad))
    obs_ref, reward_ref, term_ref, trunc_ref, info_ref = _step_fresh(env_id, np.full(6, same_as))
    np.testing.assert_array_equal(obs, obs_ref)
    assert (reward, term, trunc) == (reward_ref, term_ref, trunc_ref)
    np.testing.assert_array_equal(info["tau_command"], info_ref["tau_command"])
    assert info["action_clipped"] is True and info["action_nonfinite"] is True
    assert info_ref["action_nonfinite"] is False
    assert info_ref["action_clipped"] is False


def test_mixed_action_components_and_per_row_flags():
    scale = gym.make(TRACKING).unwrapped.action_scale
    _, _, _, _, info = _step_fresh(TRACKING, np.array([np.inf, -np.inf, np.nan, 2.0, -0.5, 0.3]))
    np.testing.assert_allclose(info["tau_command"], scale * [1, -1, 0, 1, -0.5, 0.3])
    # out of range but finite: clipped, not non-finite
    _, _, _, _, info = _step_fresh(TRACKING, np.array([2.0, 0, 0, 0, 0, 0]))
    assert info["action_clipped"] is True and info["action_nonfinite"] is False
    venv = gym.make_vec(TRACKING, num_envs=3, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    actions = np.zeros((3, 6))
    actions[1, 2] = np.inf
    actions[2, 0] = -7.0
    *_, info = venv.step(actions)
    assert info["action_nonfinite"].tolist() == [False, True, False]
    assert info["action_clipped"].tolist() == [False, True, True]
    _, info = venv.reset(seed=0)
    assert not info["action_nonfinite"].any()  # reset reports the key too


# ---------------------------------------------------------------- wrong shapes
def test_wrong_shape_action_names_the_expected_shape():
    env = gym.make(TRACKING)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(6,\), got shape \(7,\)"):
        env.step(np.zeros(7))
    with pytest.raises(ValueError, match=r"action must have shape \(6,\), got shape \(2, 3\)"):
        env.step(np.zeros((2, 3)))
    env.step(np.zeros((1, 6)))  # one row of a batch is the single env's action
    venv = gym.make_vec(TRACKING, num_envs=3, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(3, 6\) \(num_envs, action_dim\)"
                                         r", got shape \(2, 6\)"):
        venv.step(np.zeros((2, 6)))


# ---------------------------------------------------------------- autoreset
@pytest.mark.parametrize("compiled", [True, False], ids=["control_period", "python"])
def test_autoreset_does_not_integrate_the_waiting_sub_envs(compiled):
    venv = gym.make_vec(TRACKING, num_envs=3, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    core = venv.unwrapped._core
    assert core._shared_plant is not None  # the shared-plant path (no mismatch)
    if not compiled:
        core.control_period = None  # PlanarPCC.step from Python
    core.q[1] = core.q_max + 0.05  # outside the limits: sub-env 1 terminates on this step
    _, _, terminated, _, _ = venv.step(np.zeros((3, 6)))
    assert terminated.tolist() == [False, True, False]
    rows_integrated = []
    if compiled:  # the rows the compiled period advances
        run = core.control_period.run

        def spy(q, qd, tau, dt, n_steps, active=None, *args):
            rows_integrated.append(len(q) if active is None else int(np.count_nonzero(active)))
            return run(q, qd, tau, dt, n_steps, active, *args)

        core.control_period.run = spy
    else:
        step = core._shared_plant.step

        def spy(q, qd, tau, *args, **kwargs):
            rows_integrated.append(np.shape(q)[0])
            return step(q, qd, tau, *args, **kwargs)

        core._shared_plant.step = spy
    obs, reward, terminated, truncated, _ = venv.step(np.full((3, 6), 0.2))
    assert rows_integrated == [2]  # sub-env 1 waits for its reset: not integrated
    assert reward[1] == 0.0 and not terminated[1] and not truncated[1]
    assert core.t.tolist() == pytest.approx([0.02, 0.0, 0.02])
    venv.step(np.full((3, 6), 0.2))
    assert rows_integrated == [2, 3]


# ---------------------------------------------------------------- human rendering
@pytest.fixture
def agg_backend():
    """pyplot on the non-interactive Agg backend (what a machine without a display has)."""
    previous = matplotlib.get_backend()
    plt.switch_backend("agg")
    yield
    plt.switch_backend(previous)


def test_human_mode_without_a_window_fails_at_construction(agg_backend):
    n_figures = len(plt.get_fignums())
    with pytest.raises(RuntimeError, match=r"render_mode='human' needs a window.*'agg' is not "
                                           r"interactive.*use render_mode='rgb_array'"):
        gym.make("OctArm/Teleop-v0", render_mode="human")
    assert len(plt.get_fignums()) == n_figures  # the figure it tried was closed


def test_human_mode_draws_into_an_interactive_canvas(fake_display):
    env = gym.make("OctArm/Teleop-v0", render_mode="human")
    fig = env.unwrapped._renderer.fig
    assert fig.number in plt.get_fignums()
    env.reset(seed=0)
    env.step(np.zeros(6, np.float32))
    assert env.render() is None  # Gymnasium's human mode returns nothing
    env.close()
    assert fig.number not in plt.get_fignums()
