"""``octarm evaluate RUN_OR_POLICY --task NAME [--scenario S ...] [--episodes N]``.

The leaderboard's metrics for one policy, on the leaderboard's seeded episodes of one task:
the same plan, episode runner and summary as ``octarm leaderboard`` (one code path for
agents and baselines). RUN_OR_POLICY is a run directory of ``octarm train`` (or a folder of
runs with a ``latest``), a seed group of ``octarm train --seeds`` (or a folder whose
``latest`` is one), an ``.onnx`` file of ``octarm export``, a registered policy name
(``computed_torque_pd``, ...) or ``module:callable`` (a factory ``callable(env, **overrides)
-> policy``, see docs/INTERFACES.md). A seed group evaluates each seed's run and prints
the spread across the seeds (mean, std, min, max;
:mod:`~octarm_gym.evaluation.seed_spread`).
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
                        help="a run directory, a seed group (each seed evaluated, their spread "
                             "printed), a folder whose 'latest' is one of these, an .onnx "
                             "file, a policy name or module:callable")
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


def _runs(spec: str) -> list[tuple[str, str | None]]:
    """The run directories (or ``.onnx`` file) of RUN_OR_POLICY, each with its seed group's
    label (None for a lone run); a seed group gives each seed's run."""
    from octarm_gym.agents.run_dir import RunDir
    from octarm_gym.apps.leaderboard.user_policies import expand_runs
    from octarm_gym.apps.run_dirs import resolve_latest
    from octarm_gym.apps.seed_groups import is_group

    p = Path(spec)
    if p.is_file():
        if p.suffix != ".onnx":
            raise UsageError(f"RUN_OR_POLICY {spec}: a file, but not an .onnx file of "
                             f"octarm export")
        return [(spec, None)]

    def fits(q: Path | None) -> bool:
        return q is not None and (RunDir(q).is_run() or is_group(q))

    target = p if fits(p) else resolve_latest(p)
    if not fits(target):
        raise UsageError(f"RUN_OR_POLICY {spec}: not a run directory of octarm train, a seed "
                         f"group, nor a folder whose 'latest' is one")
    runs = expand_runs([str(target)])
    if not runs:
        raise UsageError(f"RUN_OR_POLICY {spec}: the seed group {target} has no run yet")
    return runs


def _entries(spec: str, registry: Any, cfg: Any, checkpoint: str) -> list[Any]:
    """The policy entries RUN_OR_POLICY names (one per seed of a seed group); those of runs
    registered."""
    import dataclasses

    from octarm_gym.agents.run_dir import RunDir
    from octarm_gym.apps.leaderboard import user_policies

    if spec in registry or not Path(spec).exists():
        return [user_policies.policy_entry(spec, registry, cfg)]
    out = []
    for path, group in _runs(spec):
        if Path(path).is_dir():
            RunDir(path).policy_files(checkpoint)  # no checkpoint (yet), or an unknown one
        entry = user_policies.trained_entry(path, cfg, checkpoint=checkpoint)
        name = entry.name
        while name in registry:
            name += "_run"
        entry = dataclasses.replace(entry, name=name, group=group)
        registry.register(entry)
        out.append(entry)
    return out


def _why_not(entry: Any, path: str, task: str, cfg: Any) -> str:
    """The reason a trained agent does not fit the task's env."""
    import gymnasium as gym

    from octarm_gym.agents.interface import interface_mismatch
    from octarm_gym.apps.leaderboard import user_policies

    interface = user_policies.interface_and_meta(Path(path))[0]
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
    from octarm_gym.apps.leaderboard.report import print_tables
    from octarm_gym.apps.leaderboard.runner import build_plan, run_episodes
    from octarm_gym.apps.run_dirs import check_output_file
    from octarm_gym.evaluation.ranking import summarize_results
    from octarm_gym.evaluation.seed_spread import seed_group_rows
    from octarm_gym.files import write_json

    if console is None:
        console = Console()
        if not console.is_terminal and "COLUMNS" not in os.environ:
            console.width = 160
    with user_input():
        if args.workers < 1:
            raise UsageError(f"--workers must be >= 1, got {args.workers}")
        if args.json is not None:
            check_output_file(args.json, "--json")
        registry = default_registry()
        base = load_config(args.config, registry)
        if args.task not in base.tasks:
            raise UsageError(f"--task: unknown task {args.task!r}; valid tasks are "
                             f"{list(base.tasks)}")
        entries = _entries(args.policy, registry, base, args.checkpoint)
        if entries[0].name not in registry:
            registry.register(entries[0])
        cfg = base.select(registry, tasks=[args.task], scenarios=args.scenario,
                          policies=[e.name for e in entries], episodes=args.episodes,
                          episode_seconds=args.episode_seconds)
        plan = build_plan(cfg, registry)
        missing = [e for e in entries if not any(s.policy == e.name for s in plan.specs)]
        if missing:
            entry = missing[0]
            if entry.kind == "trained":
                path = entry.factory.args[0]
                why = _why_not(entry, path, args.task, cfg)
                raise UsageError(f"{path} does not fit task {args.task!r}: {why}")
            raise UsageError(f"{entry.name} does not apply to task {args.task!r} "
                             f"({plan.families[args.task]}); it applies to {entry.tasks}")
    outcome = run_episodes(plan.specs, workers=args.workers, progress=not args.no_progress,
                           console=Console(stderr=True))
    rows = summarize_results(plan, outcome.results)
    print_tables(plan, rows, console)
    groups = seed_group_rows(plan, rows)
    for g in groups:
        print_spread(g, console)
    if args.json is not None:
        write_json(args.json, {"policy": args.policy if groups else entries[0].name,
                               "kind": entries[0].kind, "task": args.task, "rows": rows,
                               "seed_groups": groups})
    return 130 if outcome.interrupted else 0


def print_spread(group: dict[str, Any], console: Any) -> None:
    """The spread across a seed group's seeds of each metric of a
    :func:`~octarm_gym.evaluation.seed_spread.seed_group_rows` row."""
    from octarm_gym.apps.seed_groups import format_number as f

    console.print(f"seed group {group['group']} on {group['task']}/{group['scenario']}: "
                  f"{len(group['seeds'])} seed(s), spread across the seeds (sample std):")
    for name, m in group["metrics"].items():
        console.print(f"  {name}: mean {f(m['mean'])}, std {f(m['std_across_seeds'])}, "
                      f"min {f(m['min'])}, max {f(m['max'])}")
