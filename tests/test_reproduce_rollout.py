"""The one rollout of the applications (``octarm_gym.evaluation.rollout``), used by the leaderboard
and the thesis reproductions alike; on the fakes of leaderboard_fakes (no physics)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from leaderboard_fakes import FlakyPolicy, RandomPolicy, ZeroPolicy

from octarm_gym.apps.leaderboard import runner
from octarm_gym.apps.reproduce import chapter3, chapter4, chapter5
from octarm_gym.evaluation.rollout import Rollout, rollout


def fake_env(seconds=0.1):
    return gym.make("leaderboard_fakes:LeaderboardFake/Tracking-v0", episode_seconds=seconds)


def test_both_applications_use_the_one_rollout():
    assert runner.rollout is rollout
    assert chapter3.rollout is chapter4.rollout is chapter5.rollout is rollout


def test_rollout_records_the_episode_and_seeds_the_policy():
    env = fake_env()
    runs = [rollout(env, RandomPolicy(env), seed=s) for s in (3, 3, 4)]
    a, b, c = runs
    assert a.steps == 10 and a.truncated and not a.terminated
    assert a.obs.shape == (11, env.observation_space.shape[0]) and a.actions.shape == (10, 6)
    assert a.rewards.shape == (10,) and a.t[-1] == pytest.approx(0.1)
    np.testing.assert_array_equal(a.actions, b.actions)  # the policy's reset(seed=3)
    np.testing.assert_array_equal(a.obs, b.obs)
    assert not np.array_equal(a.actions, c.actions)
    assert a.stack("config_error").shape == (10, 6)


def test_rollout_passes_reset_options_and_stops_at_max_steps():
    seen = {}

    class Env(gym.Wrapper):
        def reset(self, **kwargs):
            seen.update(kwargs)
            return self.env.reset(seed=kwargs["seed"])

    env = Env(fake_env())
    ro = rollout(env, ZeroPolicy(env), seed=5, options={"q": [1.0]}, max_steps=4)
    assert seen == {"seed": 5, "options": {"q": [1.0]}}
    assert ro.steps == 4 and not ro.truncated


def test_record_keeps_the_steps_before_an_exception():
    env = fake_env()
    policy = FlakyPolicy(env, bad_seed=1, at_step=3)
    ro = Rollout.for_env(env)
    with pytest.raises(RuntimeError, match="flaky policy broke at step 3"):
        rollout(env, policy, seed=1, record=ro)
    assert ro.steps == 2 and ro.actions.shape == (2, 6) and ro.obs.shape[0] == 3
    assert Rollout.for_env(env).actions.shape == (0, 6)  # no steps: still (T, n_a)
