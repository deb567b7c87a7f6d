"""``OctArm/SelfMotion-v0`` at ``level="dynamic_3d"``: self-motion of the spatial
3-section arm (``SpatialPCC``, 9 generalized forces), the tip held in 3-D.

The goal lies on the start's self-motion manifold, the resolved-rate baseline (thesis
(4.5)-(4.20) with computed torque on the nominal model) holds the tip and reaches the goal,
crashing scores below it, batched rows equal single envs (checkers and frames:
tests/test_envs_checkers.py, tests/test_envs_training.py)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from test_envs_reward import Constant  # constant actions: full scale leaves the limits

import octarm_gym  # noqa: F401  (registers the ids)
from octarm_gym.baselines import make_baseline

ID, KW = "OctArm/SelfMotion-v0", {"level": "dynamic_3d"}


def run(env: gym.Env, policy, seed: int) -> tuple[float, bool, dict, float]:
    """``(return, terminated, last info, max tip drift)`` of one episode."""
    obs, _ = env.reset(seed=seed)
    ret, drift = 0.0, 0.0
    while True:
        action, _ = policy.predict(obs)
        obs, r, terminated, truncated, info = env.step(action)
        ret, drift = ret + r, max(drift, info["tip_drift"])
        if terminated or truncated:
            return ret, terminated, info, drift


def test_layout_and_a_goal_on_the_self_motion_manifold():
    env = gym.make(ID, **KW)
    u = env.unwrapped
    sizes = [("q", 9), ("qd", 9), ("tip", 3), ("tip_target", 3), ("shape_goal", 9),
             ("goal_mask", 9)]
    start = 0
    for name, size in sizes:
        assert u.obs_slices[name] == slice(start, start + size)
        start += size
    assert env.observation_space.shape == (42,) and env.action_space.shape == (9,)
    assert u.nominal_model.n_dof == 9 and u.q_names[1:3] == ("kx1", "ky1")
    for seed in (0, 1):
        obs, info = env.reset(seed=seed)
        q, goal = obs[u.obs_slices["q"]], obs[u.obs_slices["shape_goal"]]
        target = obs[u.obs_slices["tip_target"]]
        np.testing.assert_allclose(u.nominal_model.tip(goal), target, atol=1e-9)
        np.testing.assert_allclose(u.nominal_model.tip(q), target, atol=1e-12)
        assert info["shape_error"] > 0.05 and np.all(goal != q)
        assert np.ptp(goal[2::3]) > 0.1  # the goal is bent out of the X-Z plane


def test_resolved_rate_holds_the_tip_and_reaches_the_goal_and_crashing_scores_lowest():
    env = gym.make(ID, episode_seconds=2.5, **KW)
    for seed in (0, 1):
        ret, failed, info, drift = run(env, make_baseline("resolved_rate_self_motion",
                                                          env.unwrapped), seed)
        zero, zero_failed, _, zero_drift = run(env, Constant(0.0, 9), seed)
        crash, crashed, _, _ = run(env, Constant(1.0, 9), seed)
        start = env.reset(seed=seed)[1]["shape_error"]
        assert not failed and drift < 1e-3, (seed, drift)
        assert info["shape_error"] < 0.2 * start, (seed, start, info["shape_error"])
        assert crashed and crash < 0 < ret and crash < zero < ret
        assert zero_drift > 0.1  # the passive arm springs back: the tip does not stay


def test_baseline_case_is_general_only():
    env = gym.make(ID, **KW)
    with pytest.raises(ValueError, match="the 3-D dynamic level has the general case only"):
        make_baseline("resolved_rate_self_motion", env.unwrapped, case="cc")


def test_vector_rows_reproduce_single_envs():
    kwargs = {**KW, "mismatch": True, "noise_snr_db": 40.0, "episode_seconds": 0.05}
    venv = gym.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    singles = [gym.make(ID, **kwargs) for _ in range(2)]
    obs_v, _ = venv.reset(seed=3)
    np.testing.assert_array_equal(obs_v, np.stack([e.reset(seed=3 + i)[0]
                                                   for i, e in enumerate(singles)]))
    rng = np.random.default_rng(0)
    for _ in range(4):
        a = rng.uniform(-0.05, 0.05, (2, 9)).astype(np.float32)
        obs_v, r_v, *_ = venv.step(a)
        for i, e in enumerate(singles):
            o, r, *_ = e.step(a[i])
            np.testing.assert_array_equal(obs_v[i], o)
            assert r_v[i] == r
