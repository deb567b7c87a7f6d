"""The stable-baselines3 callbacks of a training run (glue; SB3 drives them).

- :class:`PeriodicCheckpoint`: every ``checkpoint_freq`` env steps, calls the runner's
  crash-safe save (model, normalization statistics, replay buffer).
- :class:`StopOnSignal`: SIGINT/SIGTERM end training at the next step (then the runner
  writes a checkpoint); a second Ctrl-C interrupts at once.
- :class:`PeriodicEvaluation`: every ``eval_freq`` env steps, an injected evaluator scores
  the current policy (:data:`Evaluator`); the scores go to the logger (TensorBoard, metrics
  CSV) under ``eval/``, to ``evaluations.csv``, to the progress bar, and the best so far
  is kept in ``best/``. The apps layer injects the leaderboard's metrics here;
  :func:`sb3_evaluator` is the stand-alone default (SB3's ``evaluate_policy``).
- :class:`RichProgress`: a progress bar with env steps/s and the latest evaluation.
"""

from __future__ import annotations

import logging
import math
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

__all__ = ["Evaluation", "Evaluator", "TrainingStatus", "PeriodicCheckpoint", "StopOnSignal",
           "PeriodicEvaluation", "RichProgress", "sb3_evaluator", "stop_on_signals"]

log = logging.getLogger(__name__)


@dataclass
class Evaluation:
    """One evaluation of the current policy.

    ``metrics``: named numbers (logged as ``eval/<name>``); ``rank``: lower is better (the
    best evaluation's model is kept); ``summary``: one line for the progress bar and the log.
    """

    metrics: dict[str, float]
    rank: tuple[float, ...]
    summary: str = ""


# evaluate(make_policy) -> Evaluation, where make_policy(env) -> a policy with predict/reset
# acting with the model as it is now (normalization frozen, residual baseline built for env)
Evaluator = Callable[[Callable[[Any], Any]], Evaluation]


@dataclass
class TrainingStatus:
    """What the callbacks share: the stop flag and the latest evaluation."""

    stop_requested: bool = False
    signal_name: str | None = None
    last_evaluation: Evaluation | None = None
    last_eval_step: int | None = None
    eval_seconds: float = 0.0  # wall time spent in evaluations (this session)
    evaluations: list[tuple[int, Evaluation]] = field(default_factory=list)


class PeriodicCheckpoint(BaseCallback):
    """Call ``save(num_timesteps)`` each time the step count passes a multiple of ``freq``."""

    def __init__(self, freq: int, save: Callable[[int], None]) -> None:
        super().__init__()
        self.freq = int(freq)
        self.save = save
        self._next: int | None = None

    def _on_training_start(self) -> None:
        self._next = (self.num_timesteps // self.freq + 1) * self.freq

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self.save(self.num_timesteps)
            self._next = (self.num_timesteps // self.freq + 1) * self.freq
        return True


class StopOnSignal(BaseCallback):
    """Return False (SB3 then ends ``learn``) once ``status.stop_requested`` is set."""

    def __init__(self, status: TrainingStatus) -> None:
        super().__init__()
        self.status = status

    def _on_step(self) -> bool:
        return not self.status.stop_requested


@contextmanager
def stop_on_signals(status: TrainingStatus) -> Iterator[TrainingStatus]:
    """While inside: the first SIGINT/SIGTERM sets ``status.stop_requested``; a second
    SIGINT raises KeyboardInterrupt. Outside the main thread, nothing is installed."""
    if threading.current_thread() is not threading.main_thread():
        yield status
        return
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def handler(signum: int, frame: Any) -> None:
        if status.stop_requested and signum == signal.SIGINT:
            raise KeyboardInterrupt
        status.stop_requested = True
        status.signal_name = signal.Signals(signum).name
        log.warning("%s: stopping after this step and writing a checkpoint (Ctrl-C again "
                    "to quit at once)", status.signal_name)

    for s in previous:
        signal.signal(s, handler)
    try:
        yield status
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


class PeriodicEvaluation(BaseCallback):
    """Evaluate every ``freq`` env steps with ``evaluator`` (see :data:`Evaluator`).

    ``make_policy(env)`` builds the policy acting with the current model; ``record(step,
    evaluation, is_best)`` persists an evaluation (the runner's: ``evaluations.csv`` and
    ``best/``).
    """

    def __init__(self, freq: int, evaluator: Evaluator, make_policy: Callable[[Any], Any],
                 status: TrainingStatus,
                 record: Callable[[int, Evaluation, bool], None] | None = None) -> None:
        super().__init__()
        self.freq = int(freq)
        self.evaluator = evaluator
        self.make_policy = make_policy
        self.status = status
        self.record = record
        self.best_rank: tuple[float, ...] | None = None
        self._next: int | None = None

    def _on_training_start(self) -> None:
        self._next = (self.num_timesteps // self.freq + 1) * self.freq

    def evaluate_now(self) -> Evaluation:
        """Evaluate at the current step (also called by the runner at the end)."""
        step = self.model.num_timesteps
        t0 = time.perf_counter()
        ev = self.evaluator(self.make_policy)
        seconds = time.perf_counter() - t0
        self.status.eval_seconds += seconds
        for k, v in ev.metrics.items():
            self.logger.record(f"eval/{k}", v)
        self.logger.record("eval/seconds", seconds)
        self.logger.dump(step)
        is_best = self.best_rank is None or tuple(ev.rank) < self.best_rank
        if is_best:
            self.best_rank = tuple(ev.rank)
        self.status.last_evaluation = ev
        self.status.last_eval_step = step
        self.status.evaluations.append((step, ev))
        if self.record is not None:
            self.record(step, ev, is_best)
        log.info("step %d: %s (%.1f s)%s", step, ev.summary, seconds, " best" if is_best else "")
        return ev

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self.evaluate_now()
            self._next = (self.num_timesteps // self.freq + 1) * self.freq
        return True


class RichProgress(BaseCallback):
    """A rich progress bar over the run's total steps: env steps/s, ETA, latest evaluation."""

    def __init__(self, total: int, status: TrainingStatus, console: Any = None,
                 refresh_seconds: float = 0.5) -> None:
        super().__init__()
        self.total = int(total)
        self.status = status
        self.console = console
        self.refresh_seconds = refresh_seconds
        self._progress: Any = None
        self._task: Any = None
        self._t0 = 0.0
        self._s0 = 0
        self._last = 0.0

    def _on_training_start(self) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._progress = Progress(
            TextColumn("[bold]train"), BarColumn(), MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("eta"),
            TimeRemainingColumn(), TextColumn("{task.fields[eval]}"),
            console=self.console or Console(stderr=True), transient=False)
        self._progress.start()
        self._task = self._progress.add_task("train", total=self.total,
                                             completed=self.num_timesteps, rate="", eval="")
        self._t0 = time.perf_counter()
        self._s0 = self.num_timesteps

    def _on_step(self) -> bool:
        now = time.perf_counter()
        if now - self._last >= self.refresh_seconds:
            self._last = now
            self._refresh(now)
        return True

    def _refresh(self, now: float) -> None:
        dt = max(now - self._t0, 1e-9)
        rate = (self.num_timesteps - self._s0) / dt
        ev = self.status.last_evaluation
        self._progress.update(self._task, completed=self.num_timesteps,
                              rate=f"{rate:,.0f} steps/s",
                              eval=f"eval: {ev.summary}" if ev is not None else "")

    def _on_training_end(self) -> None:
        if self._progress is not None:
            self._refresh(time.perf_counter())
            self._progress.stop()
            self._progress = None


def sb3_evaluator(cfg: Any, episodes: int, seed: int = 1_000_000) -> Evaluator:
    """A stand-alone evaluator: ``episodes`` episodes of the config's env (sub-env ``i``
    seeded ``seed + i``) through SB3's ``evaluate_policy``; rank = -mean return."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import VecMonitor

    from octarm_gym.agents.training_env import make_policy_env
    from octarm_gym.agents.vec_env import make_sb3_vec_env

    def evaluate(make_policy: Callable[[Any], Any]) -> Evaluation:
        env = make_policy_env(cfg)
        try:
            policy = make_policy(env)
        finally:
            env.close()
        venv = VecMonitor(make_sb3_vec_env(cfg.env_id, episodes, seed, **cfg.env_kwargs))
        try:
            policy.reset()
            returns, lengths = evaluate_policy(policy, venv, n_eval_episodes=episodes,
                                               deterministic=True, return_episode_rewards=True,
                                               warn=False)
        finally:
            venv.close()
        mean = float(np.mean(returns))
        return Evaluation({"return": mean, "return_std": float(np.std(returns)),
                           "episode_length": float(np.mean(lengths))},
                          (-mean if math.isfinite(mean) else math.inf,),
                          f"return {mean:.4g}")

    return evaluate
