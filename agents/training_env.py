"""The training env of an agent config: batched vec env -> residual -> VecMonitor -> VecNormalize.

``make_training_env(cfg, seed)`` steps all ``n_envs`` episodes in one batched model call
(:func:`octarm_gym.agents.vec_env.make_sb3_vec_env`), adds the residual baseline's action
when the config has one (below normalization: the baseline reads physical observations),
records episode returns and lengths (``VecMonitor``, for SB3's ``rollout/ep_rew_mean``) and
normalizes observations and rewards as the config's ``normalize`` asks (rl-zoo3's reading).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from stable_baselines3.common.vec_env import VecEnv, VecMonitor, VecNormalize

from octarm_gym.agents.config import AgentConfig
from octarm_gym.agents.residual_env import ResidualVecEnv
from octarm_gym.agents.vec_env import make_sb3_vec_env

__all__ = ["make_policy_env", "make_training_env", "find_vecnormalize"]


def make_policy_env(cfg: AgentConfig) -> gym.Env:
    """One env of the config's task and kwargs (what a baseline or interface check reads)."""
    import octarm_gym  # noqa: F401  (registers the ids)

    return gym.make(cfg.env_id, **cfg.env_kwargs)


def make_training_env(cfg: AgentConfig, seed: int | None = None, n_envs: int | None = None,
                      normalizer_path: str | None = None, training: bool = True) -> VecEnv:
    """The wrapped vec env of ``cfg`` (sub-env ``i`` seeded ``seed + i``).

    ``normalizer_path``: a saved ``VecNormalize`` whose statistics are restored (resume).
    Raises ValueError (from the env) for bad ``env_kwargs``.
    """
    seed = cfg.seed if seed is None else seed
    venv: VecEnv = make_sb3_vec_env(cfg.env_id, n_envs or cfg.n_envs, seed, **cfg.env_kwargs)
    if cfg.residual is not None:
        policy_env = make_policy_env(cfg)
        try:
            venv = ResidualVecEnv(venv, cfg.residual, policy_env)
        finally:
            policy_env.close()
    venv = VecMonitor(venv)
    norm = cfg.normalize_kwargs
    if normalizer_path is not None:
        venv = VecNormalize.load(normalizer_path, venv)
        venv.training = training
    elif norm is not None:
        venv = VecNormalize(venv, training=training, **norm)
    return venv


def find_vecnormalize(env: Any) -> VecNormalize | None:
    """The ``VecNormalize`` layer of a wrapped vec env (None without one)."""
    while env is not None:
        if isinstance(env, VecNormalize):
            return env
        env = getattr(env, "venv", None)
    return None
