"""``octarm evaluate RUN_OR_POLICY --task NAME [--scenario S ...] [--episodes N]``.

The leaderboard's metrics for one policy, on the leaderboard's seeded episodes of one task:
the same plan, episode runner and summary as ``octarm leaderboard`` (one code path for
agents and baselines). RUN_OR_POLICY is a run directory of ``octarm train`` (or a folder of
runs with a ``latest``), an ``.onnx`` file of ``octarm export``, a registered policy name
(``computed_torque_pd``, ...) or ``module:callable`` (a factory ``callable(env, **overrides)
-> policy``, see docs/INTERFACES.md).
"""

from __future__ import annotations

import argparse
import logging
import os
from pathlib import Path
from typing import Any

from octarm_gym.apps.errors import UsageError, user_input

NAME = "evaluate"
HELP = "the leaderboard metrics of one policy (a trained run, an ONNX file or a baseline)"

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("policy", metavar="RUN_OR_POLICY",
                        help="a run directory, an .onnx file, a policy name or module:callable")
    parser.add_argument("--task", required=True, metavar="NAME",
                        help="a task of the leaderboard config (e.g. tracking_sines)")
    parser.add_argument("--scenario", nargs="+", default=["nominal"], metavar="S",
                        help="scenario(s) of the leaderboard config (default: nominal)")
    parser.add_argument("--episodes", type=int, metavar="N",
                        help="episodes per scenario: the first N leaderboard seeds")
    parser.add_argument("--episode-seconds", type=float, metavar="S",
                        help="simulated seconds per episode")
    parser.add_argument("--checkpoint", default="latest", metavar="C",
                        help="run directories: latest (default), best or step_<N>")
    parser.add_argument("--config", default=None, metavar="YAML",
                        help="leaderboard config (default: the packaged one)")
    parser.add_argument("--workers", type=int, default=1, metavar="K",
                        help="worker processes (default: 1)")
    parser.add_argument("--json", default=None, metavar="FILE",
                        help="also write the summary rows as JSON")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _entry(spec: str, registry: Any, cfg: Any, checkpoint: str) -> Any:
    import dataclasses
    import functools

    from octarm_gym.apps.leaderboard import user_policies

    entry = user_policies.policy_entry(spec, registry, cfg)
    if entry.kind == "trained" and checkpoint != "latest":
        path = entry.factory.args[0]
        entry = dataclasses.replace(entry, factory=functools.partial(
            user_policies.make_trained, path, checkpoint=checkpoint))
    return entry


def _why_not(entry: Any, path: str, task: str, cfg: Any) -> str:
    """The reason a trained agent does not fit the task's env."""
    import gymnasium as gym

    from octarm_gym.agents.interface import interface_mismatch
    from octarm_gym.apps.leaderboard import user_policies

    p = user_policies.resolve_run(path)
    interface = user_policies.interface_and_meta(p)[0]
    tc = cfg.tasks[task]
    env = gym.make(tc.env_id, **{**tc.kwargs, "episode_seconds": cfg.episode_seconds})
    try:
        return interface_mismatch(interface, env) or "unknown"
    finally:
        env.close()


def run(args: argparse.Namespace, console: Any = None) -> int:
    from rich.console import Console

    from octarm_gym.apps.leaderboard.config import load_config
    from octarm_gym.apps.leaderboard.policies import default_registry
    from octarm_gym.apps.leaderboard.report import print_tables, summarize_results
    from octarm_gym.apps.leaderboard.runner import build_plan, run_episodes
    from octarm_gym.files import write_json

    if console is None:
        console = Console()
        if not console.is_terminal and "COLUMNS" not in os.environ:
            console.width = 160
    with user_input():
        if args.workers < 1:
            raise UsageError(f"--workers must be >= 1, got {args.workers}")
        registry = default_registry()
        base = load_config(args.config, registry)
        if args.task not in base.tasks:
            raise UsageError(f"--task: unknown task {args.task!r}; valid tasks are "
                             f"{list(base.tasks)}")
        entry = _entry(args.policy, registry, base, args.checkpoint)
        if entry.name not in registry:
            registry.register(entry)
        cfg = base.select(registry, tasks=[args.task], scenarios=args.scenario,
                          policies=[entry.name], episodes=args.episodes,
                          episode_seconds=args.episode_seconds)
        plan = build_plan(cfg, registry)
        if not plan.specs:
            if entry.kind == "trained":
                why = _why_not(entry, args.policy, args.task, cfg)
                raise UsageError(f"{args.policy} does not fit task {args.task!r}: {why}")
            raise UsageError(f"{entry.name} does not apply to task {args.task!r} "
                             f"({plan.families[args.task]}); it applies to {entry.tasks}")
        if args.json is not None and Path(args.json).is_dir():
            raise UsageError(f"--json {args.json}: is a folder")
    outcome = run_episodes(plan.specs, workers=args.workers, progress=not args.no_progress,
                           console=Console(stderr=True))
    rows = summarize_results(plan, outcome.results)
    print_tables(plan, rows, console)
    if args.json is not None:
        write_json(args.json, {"policy": entry.name, "kind": entry.kind, "task": args.task,
                               "rows": rows})
    return 130 if outcome.interrupted else 0
