"""``octarm tune CONFIG --trials N [--space YAML] [--metric M] [--backend ray]``.

Searches the hyperparameters of an agent config with Optuna (:mod:`octarm_gym.apps.tuning`):
each trial trains the config with sampled values (the code of ``octarm train``) and is
scored by its final evaluation on the leaderboard's episodes. Writes into a new timestamped
folder under ``--out`` (default ``tune/<config>/``; ``latest`` points at the newest): the
trials' run directories, ``trials.csv``, ``best.yml`` (the config with the best values, for
``octarm train best.yml``) and ``tune.json``. Every input is checked before the first trial.
"""

from __future__ import annotations

import argparse
import functools
import logging
import os
from pathlib import Path
from typing import Any

from octarm_gym.apps.backends import add_backend_arguments
from octarm_gym.apps.errors import UsageError, user_input

NAME = "tune"
HELP = "search an agent config's hyperparameters with Optuna (one training per trial)"
DEFAULT_ROOT = "tune"
MAX_TRIALS = 100_000

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("config", metavar="CONFIG",
                        help="agent config: a packaged name (e.g. ppo_tracking) or a YAML file")
    parser.add_argument("--trials", type=int, required=True, metavar="N",
                        help="how many trainings (trials) to run")
    parser.add_argument("--space", default=None, metavar="YAML",
                        help="search space: config keys with distributions (default: the "
                             "packaged configs/tune/<algo>.yaml)")
    parser.add_argument("--metric", default="return", metavar="METRIC",
                        help="the final evaluation's metric to optimize: return (default), "
                             "failure_rate or the evaluation task's ranking metric")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE",
                        help="override a config value for every trial (YAML), e.g. "
                             "n_timesteps=5e4 (repeat --set for more)")
    parser.add_argument("--seed", type=int, default=0, metavar="N",
                        help="seed of Optuna's sampler (default 0); the trainings use the "
                             "config's octarm.seed")
    add_backend_arguments(parser, "trials", workers=True)
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help=f"root folder: each tuning writes into a new timestamped folder "
                             f"of it (default: {DEFAULT_ROOT}/<config>/)")
    parser.add_argument("--leaderboard-config", default=None, metavar="YAML",
                        help="leaderboard config whose task evaluates the trials (default: "
                             "the packaged one)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _trial_config(data: dict[str, Any], source: str, name: str, overrides: list[str],
                  space: Any, values: dict[str, Any]) -> Any:
    """The config of a trial: the base config's mapping with ``overrides`` and the trial's
    ``values`` (built from data, not the file: a Ray worker may run elsewhere)."""
    from octarm_gym.agents.config import apply_overrides, parse_agent_config

    return parse_agent_config(apply_overrides(data, [*overrides, *space.overrides(values)]),
                              source=source, name=name)


def _check_space(make_config: Any, space: Any) -> None:
    """Each end of every range and every choice on the config: a bad key or value is an
    error now, not in a trial."""
    first = {p.key: p.examples()[0] for p in space.params}
    for p in space.params:
        for v in p.examples():
            try:
                make_config({**first, p.key: v})
            except ValueError as exc:
                raise ValueError(f"{space.source}: {p.key}={v!r} does not fit the config: "
                                 f"{exc}") from None


def run(args: argparse.Namespace, console: Any = None) -> int:
    from octarm_gym.agents.config import load_agent_config
    from octarm_gym.apps.backends import backend_from_args
    from octarm_gym.apps.leaderboard.training_eval import choose_task
    from octarm_gym.apps.run_dirs import reserve_run_dir, update_latest
    from octarm_gym.apps.training_job import TrainJob, check_config, load_leaderboard, share_reference
    from octarm_gym.apps.tuning import (
        TRIALS_DIR,
        TrialRecord,
        TuneOutputs,
        load_space,
        objective_of,
        require_optuna,
        run_process_study,
        run_ray_study,
        top_rows,
        trial_dir_name,
        yaml_text,
    )
    from octarm_gym.evaluation.metrics import METRICS

    with user_input():  # everything checked before the first trial
        if not 1 <= args.trials <= MAX_TRIALS:
            raise UsageError(f"--trials must be between 1 and {MAX_TRIALS}, got {args.trials}")
        if args.seed < 0:
            raise UsageError(f"--seed must be >= 0, got {args.seed}")
        if args.workers is not None and args.workers < 1:
            raise UsageError(f"--workers must be >= 1, got {args.workers}")
        require_optuna()
        workers = args.workers
        if args.backend == "process" and workers is None:
            workers = max(1, min(args.trials, os.cpu_count() or 1))
        backend = backend_from_args(args, workers, graceful=True)
        overrides = list(args.overrides)
        base = load_agent_config(args.config, overrides)
        if int(base.run["eval_freq"]) <= 0:
            raise UsageError("octarm tune scores each trial by its final evaluation: the "
                             "config needs octarm.eval_freq > 0 (e.g. --set "
                             f"octarm.eval_freq={base.n_timesteps})")
        lb_path = None if args.leaderboard_config is None else \
            str(Path(args.leaderboard_config).resolve())
        space = load_space(args.space or base.algo)
        check_config(base, lb_path)
        lb = load_leaderboard(lb_path)
        task = choose_task(base, lb)
        allowed = ["return", "failure_rate", lb.tasks[task].rank_by]
        if args.metric not in allowed:
            raise UsageError(f"--metric {args.metric!r}: the trials' evaluation on {task} "
                             f"gives {allowed}")
        import yaml

        data = yaml.safe_load(Path(base.source).read_text())
        make_config = functools.partial(_trial_config, data, base.source, base.name, overrides,
                                        space)
        _check_space(make_config, space)
        out_root = args.out if args.out is not None else Path(DEFAULT_ROOT) / base.name
        backend.start()  # a cluster that cannot be joined: before the folder exists
    try:
        with user_input():
            folder = reserve_run_dir(out_root).resolve()
        update_latest(folder)
        higher = METRICS[args.metric].higher_is_better
        outputs = TuneOutputs(folder, space, args.metric, higher, args.trials, args.seed,
                              make_config, base, backend=backend.name)
        outputs.write()

        def make_job(number: int, values: dict[str, Any]) -> TrainJob:
            return TrainJob(number, make_config(values),
                            str(folder / TRIALS_DIR / trial_dir_name(number)), False, lb_path)

        print(f"tuning {base.name} ({base.algo}, {base.env_id}, {base.n_timesteps:,} steps per "
              f"trial): {args.trials} trial(s) over {[p.key for p in space.params]}, "
              f"{'maximizing' if higher else 'minimizing'} {args.metric}, on "
              f"{backend.describe()}; into {folder}", flush=True)
        share_reference(base, lb_path, folder, [], workers)  # the trials copy it (_run_trial)
        done = 0

        def on_trial(number: int, values: dict[str, Any], rec: dict[str, Any] | None,
                     why: str | None) -> float | None:
            nonlocal done
            from octarm_gym.apps.training_job import run_record

            run_dir = folder / TRIALS_DIR / trial_dir_name(number)
            if rec is None:
                rec = {**run_record(run_dir), "status": "failed", "error": why}
            value = objective_of(rec, args.metric)
            outputs.add(TrialRecord(number, values, rec, value))
            done += 1
            shown = "failed" if value is None else f"{args.metric} {value:.4g}"
            print(f"trial {number}: {rec.get('status')}, {shown}"
                  + (f" ({rec['error']})" if rec.get("error") else "")
                  + f" [{done}/{args.trials}]", flush=True)
            return value

        complete = True
        try:
            if backend.name == "ray":
                complete = run_ray_study(backend, space, args.trials, higher, args.seed,
                                         functools.partial(_run_trial, str(folder)), make_job,
                                         on_trial, folder, args.metric)
            else:
                complete = run_process_study(backend, space, args.trials, higher, args.seed,
                                             functools.partial(_run_trial, str(folder)),
                                             make_job, on_trial)
        except KeyboardInterrupt:
            complete = False
        complete = complete and len(outputs.records) == args.trials  # Ray Tune stopped early
    finally:
        backend.close()
    best = outputs.best()
    for r in top_rows(list(outputs.records.values()), higher):
        print(f"  trial {r.number}: {args.metric} {r.objective:.4g}  "
              + ", ".join(f"{k}={yaml_text(v)}" for k, v in r.params.items()), flush=True)
    if best is None:
        print(f"no trial finished with an evaluation; trial table in {folder / 'trials.csv'}",
              flush=True)
        return 130 if not complete else 1
    print(f"best: trial {best.number}, {args.metric} {best.objective:.4g}; config "
          f"{folder / 'best.yml'}, trial table {folder / 'trials.csv'}", flush=True)
    return 0 if complete else 130


def _run_trial(folder: str, job: Any) -> dict[str, Any]:
    """A trial's training (:func:`~octarm_gym.apps.training_job.train_job`), with the
    tuning's shared baseline reference copied into its run directory first."""
    from octarm_gym.apps.training_job import REFERENCE, train_job

    share = Path(folder) / REFERENCE
    target = Path(job.run_dir) / REFERENCE
    if share.is_file() and not target.exists():
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(share.read_bytes())
    return train_job(job)
