"""The ranking rule of the leaderboard, per task and scenario: by failure rate (lower first),
then the task's ``rank_by`` metric (its direction from
:data:`~octarm_gym.evaluation.metrics.METRICS`), then the order of the policies in the config.
A cell where the policy (or the env) raised is not ranked: its row has status ``error`` (rank
None) and comes after the ranked rows; its metrics cover the episodes that did not raise.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

from octarm_gym.evaluation.metrics import METRICS, SOLVE_TIME_METRICS, metric_names, summarize

__all__ = ["ScoredEpisode", "ranking_text", "summarize_results"]


class ScoredEpisode(Protocol):
    """What the ranking reads of one episode's result (the leaderboard's ``EpisodeResult``)."""

    task: str
    scenario: str
    policy: str

    @property
    def metrics(self) -> Mapping[str, Any]: ...

    @property
    def errored(self) -> bool: ...


def _sort_value(agg: dict[str, Any] | None, higher_is_better: bool) -> float:
    if not agg or agg.get("mean") is None:
        return math.inf
    return -agg["mean"] if higher_is_better else agg["mean"]


def _error_counts(eps: Sequence[ScoredEpisode]) -> dict[str, int]:
    """``{exception text: episodes}`` of the episodes that raised."""
    out: dict[str, int] = {}
    for e in eps:
        if e.errored:
            text = str(e.metrics.get("error"))
            out[text] = out.get(text, 0) + 1
    return out


def summarize_results(plan: Any, results: Sequence[ScoredEpisode]) -> list[dict[str, Any]]:
    """One row per (task, scenario, policy) with results, ranked within (task, scenario).

    ``plan``: the leaderboard's plan (its ``config``: tasks with ``rank_by``, scenarios,
    policies in order, bootstrap settings; its ``families``: task -> family).

    A row's metrics aggregate its episodes that did not raise (``episodes`` of them);
    ``errors`` maps each exception text to its number of episodes. A row with errors has
    status ``error`` and rank None, after the ranked rows (status ``ok``).
    ``nonfinite_actions`` of ``steps``: the steps whose action had a NaN or inf component.
    """
    cfg = plan.config
    boot = cfg.bootstrap
    cells: dict[tuple[str, str, str], list[ScoredEpisode]] = {}
    for r in results:
        cells.setdefault((r.task, r.scenario, r.policy), []).append(r)
    rows: list[dict[str, Any]] = []
    policy_order = list(cfg.policies)
    for task, tc in cfg.tasks.items():
        family = plan.families[task]
        names = metric_names(family)
        info = METRICS[tc.rank_by]
        for scenario in cfg.scenarios:
            group = []
            for policy in policy_order:
                eps = cells.get((task, scenario, policy))
                if not eps:
                    continue
                errors = _error_counts(eps)
                timed = tuple(k for k in SOLVE_TIME_METRICS if any(k in e.metrics for e in eps))
                s = summarize([e.metrics for e in eps if not e.errored], names + timed,
                              boot.confidence, boot.resamples, boot.seed, boot.min_episodes)
                group.append({"task": task, "family": family, "scenario": scenario,
                              "policy": policy, "rank_by": tc.rank_by,
                              "status": "error" if errors else "ok",
                              "episodes": s.pop("episodes"), "failures": s.pop("failures"),
                              "errors": errors,
                              "nonfinite_actions": sum(int(e.metrics.get("nonfinite_actions")
                                                           or 0) for e in eps),
                              "steps": sum(int(e.metrics.get("steps") or 0) for e in eps),
                              "metrics": s})
            group.sort(key=lambda row: (
                row["status"] == "error",
                _sort_value(row["metrics"]["failure_rate"], False),
                _sort_value(row["metrics"].get(tc.rank_by), info.higher_is_better),
                policy_order.index(row["policy"])))
            ranked = [row for row in group if row["status"] != "error"]
            for rank, row in enumerate(group, 1):
                row["rank"] = rank if rank <= len(ranked) else None
            rows.extend(group)
    return rows


def ranking_text(rank_by: str, quote: str = "") -> str:
    """How :func:`summarize_results` orders a task's rows, as shown in every table header."""
    better = "higher" if METRICS[rank_by].higher_is_better else "lower"
    return (f"ranked by failure rate first, then {quote}{rank_by}{quote} "
            f"({better} is better)")
