"""Training learns: a short, seeded PPO run on a small tracking setting (0.3 s episodes from
the trajectory's start) ends with a higher mean return than the same policy untrained and
than the zero policy, on the same held-out episodes, and survives all of them."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecMonitor

import octarm_gym  # noqa: F401
from octarm_gym.agents.config import parse_agent_config
from octarm_gym.agents.policy import live_policy, load_run_policy
from octarm_gym.agents.train import train
from octarm_gym.agents.training_env import find_vecnormalize, make_training_env
from octarm_gym.agents.vec_env import make_sb3_vec_env
from octarm_gym.baselines.registry import make_baseline

pytestmark = [pytest.mark.slow, pytest.mark.training]

ENV = "OctArm/ConfigTracking-v0"
KWARGS = {"episode_seconds": 0.3, "trajectory": "sines", "init_offset": 0.0}
EPISODES, EVAL_SEED = 8, 12345


def _returns(policy) -> tuple[float, float]:
    """Mean return and mean length on the held-out episodes (seeds 12345 + i)."""
    venv = VecMonitor(make_sb3_vec_env(ENV, EPISODES, EVAL_SEED, **KWARGS))
    returns, lengths = evaluate_policy(policy, venv, EPISODES, deterministic=True,
                                       return_episode_rewards=True, warn=False)
    return float(np.mean(returns)), float(np.mean(lengths))


def test_a_short_ppo_run_improves_the_return(tmp_path):
    cfg = parse_agent_config({ENV: {
        "n_envs": 16, "n_timesteps": 8192, "policy": "MlpPolicy", "normalize": True,
        "n_steps": 64, "batch_size": 256, "n_epochs": 10, "learning_rate": 1e-3, "gamma": 0.9,
        "policy_kwargs": "dict(net_arch=[64, 64], log_std_init=-2.0)", "env_kwargs": KWARGS,
    }, "octarm": {"algo": "ppo", "eval_freq": 0, "tensorboard": False}})
    env = gym.make(ENV, **KWARGS)
    # the untrained policy: the same seed, so the same initial network as the trained one
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    venv = make_training_env(cfg)
    untrained = cfg.algo_class()("MlpPolicy", venv, seed=cfg.seed, device="cpu",
                                 **cfg.algo_kwargs())
    before, _ = _returns(live_policy(untrained, find_vecnormalize(venv), None, env))
    torch.set_num_threads(threads)
    zero, _ = _returns(make_baseline("zero", env))

    result = train(cfg, tmp_path / "run", progress=False)
    after, length = _returns(load_run_policy(result.run_dir, env))
    max_return = KWARGS["episode_seconds"] * 100  # 30 steps of reward <= 1
    assert length == max_return  # no episode terminates
    assert after > before + 2.0, (before, after)
    assert after > zero + 2.0, (zero, after)
    assert after <= max_return
