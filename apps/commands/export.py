"""``octarm export RUN --format onnx [--out FILE] [--checkpoint C]``.

Writes a trained run's deterministic policy with its observation normalization folded in
(:func:`octarm_gym.agents.export.export_policy`): ``onnx`` (loadable with onnxruntime alone,
:class:`octarm_gym.agents.onnx_policy.OnnxPolicy`) or ``torchscript``. The written file is
checked at once against the run's stable-baselines3 policy on 1000 observations.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from octarm_gym.apps.errors import UsageError, user_input

NAME = "export"
HELP = "export a trained run's policy as ONNX (or TorchScript)"
CHECK_OBSERVATIONS = 1000
TOLERANCE = 1e-5


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", metavar="RUN", help="a run directory of octarm train")
    parser.add_argument("--format", default="onnx", choices=("onnx", "torchscript"),
                        help="file format (default: onnx)")
    parser.add_argument("--out", default=None, metavar="FILE",
                        help="output file (default: RUN/policy.onnx or RUN/policy.pt)")
    parser.add_argument("--checkpoint", default="latest", metavar="C",
                        help="latest (default), best or step_<N>")


def check_export(run_dir: Path, path: Path, fmt: str, checkpoint: str,
                 n: int = CHECK_OBSERVATIONS) -> float:
    """Max |exported - SB3| action difference on ``n`` observations drawn around the run's
    normalization statistics (or uniformly within bounded observation ranges)."""
    import numpy as np

    from octarm_gym.agents.config import load_agent_config
    from octarm_gym.agents.policy import load_policy, load_run_policy
    from octarm_gym.agents.training_env import make_policy_env

    cfg = load_agent_config(run_dir / "config.yml")
    env = make_policy_env(cfg)
    try:
        ref = load_run_policy(run_dir, env, checkpoint=checkpoint)
        rng = np.random.default_rng(0)
        space = env.observation_space
        if ref.normalizer is not None and ref.normalizer.norm_obs:
            mean, var = ref.normalizer.obs_rms.mean, ref.normalizer.obs_rms.var
            obs = mean + np.sqrt(var) * rng.standard_normal((n, mean.shape[0])) * 2.0
        else:
            obs = rng.uniform(np.maximum(space.low, -10.0), np.minimum(space.high, 10.0),
                              size=(n, space.shape[0]))
        obs = np.clip(obs, space.low, space.high)
        expected, _ = ref.predict(obs)
        if fmt == "onnx":
            got, _ = load_policy(path, env).predict(obs)
        else:
            import warnings

            import torch

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)  # torch.jit, torch >= 2.9
                module = torch.jit.load(str(path))
            got = module(torch.as_tensor(obs)).numpy()
            if ref.residual is not None:
                got = ref.residual.combine(got, ref.residual.base_action(obs))
    finally:
        env.close()
    return float(np.max(np.abs(np.asarray(got, float) - np.asarray(expected, float))))


def run(args: argparse.Namespace, console: Any = None) -> int:
    from octarm_gym.agents.export import FORMATS, export_policy, policy_module
    from octarm_gym.agents.run_dir import RunDir
    from octarm_gym.apps.run_dirs import check_output_file

    with user_input():
        run_dir = Path(args.run)
        if not RunDir(run_dir).is_run():
            raise UsageError(f"{run_dir}: not a run directory of octarm train (no config.yml)")
        RunDir(run_dir).policy_files(args.checkpoint)  # an unknown checkpoint: now
        out = (Path(args.out) if args.out is not None
               else run_dir / f"policy{FORMATS[args.format]}")
        check_output_file(out, "--out")
        if args.format == "onnx":
            try:
                import onnx  # noqa: F401
                import onnxruntime  # noqa: F401
            except ImportError:
                raise UsageError("ONNX export needs onnx and onnxruntime: pip install "
                                 "'octarm-gym[onnx]'") from None
        module = policy_module(run_dir, args.checkpoint)  # a damaged model file: now
    path = export_policy(run_dir, args.format, out, args.checkpoint, module=module)
    diff = check_export(run_dir, path, args.format, args.checkpoint)
    status = "ok" if diff <= TOLERANCE else "MISMATCH"
    print(f"{path}: {args.format}, max |action - SB3 action| = {diff:.2g} on "
          f"{CHECK_OBSERVATIONS} observations ({status})")
    return 0 if diff <= TOLERANCE else 1
