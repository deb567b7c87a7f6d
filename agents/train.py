"""Train an agent from a config into a run directory: glue over stable-baselines3.

``train(cfg, run_dir)`` builds the training env (:mod:`~octarm_gym.agents.training_env`) and
the SB3 algorithm, and runs ``learn`` with the callbacks of :mod:`~octarm_gym.agents.callbacks`
(crash-safe checkpoints, periodic evaluation, progress bar, stop on Ctrl-C) plus any the
caller passes (dependency injection: the apps layer passes an evaluator built on the
leaderboard's metrics). ``resume=True`` continues a run from its newest checkpoint: the
step count, the normalization statistics and, for off-policy algorithms, the replay buffer.
See :mod:`~octarm_gym.agents.run_dir` for what the run directory holds.
"""

from __future__ import annotations

import csv
import logging
import platform
import time
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from octarm_gym.agents.callbacks import (
    Evaluation,
    Evaluator,
    PeriodicCheckpoint,
    PeriodicEvaluation,
    RichProgress,
    StopOnSignal,
    TrainingStatus,
    sb3_evaluator,
    stop_on_signals,
)
from octarm_gym.agents.config import AgentConfig, load_agent_config
from octarm_gym.agents.interface import env_interface
from octarm_gym.agents.run_dir import MODEL, REPLAY, VECNORM, RunDir
from octarm_gym.files import atomic_write, atomic_write_text

__all__ = ["TrainResult", "train", "check_resumable", "RESUME_MAY_CHANGE"]

log = logging.getLogger(__name__)

# what a resumed run may change: the budget and the octarm block's bookkeeping
RESUME_MAY_CHANGE = ("n_timesteps", "octarm.checkpoint_freq", "octarm.keep_checkpoints",
                     "octarm.eval_freq", "octarm.eval_episodes", "octarm.tensorboard",
                     "octarm.log_interval", "octarm.torch_threads", "octarm.torch_mkldnn",
                     "octarm.device",
                     "octarm.description")


@dataclass
class TrainResult:
    """The outcome of :func:`train` (this session's numbers; ``run.json`` has the totals)."""

    run_dir: Path
    status: str  # "finished" | "interrupted"
    steps: int  # the run's step count now
    session_steps: int
    wall_seconds: float
    steps_per_second: float
    last_evaluation: Evaluation | None


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for pkg in ("octarm-gym", "stable_baselines3", "torch", "gymnasium", "numpy"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:  # pragma: no cover
            pass
    return out


def check_resumable(stored: AgentConfig, cfg: AgentConfig) -> None:
    """Raise a ValueError naming the keys ``cfg`` changes that a resume may not change."""
    ignore = [k.removeprefix("octarm.") for k in RESUME_MAY_CHANGE]
    diffs = stored.differences(cfg, ignore=ignore)
    if diffs:
        raise ValueError(f"--resume: the config differs from the run's own (its config.yml) "
                         f"in {diffs}; a resumed run may change only {list(RESUME_MAY_CHANGE)}")


def _resume_record(stored: AgentConfig, cfg: AgentConfig, step: int) -> dict[str, Any]:
    """What ``run.json`` keeps of one resume: the step, when, and the keys it changed."""
    return {"from_step": step, "at": datetime.now(timezone.utc).isoformat(),
            "changed": {k: {"from": a, "to": b} for k, (a, b) in stored.changes(cfg).items()}}


class _EvalLog:
    """``evaluations.csv`` (rows past a resumed step dropped) and ``best/``."""

    def __init__(self, run: RunDir, until: int | None, save_best) -> None:
        from octarm_gym.agents.logs import AppendingCSV

        self.csv = AppendingCSV(run.evaluations, until)
        self.save_best = save_best

    def __call__(self, step: int, ev: Evaluation, is_best: bool) -> None:
        ranks = {f"rank_{i}": r for i, r in enumerate(ev.rank)}
        self.csv.append({**ev.metrics, **ranks, "best": is_best}, step)
        if is_best:
            self.save_best()


def _previous_best(run: RunDir, until: int) -> tuple[float, ...] | None:
    """The best (lowest) rank among the evaluations up to step ``until``."""
    if not run.evaluations.is_file():
        return None
    ranks = []
    with run.evaluations.open(newline="") as fh:
        for row in csv.DictReader(fh):
            try:
                if float(row.get("step") or 0) > until:
                    continue
                keys = sorted((k for k in row if k.startswith("rank_")), key=lambda k: int(k[5:]))
                ranks.append(tuple(float(row[k]) if row[k] not in ("", None) else float("inf")
                                   for k in keys))
            except ValueError:
                continue
    return min(ranks) if ranks else None


def train(cfg: AgentConfig, run_dir: str | Path, *, resume: bool = False,
          evaluator: Evaluator | None = None, callbacks: Sequence[Any] = (),
          progress: bool = True, console: Any = None) -> TrainResult:
    """Train ``cfg`` into ``run_dir`` (see the module docstring).

    Args:
        cfg: a validated config (:func:`~octarm_gym.agents.config.load_agent_config`).
        run_dir: the run directory; a new run needs one without a run in it.
        resume: continue the run in ``run_dir``; ``cfg`` is the run's own saved config
            (``config.yml``), changed at most in :data:`RESUME_MAY_CHANGE`. The changes are
            written to ``config.yml`` and recorded in ``run.json`` (``resumes``: the step,
            the time, each changed key's old and new value).
        evaluator: scores the policy every ``octarm.eval_freq`` steps and at the end
            (default: :func:`~octarm_gym.agents.callbacks.sb3_evaluator`).
        callbacks: extra SB3 callbacks, run after the built-in ones.
        progress: show the progress bar.

    Raises ValueError before any training for a bad run directory, a config a resume may
    not change, or env kwargs the env rejects. Ctrl-C / SIGTERM stop at the next step with a
    checkpoint written (status ``interrupted``).
    """
    import torch
    from stable_baselines3.common.callbacks import CallbackList

    from octarm_gym.agents.logs import make_logger
    from octarm_gym.agents.policy import live_policy
    from octarm_gym.agents.training_env import find_vecnormalize, make_policy_env, make_training_env

    run = RunDir(run_dir)
    start_ckpt = None
    if resume:
        if not run.is_run():
            raise ValueError(f"--resume: {run.path} holds no run (no config.yml)")
        stored = load_agent_config(run.config)
        check_resumable(stored, cfg)
        run.clean_temporaries()
        start_ckpt = run.latest_checkpoint()
        if start_ckpt is None:
            log.warning("%s has no checkpoint yet: starting from step 0", run.path)
    elif run.is_run():
        raise ValueError(f"{run.path} holds a run already; pass --resume to continue it or "
                         f"choose another output folder")
    run.path.mkdir(parents=True, exist_ok=True)
    start_step = start_ckpt[0] if start_ckpt else 0

    # the env first: bad env kwargs fail here, before anything is written
    policy_env = make_policy_env(cfg)
    try:
        interface = env_interface(policy_env)
    finally:
        policy_env.close()
    threads_before = torch.get_num_threads()
    mkldnn_before = torch.backends.mkldnn.enabled
    torch.set_num_threads(int(cfg.run["torch_threads"]))
    torch.backends.mkldnn.enabled = bool(cfg.run["torch_mkldnn"])
    info = run.read_info() if resume else {}
    wall_before = float(info.get("wall_seconds", 0.0))
    eval_before = float(info.get("eval_seconds", 0.0))
    session_t0 = time.perf_counter()
    env = None
    try:
        # a resumed run reseeds with seed + step: new episodes, still reproducible
        seed = cfg.seed + start_step
        vecnorm_path = None
        if start_ckpt is not None and (start_ckpt[1] / VECNORM).is_file():
            vecnorm_path = str(start_ckpt[1] / VECNORM)
        env = make_training_env(cfg, seed=seed, normalizer_path=vecnorm_path)
        algo = cfg.algo_class()
        device = cfg.run["device"]
        if start_ckpt is not None:
            model = algo.load(start_ckpt[1] / MODEL, env=env, device=device)
            if cfg.off_policy and (start_ckpt[1] / REPLAY).is_file():
                model.load_replay_buffer(start_ckpt[1] / REPLAY)
            model.set_random_seed(seed)
        else:
            try:
                model = algo(cfg.hyperparams.get("policy", "MlpPolicy"), env, seed=cfg.seed,
                             device=device, verbose=0, **cfg.algo_kwargs())
            except (AssertionError, ValueError, TypeError) as exc:  # SB3's own checks
                raise ValueError(f"{cfg.algo} rejects the config: {exc}") from None
        tb = run.tensorboard if cfg.run["tensorboard"] else None
        model.set_logger(make_logger(run.metrics, tb, until=start_step if resume else None))
        atomic_write_text(run.config, cfg.to_yaml())
        if resume:  # the config it continues with is the run's own, changes recorded
            info["resumes"] = [*info.get("resumes", []),
                               _resume_record(stored, cfg, start_step)]
        info.update({
            "status": "running", "config": info.get("config") or cfg.name,
            "env_id": cfg.env_id, "algo": cfg.algo,
            "n_timesteps": cfg.n_timesteps, "steps": start_step, "interface": interface,
            "residual": None if cfg.residual is None else cfg.residual.to_dict(),
            "started": info.get("started") or datetime.now(timezone.utc).isoformat(),
            "resumed_from": start_step if resume else None,
            "wall_seconds": wall_before, "versions": _versions(), "host": platform.node(),
        })
        run.write_info(info)

        normalizer = find_vecnormalize(env)

        def save_into(folder: Path, with_buffer: bool) -> None:
            atomic_write(folder / MODEL, lambda tmp: model.save(tmp))
            if normalizer is not None:
                atomic_write(folder / VECNORM, lambda tmp: normalizer.save(str(tmp)))
            if with_buffer and cfg.off_policy:
                atomic_write(folder / REPLAY, lambda tmp: model.save_replay_buffer(tmp))

        def checkpoint(step: int) -> Path:
            path = run.write_checkpoint(step, lambda f: save_into(f, True),
                                        keep=int(cfg.run["keep_checkpoints"]))
            info.update(steps=step, wall_seconds=wall_before + time.perf_counter() - session_t0)
            run.write_info(info)
            return path

        status = TrainingStatus()
        cbs: list[Any] = [StopOnSignal(status),
                          PeriodicCheckpoint(int(cfg.run["checkpoint_freq"]), checkpoint)]
        evaluation = None
        if int(cfg.run["eval_freq"]) > 0:
            evaluator = evaluator or sb3_evaluator(cfg, int(cfg.run["eval_episodes"]))
            record = _EvalLog(run, start_step if resume else None,
                              lambda: run.write_best(lambda f: save_into(f, False)))
            evaluation = PeriodicEvaluation(
                int(cfg.run["eval_freq"]), evaluator,
                lambda e: live_policy(model, normalizer, cfg.residual, e), status, record)
            evaluation.best_rank = _previous_best(run, start_step) if resume else None
            cbs.append(evaluation)
        if progress:
            cbs.append(RichProgress(cfg.n_timesteps, status, console))
        cbs.extend(callbacks)
        remaining = cfg.n_timesteps - start_step
        learn_kwargs: dict[str, Any] = {}
        if cfg.run["log_interval"] is not None:
            learn_kwargs["log_interval"] = int(cfg.run["log_interval"])
        interrupted = False
        if remaining > 0:
            with stop_on_signals(status):
                try:
                    model.learn(remaining, callback=CallbackList(cbs),
                                reset_num_timesteps=start_ckpt is None, **learn_kwargs)
                except KeyboardInterrupt:  # a second Ctrl-C: quit, keep the last checkpoint
                    info.update(status="interrupted")
                    run.write_info(info)
                    raise
            interrupted = status.stop_requested
        steps = int(model.num_timesteps)
        last = checkpoint(steps)
        if not interrupted:
            if evaluation is not None and status.last_eval_step != steps:
                evaluation.evaluate_now()
            run.copy_final(last)
        session_wall = time.perf_counter() - session_t0
        session_steps = steps - start_step
        train_wall = wall_before + session_wall - eval_before - status.eval_seconds
        info.update(status="interrupted" if interrupted else "finished", steps=steps,
                    wall_seconds=wall_before + session_wall,
                    eval_seconds=eval_before + status.eval_seconds,
                    # env steps per second of training alone (evaluations left out)
                    steps_per_second=steps / max(train_wall, 1e-9),
                    session_steps_per_second=session_steps / max(session_wall, 1e-9),
                    finished=None if interrupted else datetime.now(timezone.utc).isoformat())
        if status.last_evaluation is not None:
            info["last_evaluation"] = {"step": status.last_eval_step,
                                       **status.last_evaluation.metrics}
        run.write_info(info)
        _plot_curve(run)
        return TrainResult(run.path, info["status"], steps, session_steps, session_wall,
                           session_steps / max(session_wall, 1e-9), status.last_evaluation)
    except BaseException as exc:
        if not isinstance(exc, (KeyboardInterrupt, ValueError)) and run.info.is_file():
            info.update(status="failed", error=f"{type(exc).__name__}: {exc}")
            run.write_info(info)
        raise
    finally:
        if env is not None:
            env.close()
        torch.set_num_threads(threads_before)
        torch.backends.mkldnn.enabled = mkldnn_before


def _plot_curve(run: RunDir) -> None:
    try:
        from octarm_gym.agents.curves import plot_training_curve

        plot_training_curve(run.path)
    except Exception as exc:  # a plot must never lose a finished run
        log.warning("training curve not written: %s", exc)
