"""Integral action of the computed-torque baseline (``integral_gain``, ``computed_torque_pid``):
zero gain is the thesis PD bit for bit, a constant force disturbance leaves the PD a static
error and the PID none, and the anti-windup bounds the integral force."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import octarm_gym  # noqa: F401  (registers the env ids)
from octarm_gym.baselines import make_baseline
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


def test_zero_integral_gain_is_the_pd_bit_for_bit(env):
    pd = make_baseline("computed_torque_pd", env)
    pid0 = make_baseline("computed_torque_pid", env, integral_gain=0.0)
    obs, _ = env.reset(seed=0)
    for _ in range(100):
        action, _ = pd.predict(obs)
        np.testing.assert_array_equal(action, pid0.predict(obs)[0])
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    assert pid0.integral_force is None


def test_pid_removes_the_static_error_of_a_constant_force(env):
    d = np.zeros(env.unwrapped.action_scale.shape)
    d[0] = -0.2                                   # N on the base section's length
    gains = {"integral_gain": [50.0, 0.0, 50.0, 0.0, 500.0, 0.0]}
    e_pd, _ = _hold(env, "computed_torque_pd", d, 30.0)
    e_pid, pid = _hold(env, "computed_torque_pid", d, 30.0, **gains)
    assert abs(e_pd[0]) > 0.005                   # M_hat kp ~ 17 N/m (and coupling): ~0.02 m
    assert abs(e_pid[0]) < 0.01 * abs(e_pd[0])
    assert pid.integral_force[0, 0] > -0.5 * d[0]  # the integral force opposes d


def test_anti_windup_bounds_the_integral_force(env):
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    q = obs[u.obs_slices["q"]]
    q_d = q + np.array([0.02, 0.0, -0.02, 0.0, 0.0, 0.0])
    pid = make_baseline("computed_torque_pid", env, integral_gain=[1e4, 0, 1e4, 0, 0, 0],
                        integral_limit=0.2)
    for _ in range(200):
        pid.predict(_obs(u, q, np.zeros_like(q), q_d))
    w = pid.integral_force[0].copy()
    bound = 0.2 * u.action_scale
    assert np.all(np.abs(w) <= bound + 1e-12)
    assert np.isclose(abs(w[0]), bound[0]) and np.isclose(abs(w[2]), bound[2])
    # a component whose command saturates does not integrate further in that direction
    far = q + np.array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0])   # PD alone saturates s2
    sat = make_baseline("computed_torque_pid", env, integral_gain=[0, 0, 1e4, 0, 0, 0])
    for _ in range(20):
        sat.predict(_obs(u, q, np.zeros_like(q), far))
    assert sat.integral_force[0, 2] == 0.0
    # episode_start and reset restart it
    pid.predict(_obs(u, q, np.zeros_like(q), q), episode_start=np.array([True]))
    assert np.all(pid.integral_force == 0.0) and np.abs(w).max() > 0
    pid.reset()
    assert pid.integral_force is None


def test_pid_config_extends_the_pd():
    pd, pid = baseline_config("computed_torque_pd"), baseline_config("computed_torque_pid")
    assert pd["integral_gain"] == 0.0
    assert {k: v for k, v in pid.items() if k not in ("integral_gain",)} == \
        {k: v for k, v in pd.items() if k not in ("integral_gain",)}
    with pytest.raises(ValueError, match="integral_gain"):
        make_baseline("computed_torque_pid", gym.make("OctArm/ConfigTracking-v0"),
                      integral_gain=-1.0)
