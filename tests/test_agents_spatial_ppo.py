"""A short off-the-shelf stable-baselines3 PPO run on ``OctArm/SpatialTracking-v0`` does not
learn to crash: with the termination penalty (``envs/README.md``, "Rewards") its episodes get
longer as it trains (SB3's PPO and MlpPolicy with their defaults, but for a small initial action
noise, ``log_std_init=-2``, as the shipped agent configs, and a shorter rollout)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

import octarm_gym  # noqa: F401
from octarm_gym.agents.vec_env import make_sb3_vec_env

pytestmark = [pytest.mark.slow, pytest.mark.training]


class EpisodeLengths(BaseCallback):
    def __init__(self) -> None:
        super().__init__()
        self.lengths: list[int] = []

    def _on_step(self) -> bool:
        self.lengths += [int(i["episode"]["l"]) for i in self.locals["infos"] if "episode" in i]
        return True


def test_short_ppo_run_on_spatial_tracking_learns_to_stay_alive():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        venv = VecNormalize(VecMonitor(make_sb3_vec_env(
            "OctArm/SpatialTracking-v0", 8, 0, episode_seconds=1.0, trajectory="sines")),
            norm_reward=False)
        model = PPO("MlpPolicy", venv, n_steps=64, batch_size=128, n_epochs=5, seed=0,
                    device="cpu", policy_kwargs={"log_std_init": -2.0, "net_arch": [64, 64]})
        cb = EpisodeLengths()
        model.learn(6144, callback=cb)
    finally:
        torch.set_num_threads(threads)
    first, last = np.mean(cb.lengths[:24]), np.mean(cb.lengths[-24:])
    assert last > 1.3 * first, (first, last)
