"""Rendering works: rgb_array frames, reused figures (human mode: tests/test_envs_inputs.py).

Training (that SB3 runs on every env, and that it learns) is tested in tests/test_agents_*.py."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import octarm_gym  # noqa: F401


@pytest.mark.parametrize(("env_id", "kwargs"), [("OctArm/ConfigTracking-v0", {}),
                                                ("OctArm/SelfMotion-v0", {}),
                                                ("OctArm/Teleop-v0", {}),
                                                ("OctArm/SpatialTracking-v0", {}),
                                                ("OctArm/SelfMotion-v0",
                                                 {"level": "dynamic_3d"})])
def test_rgb_array_frames_reuse_one_figure(env_id, kwargs):
    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    env.reset(seed=0)
    f0 = env.render()
    fig = env.unwrapped._renderer.fig
    for _ in range(5):
        env.step(np.full(env.action_space.shape, 0.3, np.float32))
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
