"""``octarm leaderboard``: evaluate the registered policies on every task and scenario of the
leaderboard config, rank them, and write ``leaderboard.{md,json,csv}`` and plots.

An existing non-empty output folder is never overwritten: the results go to a new
timestamped subfolder of it (``results/2026-12-14T101500/``) unless ``--force``.
"""

from __future__ import annotations

import argparse
import logging
import os
import time
from datetime import datetime
from pathlib import Path
from typing import Any

NAME = "leaderboard"
log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default=None, metavar="YAML",
                        help="leaderboard config (default: the packaged configs/leaderboard.yaml)")
    parser.add_argument("--tasks", nargs="+", metavar="TASK", help="only these tasks")
    parser.add_argument("--policies", nargs="+", metavar="POLICY", help="only these policies")
    parser.add_argument("--scenarios", nargs="+", metavar="SCENARIO",
                        help="only these scenarios")
    parser.add_argument("--episodes", type=int, metavar="N",
                        help="episodes per (task, scenario, policy): the first N seeds")
    parser.add_argument("--seeds", type=int, nargs="+", metavar="SEED",
                        help="the seed list (episode i resets with seed i of it)")
    parser.add_argument("--episode-seconds", type=float, metavar="S",
                        help="simulated seconds per episode")
    parser.add_argument("--workers", type=int, metavar="K",
                        help="worker processes (default: min(2, cpu count))")
    parser.add_argument("--out", default="results", metavar="DIR",
                        help="output folder (default: results/)")
    parser.add_argument("--quick", action="store_true",
                        help="the config's quick profile: a few seconds per task")
    parser.add_argument("--force", action="store_true",
                        help="write into --out even if it is not empty")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def output_dir(out: str | Path, force: bool, now: datetime | None = None) -> Path:
    """``out`` if it is new, empty or ``force``; else a new timestamped subfolder of it."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} exists and is not a folder")
    if force or not out.exists() or not any(out.iterdir()):
        return out
    stamp = (now or datetime.now()).strftime("%Y-%m-%dT%H%M%S")
    candidate, i = out / stamp, 1
    while candidate.exists():
        candidate, i = out / f"{stamp}-{i}", i + 1
    return candidate


def _remove_old_plots(out: Path) -> None:
    plots = out / "plots"
    if plots.is_dir():
        for path in list(plots.glob("bar_*.png")) + list(plots.glob("curves_*.png")):
            path.unlink()


def run(args: argparse.Namespace, registry: Any = None, console: Any = None) -> int:
    """Run the leaderboard; ``registry`` (default: the baselines) and ``console`` for tests."""
    from rich.console import Console

    from octarm_gym.apps.leaderboard.config import load_config
    from octarm_gym.apps.leaderboard.policies import default_registry
    from octarm_gym.apps.leaderboard.report import (
        collect_metadata,
        print_tables,
        summarize_results,
        write_outputs,
    )
    from octarm_gym.apps.leaderboard.runner import build_plan, default_workers, run_episodes

    if console is None:
        console = Console()
        if not console.is_terminal and "COLUMNS" not in os.environ:
            console.width = 160  # piped to a file: the full table, not 80 columns
    if registry is None:
        try:
            registry = default_registry()
        except ModuleNotFoundError as exc:
            raise ValueError(f"the baseline policies are not available ({exc})") from None
    workers = default_workers() if args.workers is None else args.workers
    if workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    cfg = load_config(args.config, registry).select(
        registry, quick=args.quick, tasks=args.tasks, scenarios=args.scenarios,
        policies=args.policies, episodes=args.episodes, seeds=args.seeds,
        episode_seconds=args.episode_seconds)
    out = output_dir(args.out, args.force)
    plan = build_plan(cfg, registry)  # every env made once: config errors before any work
    if not plan.specs:
        raise ValueError("no episodes to run: the chosen policies or scenarios do not apply "
                         f"to the chosen tasks (policies skipped: {plan.skipped}; scenarios "
                         f"skipped: {plan.skipped_scenarios})")
    console.print(f"{len(plan.specs)} episodes: {len(cfg.tasks)} task(s) x "
                  f"{len(cfg.scenarios)} scenario(s) x applicable policies x "
                  f"{cfg.episodes} seed(s), {cfg.episode_seconds:g} s each, "
                  f"{workers} worker(s)")
    t0 = time.perf_counter()
    outcome = run_episodes(plan.specs, workers=workers,
                           progress=not getattr(args, "no_progress", False),
                           console=Console(stderr=True))
    wall = time.perf_counter() - t0
    if outcome.interrupted:
        console.print(f"[yellow]interrupted: writing the {len(outcome.results)} finished "
                      f"of {len(plan.specs)} episodes[/yellow]")
    rows = summarize_results(plan, outcome.results)
    meta = collect_metadata(plan, None, workers, wall, outcome.interrupted,
                            len(outcome.results))
    if args.force:
        _remove_old_plots(out)
    write_outputs(out, plan, rows, outcome.results, meta)
    print_tables(plan, rows, console)
    failed = sum(r.failed for r in outcome.results)
    console.print(f"{len(outcome.results)} episodes in {wall:.1f} s ({failed} failed); "
                  f"results in {out}")
    return 130 if outcome.interrupted else 0
