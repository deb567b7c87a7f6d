"""Trained agents as policies with the baselines' interface.

``load_run_policy(run_dir, env)`` loads a run directory's model and observation
normalization and returns a :class:`TrainedPolicy`:
``predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)``
and ``reset()``, on raw (physical) observations, one ``(obs_dim,)`` or a batch
``(B, obs_dim)``. Normalization is applied inside, and a residual agent adds its baseline's
action (:func:`octarm_gym.agents.residual.combine_residual`), so the caller sees the same
actions the agent took in training.

:func:`load_policy` takes a run directory or an exported ``.onnx`` file (then no torch is
imported: :class:`octarm_gym.agents.onnx_policy.OnnxPolicy`).
"""

from __future__ import annotations

import copy
import pickle
from pathlib import Path
from typing import Any

import numpy as np

from octarm_gym.agents.agent_policy import AgentPolicy
from octarm_gym.agents.interface import check_interface
from octarm_gym.agents.residual import ResidualController, ResidualSpec
from octarm_gym.envs.interfaces import Policy, TaskEnv

__all__ = ["AgentPolicy", "TrainedPolicy", "load_run_policy", "load_policy", "run_interface"]

_CACHE: dict[tuple[str, float], tuple[Any, Any]] = {}


class TrainedPolicy(AgentPolicy):
    """An SB3 model behind the baselines' ``predict`` interface.

    Args:
        model: a stable-baselines3 algorithm (its ``predict`` is used, deterministic by
            default).
        normalizer: a ``VecNormalize`` whose observation statistics the model was trained
            with (None: observations go in raw). Only read, never updated.
        residual: the baseline the agent's action is added to (None: a plain agent).
        obs_dim: the observation size (checked).
    """

    name = "trained"

    def __init__(self, model: Any, normalizer: Any = None,
                 residual: ResidualController | None = None, obs_dim: int | None = None
                 ) -> None:
        self.model = model
        self.normalizer = normalizer
        self.residual = residual
        self.obs_dim = int(obs_dim if obs_dim is not None else model.observation_space.shape[0])
        self.action_space = model.action_space
        self.action_dtype = model.action_space.dtype

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        """The observation the network sees (the normalizer's, or ``obs`` itself)."""
        if self.normalizer is None:
            return obs
        return self.normalizer.normalize_obs(obs)

    def act(self, batch: np.ndarray, deterministic: bool) -> np.ndarray:
        action, _ = self.model.predict(self.normalize(batch).astype(np.float32),
                                       deterministic=deterministic)
        return action


def run_interface(run_dir: str | Path) -> dict[str, Any]:
    """The training env's interface recorded in ``run.json`` (see ``agents.interface``)."""
    from octarm_gym.agents.run_dir import RunDir

    info = RunDir(run_dir).read_info()
    if "interface" not in info:
        raise ValueError(f"{run_dir}: run.json lacks the training env's interface "
                         f"(not a run directory of octarm train?)")
    return info["interface"]


def _load_files(folder: Path, algo_cls: type, device: str) -> tuple[Any, Any]:
    from octarm_gym.agents.run_dir import MODEL, VECNORM

    model_path = folder / MODEL
    key = (str(model_path.resolve()), model_path.stat().st_mtime)
    if key not in _CACHE:
        model = algo_cls.load(model_path, device=device)
        normalizer = None
        if (folder / VECNORM).is_file():
            with open(folder / VECNORM, "rb") as fh:
                normalizer = frozen_normalizer(pickle.load(fh))
        if len(_CACHE) > 8:
            _CACHE.clear()
        _CACHE[key] = (model, normalizer)
    return _CACHE[key]


def load_run_policy(run_dir: str | Path, env: TaskEnv, checkpoint: str = "latest",
                    device: str = "cpu", torch_threads: int | None = 1) -> TrainedPolicy:
    """The policy of a run directory of ``octarm train``, for ``env``.

    Args:
        run_dir: the run directory.
        env: the env the policy will act in; it must have the training env's task,
            observation layout, action shape and control period (else ValueError naming the
            difference). A residual agent builds its baseline from it.
        checkpoint: ``latest`` (the final model of a finished run, else its newest
            checkpoint), ``best`` (the best periodic evaluation) or ``step_<N>``.
        device: torch device of the model.
        torch_threads: ``torch.set_num_threads`` (1: a small MLP runs fastest on one thread
            and worker processes do not oversubscribe the cores) and torch's oneDNN backend
            off (its per-call overhead makes single-observation MLPs slow on aarch64, see
            ``octarm.torch_mkldnn``); None leaves both.
    """
    import torch

    from octarm_gym.agents.config import load_agent_config
    from octarm_gym.agents.run_dir import RunDir

    run = RunDir(run_dir)
    if not run.is_run():
        raise ValueError(f"{run_dir}: not a run directory (no config.yml)")
    cfg = load_agent_config(run.config)
    check_interface(run_interface(run_dir), env, f"the agent of {run_dir}")
    if torch_threads is not None:
        torch.set_num_threads(torch_threads)
        torch.backends.mkldnn.enabled = False
    model, normalizer = _load_files(run.policy_files(checkpoint), cfg.algo_class(), device)
    residual = ResidualController(cfg.residual, env) if cfg.residual is not None else None
    return TrainedPolicy(model, normalizer, residual)


def live_policy(model: Any, normalizer: Any, residual: ResidualSpec | None, env: TaskEnv
                ) -> TrainedPolicy:
    """A policy acting with a model being trained (periodic evaluation): a frozen copy of
    the normalization statistics, the residual baseline built for ``env``."""
    frozen = None if normalizer is None else frozen_normalizer(normalizer)
    controller = ResidualController(residual, env) if residual is not None else None
    return TrainedPolicy(model, frozen, controller)


def frozen_normalizer(normalizer: Any) -> Any:
    """A copy of a ``VecNormalize`` without its env, statistics frozen (``training=False``)."""
    frozen = object.__new__(type(normalizer))
    state = {k: v for k, v in normalizer.__dict__.items()
             if k not in ("venv", "class_attributes", "returns")}  # as VecNormalize pickles
    frozen.__setstate__(copy.deepcopy(state))
    frozen.training = False
    return frozen


def load_policy(path: str | Path, env: TaskEnv, **kwargs: Any) -> Policy:
    """A policy from a run directory (:func:`load_run_policy`) or an ``.onnx`` file
    (:class:`~octarm_gym.agents.onnx_policy.OnnxPolicy`, onnxruntime only)."""
    p = Path(path)
    if p.is_file() and p.suffix == ".onnx":
        from octarm_gym.agents.onnx_policy import OnnxPolicy

        return OnnxPolicy(p, env)
    if p.is_dir():
        return load_run_policy(p, env, **kwargs)
    raise ValueError(f"{path}: neither a run directory nor an .onnx file")
