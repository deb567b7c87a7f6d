"""``octarm train CONFIG [--set key=value ...] [--out DIR] [--resume] [--seed N | --seeds 0-4]``.

Trains the agent of an agent config (``configs/agents/<name>.yml`` by name, or a YAML file;
rl-zoo3's hyperparameter format, :mod:`octarm_gym.agents.config`) with stable-baselines3
(:func:`octarm_gym.agents.train.train`) into a run directory: a new timestamped folder under
``--out`` (default ``runs/<config name>/``), ``<out>/latest`` pointing at the newest run.
During training the policy is evaluated every ``octarm.eval_freq`` steps on the
leaderboard's episodes of ``octarm.eval_task`` with the leaderboard's metrics, beside the
strongest baseline (:class:`~octarm_gym.apps.leaderboard.training_eval.LeaderboardEvaluator`).

``--seeds 0-4`` trains once per seed (``octarm.seed``), in parallel where CPUs allow, on
the ``--backend`` (this machine's worker processes, or Ray tasks): the timestamped folder is
then a seed group (:mod:`octarm_gym.apps.seed_groups`) with one run directory per seed and
a ``summary.json``/``summary.md`` of the final evaluation metrics (mean and spread).

``--resume`` continues a run: ``--out`` (or CONFIG itself) is the run directory, or a root
whose ``latest`` is; or a seed group, whose unfinished seeds continue. A resumed run
continues with its own saved config (``<run>/config.yml``), never CONFIG's current values;
``--set`` on a resume may change only :data:`~octarm_gym.agents.train.RESUME_MAY_CHANGE`
(the budget ``n_timesteps`` and the ``octarm`` block's bookkeeping), is written to the run's
``config.yml`` and recorded in ``run.json`` (``resumes``); any other ``--set`` is refused.
Ctrl-C stops at the next step and writes a checkpoint (exit 130); ``--resume`` then
continues from it. A training that fails or is stopped before it starts removes the run
folder it reserved (``latest`` goes back to the previous run).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import logging
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from octarm_gym.apps.backends import add_backend_arguments
from octarm_gym.apps.errors import UsageError, describe, user_input
from octarm_gym.apps.training_job import (
    TrainJob,
    check_config,
    run_record,
    share_reference,
    train_job,
    train_run,
)

NAME = "train"
HELP = "train an agent from a config (stable-baselines3) into a run directory"
DEFAULT_ROOT = "runs"

log = logging.getLogger(__name__)


def _seeds_type(text: str) -> list[int]:
    from octarm_gym.apps.seed_groups import parse_seeds

    try:
        return parse_seeds(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--seeds ")) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("config", metavar="CONFIG",
                        help="agent config: a packaged name (e.g. ppo_tracking), a YAML file, "
                             "or a run directory (with --resume)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE",
                        help="override a config value (YAML), e.g. n_timesteps=2e5, "
                             "env_kwargs.trajectory=steps, octarm.eval_freq=0 (repeat --set for "
                             "more); with --resume only n_timesteps and the octarm block's "
                             "bookkeeping (checkpoint_freq, eval_freq, ...), written to the "
                             "run's config.yml and recorded in its run.json; others are refused")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help=f"root folder of the runs (default: {DEFAULT_ROOT}/<config>/); "
                             "with --resume or --force: the run directory (or seed group) itself")
    parser.add_argument("--resume", action="store_true",
                        help="continue the run in --out (or its 'latest') from its newest "
                             "checkpoint with the run's own saved config (its config.yml, not "
                             "CONFIG's); for a seed group, its unfinished seeds")
    parser.add_argument("--force", action="store_true",
                        help="train into --out itself instead of a new timestamped folder")
    seeds = parser.add_mutually_exclusive_group()
    seeds.add_argument("--seed", type=int, default=None, metavar="N",
                       help="seed of the envs and the model (octarm.seed)")
    seeds.add_argument("--seeds", type=_seeds_type, default=None, metavar="SEEDS",
                       help="train once per seed (e.g. 0-4 or 0,2,7) into a seed group: one "
                            "run directory per seed and a summary of their final evaluation")
    add_backend_arguments(parser, "trainings of --seeds", workers=True)
    parser.add_argument("--leaderboard-config", default=None, metavar="YAML",
                        help="leaderboard config whose task evaluates the agent "
                             "(default: the packaged one)")
    parser.add_argument("--model", metavar="YAML",
                        help="train on this model (a model YAML, e.g. from octarm identify): "
                             "the env kwarg params")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _resume_dir(args: argparse.Namespace, name: str, group_ok: bool = False) -> Path:
    from octarm_gym.agents.run_dir import RunDir
    from octarm_gym.apps.run_dirs import resolve_latest
    from octarm_gym.apps.seed_groups import is_group

    candidates = [Path(args.out)] if args.out else []
    if not args.out:
        if Path(args.config).is_dir():
            candidates.append(Path(args.config))
        candidates.append(Path(DEFAULT_ROOT) / name)

    def fits(p: Path) -> bool:
        return RunDir(p).is_run() or (group_ok and is_group(p))

    for c in candidates:
        if fits(c):
            return c
        latest = resolve_latest(c) if c.is_dir() else None
        if latest is not None and fits(latest):
            return latest
    what = "a run directory has a config.yml" + (", a seed group a summary.json"
                                                  if group_ok else "")
    raise UsageError(f"--resume: no run found in {', '.join(map(str, candidates))} ({what})")


def _run_config(run_dir: Path, overrides: list[str], name: str | None = None) -> Any:
    """A run's own saved config (``config.yml``) with ``overrides``, named as its
    ``run.json`` records (or ``name``)."""
    from octarm_gym.agents.config import load_agent_config
    from octarm_gym.agents.run_dir import RunDir

    cfg = load_agent_config(RunDir(run_dir).config, overrides)
    name = RunDir(run_dir).read_info().get("config") or name
    return dataclasses.replace(cfg, name=name) if name else cfg


def _resume_target(args: argparse.Namespace, overrides: list[str]
                   ) -> tuple[Path, Path | None, Any]:
    """``--resume``: the run (or seed group) to continue, the group (or None), and the
    config it continues with: the (first) run's own, ``--set`` applied and checked."""
    from octarm_gym.agents.config import agent_config_name, load_agent_config
    from octarm_gym.agents.run_dir import RunDir
    from octarm_gym.agents.train import check_resumable
    from octarm_gym.apps.seed_groups import group_runs, is_group

    given = Path(args.config)
    found = _resume_dir(args, given.name if given.is_dir() else agent_config_name(given),
                        group_ok=True)
    group = found if is_group(found) else None
    if group is None and args.seeds is not None:
        raise UsageError(f"--resume --seeds: {found} is a single run, not a seed group")
    runs = group_runs(group) if group is not None else [found]
    if not runs:
        if given.is_dir():
            raise UsageError(f"--resume: the seed group {group} has no started training; "
                             f"give its agent config as CONFIG")
        return found, group, load_agent_config(args.config, overrides)
    cfg = _run_config(runs[0], overrides)
    check_resumable(load_agent_config(RunDir(runs[0]).config), cfg)
    if not given.is_dir():
        named = load_agent_config(args.config)
        if (named.algo, named.env_id) != (cfg.algo, cfg.env_id):
            raise UsageError(f"--resume: {found} is a run of {cfg.name} ({cfg.algo} on "
                             f"{cfg.env_id}), not of {args.config} ({named.algo} on "
                             f"{named.env_id})")
    return found, group, cfg


def resumes_from(run_dir: str | Path) -> str:
    """The step a resume of ``run_dir`` starts from, as the banner says it."""
    from octarm_gym.agents.run_dir import RunDir

    last = RunDir(run_dir).latest_checkpoint()
    return f"step {last[0]:,}" if last else "step 0 (no checkpoint yet)"


def _resume_banner(cfg: Any, run_dir: Path) -> str:
    from octarm_gym.agents.config import load_agent_config
    from octarm_gym.agents.run_dir import RunDir

    changed = load_agent_config(RunDir(run_dir).config).changes(cfg)
    return (f"resuming {cfg.name} ({cfg.algo}, {cfg.env_id}) in {run_dir} from "
            f"{resumes_from(run_dir)} to {cfg.n_timesteps:,} steps, with the run's own config"
            + ("; --set " + ", ".join(f"{k}: {a!r} -> {b!r}" for k, (a, b) in changed.items())
               if changed else ""))


@contextlib.contextmanager
def discard_unless_started(folder: Path, new_root: bool = False) -> Iterator[None]:
    """Remove ``folder`` (a run folder this command reserved) if an error or Ctrl-C ends the
    command before any training in it wrote its ``config.yml``; ``latest`` then points
    back at the previous run (or goes), and a ``new_root`` left empty goes too. A
    ValueError then is the user's input (one line), not a failure of the training."""
    from octarm_gym.apps.run_dirs import LATEST, resolve_latest, update_latest

    folder = Path(folder)
    previous = resolve_latest(folder.parent)
    try:
        yield
    except BaseException as exc:
        if any(folder.rglob("config.yml")):
            raise
        shutil.rmtree(folder, ignore_errors=True)
        now = resolve_latest(folder.parent)
        if now is not None and now.resolve() == folder.resolve():
            if previous is not None and previous.is_dir():
                update_latest(previous)
            else:
                (folder.parent / LATEST).unlink(missing_ok=True)
        if new_root and not any(folder.parent.iterdir()):
            folder.parent.rmdir()
        if isinstance(exc, ValueError) and not isinstance(exc, UsageError):
            raise UsageError(describe(exc)) from None
        raise


def _out_root(args: argparse.Namespace, cfg: Any) -> Path:
    """``--out``, or the default root of CONFIG's runs."""
    return Path(args.out) if args.out else Path(DEFAULT_ROOT) / cfg.name


def run(args: argparse.Namespace, console: Any = None) -> int:
    from octarm_gym.agents.config import load_agent_config
    from octarm_gym.agents.run_dir import RunDir
    from octarm_gym.apps.run_dirs import reserve_run_dir, update_latest
    from octarm_gym.apps.seed_groups import is_group

    with user_input():
        overrides = list(args.overrides)
        if getattr(args, "model", None) is not None:
            from octarm_gym.apps.commands.identify import model_file_option

            overrides.append(f"env_kwargs.params={model_file_option(args.model)}")
        if args.seed is not None:
            if args.seed < 0:
                raise UsageError(f"--seed must be >= 0, got {args.seed}")
            overrides.append(f"octarm.seed={args.seed}")
        if args.workers is not None and args.workers < 1:
            raise UsageError(f"--workers must be >= 1, got {args.workers}")
        group = None
        if args.resume:
            found, group, cfg = _resume_target(args, overrides)
        else:
            cfg = load_agent_config(args.config, overrides)
        seeds = args.seeds is not None or group is not None
        if not seeds and (args.backend != "process" or args.address is not None
                          or args.workers is not None):
            raise UsageError("--backend, --address and --workers apply to --seeds (a single "
                             "training runs in this process)")
    if seeds:  # checks its own input first, then trains (outside user_input: real errors)
        return _run_seeds(args, cfg, group, console, overrides)
    with user_input():
        check_config(cfg, args.leaderboard_config)
        if args.resume:
            run_dir = found
        else:
            out = _out_root(args, cfg)
            if args.force and (RunDir(out).is_run() or is_group(out)):
                raise UsageError(f"--force --out {out}: holds a run already; --resume "
                                 f"continues it")
            new_root = not out.exists()
            run_dir = reserve_run_dir(out, force=args.force)
    fresh = not args.resume and not args.force
    with discard_unless_started(run_dir, new_root) if fresh else contextlib.nullcontext():
        if fresh:
            update_latest(run_dir)  # the newest run, also while it trains (--resume finds it)
        if args.resume:
            print(_resume_banner(cfg, run_dir), flush=True)
        else:
            print(f"training {cfg.name} ({cfg.algo}, {cfg.env_id}, {cfg.n_timesteps:,} steps, "
                  f"{cfg.n_envs} envs) into {run_dir}", flush=True)
        result = train_run(cfg, run_dir, resume=args.resume,
                           leaderboard_config=args.leaderboard_config,
                           progress=not args.no_progress, console=console)
    ev = result.last_evaluation
    print(f"{result.status}: {result.steps:,} steps ({result.session_steps:,} in "
          f"{result.wall_seconds:.0f} s, {result.steps_per_second:,.0f} steps/s)"
          + (f"; last evaluation: {ev.summary}" if ev is not None else "")
          + f"; run directory {result.run_dir}", flush=True)
    return 130 if result.status == "interrupted" else 0


def _seed_jobs(args: argparse.Namespace, cfg: Any, group: Path | None,
               overrides: list[str]) -> tuple[Path, list[int], list[TrainJob], dict[int, Any]]:
    """The group folder, its seeds, the jobs to run, and the records of seeds already done
    (a resumed group). Checks everything first (ValueError)."""
    from octarm_gym.agents.config import load_agent_config
    from octarm_gym.agents.run_dir import RunDir
    from octarm_gym.agents.train import check_resumable
    from octarm_gym.apps.run_dirs import reserve_run_dir
    from octarm_gym.apps.seed_groups import read_summary, seed_dir_name

    lb = None if args.leaderboard_config is None else str(Path(args.leaderboard_config).resolve())
    if group is not None:
        seeds = [int(s) for s in (read_summary(group) or {}).get("seeds", [])]
        if args.seeds is not None and list(args.seeds) != seeds:
            raise ValueError(f"--resume --seeds {args.seeds}: the group {group} has the seeds "
                             f"{seeds}")
    else:
        seeds = list(args.seeds)
        out = _out_root(args, cfg)
        if args.force and (RunDir(out).is_run() or read_summary(out) is not None):
            raise ValueError(f"--force --out {out}: holds a run already; --resume continues it")
    cfgs = {}
    for s in seeds:  # a started seed continues with its own config, a new one with the group's
        run_dir = None if group is None else group / seed_dir_name(s)
        if run_dir is not None and RunDir(run_dir).is_run():
            cfgs[s] = _run_config(run_dir, overrides, cfg.name)
            check_resumable(load_agent_config(RunDir(run_dir).config), cfgs[s])
        else:
            cfgs[s] = dataclasses.replace(
                load_agent_config(cfg.source, [*overrides, f"octarm.seed={s}"]), name=cfg.name)
    check_config(cfgs[seeds[0]], lb)
    if group is None:
        group = reserve_run_dir(out, force=args.force)
    group = group.resolve()
    jobs, done = [], {}
    for s in seeds:
        run_dir = group / seed_dir_name(s)
        resume = RunDir(run_dir).is_run()
        if resume:
            rec = run_record(run_dir)
            if rec["status"] == "finished" and rec["steps"] >= cfgs[s].n_timesteps:
                done[s] = rec
                continue
        jobs.append(TrainJob(s, cfgs[s], str(run_dir), resume, lb))
    return group, seeds, jobs, done


def _run_seeds(args: argparse.Namespace, cfg: Any, group: Path | None, console: Any,
               overrides: list[str]) -> int:
    """``--seeds``: one training per seed on the backend, then the group's summary."""
    from octarm_gym.apps.backends import backend_from_args
    from octarm_gym.apps.seed_groups import read_summary

    with user_input():
        resumed = group is not None
        workers = args.workers
        if args.backend == "process" and workers is None:
            n = len(args.seeds) if args.seeds else 1
            workers = max(1, min(n, os.cpu_count() or 1))
        backend = backend_from_args(args, workers, graceful=True)
        new_root = not resumed and not _out_root(args, cfg).exists()
        group, seeds, jobs, records = _seed_jobs(args, cfg, group, overrides)
        name = (read_summary(group) or {}).get("config", cfg.name) if resumed else cfg.name
    fresh = not resumed and not args.force
    with discard_unless_started(group, new_root) if fresh else contextlib.nullcontext():
        with user_input():
            backend.start()  # a cluster that cannot be joined: before any training
        return _train_seeds(args, cfg, backend, group, name, seeds, jobs, records)


def _train_seeds(args: argparse.Namespace, cfg: Any, backend: Any, group: Path, name: str,
                 seeds: list[int], jobs: list[TrainJob], records: dict[int, Any]) -> int:
    """Run a seed group's ``jobs`` on the started ``backend``; its summary, printed."""
    from rich.console import Console

    from octarm_gym.apps.progress import progress_bar
    from octarm_gym.apps.run_dirs import update_latest
    from octarm_gym.apps.seed_groups import summarize_group, write_summary

    resumed = args.resume
    status = "finished"
    try:
        if not resumed and not args.force:
            update_latest(group)
        write_summary(group, summarize_group(name, seeds, records))
        print(f"training {cfg.name} ({cfg.algo}, {cfg.env_id}, {cfg.n_timesteps:,} steps, "
              f"{cfg.n_envs} envs) with seeds {seeds} into {group}: {len(jobs)} training(s) "
              f"on {backend.describe()}", flush=True)
        for job in jobs if resumed else ():
            print(f"  seed {job.key}: " + (f"resuming from {resumes_from(job.run_dir)} with "
                                           f"its own config" if job.resume else "starting"),
                  flush=True)
        share_reference(jobs[0].cfg if jobs else cfg, jobs[0].leaderboard_config if jobs
                         else None, group, jobs)
        bar = progress_bar(not args.no_progress, Console(stderr=True))
        with bar:
            task = bar.add_task("trainings", total=len(jobs))
            try:
                with contextlib.closing(backend.map(train_job, jobs)) as outcomes:
                    for i, rec, why in outcomes:
                        job = jobs[i]
                        if why is not None:  # the job raised, or its worker died
                            rec = {**run_record(job.run_dir), "status": "failed", "error": why}
                        records[job.key] = rec
                        write_summary(group, summarize_group(name, seeds, records))
                        bar.advance(task)
                        ev = rec.get("final_evaluation") or {}
                        print(f"seed {job.key}: {rec['status']}, {rec.get('steps', 0):,} steps"
                              + (f", final return {ev['return']:.4g}" if "return" in ev else "")
                              + (f" ({rec['error']})" if rec.get("error") else ""), flush=True)
                        if rec["status"] == "interrupted":  # Ctrl-C in a serial run
                            status = "interrupted"
                            break
            except KeyboardInterrupt:
                status = "interrupted"
    finally:
        backend.close()
    for job in jobs:  # what the interrupted or killed ones left
        if job.key not in records or records[job.key].get("status") == "running":
            records[job.key] = run_record(job.run_dir)
    summary = summarize_group(name, seeds, records)
    write_summary(group, summary)
    for k, s in summary["final_evaluation"].items():
        if k.startswith("ref_") or s["mean"] is None:
            continue
        std = "" if s["std"] is None else f" ± {s['std']:.3g}"
        print(f"  {k}: {s['mean']:.4g}{std} over {s['n']} seed(s)", flush=True)
    print(f"{summary['finished']} of {len(seeds)} seed(s) finished; summary in "
          f"{group / 'summary.md'}", flush=True)
    if status == "interrupted":
        return 130
    return 0 if summary["complete"] else 1
