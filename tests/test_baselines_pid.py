"""The plant-error feedback of the model-based trackers (baselines/plant_error.py:
``stiffness_feedback``, ``integral_gain``; ``computed_torque_pid``): off is the thesis law bit
for bit, a constant force disturbance leaves the PD a static error and the integral none, the
anti-windup bounds the integral force, the stiffness feedback is the diagonal elastic
stiffness times the error and holds a softer, over-driven plant that the thesis PD loses."""

from __future__ import annotations

import inspect

import gymnasium as gym
import numpy as np
import pytest

import octarm_gym  # noqa: F401  (registers the env ids)
from octarm_gym.baselines import make_baseline
from octarm_gym.baselines import registry as R
from octarm_gym.baselines.computed_torque import ComputedTorquePD
from octarm_gym.baselines.plant_error import PlantErrorFeedback
from octarm_gym.baselines.registry import baseline_config


@pytest.fixture()
def env():
    e = gym.make("OctArm/ConfigTracking-v0", trajectory="sines", episode_seconds=1.0)
    yield e
    e.close()


def _obs(u, q, qd, q_d) -> np.ndarray:
    """A tracking observation holding the constant reference ``q_d``."""
    obs = np.zeros(u.observation_space.shape[0])
    obs[u.obs_slices["q"]], obs[u.obs_slices["qd"]], obs[u.obs_slices["q_d"]] = q, qd, q_d
    return obs


def _hold(env, name: str, disturbance: np.ndarray, seconds: float, **overrides):
    """Hold the start configuration on the exact nominal model under a constant generalized
    force ``disturbance`` added to the command; returns (final error q_d - q, policy)."""
    u = env.unwrapped
    obs, _ = env.reset(seed=3)
    q_d = obs[u.obs_slices["q"]].copy()
    q, qd = q_d.copy(), np.zeros_like(q_d)
    pol = make_baseline(name, env, **overrides)
    model, dt = u.nominal_model, u.control_dt
    for _ in range(int(round(seconds / dt))):
        action, _ = pol.predict(_obs(u, q, qd, q_d))
        q, qd, status = model.step(q, qd, action * u.action_scale + disturbance, dt=dt / 10,
                                   n_steps=10)
        assert status == 0
    return q_d - q, pol


def test_the_feedback_off_is_the_pd_bit_for_bit(env):
    pd = make_baseline("computed_torque_pd", env)
    pid0 = make_baseline("computed_torque_pid", env, integral_gain=0.0, stiffness_feedback=0.0,
                         actuator_aware=False)
    obs, _ = env.reset(seed=0)
    for _ in range(100):
        action, _ = pd.predict(obs)
        np.testing.assert_array_equal(action, pid0.predict(obs)[0])
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    assert pid0.plant_error.integral is None and not pid0.plant_error.active


def test_pid_removes_the_static_error_of_a_constant_force(env):
    d = np.zeros(env.unwrapped.action_scale.shape)
    d[0] = -0.2                                   # N on the base section's length
    gains = {"integral_gain": [100.0, 0.0, 100.0, 0.0, 100.0, 0.0], "stiffness_feedback": 0.0}
    e_pd, _ = _hold(env, "computed_torque_pd", d, 30.0)
    e_pid, pid = _hold(env, "computed_torque_pid", d, 30.0, actuator_aware=False, **gains)
    assert abs(e_pd[0]) > 0.005                   # M_hat kp ~ 17 N/m (and coupling): ~0.02 m
    assert abs(e_pid[0]) < 0.01 * abs(e_pd[0])
    assert pid.plant_error.integral[0, 0] > -0.5 * d[0]  # the integral force opposes d


def test_anti_windup_bounds_the_integral_force(env):
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    q = obs[u.obs_slices["q"]]
    q_d = q + np.array([0.02, 0.0, -0.02, 0.0, 0.0, 0.0])
    pid = make_baseline("computed_torque_pid", env, integral_gain=[1e4, 0, 1e4, 0, 0, 0],
                        integral_limit=0.2)
    for _ in range(200):
        pid.predict(_obs(u, q, np.zeros_like(q), q_d))
    w = pid.plant_error.integral[0].copy()
    bound = 0.2 * u.action_scale
    assert np.all(np.abs(w) <= bound + 1e-12)
    assert np.isclose(abs(w[0]), bound[0]) and np.isclose(abs(w[2]), bound[2])
    # episode_start and reset restart it
    pid.predict(_obs(u, q, np.zeros_like(q), q), episode_start=np.array([True]))
    assert np.all(pid.plant_error.integral == 0.0) and np.abs(w).max() > 0
    pid.reset()
    assert pid.plant_error.integral is None


def test_pid_config_extends_the_pd():
    pd, pid = baseline_config("computed_torque_pd"), baseline_config("computed_torque_pid")
    # the PD's YAML leaves integral action to the class's defaults: gain 0, limit 0.3
    assert "integral_gain" not in pd and "integral_limit" not in pd
    defaults = inspect.signature(ComputedTorquePD).parameters
    assert (defaults["integral_gain"].default, defaults["integral_limit"].default) == (0.0, 0.3)
    own = ("integral_gain", "integral_limit", "stiffness_feedback")
    assert {k: v for k, v in pid.items() if k not in own} == {k: v for k, v in pd.items()
                                                              if k not in own}
    with pytest.raises(ValueError, match="integral_gain"):
        make_baseline("computed_torque_pid", gym.make("OctArm/ConfigTracking-v0"),
                      integral_gain=-1.0)


def test_the_pd_takes_its_integral_keywords_as_overrides(env):
    pd = make_baseline("computed_torque_pd", env)
    assert np.all(pd.plant_error.ki == 0.0) and np.all(pd.plant_error.stiffness == 0.0)
    assert np.array_equal(pd.plant_error.bound, 0.3 * env.unwrapped.action_scale)
    pd = make_baseline("computed_torque_pd", env, integral_limit=0.5)
    assert np.array_equal(pd.plant_error.bound, 0.5 * env.unwrapped.action_scale)


def test_extends_accepts_the_class_keywords_the_parent_leaves_out(monkeypatch):
    files = {"baselines/computed_torque_pd.yaml": {"kp": 1.0, "kv": 2.0},
             "baselines/computed_torque_pid.yaml": {"extends": "computed_torque_pd",
                                                    "integral_limit": 0.5}}
    monkeypatch.setattr(R, "load_yaml", lambda name: dict(files[name]))
    assert baseline_config("computed_torque_pid") == {"kp": 1.0, "kv": 2.0, "integral_limit": 0.5}
    files["baselines/computed_torque_pid.yaml"]["integral_limt"] = 0.5
    with pytest.raises(ValueError, match=r"computed_torque_pid.yaml: unknown key\(s\) "
                                         r"\['integral_limt'\].*'integral_limit', 'kp'"):
        baseline_config("computed_torque_pid")


@pytest.mark.parametrize("env_id", ["OctArm/ConfigTracking-v0", "OctArm/SpatialTracking-v0"])
def test_stiffness_feedback_is_the_diagonal_elastic_stiffness_times_the_error(env_id):
    e = gym.make(env_id)
    model = e.unwrapped.nominal_model
    rng = np.random.default_rng(0)
    obs, _ = e.reset(seed=1)
    q = obs[e.unwrapped.obs_slices["q"]][None] + rng.normal(0, 0.01, (1, model.n_dof))
    err = rng.normal(0, 1.0, q.shape) * 1e-6
    got = PlantErrorFeedback.elastic_error(model, q, q + err)
    h = 1e-6                                      # central differences of B + E per DOF
    diag = np.array([(model.elastic_forces(q + h * np.eye(model.n_dof)[i])[0, i]
                      - model.elastic_forces(q - h * np.eye(model.n_dof)[i])[0, i]) / (2 * h)
                     for i in range(model.n_dof)])
    assert np.all(diag >= 0)                      # ke + kb k^2/s0 and kb s^2/s0: never negative
    np.testing.assert_allclose(got[0], diag * err[0], rtol=1e-4, atol=1e-9)
    assert np.all(PlantErrorFeedback.elastic_error(model, q, q) == 0.0)   # exact at e = 0
    e.close()


def test_stiffness_feedback_holds_a_soft_over_driven_plant_the_thesis_pd_loses(env):
    """The rig's failure in miniature: a plant 15 % softer in extension whose actuators
    deliver 5 % more force than commanded (a regulator gain). The thesis PD cancels the
    nominal stiffness and its length gains (M_hat kp ~ 15 N/m) cannot hold the rest; with
    the stiffness feedback the loop keeps the arm's stiffness and stays close."""
    from dataclasses import replace

    from octarm_gym.model.dynamics import PlanarPCC

    u = env.unwrapped
    nominal = u.nominal_model
    p = nominal.params
    plant = PlanarPCC(replace(p, ke=tuple(0.85 * np.asarray(p.ke))))

    def hold(**overrides) -> float:
        obs, _ = env.reset(seed=3)
        q_d = obs[u.obs_slices["q"]].copy()
        q, qd = q_d.copy(), np.zeros_like(q_d)
        pol = make_baseline("computed_torque_pd", env, **overrides)
        worst = 0.0
        for _ in range(300):
            action, _ = pol.predict(_obs(u, q, qd, q_d))
            q, qd, status = plant.step(q, qd, 1.05 * action * u.action_scale, dt=u.control_dt / 10,
                                       n_steps=10)
            if status != 0:
                return np.inf
            worst = max(worst, float(np.max(np.abs((q_d - q)[0::2]))))
        return worst

    thesis = hold()
    robust = hold(stiffness_feedback=[1.0, 0.5, 1.0, 0.5, 0.3, 0.3])
    assert robust < 0.02                          # lengths within 2 cm
    assert thesis > 3 * robust
