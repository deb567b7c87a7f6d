"""Gymnasium's and stable-baselines3's env checkers pass for every id, level, mode and actuation,
with no warning (a warning from either checker fails the test). The render modes are checked
on one variant per id and level (each check builds new figures, which is slow)."""

from __future__ import annotations

import warnings

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import octarm_gym  # noqa: F401

VARIANTS = [
    ("OctArm/ConfigTracking-v0", {}),
    ("OctArm/ConfigTracking-v0", {"trajectory": "thesis_exp", "actuation": "pneumatic"}),
    ("OctArm/ConfigTracking-v0", {"trajectory": "sines", "noise_snr_db": 40.0, "mismatch": True,
                                  "obs_delay_steps": 2}),
    ("OctArm/ConfigTracking-v0", {"trajectory": "steps", "gravity": True,
                                  "plant_scale": {"mass": 1.2, "ke": 1.2, "kb": 1.2}}),
    ("OctArm/SelfMotion-v0", {}),
    ("OctArm/SelfMotion-v0", {"mode": "cc"}),
    ("OctArm/SelfMotion-v0", {"mode": "cl"}),
    ("OctArm/SelfMotion-v0", {"mode": "co"}),
    ("OctArm/SelfMotion-v0", {"mode": "general", "noise_snr_db": 40.0, "init": "thesis"}),
    ("OctArm/SelfMotion-v0", {"level": "dynamic"}),
    ("OctArm/SelfMotion-v0", {"level": "dynamic", "actuation": "pneumatic", "mismatch": True}),
    ("OctArm/Teleop-v0", {}),
    ("OctArm/Teleop-v0", {"trajectory": "random", "actuation": "pneumatic",
                          "noise_snr_db": 40.0}),
    ("OctArm/Reach-v0", {}),
    ("OctArm/Reach-v0", {"n_obstacles": 2, "actuation": "pneumatic", "noise_snr_db": 40.0,
                         "mismatch": True, "obs_delay_steps": 1}),
    ("OctArm/Reach-v0", {"n_obstacles": 0}),
    ("OctArm/Reach-v0", {"spatial": True, "n_obstacles": 2, "mismatch": True,
                         "noise_snr_db": 40.0, "actuation": "pneumatic"}),
    # the 9-DOF spatial arm
    ("OctArm/SpatialTracking-v0", {}),
    ("OctArm/SpatialTracking-v0", {"trajectory": "sines", "noise_snr_db": 40.0,
                                   "mismatch": True, "obs_delay_steps": 2,
                                   "gravity": (0.0, 4.0, 9.81)}),
    ("OctArm/SpatialTracking-v0", {"trajectory": "steps", "actuation": "pneumatic"}),
    ("OctArm/SelfMotion-v0", {"level": "dynamic_3d", "mismatch": True, "noise_snr_db": 40.0,
                              "gravity": (0.0, 3.0, 9.81)}),
]


@pytest.mark.parametrize(("env_id", "kwargs"), VARIANTS,
                         ids=[f"{e.split('/')[1]}-{i}" for i, (e, _) in enumerate(VARIANTS)])
def test_checkers_pass_without_warnings(env_id, kwargs, request):
    render = not kwargs or kwargs == {"level": "dynamic"}
    if render:  # Gymnasium's render check also builds render_mode="human": give it a window
        request.getfixturevalue("fake_display")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id, render_mode="rgb_array" if render else None, **kwargs)
        check_env(env.unwrapped, skip_render_check=not render)
        sb3_check_env(env.unwrapped, warn=True)
        env.close()
