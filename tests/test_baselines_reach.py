"""The ``resolved_rate_reach`` baseline: it reaches the targets (also under mismatch, noise and
pneumatic actuation, planar and 3-D) and avoids an obstacle that blocks the straight tip path."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import octarm_gym  # noqa: F401  (registers the ids)
from octarm_gym.baselines import make_baseline

ID = "OctArm/Reach-v0"


def run(env, seed, options=None, **overrides):
    """``(terminated, reason, final tip error, min clearance, tip errors)`` of one episode."""
    obs, _ = env.reset(seed=seed, options=options)
    policy = make_baseline("resolved_rate_reach", env.unwrapped, **overrides)
    policy.reset()
    errors, clear = [], []
    while True:
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        errors.append(info["tip_error"])
        clear.append(info["clearance"])
        if terminated or truncated:
            return terminated, info["termination_reason"], errors[-1], min(clear), errors


@pytest.mark.parametrize(("kwargs", "tol"), [
    ({"n_obstacles": 2}, 0.005), ({"mismatch": True}, 0.005), ({"noise_snr_db": 40.0}, 0.01),
    # the 50 ms pressure lag slows the approach (the baseline switches to softer gains)
    ({"actuation": "pneumatic"}, 0.02), ({"actuation": "pneumatic", "mismatch": True}, 0.04),
    ({"n_obstacles": 2, "spatial": True}, 0.005),
    ({"spatial": True, "mismatch": True, "noise_snr_db": 40.0}, 0.02),
], ids=["obstacles", "mismatch", "noise", "pneumatic", "pneumatic-mismatch", "3d",
        "3d-mismatch-noise"])
def test_reaches_the_targets_without_failures(kwargs, tol):
    env = gym.make(ID, episode_seconds=2.0, **kwargs)
    for seed in range(3):
        terminated, reason, final, clearance, errors = run(env, seed)
        assert not terminated, reason
        assert errors[0] > 0.1 and final < tol, (seed, errors[0], final)
        assert clearance > 0


@pytest.mark.parametrize("spatial", [False, True], ids=["planar", "3d"])
def test_avoids_an_obstacle_on_the_straight_tip_path(spatial):
    env = gym.make(ID, episode_seconds=3.0, n_obstacles=1, spatial=spatial)
    for seed in (1, 3):
        env.reset(seed=seed)
        core = env.unwrapped._core
        tip0, target = core._tip_of(core.q[0]), core.target[0].copy()
        mid = 0.5 * (tip0 + target)
        options = {"obstacles": [[*mid, 0.04]]}  # right on the straight tip path
        # without the avoidance terms the tip runs straight into it
        hit = run(env, seed, options, influence=0.0, avoid_speed=0.0, k_avoid=0.0)
        assert hit[0] and hit[1].startswith("contact:")
        terminated, reason, final, clearance, _ = run(env, seed, options)
        assert not terminated, reason
        assert final < 0.01 and clearance > 0.005


def test_rejects_other_tasks_and_bad_overrides():
    with pytest.raises(ValueError, match=r"applies to the tasks \['reach'\]"):
        make_baseline("resolved_rate_reach", gym.make("OctArm/ConfigTracking-v0").unwrapped)
    env = gym.make(ID)
    with pytest.raises(ValueError, match="max_speed must be a number >= 0"):
        make_baseline("resolved_rate_reach", env.unwrapped, max_speed=-1.0)
    with pytest.raises(ValueError, match="tip_feedback must be one of"):
        make_baseline("resolved_rate_reach", env.unwrapped, tip_feedback="psychic")
    obs, _ = env.reset(seed=0)
    a, _ = make_baseline("resolved_rate_reach", env.unwrapped).predict(np.stack([obs, obs]))
    assert a.shape == (2, 6) and np.all(np.abs(a) <= 1)
