"""Rewards that cannot be gamed by crashing: every task's reward is 1 / (1 + cost)
in (0, 1] per step, and the step that terminates pays ``termination_penalty`` (default
``max_steps``), so leaving the limits never raises the return."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import octarm_gym  # noqa: F401  (registers the ids)
from octarm_gym.baselines import make_baseline

SECONDS = 2.0
# task -> (env id, kwargs, the baselines that must survive it)
TASKS = {
    "tracking_sines": ("OctArm/ConfigTracking-v0", {"trajectory": "sines"},
                       ["computed_torque_pd", "sliding_mode_boundary_layer"]),
    "tracking_thesis": ("OctArm/ConfigTracking-v0", {"trajectory": "thesis_sim"},
                        ["computed_torque_pd", "sliding_mode_boundary_layer"]),
    "self_motion_dynamic": ("OctArm/SelfMotion-v0", {"level": "dynamic"},
                            ["resolved_rate_self_motion"]),
    "self_motion_kinematic": ("OctArm/SelfMotion-v0", {"level": "kinematic"},
                              ["resolved_rate_self_motion"]),
    "teleop": ("OctArm/Teleop-v0", {}, ["teleop_feedback_linearization"]),
    "teleop_thesis_start": ("OctArm/Teleop-v0", {"init": "thesis"},
                            ["teleop_feedback_linearization"]),
    "reach": ("OctArm/Reach-v0", {"n_obstacles": 2}, ["resolved_rate_reach"]),
    "reach_3d": ("OctArm/Reach-v0", {"n_obstacles": 2, "spatial": True},
                 ["resolved_rate_reach"]),
}


class Constant:
    """Every action component at ``value``: full scale leaves the limits within a few steps."""

    def __init__(self, value: float, n: int) -> None:
        self.action = np.full(n, value, dtype=np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.action, state


def episode(env: gym.Env, policy, seed: int) -> tuple[float, bool, list[float]]:
    """``(return, terminated, rewards)`` of one episode."""
    obs, _ = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    rewards = []
    while True:
        action, _ = policy.predict(obs)
        obs, r, terminated, truncated, _ = env.step(action)
        rewards.append(r)
        if terminated or truncated:
            return float(np.sum(rewards)), bool(terminated), rewards


@pytest.mark.parametrize("task", sorted(TASKS))
def test_crashing_scores_below_zero_policy_and_every_surviving_baseline(task: str) -> None:
    env_id, kwargs, baselines = TASKS[task]
    env = gym.make(env_id, episode_seconds=SECONDS, **kwargs)
    n = env.action_space.shape[0]
    for seed in (0, 1):
        crash, crashed, _ = episode(env, Constant(1.0, n), seed)
        assert crashed, "full-scale actions must leave the limits"
        zero, zero_failed, _ = episode(env, Constant(0.0, n), seed)
        if not zero_failed:
            assert crash < zero
        for name in baselines:
            ret, failed, _ = episode(env, make_baseline(name, env.unwrapped), seed)
            assert not failed, f"{name} must survive {task} (seed {seed})"
            assert crash < 0 < ret, (name, crash, ret)
            assert crash < zero or zero_failed


@pytest.mark.parametrize("task", ["tracking_sines", "teleop"])
def test_per_step_reward_is_bounded_and_the_penalty_only_on_termination(task: str) -> None:
    env_id, kwargs, _ = TASKS[task]
    env = gym.make(env_id, episode_seconds=SECONDS, **kwargs)
    u = env.unwrapped
    assert u.termination_penalty == u.max_steps  # "auto"
    rng = np.random.default_rng(0)
    for seed in range(3):
        env.reset(seed=seed)
        while True:
            action = rng.uniform(-0.05, 0.05, size=6).astype(np.float32)
            _, r, terminated, truncated, _ = env.step(action)
            if terminated:
                assert -u.termination_penalty < r <= 1.0 - u.termination_penalty
            else:
                assert 0.0 < r <= 1.0
            if terminated or truncated:
                break
    # the time limit is free: a surviving episode's return is positive, with no penalty
    ret, failed, rewards = episode(env, make_baseline(TASKS[task][2][0], u), 0)
    assert not failed and len(rewards) == u.max_steps and min(rewards) > 0


def test_a_failed_episode_scores_below_any_episode_that_lasts() -> None:
    """With the default penalty, the return of an episode that terminates (at any step) is
    negative; one that reaches the time limit is positive, however badly it tracks."""
    env = gym.make("OctArm/ConfigTracking-v0", trajectory="sines", episode_seconds=SECONDS)
    pd = make_baseline("computed_torque_pd", env.unwrapped)
    n = env.unwrapped.max_steps
    obs, _ = env.reset(seed=0)
    rewards = []
    for step in range(n):
        # track well with the PD baseline, then leave the limits in the last steps
        action = np.ones(6, np.float32) if step >= n - 4 else pd.predict(obs)[0]
        obs, r, terminated, truncated, _ = env.step(action)
        rewards.append(r)
        if terminated or truncated:
            break
    assert terminated and len(rewards) > n - 4
    assert np.mean(rewards[:-5]) > 0.5 and np.sum(rewards) < 0


def test_termination_penalty_is_configurable_and_validated() -> None:
    env = gym.make("OctArm/ConfigTracking-v0", config={"termination_penalty": 10.0})
    assert env.unwrapped.termination_penalty == 10.0
    with pytest.raises(ValueError, match="^config: key 'termination_penalty': must be 'auto' or "
                                         "a number >= 0, got -1$"):
        gym.make("OctArm/ConfigTracking-v0", config={"termination_penalty": -1})
    with pytest.raises(ValueError, match="termination_penalty"):
        gym.make("OctArm/ConfigTracking-v0", config={"termination_penalty": "big"})
