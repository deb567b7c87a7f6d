"""``octarm leaderboard``: evaluate the registered policies on every task and scenario of the
leaderboard config, rank them, and write ``leaderboard.{md,json,csv}`` and plots.

Every run writes into a new timestamped folder under ``--out`` (``results/2026-12-14T101500/``),
and ``results/latest`` points at the newest complete one (a run stopped by Ctrl-C writes its
finished episodes, marked PARTIAL, and leaves ``latest`` alone); a policy that raises gives
rows of status ``error``, reported on the console and never ranked as an arm failure.
``--force --out DIR`` writes into ``DIR`` itself
(e.g. ``results/latest``), replacing its files (:mod:`octarm_gym.apps.run_dirs`). Every
config, env, policy and path is checked before the first episode; a bad one is a
:class:`~octarm_gym.apps.errors.UsageError` (one line, exit code 2).

``octarm leaderboard compare RUN_A RUN_B [--out DIR]`` compares two runs instead
(:mod:`octarm_gym.apps.leaderboard.compare`).
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import os
import time
from pathlib import Path
from typing import Any

from octarm_gym.apps.backends import add_backend_arguments
from octarm_gym.apps.errors import UsageError, user_input
from octarm_gym.apps.run_dirs import add_output_arguments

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
                        help="worker processes (default: min(2, cpu count)); with --backend "
                             "ray: at most K episodes at once (default: as many as the "
                             "cluster's CPUs)")
    add_backend_arguments(parser, "episodes")
    add_output_arguments(parser, "results", "results/latest")
    parser.add_argument("--quick", action="store_true",
                        help="the config's quick profile: a few seconds per task")
    parser.add_argument("--model", metavar="YAML",
                        help="every task on this model (a model YAML, e.g. from octarm "
                             "identify): the env kwarg params")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--runs", nargs="+", metavar="DIR",
                        help="add trained agents: run directories of octarm train (or folders "
                             "of runs with a 'latest', or .onnx files), ranked as kind trained")
    parser.add_argument("--no-trained", action="store_true",
                        help="leave out the config's learned agents (its 'trained' list: the "
                             "shipped reference agents)")
    parser.add_argument("--policy", dest="user_policies", nargs="+", metavar="MODULE:CALLABLE",
                        help="add your own policies: callable(env, **overrides) -> policy "
                             "(docs/INTERFACES.md)")
    actions = parser.add_subparsers(dest="leaderboard_action", metavar="{compare}")
    cmp = actions.add_parser(
        "compare", help="what changed between two runs (cells beyond their intervals, "
        "failures gained or lost, cells of one run only)",
        description="Compare two leaderboard runs: print it, write compare.md and compare.html.")
    cmp.add_argument("run_a", metavar="RUN_A", help="the earlier run: a run folder or a 'latest'")
    cmp.add_argument("run_b", metavar="RUN_B", help="the run to check against RUN_A")
    cmp.add_argument("--out", dest="compare_out", type=Path, metavar="DIR",
                     help="write compare.md/.html here (default: RUN_B's run folder)")


def _remove_old_plots(out: Path) -> None:
    plots = out / "plots"
    if plots.is_dir():
        for path in list(plots.glob("bar_*.png")) + list(plots.glob("curves_*.png")):
            path.unlink()


def compare(args: argparse.Namespace, console: Any = None) -> int:
    """``octarm leaderboard compare RUN_A RUN_B`` (:mod:`octarm_gym.apps.leaderboard.compare`)."""
    from rich.console import Console

    from octarm_gym.apps.leaderboard import compare as lb_compare

    with user_input():  # a missing run, a file, no leaderboard JSON, a bad --out: one line
        a, b = lb_compare.load_run(args.run_a), lb_compare.load_run(args.run_b)
        out = lb_compare.output_dir(args.compare_out, b)
    result = lb_compare.compare_runs(a, b)
    paths = lb_compare.write_comparison(out, result)
    console = console or Console(soft_wrap=True)
    console.print(lb_compare.markdown(result), markup=False, highlight=False)
    console.print(f"written: {', '.join(map(str, paths))}", markup=False, highlight=False)
    return 0


def run(args: argparse.Namespace, registry: Any = None, console: Any = None) -> int:
    """Run the leaderboard; ``registry`` (default: the baselines) and ``console`` for tests."""
    if getattr(args, "leaderboard_action", None) == "compare":
        return compare(args, console)
    from rich.console import Console
    from rich.markup import escape

    from octarm_gym.apps.backends import backend_from_args
    from octarm_gym.apps.leaderboard.config import load_config
    from octarm_gym.apps.leaderboard.html import write_html
    from octarm_gym.apps.leaderboard.policies import default_registry
    from octarm_gym.apps.leaderboard.report import (
        collect_metadata,
        error_lines,
        nonfinite_lines,
        partial_note,
        print_tables,
        write_outputs,
    )
    from octarm_gym.apps.leaderboard.runner import build_plan, default_workers, run_episodes
    from octarm_gym.apps.leaderboard.user_policies import add_entries
    from octarm_gym.apps.run_dirs import LATEST, reserve_run_dir, resolve_latest, update_latest
    from octarm_gym.evaluation.ranking import summarize_results

    if console is None:
        console = Console()
        if not console.is_terminal and "COLUMNS" not in os.environ:
            console.width = 160  # piped to a file: the full table, not 80 columns
    if registry is None:
        try:
            registry = default_registry()
        except ModuleNotFoundError as exc:
            raise UsageError(f"the baseline policies are not available ({exc})") from None
    ray = getattr(args, "backend", "process") == "ray"
    workers = default_workers() if args.workers is None and not ray else args.workers
    if workers is not None and workers < 1:
        raise UsageError(f"--workers must be >= 1, got {workers}")
    with user_input():  # every mistake in the config, a name or --out: before any episode
        backend = backend_from_args(args, workers)  # Ray missing: the line says how to install
        base = load_config(args.config, registry)
        policies = args.policies
        # the config's learned agents: registered (so --policies can name them), and ranked
        # by default beside the config's policies
        shipped = ([] if getattr(args, "no_trained", False)
                   else add_entries(registry, list(base.trained), None, base))
        extra = add_entries(registry, getattr(args, "runs", None),
                            getattr(args, "user_policies", None), base)
        if extra or (shipped and not policies):
            # the chosen (or the config's, or the quick profile's) policies + extra
            profile = (base.quick or {}).get("policies") if args.quick else None
            policies = [*(policies or profile or base.policies),
                        *([] if policies else shipped), *extra]
        cfg = base.select(
            registry, quick=args.quick, tasks=args.tasks, scenarios=args.scenarios,
            policies=policies, episodes=args.episodes, seeds=args.seeds,
            episode_seconds=args.episode_seconds)
        if getattr(args, "model", None) is not None:
            from octarm_gym.apps.commands.identify import model_file_option

            model = model_file_option(args.model)
            cfg = dataclasses.replace(cfg, tasks={
                n: dataclasses.replace(t, kwargs={**t.kwargs, "params": model})
                for n, t in cfg.tasks.items()})
        plan = build_plan(cfg, registry)  # every env and policy made once
        if not plan.specs:
            raise UsageError("no episodes to run: the chosen policies or scenarios do not "
                             f"apply to the chosen tasks (policies skipped: {plan.skipped}; "
                             f"scenarios skipped: {plan.skipped_scenarios})")
        backend.start()  # a cluster that cannot be joined: before the run folder exists
    try:
        with user_input():
            out = reserve_run_dir(args.out, force=args.force)
        console.print(f"{len(plan.specs)} episodes: {len(cfg.tasks)} task(s) x "
                      f"{len(cfg.scenarios)} scenario(s) x applicable policies x "
                      f"{cfg.episodes} seed(s), {cfg.episode_seconds:g} s each, "
                      f"{backend.describe()}")
        t0 = time.perf_counter()
        outcome = run_episodes(plan.specs, progress=not getattr(args, "no_progress", False),
                               console=Console(stderr=True), backend=backend)
        wall = time.perf_counter() - t0
        slots = backend.slots
    finally:
        backend.close()
    rows = summarize_results(plan, outcome.results)
    meta = collect_metadata(plan, None, slots, wall, outcome.interrupted,
                            len(outcome.results))
    meta["backend"] = backend.name
    partial = partial_note(meta)
    if partial:
        console.print(f"[bold yellow]{partial}[/bold yellow]", highlight=False)
    if args.force:
        _remove_old_plots(out)
    write_outputs(out, plan, rows, outcome.results, meta)
    write_html(out, plan, rows, outcome.results, meta)  # after the plots it inlines
    if not args.force and not partial:  # `latest`: the newest complete run
        update_latest(out)
    print_tables(plan, rows, console)
    from octarm_gym.evaluation.seed_spread import print_seed_groups, seed_group_rows

    print_seed_groups(seed_group_rows(plan, rows), console)
    for line in error_lines(rows):
        console.print(f"[bold red]ERROR[/bold red] {escape(line)}", highlight=False)
    for line in nonfinite_lines(rows):
        console.print(f"[yellow]warning:[/yellow] {escape(line)}", highlight=False)
    failed = sum(r.failed for r in outcome.results)
    raised = sum(r.errored for r in outcome.results)
    console.print(f"{len(outcome.results)} episodes in {wall:.1f} s ({failed} failed"
                  + (f", {raised} raised: not ranked" if raised else "") + f"); results in {out}")
    if partial and not args.force:
        latest = resolve_latest(out.parent)
        console.print(f"{partial}; {out.parent / LATEST} still points at "
                      + (f"{latest.name}, the last complete run" if latest else "no run"),
                      highlight=False)
    return 130 if outcome.interrupted else 0
