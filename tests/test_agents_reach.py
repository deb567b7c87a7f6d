"""``configs/agents/ppo_reach.yml`` validates, and a very short PPO run on Reach does not learn to
crash: its deterministic policy survives most held-out episodes with a positive return (the
zero policy survives them all: the arm starts at rest in its rest shape)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecMonitor

import octarm_gym  # noqa: F401
from octarm_gym.agents.config import load_agent_config
from octarm_gym.agents.policy import load_run_policy
from octarm_gym.agents.train import train
from octarm_gym.agents.vec_env import make_sb3_vec_env

pytestmark = [pytest.mark.slow, pytest.mark.training]

ENV = "OctArm/Reach-v0"
KWARGS = {"n_obstacles": 2, "episode_seconds": 0.3}


def test_ppo_reach_config_and_a_short_run_does_not_crash(tmp_path):
    cfg = load_agent_config("ppo_reach")
    assert cfg.env_id == ENV and cfg.run["eval_task"] == "reach"
    cfg = load_agent_config("ppo_reach", [
        "n_timesteps=1024", "n_envs=8", "n_steps=64", "batch_size=256", "n_epochs=4",
        "env_kwargs.episode_seconds=0.3", "octarm.eval_freq=0", "octarm.tensorboard=false",
        "octarm.checkpoint_freq=100000"])
    result = train(cfg, tmp_path / "run", progress=False)
    policy = load_run_policy(result.run_dir, gym.make(ENV, **KWARGS))
    venv = VecMonitor(make_sb3_vec_env(ENV, 6, 1000, **KWARGS))
    returns, lengths = evaluate_policy(policy, venv, 6, deterministic=True,
                                       return_episode_rewards=True, warn=False)
    # crashing pays the termination penalty (30 here): a policy that learned to crash has
    # negative returns; after one update it may still graze an obstacle now and then
    assert np.median(returns) > 0, returns
    assert np.mean(np.asarray(lengths) == 30) >= 2 / 3, lengths
