"""Export a trained run as a deterministic policy file: ONNX (onnxruntime) or TorchScript.

The exported graph maps a batch of raw (physical) observations ``obs`` (float64,
``(batch, obs_dim)``) to the agent's deterministic actions ``action`` (float32,
``(batch, action_dim)``), with the run's observation normalization folded in::

    x = clip((obs - mean) / sqrt(var + eps), -clip_obs, clip_obs)     # VecNormalize
    action = clip(policy(x), low, high)        # SAC/TD3: tanh-squashed, rescaled to the box

A residual agent's file holds the agent's part only: its metadata names the baseline
(``residual_to``, ``residual_scale``) that :class:`~octarm_gym.agents.onnx_policy.OnnxPolicy`
adds with the same :func:`~octarm_gym.agents.residual.combine_residual` as in training. The
metadata (``octarm`` key, JSON) also records the env id and kwargs, the training env's
interface (task, observation layout, control period) and the run's step count.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from octarm_gym.agents.config import load_agent_config
from octarm_gym.agents.policy import load_run_policy, run_interface
from octarm_gym.agents.run_dir import RunDir
from octarm_gym.files import atomic_write

__all__ = ["FORMATS", "export_policy", "policy_module", "export_metadata"]

FORMATS = {"onnx": ".onnx", "torchscript": ".pt"}
OPSET = 17


class _DeterministicPolicy(nn.Module):
    """Raw observation -> deterministic action of an SB3 policy, normalization folded in."""

    def __init__(self, sb3_policy: Any, normalizer: Any) -> None:
        super().__init__()
        self.policy = sb3_policy
        n = sb3_policy.observation_space.shape[0]
        norm = normalizer is not None and normalizer.norm_obs
        mean = normalizer.obs_rms.mean if norm else np.zeros(n)
        var = normalizer.obs_rms.var if norm else np.ones(n)
        eps = float(normalizer.epsilon) if norm else 0.0
        self.normalize = bool(norm)
        self.clip_obs = float(normalizer.clip_obs) if norm else 0.0
        self.register_buffer("mean", torch.as_tensor(mean, dtype=torch.float64))
        self.register_buffer("std", torch.sqrt(torch.as_tensor(var, dtype=torch.float64) + eps))
        space = sb3_policy.action_space
        self.register_buffer("low", torch.as_tensor(space.low, dtype=torch.float32))
        self.register_buffer("high", torch.as_tensor(space.high, dtype=torch.float32))
        self.squash = bool(sb3_policy.squash_output)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = obs
        if self.normalize:
            x = torch.clamp((obs - self.mean) / self.std, -self.clip_obs, self.clip_obs)
        action = self.policy._predict(x.float(), deterministic=True)
        if self.squash:  # SB3's unscale_action: [-1, 1] -> [low, high]
            return self.low + 0.5 * (action + 1.0) * (self.high - self.low)
        return torch.maximum(torch.minimum(action, self.high), self.low)


def policy_module(run_dir: str | Path, checkpoint: str = "latest") -> nn.Module:
    """The run's deterministic policy as a torch module (eval mode, CPU)."""
    from octarm_gym.agents.training_env import make_policy_env

    cfg = load_agent_config(RunDir(run_dir).config)
    env = make_policy_env(cfg)
    try:
        trained = load_run_policy(run_dir, env, checkpoint=checkpoint, torch_threads=None)
    except ValueError:
        raise
    except Exception as exc:  # a truncated or damaged file: say which run and checkpoint
        raise ValueError(f"{run_dir}: cannot load checkpoint {checkpoint!r} "
                         f"({type(exc).__name__}: {exc})") from None
    finally:
        env.close()
    module = _DeterministicPolicy(trained.model.policy, trained.normalizer)
    module.eval()
    module.requires_grad_(False)
    return module


def export_metadata(run_dir: str | Path, checkpoint: str = "latest") -> dict[str, Any]:
    """What an exported file records about its run (JSON-able)."""
    run = RunDir(run_dir)
    cfg = load_agent_config(run.config)
    info = run.read_info()
    return {
        "format_version": 1,
        "config": cfg.name, "algo": cfg.algo, "env_id": cfg.env_id,
        "env_kwargs": cfg.env_kwargs, "interface": run_interface(run_dir),
        "residual": None if cfg.residual is None else cfg.residual.to_dict(),
        "checkpoint": checkpoint, "steps": info.get("steps"),
        "obs_dtype": "float64", "action_dtype": "float32",
    }


def export_policy(run_dir: str | Path, fmt: str = "onnx", out: str | Path | None = None,
                  checkpoint: str = "latest", module: nn.Module | None = None) -> Path:
    """Write the run's policy as ``fmt`` (``onnx`` | ``torchscript``) to ``out`` (default
    ``<run>/policy.onnx`` or ``<run>/policy.pt``), atomically; returns the path.
    ``module``: the run's :func:`policy_module`, if already loaded."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown export format {fmt!r}; valid ones are {list(FORMATS)}")
    run = RunDir(run_dir)
    if not run.is_run():
        raise ValueError(f"{run_dir}: not a run directory (no config.yml)")
    out = Path(out) if out is not None else run.path / f"policy{FORMATS[fmt]}"
    module = module if module is not None else policy_module(run_dir, checkpoint)
    meta = export_metadata(run_dir, checkpoint)
    example = torch.zeros((1, meta["interface"]["obs_dim"]), dtype=torch.float64)
    if fmt == "onnx":
        atomic_write(out, lambda tmp: _write_onnx(module, example, tmp, meta))
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            traced = torch.jit.trace(module, example)
        extra = {"octarm.json": json.dumps(meta)}
        atomic_write(out, lambda tmp: torch.jit.save(traced, str(tmp), _extra_files=extra))
    return out


def _write_onnx(module: nn.Module, example: torch.Tensor, path: Path, meta: dict[str, Any]
                ) -> None:
    import onnx

    with warnings.catch_warnings():
        # the TorchScript-based exporter: no onnxscript needed, exact for these MLPs
        warnings.simplefilter("ignore")
        torch.onnx.export(module, (example,), str(path), dynamo=False, input_names=["obs"],
                          output_names=["action"], opset_version=OPSET,
                          dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}})
    model = onnx.load(str(path))
    entry = model.metadata_props.add()
    entry.key, entry.value = "octarm", json.dumps(meta)
    model.producer_name = "octarm-gym"
    onnx.save(model, str(path))
