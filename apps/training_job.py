"""One training of an agent config with the leaderboard's evaluation: the job behind
``octarm train`` (one run, or one per seed of a seed group) and each trial of ``octarm tune``.

:func:`train_run` trains into a run directory with the leaderboard's evaluator
(:class:`~octarm_gym.apps.leaderboard.training_eval.LeaderboardEvaluator`) when
``octarm.eval_freq`` > 0; :class:`TrainJob` and :func:`train_job` are the picklable form a
worker process or a Ray task runs; :func:`share_reference` computes the baselines' reference
once for a group of jobs.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["REFERENCE", "TrainJob", "check_config", "load_leaderboard", "run_record",
           "share_reference", "train_job", "train_run"]

REFERENCE = "reference.json"


def check_config(cfg: Any, leaderboard_config: str | None) -> None:
    """Everything a training checks before it starts: the env kwargs and the evaluation
    task (ValueError)."""
    from octarm_gym.agents.training_env import make_policy_env

    make_policy_env(cfg).close()  # bad env_kwargs: an error now, not after the set-up
    if int(cfg.run["eval_freq"]) > 0:
        from octarm_gym.apps.leaderboard.training_eval import choose_task

        choose_task(cfg, load_leaderboard(leaderboard_config))  # a bad task: now


def train_run(cfg: Any, run_dir: Path, *, resume: bool = False,
              leaderboard_config: str | None = None, progress: bool = True,
              console: Any = None, announce: bool = True) -> Any:
    """Train ``cfg`` into ``run_dir`` with the leaderboard's evaluator (when
    ``octarm.eval_freq`` > 0; its baseline reference cached in ``run_dir/reference.json``);
    the :class:`~octarm_gym.agents.train.TrainResult`. ``announce``: print what it does."""
    from octarm_gym.agents.train import train

    evaluator = None
    if int(cfg.run["eval_freq"]) > 0:
        from octarm_gym.apps.leaderboard.training_eval import LeaderboardEvaluator

        evaluator = LeaderboardEvaluator(cfg, leaderboard_config,
                                         cache=Path(run_dir) / REFERENCE)
        if announce:
            print(f"evaluating every {cfg.run['eval_freq']:,} steps on {evaluator.task}/"
                  f"{evaluator.scenario} ({cfg.run['eval_episodes']} validation seeds), "
                  f"strongest baseline {evaluator.reference_name}: {evaluator.rank_by} "
                  f"{evaluator.reference.get(evaluator.rank_by, float('nan')):.4g}",
                  flush=True)
    return train(cfg, run_dir, resume=resume, evaluator=evaluator, progress=progress,
                 console=console)


def load_leaderboard(path: str | None) -> Any:
    """The leaderboard config (None: the packaged one) with the default registry."""
    from octarm_gym.apps.leaderboard.config import load_config
    from octarm_gym.apps.leaderboard.policies import default_registry

    return load_config(path, default_registry())


@dataclass(frozen=True)
class TrainJob:
    """One training of a seed group or a tuning trial (picklable: shipped to a worker
    process or a Ray task)."""

    key: int  # the seed of a seed group, the number of a trial
    cfg: Any  # the AgentConfig to train
    run_dir: str  # absolute: a Ray worker may run elsewhere
    resume: bool = False
    leaderboard_config: str | None = None


def run_record(run_dir: str | Path, result: Any = None) -> dict[str, Any]:
    """What a seed group's summary keeps of one run: from its ``run.json`` (status, steps,
    wall seconds, the last evaluation's metrics)."""
    from octarm_gym.agents.run_dir import RunDir

    try:
        info = RunDir(run_dir).read_info()
    except ValueError:
        info = {}
    rec: dict[str, Any] = {"status": info.get("status", "not started"),
                           "steps": info.get("steps", 0),
                           "wall_seconds": info.get("wall_seconds"),
                           "steps_per_second": info.get("steps_per_second")}
    if result is not None:
        rec["status"] = result.status
    final = info.get("last_evaluation")
    if final:
        rec["final_evaluation"] = {k: v for k, v in final.items() if k != "step"}
        rec["evaluated_at_step"] = final.get("step")
    if info.get("error"):
        rec["error"] = info["error"]
    return rec


def train_job(job: TrainJob) -> dict[str, Any]:
    """Run one job's training (:func:`train_run`); its :func:`run_record`."""
    result = train_run(job.cfg, Path(job.run_dir), resume=job.resume,
                       leaderboard_config=job.leaderboard_config, progress=False,
                       announce=False)
    return run_record(job.run_dir, result)


def share_reference(cfg: Any, lb: str | None, group: Path, jobs: list[TrainJob],
                    workers: int | None = None) -> None:
    """The baselines' reference of the evaluation, computed once for the group (or tuning)
    and copied into each job's run directory (the trainings read it instead of recomputing
    it); prints what the evaluation is. ``workers``: processes for the baselines' episodes
    (None: the leaderboard's default; 1: in this process)."""
    if int(cfg.run["eval_freq"]) <= 0:
        return
    from octarm_gym.apps.leaderboard.training_eval import LeaderboardEvaluator

    ev = LeaderboardEvaluator(cfg, lb, cache=group / REFERENCE, workers=workers)
    print(f"evaluating every {cfg.run['eval_freq']:,} steps on {ev.task}/{ev.scenario} "
          f"({cfg.run['eval_episodes']} validation seeds), strongest baseline "
          f"{ev.reference_name}: {ev.rank_by} "
          f"{ev.reference.get(ev.rank_by, float('nan')):.4g}", flush=True)
    if not (group / REFERENCE).is_file():
        return
    for job in jobs:
        target = Path(job.run_dir) / REFERENCE
        if not target.is_file():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(group / REFERENCE, target)
