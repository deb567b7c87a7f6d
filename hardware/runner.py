"""Deploying a policy on the rig: pre-flight, dry run, ramp-in, run, vent, timing report.

:func:`run_policy` drives an :class:`~octarm_gym.hardware.env.OctArmEnv` with any callable
``act(observation) -> action`` (a baseline's or a trained policy's ``predict``):

0. warm-up: the policy runs on an example observation (no contact with the rig), so that
   its first real call (JIT compilation, caches, torch start-up) meets the deadline;
1. pre-flight: :meth:`OctArmEnv.reset` checks the link, the bridge and the state; then the
   policy runs for ``preflight_s`` seconds with its outputs suppressed (HOLD), and every
   output must have the action's shape and be finite;
2. the run: a new reset (state check again), the supervisor's ramp-in, ``duration_s``
   seconds (or the task's episode) unless the supervisor trips;
3. always: vent and close the log (also on Ctrl-C or an exception).

It returns what the leaderboard's metrics need (``infos``, ``rewards``, ``actions``) plus
the loop timing (:func:`loop_timing`) and the safety counters.
"""

from __future__ import annotations

import gc
import logging
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from octarm_gym.hardware.env import OctArmEnv, PreflightError

logger = logging.getLogger(__name__)
PERCENTILES = (50, 90, 99, 99.9)
WARMUP_CALLS = 3
SWITCH_INTERVAL_S = 1e-4  # the GIL switch interval while a real-time loop runs
PROGRESS_HZ = 10  # progress callbacks per second of run time at most
MAX_MISSED_PREFLIGHT = 0.05  # the pre-flight refuses a host missing more of its deadlines


def loop_timing(ticks: list[float] | np.ndarray, period: float,
                late: list[float] | np.ndarray | None = None) -> dict[str, Any]:
    """Achieved rate [Hz], period and jitter (period - nominal) percentiles [ms] of
    ``|jitter|``, and the deadlines missed, from the tick times ``ticks`` [s]."""
    t = np.asarray(ticks, float)
    out: dict[str, Any] = {"nominal_hz": 1.0 / period, "ticks": int(t.size),
                           "missed_deadlines": int(np.sum(late)) if late is not None else 0}
    if t.size < 2:
        return out
    periods = np.diff(t)
    jitter = np.abs(periods - period) * 1e3
    out["achieved_hz"] = float((t.size - 1) / (t[-1] - t[0])) if t[-1] > t[0] else float("nan")
    out["period_ms_mean"] = float(periods.mean() * 1e3)
    out["period_ms_max"] = float(periods.max() * 1e3)
    for p in PERCENTILES:
        out[f"jitter_ms_p{p:g}"] = float(np.percentile(jitter, p))
    out["jitter_ms_max"] = float(jitter.max())
    out["overruns"] = int(np.sum(periods > 1.5 * period))
    return out


@dataclass
class DeployResult:
    """What a run left behind (``infos``/``rewards``/``actions`` of the run proper)."""

    infos: list[dict[str, Any]] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)
    terminated: bool = False
    reason: str | None = None
    interrupted: bool = False
    preflight_steps: int = 0
    timing: dict[str, Any] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def steps(self) -> int:
        return len(self.infos)


def _check_action(a: Any, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.shape != shape:
        raise PreflightError(f"pre-flight: the policy's action has shape {arr.shape}, the task "
                             f"needs {shape}")
    if not np.all(np.isfinite(arr)):
        raise PreflightError("pre-flight: the policy's output is not finite")
    return arr


@contextmanager
def quiet_interpreter(enabled: bool = True, switch_s: float = SWITCH_INTERVAL_S) -> Iterator[None]:
    """The interpreter's part of a real-time loop: no cyclic garbage collection (a gen-2
    pass over a large heap stalls for tens of ms; the objects alive at the start are frozen
    out of it and collection resumes afterwards), and a short GIL switch interval, so that
    the loop, woken from its wait, takes the GIL from the log writer or a progress bar
    within ``switch_s`` rather than the default 5 ms."""
    if not enabled:
        yield
        return
    was_enabled, switch = gc.isenabled(), sys.getswitchinterval()
    gc.collect()
    gc.freeze()
    gc.disable()
    sys.setswitchinterval(switch_s)
    try:
        yield
    finally:
        sys.setswitchinterval(switch)
        gc.unfreeze()
        if was_enabled:
            gc.enable()


def _host_report(env: OctArmEnv, n: int, threshold: float = 0.0) -> str:
    """Why this host cannot keep the loop's deadlines (its load and the knobs), measured
    over the last ``n`` periods; empty when it missed at most ``threshold`` of them or the
    clock is virtual."""
    if env.clock.virtual or n <= 0:
        return ""
    late = env.timing["late"][-n:]
    missed = int(np.sum(late))
    if missed <= threshold * len(late):
        return ""
    ticks = np.asarray(env.timing["tick"][-n:])
    worst = float(np.diff(ticks).max() * 1e3) if ticks.size > 1 else float("nan")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"this host missed {missed} of {len(late)} deadlines at {env.control_hz} Hz "
            f"(worst period {worst:.1f} ms; load average {load:.1f} on {os.cpu_count()} "
            f"cores): stop other work, run with --realtime (SCHED_FIFO) or a lower --rate")


def run_policy(env: OctArmEnv, act: Callable[[np.ndarray], Any], duration_s: float | None = None,
               dry_run: bool = False, preflight_s: float | None = None,
               reset_policy: Callable[[], None] | None = None,
               progress: Callable[[int, int], None] | None = None,
               quiet: bool = True) -> DeployResult:
    """Pre-flight, then run ``act`` on ``env`` (see the module docstring); ``env`` is closed
    (vented) on return. ``quiet``: a real-clock loop runs under :func:`quiet_interpreter`
    (False only to measure what it buys). A Ctrl-C ends the run early (``interrupted``); other exceptions
    propagate after the vent."""
    result = DeployResult()
    n_pre = int(round((env.cal.run.preflight_s if preflight_s is None else preflight_s)
                      * env.control_hz))
    seconds = env.episode_seconds if duration_s is None else float(duration_s)
    n_run = max(1, int(round(seconds * env.control_hz)))
    reason = "completed"
    every = max(1, env.control_hz // PROGRESS_HZ)
    try:
        with quiet_interpreter(quiet and not env.clock.virtual):
            reason = _run(env, act, result, n_pre, n_run, dry_run, reset_policy, progress,
                          every)
    except KeyboardInterrupt:
        result.interrupted = True
        reason = "KeyboardInterrupt"
        logger.warning("interrupted: venting")
        env.vent(reason)
    except BaseException as exc:
        env.vent(f"{type(exc).__name__}: {exc}")
        raise
    finally:
        result.counts = dict(env.counts)
    env.close(reason)
    if not result.timing and env.timing["tick"]:
        result.timing = loop_timing(env.timing["tick"], env.control_dt, env.timing["late"])
    return result


def _run(env: OctArmEnv, act: Callable[[np.ndarray], Any], result: DeployResult, n_pre: int,
         n_run: int, dry_run: bool, reset_policy: Callable[[], None] | None,
         progress: Callable[[int, int], None] | None, every: int) -> str:
    """Warm-up, pre-flight and the run proper (see the module docstring); the end reason."""
    reason = "completed"
    example = env.example_observation()
    for _ in range(WARMUP_CALLS):  # compile/load the policy's code before the deadlines
        act(example)
    if reset_policy is not None:
        reset_policy()
    obs, _ = env.reset(options={"dry_run": True})
    for _ in range(n_pre):
        a = _check_action(act(obs), env.action_space.shape)
        obs, _, terminated, _, info = env.step(a)
        result.preflight_steps += 1
        if terminated:
            reason = info["termination_reason"]
            host = _host_report(env, result.preflight_steps)
            raise PreflightError(f"pre-flight dry run: {reason}"
                                 + (f"; {host}" if host and "watchdog" in reason else ""))
    if n_pre:
        host = _host_report(env, n_pre, MAX_MISSED_PREFLIGHT)
        if host:
            raise PreflightError(f"pre-flight dry run: {host}")
        logger.info("pre-flight passed: %d dry-run steps", n_pre)
    if reset_policy is not None:
        reset_policy()
    obs, _ = env.reset(options={"dry_run": dry_run})
    start = len(env.timing["tick"])
    for i in range(n_run):
        a = np.asarray(act(obs), dtype=float)
        obs, r, terminated, truncated, info = env.step(a)
        result.infos.append(info)
        result.rewards.append(r)
        result.actions.append(a)
        if progress is not None and ((i + 1) % every == 0 or i + 1 == n_run):
            progress(i + 1, n_run)
        if terminated:
            result.terminated = True
            result.reason = info.get("termination_reason")
            reason = f"terminated: {result.reason}"
            break
    result.timing = loop_timing(env.timing["tick"][start:], env.control_dt,
                                env.timing["late"][start:])
    return reason


__all__ = ["PERCENTILES", "loop_timing", "DeployResult", "run_policy"]
