"""Episode metrics and their aggregation over episodes: the one metrics module of the package.

Everything is computed from what an episode leaves behind: the per-step ``info`` dicts of
``env.step`` (keys of docs/INTERFACES.md), the rewards, the actions, and the env's
``control_dt`` and ``action_scale``. Nothing here knows about envs, policies or files, so
``octarm leaderboard`` and a later ``octarm evaluate`` share it.

Per-episode metrics (:func:`episode_metrics`), all floats unless noted:

=========================== ======== =====================================================
name                        unit     definition (over the T steps of the episode)
=========================== ======== =====================================================
return                      -        sum of rewards
steps                       -        number of control steps T (int)
seconds                     s        T * control_dt
failed                      -        bool: terminated with a ``termination_reason``
                                     (diverged, left the limits): an arm failure
failure_reason              -        the reason string, or None
status                      -        ``ok``, ``failed`` (an arm failure) or ``error`` (the
                                     policy or the env raised: not an arm failure)
error                       -        the exception's text (status ``error``), or None
nonfinite_actions           -        steps with ``info["action_nonfinite"]``: the action had
                                     a NaN or infinite component (the env applies NaN as
                                     0, inf as the bound) (int)
control_effort              SI       RMS of ``info["tau"]`` over steps and components
control_effort_normalized   -        RMS of ``info["tau"] / action_scale``
chattering                  1/s      total variation of the actions per second, averaged
                                     over the action components:
                                     ``sum_t sum_j |a_tj - a_(t-1)j| / (n_a * T * dt)``
saturation_rate             -        fraction of steps with ``info["action_clipped"]``
rms_config_error            m, 1/m   tracking: RMS of ``info["config_error"]`` (all six
                                     components, lengths in m and curvatures in 1/m)
max_config_error            m, 1/m   tracking: max of ``|config_error|``
rms_length_error            m        tracking: RMS of the length components (even indices)
rms_curvature_error         1/m      tracking: RMS of the curvature components (odd indices)
rms_tip_drift               m        self-motion: RMS of ``info["tip_drift"]``
max_tip_drift               m        self-motion: max of ``info["tip_drift"]``
final_shape_error           -        self-motion: ``info["shape_error"]`` at the last step
rms_e1, rms_e2              m        teleop: RMS over time of ``||info["e1"]||``, ``||e2||``
min_beta                    -        teleop: minimum of ``info["beta"]``
rms_tip_error               m        reach: RMS of ``info["tip_error"]``
final_tip_error             m        reach: ``info["tip_error"]`` at the last step
min_clearance               m        reach: minimum of ``info["clearance"]`` (inf: no
                                     obstacles)
solve_time_p50, _p99        ms       a policy with ``solve_times`` (seconds per solve, e.g.
                                     ``mpc``): their median and 99th percentile
=========================== ======== =====================================================

Aggregation over episodes (:func:`aggregate`, :func:`summarize`): mean, standard deviation
(``ddof=0``, as stable-baselines3's ``evaluate_policy``), and a seeded percentile-bootstrap
confidence interval of the mean when there are at least ``min_episodes`` finite values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from octarm_gym.envs.config import TASKS
from octarm_gym.envs.tasks import TASK_SPECS


@dataclass(frozen=True)
class MetricInfo:
    """Description of one scalar metric: label, unit and which direction is better."""

    label: str
    unit: str
    higher_is_better: bool = False


METRICS: dict[str, MetricInfo] = {
    "return": MetricInfo("episode return", "-", higher_is_better=True),
    "control_effort": MetricInfo("control effort (RMS tau)", "SI"),
    "control_effort_normalized": MetricInfo("control effort / action scale (RMS)", "-"),
    "chattering": MetricInfo("chattering (action total variation per s)", "1/s"),
    "saturation_rate": MetricInfo("fraction of clipped actions", "-"),
    "failure_rate": MetricInfo("failure rate", "-"),
    "rms_config_error": MetricInfo("RMS configuration error", "m, 1/m"),
    "max_config_error": MetricInfo("max configuration error", "m, 1/m"),
    "rms_length_error": MetricInfo("RMS length error", "m"),
    "rms_curvature_error": MetricInfo("RMS curvature error", "1/m"),
    "rms_tip_drift": MetricInfo("RMS tip drift", "m"),
    "max_tip_drift": MetricInfo("max tip drift", "m"),
    "final_shape_error": MetricInfo("final shape-goal error", "-"),
    "rms_e1": MetricInfo("RMS e1 (master tracking)", "m"),
    "rms_e2": MetricInfo("RMS e2 (master-slave)", "m"),
    "min_beta": MetricInfo("minimum beta", "-", higher_is_better=True),
    "rms_tip_error": MetricInfo("RMS tip error", "m"),
    "final_tip_error": MetricInfo("final tip error", "m"),
    "min_clearance": MetricInfo("minimum obstacle clearance", "m", higher_is_better=True),
    "solve_time_p50": MetricInfo("solve time per step, median", "ms"),
    "solve_time_p99": MetricInfo("solve time per step, 99th percentile", "ms"),
}
# reported for the policies that record their solve times (``policy.solve_times``)
SOLVE_TIME_METRICS = ("solve_time_p50", "solve_time_p99")

COMMON_METRICS = ("return", "control_effort", "control_effort_normalized", "chattering",
                  "saturation_rate")
# per task family, from the task table (envs/tasks.py): its own metrics, the few the tables
# show (besides return, failure rate and episodes), the label of the per-step signal whose
# curve the report plots and whose RMS is the task's main error, and the config_error layout
TASK_METRICS: dict[str, tuple[str, ...]] = {s.family: s.metrics for s in TASK_SPECS}
KEY_METRICS: dict[str, tuple[str, ...]] = {s.family: s.key_metrics for s in TASK_SPECS}
ERROR_SIGNAL_LABEL: dict[str, str] = {s.family: s.error_label for s in TASK_SPECS}
_DOFS_PER_SECTION = {s.family: s.dofs_per_section for s in TASK_SPECS if s.dofs_per_section}


def _check_task(task: str) -> None:
    if task not in TASKS:
        raise ValueError(f"unknown task family {task!r}; valid ones are {list(TASKS)}")


def metric_names(task: str) -> tuple[str, ...]:
    """The scalar metrics :func:`episode_metrics` returns for a task family, in order."""
    _check_task(task)
    return COMMON_METRICS + TASK_METRICS[task]


def _stack(infos: Sequence[Mapping[str, Any]], key: str) -> np.ndarray:
    """``info[key]`` of every step as a float array ``(T, ...)``; a KeyError names the key."""
    try:
        values = [info[key] for info in infos]
    except KeyError:
        raise KeyError(f"an info dict lacks the key {key!r} the metrics need") from None
    return np.asarray(values, dtype=float)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else math.nan


def _max(x: np.ndarray) -> float:
    return float(np.max(x)) if x.size else math.nan


def error_signal(task: str, infos: Sequence[Mapping[str, Any]]) -> np.ndarray:
    """The task's per-step error ``(T,)``: its RMS over time is the task's main error metric.

    tracking: RMS over the components of ``config_error``; self-motion: ``tip_drift``;
    teleop: ``||e2||``.
    """
    _check_task(task)
    if not infos:
        return np.zeros(0)
    if task in _DOFS_PER_SECTION:
        e = _stack(infos, "config_error").reshape(len(infos), -1)
        return np.sqrt(np.mean(e**2, axis=1))
    if task == "self_motion":
        return _stack(infos, "tip_drift").reshape(len(infos))
    if task == "reach":
        return _stack(infos, "tip_error").reshape(len(infos))
    e2 = _stack(infos, "e2").reshape(len(infos), -1)
    return np.linalg.norm(e2, axis=1)


def chattering_index(actions: np.ndarray | Sequence, control_dt: float) -> float:
    """Total variation of the actions per second, averaged over components.

    ``sum_t sum_j |a_tj - a_(t-1)j| / (n_a * T * control_dt)`` for ``actions`` of shape
    ``(T, n_a)`` (or ``(T,)``). An alternating +-1 signal gives ``2 (T - 1) / (T dt)``.
    """
    a = np.asarray(actions, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    a = a.reshape(a.shape[0], -1)
    if a.shape[0] < 2:
        return 0.0
    if not control_dt > 0:
        raise ValueError(f"control_dt must be > 0, got {control_dt}")
    tv = np.abs(np.diff(a, axis=0)).sum()
    return float(tv / (a.shape[1] * a.shape[0] * control_dt))


def failure_of(infos: Sequence[Mapping[str, Any]], terminated: bool) -> tuple[bool, str | None]:
    """``(failed, reason)``: termination with a ``termination_reason`` (an arm failure)."""
    if terminated and infos:
        reason = infos[-1].get("termination_reason")
        if reason:
            return True, str(reason)
    return False, None


def failure_kind(reason: str | None) -> str | None:
    """The class of a failure reason: the text before the first colon ('diverged', ...)."""
    if not reason:
        return None
    return reason.split(":", 1)[0].strip()


def episode_metrics(
    task: str,
    infos: Sequence[Mapping[str, Any]],
    rewards: Sequence[float] | np.ndarray,
    actions: Sequence | np.ndarray,
    control_dt: float,
    action_scale: np.ndarray | Sequence[float] | float | None = None,
    terminated: bool = False,
    error: str | None = None,
) -> dict[str, Any]:
    """Metrics of one episode (see the module docstring for the definitions).

    Args:
        task: the env's task family, one of ``TASKS``.
        infos: the ``info`` dict of every ``env.step`` call, in order (length T).
        rewards: the T rewards.
        actions: the T actions ``(T, n_a)`` as given to ``env.step``.
        control_dt: seconds per control step.
        action_scale: physical units per action unit ``(n_a,)``; None leaves
            ``control_effort_normalized`` NaN.
        terminated: whether the episode ended by termination (not truncation).
        error: the text of an exception that ended the episode, if any: status ``error``,
            which is not an arm failure (``failed`` False).

    Returns:
        A dict of the names in :func:`metric_names` (NaN where there are no steps), plus
        ``steps``, ``seconds``, ``failed``, ``failure_reason``, ``status``, ``error``,
        ``nonfinite_actions``.
    """
    _check_task(task)
    r = np.asarray(rewards, dtype=float).reshape(-1)
    n = len(infos)
    if r.shape[0] != n:
        raise ValueError(f"got {r.shape[0]} rewards for {n} info dicts")
    failed, reason = failure_of(infos, terminated) if error is None else (False, None)
    out: dict[str, Any] = {
        "return": float(r.sum()),
        "steps": n,
        "seconds": float(n * control_dt),
        "failed": failed,
        "failure_reason": reason,
        "status": "error" if error is not None else "failed" if failed else "ok",
        "error": error,
        "nonfinite_actions": sum(bool(np.any(info.get("action_nonfinite", False)))
                                 for info in infos),
    }
    if n:
        tau = _stack(infos, "tau").reshape(n, -1)
        out["control_effort"] = _rms(tau)
        if action_scale is not None:
            scale = np.broadcast_to(np.asarray(action_scale, dtype=float), tau.shape[1:])
            out["control_effort_normalized"] = _rms(tau / scale)
        else:
            out["control_effort_normalized"] = math.nan
        out["chattering"] = chattering_index(np.asarray(actions, dtype=float).reshape(n, -1),
                                             control_dt)
        clipped = [bool(info.get("action_clipped", False)) for info in infos]
        out["saturation_rate"] = float(np.mean(clipped))
    else:
        for name in COMMON_METRICS[1:]:
            out[name] = math.nan
    if task in _DOFS_PER_SECTION:
        per = _DOFS_PER_SECTION[task]
        e = _stack(infos, "config_error").reshape(n, -1) if n else np.zeros((0, 3 * per))
        out["rms_config_error"] = _rms(e)
        out["max_config_error"] = _max(np.abs(e))
        is_length = np.arange(e.shape[1]) % per == 0
        out["rms_length_error"] = _rms(e[:, is_length])
        out["rms_curvature_error"] = _rms(e[:, ~is_length])
    elif task == "self_motion":
        drift = _stack(infos, "tip_drift").reshape(n) if n else np.zeros(0)
        out["rms_tip_drift"] = _rms(drift)
        out["max_tip_drift"] = _max(drift)
        out["final_shape_error"] = float(infos[-1]["shape_error"]) if n else math.nan
    elif task == "reach":
        err = _stack(infos, "tip_error").reshape(n) if n else np.zeros(0)
        out["rms_tip_error"] = _rms(err)
        out["final_tip_error"] = float(err[-1]) if n else math.nan
        out["min_clearance"] = float(np.min(_stack(infos, "clearance"))) if n else math.nan
    else:
        e1 = _stack(infos, "e1").reshape(n, -1) if n else np.zeros((0, 2))
        e2 = _stack(infos, "e2").reshape(n, -1) if n else np.zeros((0, 2))
        out["rms_e1"] = _rms(np.linalg.norm(e1, axis=1))
        out["rms_e2"] = _rms(np.linalg.norm(e2, axis=1))
        beta = _stack(infos, "beta").reshape(n) if n else np.zeros(0)
        out["min_beta"] = float(np.min(beta)) if n else math.nan
    return out


def solve_time_metrics(times: Sequence[float] | np.ndarray) -> dict[str, float]:
    """``solve_time_p50`` and ``solve_time_p99`` [ms] of per-step solve times [s] (NaN if
    there are none)."""
    t = np.asarray(times, dtype=float).reshape(-1) * 1e3
    p50, p99 = np.percentile(t, [50, 99]) if t.size else (math.nan, math.nan)
    return {"solve_time_p50": float(p50), "solve_time_p99": float(p99)}


def bootstrap_ci(values: Sequence[float] | np.ndarray, confidence: float = 0.95,
                 n_resamples: int = 1000, seed: int = 0) -> tuple[float, float]:
    """Percentile-bootstrap confidence interval of the mean of ``values`` (seeded)."""
    x = np.asarray(values, dtype=float).reshape(-1)
    if x.size == 0:
        return math.nan, math.nan
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.size, size=(n_resamples, x.size))
    means = x[idx].mean(axis=1)
    alpha = (1 - confidence) / 2
    lo, hi = np.quantile(means, [alpha, 1 - alpha])
    return float(lo), float(hi)


def aggregate(values: Sequence[float] | np.ndarray, confidence: float = 0.95,
              n_resamples: int = 1000, seed: int = 0, min_episodes: int = 5) -> dict[str, Any]:
    """``{mean, std, ci_low, ci_high, n}`` over the finite ``values``.

    The bootstrap interval is given only when there are ``>= min_episodes`` finite values
    (else ``ci_low = ci_high = None``); non-finite values (e.g. a metric of an episode that
    failed before its first step) are left out and counted by ``n``.
    """
    x = np.asarray(values, dtype=float).reshape(-1)
    x = x[np.isfinite(x)]
    res: dict[str, Any] = {"mean": None, "std": None, "ci_low": None, "ci_high": None,
                           "n": int(x.size)}
    if x.size:
        res["mean"] = float(np.mean(x))
        res["std"] = float(np.std(x))
    if x.size >= min_episodes:
        res["ci_low"], res["ci_high"] = bootstrap_ci(x, confidence, n_resamples, seed)
    return res


def summarize(episodes: Sequence[Mapping[str, Any]], names: Sequence[str],
              confidence: float = 0.95, n_resamples: int = 1000, seed: int = 0,
              min_episodes: int = 5) -> dict[str, Any]:
    """Aggregate the metrics of several episodes (each a dict of :func:`episode_metrics`).

    Returns ``{"episodes": n, "failure_rate": {...}, "failures": {kind: count},
    name: {...} for name in names}`` where each ``{...}`` is :func:`aggregate`'s dict.
    """
    kw = dict(confidence=confidence, n_resamples=n_resamples, seed=seed,
              min_episodes=min_episodes)
    out: dict[str, Any] = {"episodes": len(episodes)}
    failed = [1.0 if ep.get("failed") else 0.0 for ep in episodes]
    out["failure_rate"] = aggregate(failed, **kw)
    kinds: dict[str, int] = {}
    for ep in episodes:
        kind = failure_kind(ep.get("failure_reason")) if ep.get("failed") else None
        if kind:
            kinds[kind] = kinds.get(kind, 0) + 1
    out["failures"] = dict(sorted(kinds.items()))
    for name in names:
        vals = [ep.get(name) for ep in episodes]
        out[name] = aggregate([math.nan if v is None else v for v in vals], **kw)
    return out
