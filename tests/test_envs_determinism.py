"""Determinism (same seed, same trajectory, bit for bit) and batching: the vector env and the SB3
adapter reproduce N single envs stepped separately, bit for bit, across autoresets."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import octarm_gym  # noqa: F401
from octarm_gym.agents.vec_env import make_sb3_vec_env

REALISTIC = {"mismatch": True, "noise_snr_db": 40.0, "obs_delay_steps": 1}
CASES = [
    ("OctArm/ConfigTracking-v0", {"trajectory": "sines", "actuation": "pneumatic", **REALISTIC,
                                  "episode_seconds": 0.1}),
    ("OctArm/ConfigTracking-v0", {"trajectory": "steps", "episode_seconds": 0.1}),
    ("OctArm/SelfMotion-v0", {"mode": "general", "noise_snr_db": 40.0, "obs_delay_steps": 2,
                              "episode_seconds": 0.08}),
    ("OctArm/SelfMotion-v0", {"level": "dynamic", **REALISTIC, "episode_seconds": 0.1}),
    ("OctArm/Teleop-v0", {"trajectory": "random", "actuation": "pneumatic", **REALISTIC,
                          "episode_seconds": 0.1}),
    ("OctArm/Reach-v0", {"n_obstacles": 2, **REALISTIC, "episode_seconds": 0.1}),
]
IDS = [f"{e.split('/')[1]}-{i}" for i, (e, _) in enumerate(CASES)]


def _actions(env_or_space, T, n=None, seed=0):
    rng = np.random.default_rng(seed)
    shape = (T, 6) if n is None else (T, n, 6)
    return rng.uniform(-0.3, 0.3, size=shape).astype(np.float32)


def _rollout(env_id, kwargs, seed, actions):
    """Single env, reset on termination like Gymnasium's NEXT_STEP autoreset."""
    env = gym.make(env_id, **kwargs)
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, False, False, info)]
    done = False
    for a in actions:
        if done:
            obs, info = env.reset()
            out.append((obs, 0.0, False, False, info))
            done = False
            continue
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc, info))
        done = term or trunc
    return out


def _same_info(a, b):
    assert set(a) == set(b)
    for k in a:
        if isinstance(a[k], np.ndarray):
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        else:
            assert a[k] == b[k], k


@pytest.mark.parametrize(("env_id", "kwargs"), CASES, ids=IDS)
def test_same_seed_same_trajectory_bit_for_bit(env_id, kwargs):
    acts = _actions(None, 25)
    run1, run2 = _rollout(env_id, kwargs, 3, acts), _rollout(env_id, kwargs, 3, acts)
    for (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) in zip(run1, run2, strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2 and te1 == te2 and tr1 == tr2
        _same_info(i1, i2)
    other = _rollout(env_id, kwargs, 4, acts)
    assert not np.array_equal(run1[0][0], other[0][0]) or not np.array_equal(run1[5][0],
                                                                             other[5][0])


@pytest.mark.parametrize(("env_id", "kwargs"), CASES, ids=IDS)
def test_vector_env_equals_single_envs(env_id, kwargs):
    N, T, seed = 3, 25, 11
    venv = gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point", **kwargs)
    acts = _actions(None, T, N)
    obs, info = venv.reset(seed=seed)
    vec = [(obs, np.zeros(N), np.zeros(N, bool), np.zeros(N, bool), info)]
    for t in range(T):
        vec.append(venv.step(acts[t]))
    resets = 0
    for n in range(N):
        single = _rollout(env_id, kwargs, seed + n, acts[:, n])
        for t, (o, r, te, tr, i) in enumerate(single):
            vo, vr, vte, vtr, vi = vec[t]
            np.testing.assert_array_equal(o, vo[n], err_msg=f"obs env {n} t {t}")
            assert r == vr[n] and te == vte[n] and tr == vtr[n], (n, t)
            _same_info(i, {k: vi[k][n] for k in i})
            resets += te or tr
    assert resets > 0  # the comparison went through at least one autoreset


def test_sb3_vec_env_equals_single_envs():
    env_id, kwargs = "OctArm/ConfigTracking-v0", {"trajectory": "sines", "episode_seconds": 0.1,
                                                  "noise_snr_db": 40.0}
    N, T = 2, 25
    venv = make_sb3_vec_env(env_id, n_envs=N, seed=5, **kwargs)
    acts = _actions(None, T, N)
    obs = venv.reset()
    for n in range(N):
        env = gym.make(env_id, **kwargs)
        o, _ = env.reset(seed=5 + n)
        np.testing.assert_array_equal(o, obs[n])
    singles = [gym.make(env_id, **kwargs) for _ in range(N)]
    for n, env in enumerate(singles):
        env.reset(seed=5 + n)
    dones_seen = 0
    for t in range(T):
        obs, rew, dones, infos = venv.step(acts[t])
        for n, env in enumerate(singles):
            o, r, te, tr, _ = env.step(acts[t, n])
            assert np.float32(r) == rew[n]
            if te or tr:
                np.testing.assert_array_equal(infos[n]["terminal_observation"], o)
                assert infos[n]["TimeLimit.truncated"] == (tr and not te)
                o, _ = env.reset()
                dones_seen += 1
            np.testing.assert_array_equal(o, obs[n])
            assert dones[n] == (te or tr)
    assert dones_seen >= N
