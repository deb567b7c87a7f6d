"""Tiny agent configs and a user policy factory for the agents tests."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np

from octarm_gym.agents.config import parse_agent_config

TASK_KWARGS = {
    "tracking": ("OctArm/ConfigTracking-v0", {"trajectory": "sines"}),
    "self_motion_dynamic": ("OctArm/SelfMotion-v0", {"level": "dynamic"}),
    "self_motion_kinematic": ("OctArm/SelfMotion-v0", {"level": "kinematic", "mode": "co"}),
    "teleop": ("OctArm/Teleop-v0", {}),
}
PPO = {"n_envs": 4, "policy": "MlpPolicy", "normalize": True, "n_steps": 64, "batch_size": 128,
       "n_epochs": 1, "policy_kwargs": "dict(net_arch=[16, 16], log_std_init=-2.0)"}
SAC = {"n_envs": 4, "policy": "MlpPolicy", "normalize": "dict(norm_obs=True, norm_reward=False)",
       "buffer_size": 4096, "learning_starts": 64, "batch_size": 64, "train_freq": 1,
       "gradient_steps": 1, "policy_kwargs": "dict(net_arch=[16, 16])"}
RESIDUAL = [{"octarm_gym.agents.residual_env.ResidualAction":
             {"residual_to": "computed_torque_pd", "residual_scale": 0.2}}]


def tiny_config(task: str = "tracking", algo: str = "ppo", steps: int = 1024,
                residual: bool = False, episode_seconds: float = 0.5, **run: Any) -> Any:
    """A config that trains in a few seconds (``run``: octarm-block keys)."""
    env_id, kwargs = TASK_KWARGS[task]
    hp = copy.deepcopy(PPO if algo == "ppo" else SAC)
    hp.update(n_timesteps=steps, env_kwargs={**kwargs, "episode_seconds": episode_seconds})
    if residual:
        hp["env_wrapper"] = copy.deepcopy(RESIDUAL)
    block = {"algo": algo, "eval_freq": 0, "checkpoint_freq": 512, "tensorboard": False, **run}
    return parse_agent_config({env_id: hp, "octarm": block}, name=f"{algo}_{task}")


def write_evaluated_config(folder: Path, steps: int) -> Path:
    """``folder/tiny.yml``: a tiny PPO config of ``steps`` env steps, evaluated once at the
    end on one 0.2 s episode of the leaderboard's ``tracking_sines``."""
    cfg = tiny_config("tracking", "ppo", steps=steps, eval_freq=steps, eval_episodes=1,
                      eval_task="tracking_sines", eval_episode_seconds=0.2)
    path = folder / "tiny.yml"
    path.write_text(cfg.to_yaml())
    return path


class HalfZero:
    """A user policy: a constant action (the documented factory returns it)."""

    def __init__(self, env: Any, level: float = 0.0) -> None:
        self.n = env.action_space.shape[0]
        self.level = float(level)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation)
        shape = (self.n,) if obs.ndim == 1 else (obs.shape[0], self.n)
        return np.full(shape, self.level, dtype=np.float32), state


def make_policy(env: Any, **overrides: Any) -> HalfZero:
    """``--policy agents_fakes:make_policy``: ``callable(env, **overrides) -> policy``."""
    return HalfZero(env, **overrides)
