"""``octarm train CONFIG [--set key=value ...] [--out DIR] [--resume] [--seed N]``.

Trains the agent of an agent config (``configs/agents/<name>.yml`` by name, or a YAML file;
rl-zoo3's hyperparameter format, :mod:`octarm_gym.agents.config`) with stable-baselines3
(:func:`octarm_gym.agents.train.train`) into a run directory: a new timestamped folder under
``--out`` (default ``runs/<config name>/``), ``<out>/latest`` pointing at the newest run.
During training the policy is evaluated every ``octarm.eval_freq`` steps on the
leaderboard's episodes of ``octarm.eval_task`` with the leaderboard's metrics, beside the
strongest baseline (:class:`~octarm_gym.apps.leaderboard.training_eval.LeaderboardEvaluator`).

``--resume`` continues a run: ``--out`` (or CONFIG itself) is the run directory, or a root
whose ``latest`` is. Ctrl-C stops at the next step and writes a checkpoint (exit 130);
``--resume`` then continues from it.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Any

from octarm_gym.apps.errors import UsageError, user_input

NAME = "train"
HELP = "train an agent from a config (stable-baselines3) into a run directory"
DEFAULT_ROOT = "runs"

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("config", metavar="CONFIG",
                        help="agent config: a packaged name (e.g. ppo_tracking), a YAML file, "
                             "or a run directory (with --resume)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE",
                        help="override a config value (YAML), e.g. n_timesteps=2e5, "
                             "env_kwargs.trajectory=steps, octarm.eval_freq=0 (repeat --set for more)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help=f"root folder of the runs (default: {DEFAULT_ROOT}/<config>/); "
                             "with --resume or --force: the run directory itself")
    parser.add_argument("--resume", action="store_true",
                        help="continue the run in --out (or its 'latest') from its newest "
                             "checkpoint")
    parser.add_argument("--force", action="store_true",
                        help="train into --out itself instead of a new timestamped folder")
    parser.add_argument("--seed", type=int, default=None, metavar="N",
                        help="seed of the envs and the model (octarm.seed)")
    parser.add_argument("--leaderboard-config", default=None, metavar="YAML",
                        help="leaderboard config whose task evaluates the agent "
                             "(default: the packaged one)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _resume_dir(args: argparse.Namespace, name: str) -> Path:
    from octarm_gym.agents.run_dir import RunDir
    from octarm_gym.apps.run_dirs import resolve_latest

    candidates = [Path(args.out)] if args.out else []
    if not args.out:
        if Path(args.config).is_dir():
            candidates.append(Path(args.config))
        candidates.append(Path(DEFAULT_ROOT) / name)
    for c in candidates:
        if RunDir(c).is_run():
            return c
        latest = resolve_latest(c) if c.is_dir() else None
        if latest is not None and RunDir(latest).is_run():
            return latest
    raise UsageError(f"--resume: no run found in {', '.join(map(str, candidates))} "
                     f"(a run directory has a config.yml)")


def run(args: argparse.Namespace, console: Any = None) -> int:
    from octarm_gym.agents.config import load_agent_config
    from octarm_gym.agents.run_dir import RunDir
    from octarm_gym.agents.train import check_resumable
    from octarm_gym.agents.training_env import make_policy_env
    from octarm_gym.apps.run_dirs import reserve_run_dir, update_latest

    with user_input():
        overrides = list(args.overrides)
        if args.seed is not None:
            if args.seed < 0:
                raise UsageError(f"--seed must be >= 0, got {args.seed}")
            overrides.append(f"octarm.seed={args.seed}")
        cfg = load_agent_config(args.config, overrides)
        make_policy_env(cfg).close()  # bad env_kwargs: an error now, not after the set-up
        evaluator = None
        if int(cfg.run["eval_freq"]) > 0:
            from octarm_gym.apps.leaderboard.training_eval import LeaderboardEvaluator, choose_task

            choose_task(cfg, _leaderboard(args.leaderboard_config))  # a bad task: now
        if args.resume:
            run_dir = _resume_dir(args, cfg.name)
            check_resumable(load_agent_config(RunDir(run_dir).config), cfg)
        else:
            out = Path(args.out) if args.out else Path(DEFAULT_ROOT) / cfg.name
            if args.force and RunDir(out).is_run():
                raise UsageError(f"--force --out {out}: holds a run already; --resume "
                                 f"continues it")
            run_dir = reserve_run_dir(out, force=args.force)
    if not args.resume and not args.force:
        update_latest(run_dir)  # the newest run, also while it trains (--resume finds it)
    print(f"training {cfg.name} ({cfg.algo}, {cfg.env_id}, {cfg.n_timesteps:,} steps, "
          f"{cfg.n_envs} envs) into {run_dir}", flush=True)
    if int(cfg.run["eval_freq"]) > 0:
        evaluator = LeaderboardEvaluator(cfg, args.leaderboard_config,
                                         cache=Path(run_dir) / "reference.json")
        print(f"evaluating every {cfg.run['eval_freq']:,} steps on {evaluator.task}/"
              f"{evaluator.scenario} ({cfg.run['eval_episodes']} leaderboard seeds), "
              f"strongest baseline {evaluator.reference_name}: "
              f"{evaluator.rank_by} {evaluator.reference.get(evaluator.rank_by, float('nan')):.4g}",
              flush=True)
    from octarm_gym.agents.train import train

    result = train(cfg, run_dir, resume=args.resume, evaluator=evaluator,
                   progress=not args.no_progress, console=console)
    ev = result.last_evaluation
    print(f"{result.status}: {result.steps:,} steps ({result.session_steps:,} in "
          f"{result.wall_seconds:.0f} s, {result.steps_per_second:,.0f} steps/s)"
          + (f"; last evaluation: {ev.summary}" if ev is not None else "")
          + f"; run directory {result.run_dir}", flush=True)
    return 130 if result.status == "interrupted" else 0


def _leaderboard(path: str | None) -> Any:
    from octarm_gym.apps.leaderboard.config import load_config
    from octarm_gym.apps.leaderboard.policies import default_registry

    return load_config(path, default_registry())
