"""A short stable-baselines3 PPO run executes on every env (single env and the batched SB3 vec
env), and rendering works: rgb_array frames, reused figures (human mode: tests/test_envs_inputs.py)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO

import octarm_gym  # noqa: F401
from octarm_gym.agents.vec_env import make_sb3_vec_env

torch.set_num_threads(1)
CASES = [("OctArm/ConfigTracking-v0", {"trajectory": "sines"}),
         ("OctArm/SelfMotion-v0", {"mode": "co"}),
         ("OctArm/SelfMotion-v0", {"level": "dynamic"}),
         ("OctArm/Teleop-v0", {})]


@pytest.mark.parametrize(("env_id", "kwargs"), CASES,
                         ids=[f"{e.split('/')[1]}-{i}" for i, (e, _) in enumerate(CASES)])
def test_short_ppo_run_executes(env_id, kwargs):
    env = gym.make(env_id, episode_seconds=1.0, **kwargs)
    model = PPO("MlpPolicy", env, n_steps=256, batch_size=128, n_epochs=1, seed=0,
                device="cpu")
    model.learn(total_timesteps=1024)
    assert model.num_timesteps >= 1024
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action)


def test_ppo_on_the_batched_sb3_vec_env():
    venv = make_sb3_vec_env("OctArm/ConfigTracking-v0", n_envs=8, seed=0, episode_seconds=0.5)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=128, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=1024)
    assert model.num_timesteps >= 1024


@pytest.mark.parametrize(("env_id", "kwargs"), [("OctArm/ConfigTracking-v0", {}),
                                                ("OctArm/SelfMotion-v0", {}),
                                                ("OctArm/Teleop-v0", {})])
def test_rgb_array_frames_reuse_one_figure(env_id, kwargs):
    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    env.reset(seed=0)
    f0 = env.render()
    fig = env.unwrapped._renderer.fig
    for _ in range(5):
        env.step(np.full(6, 0.3, np.float32))
    f1 = env.render()
    assert f0.shape == (320, 320, 3) and f0.dtype == np.uint8
    assert env.unwrapped._renderer.fig is fig  # artists updated, figure not rebuilt
    assert (f0 != f1).any()                     # the arm moved
    assert f0.std() > 10                        # not blank
    env.close()


def test_vector_rgb_array():
    venv = gym.make_vec("OctArm/ConfigTracking-v0", num_envs=2, render_mode="rgb_array",
                        vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    frames = venv.render()
    assert len(frames) == 2 and frames[0].shape == (320, 320, 3)
