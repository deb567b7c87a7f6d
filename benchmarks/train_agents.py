"""Train the shipped agents and rank them beside the baselines (a benchmark, not a test).

    python benchmarks/train_agents.py                      # every configs/agents/*.yml
    python benchmarks/train_agents.py ppo_tracking sac_residual_tracking --parallel 2
    python benchmarks/train_agents.py --skip-training      # rank the runs already there

Each config trains with ``octarm train NAME --out runs/NAME --force`` (one process per
training, ``--parallel`` at a time, each on one torch thread; an unfinished run is resumed,
a finished one reused unless ``--retrain``), its log in ``runs/NAME.log``. Then the
leaderboard's runner evaluates every learned agent beside computed-torque PD, sliding mode
(boundary layer), the task's thesis controller and zero on the leaderboard's episodes of its
``eval_task`` under the nominal, mismatch and pneumatic scenarios. Prints (and writes to
``runs/train_agents.md``) the training table (wall time, env steps/s) and the results.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from octarm_gym.agents.config import agent_config_names, load_agent_config
from octarm_gym.agents.run_dir import RunDir
from octarm_gym.apps.leaderboard.config import load_config
from octarm_gym.apps.leaderboard.policies import default_registry
from octarm_gym.apps.leaderboard.report import collect_metadata, write_outputs
from octarm_gym.apps.leaderboard.runner import build_plan, run_episodes
from octarm_gym.apps.leaderboard.training_eval import choose_task
from octarm_gym.apps.leaderboard.user_policies import trained_entry
from octarm_gym.evaluation.ranking import summarize_results
from octarm_gym.files import atomic_write_text

SCENARIOS = ("nominal", "mismatch", "pneumatic")
BASELINES = ("computed_torque_pd", "sliding_mode_boundary_layer",
             "teleop_feedback_linearization", "resolved_rate_self_motion", "zero")


def _octarm() -> list[str]:
    return [sys.executable, "-m", "octarm_gym.apps.cli"]


def train_all(names: list[str], runs: Path, parallel: int, retrain: bool,
              overrides: list[str]) -> None:
    """Train (or resume) every config not finished yet, ``parallel`` processes at a time."""
    queue = []
    for name in names:
        run = RunDir(runs / name)
        status = run.read_info().get("status") if run.is_run() else None
        if status == "finished" and not retrain:
            print(f"{name}: finished run in {run.path}, reused (--retrain to train again)")
            continue
        cmd = [*_octarm(), "train", name, "--out", str(run.path), "--no-progress"]
        cmd += [f"--set={o}" for o in overrides]
        if run.is_run() and not retrain:
            cmd.append("--resume")
        else:
            if run.is_run():  # --retrain: the old run is kept beside, renamed
                old = run.path.with_name(f"{name}.{time.strftime('%Y-%m-%dT%H%M%S')}")
                run.path.rename(old)
                print(f"{name}: the previous run moved to {old}")
            cmd.append("--force")
        queue.append((name, cmd))
    running: list[tuple[str, subprocess.Popen, Any, float]] = []
    while queue or running:
        while queue and len(running) < parallel:
            name, cmd = queue.pop(0)
            runs.mkdir(parents=True, exist_ok=True)
            log = open(runs / f"{name}.log", "a")
            print(f"{name}: {' '.join(cmd[3:])} (log {runs / (name + '.log')})", flush=True)
            running.append((name, subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT),
                            log, time.perf_counter()))
        time.sleep(1.0)
        for item in list(running):
            name, proc, log, t0 = item
            if proc.poll() is not None:
                log.close()
                running.remove(item)
                print(f"{name}: exit code {proc.returncode} after "
                      f"{time.perf_counter() - t0:.0f} s", flush=True)


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{digits}g}"


def training_table(names: list[str], runs: Path) -> list[str]:
    lines = ["| agent | algo | task (eval) | env steps | wall time | env steps/s (training) | "
             "last evaluation | strongest baseline |", "|---|---|---|---|---|---|---|---|"]
    for name in names:
        run = RunDir(runs / name)
        if not run.is_run():
            lines.append(f"| {name} | | | not trained | | | | |")
            continue
        info = run.read_info()
        cfg = load_agent_config(run.config)
        ev = info.get("last_evaluation") or {}
        ref = {}
        if (run.path / "reference.json").is_file():
            ref = json.loads((run.path / "reference.json").read_text())
        rank_by = next((k for k in ev if k not in ("step", "return", "failure_rate")
                        and not k.startswith("ref_")), None)
        last = (f"{rank_by} {_fmt(ev.get(rank_by))}, fail {_fmt(ev.get('failure_rate'), 2)}"
                if rank_by else "-")
        best = (f"{ref.get('policy')}: {rank_by} {_fmt(ev.get('ref_' + rank_by))}"
                if rank_by and ref else "-")
        lines.append(f"| {name} | {cfg.algo} | {cfg.run['eval_task']} | "
                     f"{info.get('steps', 0):,} | {info.get('wall_seconds', 0) / 60:.1f} min | "
                     f"{info.get('steps_per_second', 0):,.0f} | {last} | {best} |")
    return lines


def evaluate_all(names: list[str], runs: Path, episodes: int | None, workers: int,
                 out: Path) -> list[str]:
    """The leaderboard's episodes of each agent's task: agents and baselines, 3 scenarios."""
    registry = default_registry()
    lb = load_config(None, registry)
    tasks: dict[str, list[str]] = {}
    for name in names:
        run = RunDir(runs / name)
        if not run.is_run() or run.latest_checkpoint() is None:
            continue
        cfg = load_agent_config(run.config)
        entry = trained_entry(run.path, lb, name=name)
        registry.register(entry)
        tasks.setdefault(choose_task(cfg, lb), []).append(name)
    lines: list[str] = []
    for task, agents in tasks.items():
        scenarios = [s for s in SCENARIOS if s in lb.scenarios and lb.tasks[task].applies_to(s)]
        cfg = lb.select(registry, tasks=[task], scenarios=scenarios, episodes=episodes,
                        policies=[*agents, *(b for b in BASELINES if b in registry)])
        plan = build_plan(cfg, registry)
        print(f"{task}: {len(plan.specs)} episodes", flush=True)
        t0 = time.perf_counter()
        outcome = run_episodes(plan.specs, workers=workers, progress=sys.stderr.isatty())
        rows = summarize_results(plan, outcome.results)
        meta = collect_metadata(plan, sys.argv, workers, time.perf_counter() - t0,
                                outcome.interrupted, len(outcome.results))
        write_outputs(out / task, plan, rows, outcome.results, meta)
        rank_by = lb.tasks[task].rank_by
        lines += ["", f"**{task}** ({cfg.episodes} episodes per cell; {rank_by}, failures "
                  f"in parentheses; return below)", "",
                  "| policy | " + " | ".join(scenarios) + " |",
                  "|---|" + "---|" * len(scenarios)]
        cells = {(r["policy"], r["scenario"]): r for r in rows}
        for policy in cfg.policies:
            vals = []
            for s in scenarios:
                r = cells.get((policy, s))
                if r is None:
                    vals.append("n/a")
                    continue
                m = r["metrics"]
                fails = round((m["failure_rate"]["mean"] or 0) * r["episodes"])
                vals.append(f"{_fmt((m.get(rank_by) or {}).get('mean'))} ({fails}/"
                            f"{r['episodes']}); {_fmt(m['return']['mean'], 4)}")
            if any(v != "n/a" for v in vals):
                lines.append(f"| {policy} | " + " | ".join(vals) + " |")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", help="configs to train (default: all shipped)")
    parser.add_argument("--runs-dir", default="runs", help="where the runs go (default: runs/)")
    parser.add_argument("--parallel", type=int, default=1, help="trainings at a time")
    parser.add_argument("--retrain", action="store_true", help="train finished runs again")
    parser.add_argument("--skip-training", action="store_true", help="only evaluate")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override every config (octarm train --set)")
    parser.add_argument("--episodes", type=int, default=None,
                        help="episodes per cell (default: the leaderboard's)")
    parser.add_argument("--workers", type=int, default=2, help="evaluation processes")
    parser.add_argument("--ship", default=None, metavar="DIR",
                        help="copy each finished run's small files (final model, normalization, "
                             "config, curves; no checkpoints) to DIR/<name>/")
    parser.add_argument("--ship-checkpoint", default="latest", metavar="CKPT",
                        help="the model to ship: latest (final), best (best evaluation) or "
                             "step_<N>")
    args = parser.parse_args(argv)
    if not re.fullmatch(r"latest|best|step_\d+", args.ship_checkpoint):
        parser.error(f"--ship-checkpoint: expected latest, best or step_<N>, got "
                     f"{args.ship_checkpoint!r}")
    names = args.names or agent_config_names()
    unknown = sorted(set(names) - set(agent_config_names()))
    if unknown:
        parser.error(f"unknown config(s) {unknown}; shipped ones are {agent_config_names()}")
    runs = Path(args.runs_dir)
    os.environ.setdefault("MPLBACKEND", "Agg")
    if not args.skip_training:
        train_all(names, runs, args.parallel, args.retrain, args.overrides)
    lines = ["## Training", "", *training_table(names, runs), "", "## Results", *evaluate_all(
        names, runs, args.episodes, args.workers, runs / "train_agents")]
    if args.ship:
        for name in names:
            run = RunDir(runs / name)
            if run.is_run() and run.read_info().get("status") == "finished":
                dest = run.ship(Path(args.ship) / name, checkpoint=args.ship_checkpoint)
                print(f"{name}: shipped ({args.ship_checkpoint}) to {dest}")
    text = "\n".join(lines) + "\n"
    print(text)
    atomic_write_text(runs / "train_agents.md", text)
    print(f"written to {runs / 'train_agents.md'} (leaderboard files in "
          f"{runs / 'train_agents'}/<task>/)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
