"""The spread across seeds of the trained agents of a seed group (``--runs <group>/*``).

Every seed's run is a policy of its own in the ranking (``<config>_seed<k>``, its entry's
``group`` the group's name); this module adds, per group, task and scenario, the mean over
the seeds of each seed's mean metric, the standard deviation across the seeds (sample, ddof
1), and the mean of the seeds' standard deviations across their episodes, so the two
spreads stand side by side (``leaderboard.md``, ``leaderboard.json`` key ``seed_groups``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from octarm_gym.evaluation.metrics import KEY_METRICS, METRICS
from octarm_gym.evaluation.numbers import format_number, spread

__all__ = ["seed_group_rows", "seed_group_markdown", "print_seed_groups"]


def _groups(plan: Any) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for s in plan.specs:
        group = getattr(s.entry, "group", None)
        if group and s.policy not in out.setdefault(group, []):
            out[group].append(s.policy)
    return out


def _num(agg: Any, key: str) -> float | None:
    v = (agg or {}).get(key)
    return None if v is None or not math.isfinite(float(v)) else float(v)


def seed_group_rows(plan: Any, rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (group, task, scenario): ``seeds`` (the policies), and per metric
    (``return``, the task's ranking and key metrics, ``failure_rate``): ``mean`` over the
    seeds, ``std_across_seeds``, ``std_across_episodes`` (mean of the seeds' std)."""
    out = []
    by = {(r["task"], r["scenario"], r["policy"]): r for r in rows}
    for group, members in _groups(plan).items():
        for task, tc in plan.config.tasks.items():
            for scenario in plan.config.scenarios:
                cell = [by[(task, scenario, p)] for p in members if (task, scenario, p) in by]
                if not cell:
                    continue
                family = cell[0]["family"]
                names = ["return", tc.rank_by,
                         *(k for k in KEY_METRICS.get(family, ()) if k != tc.rank_by),
                         "failure_rate"]
                metrics = {}
                for name in dict.fromkeys(names):
                    means = [_num(r["metrics"].get(name), "mean") for r in cell]
                    stds = [_num(r["metrics"].get(name), "std") for r in cell]
                    across = spread([m for m in means if m is not None])
                    within = spread([s for s in stds if s is not None])
                    metrics[name] = {"mean": across["mean"], "std_across_seeds": across["std"],
                                     "min": across["min"], "max": across["max"],
                                     "std_across_episodes": within["mean"]}
                out.append({"group": group, "task": task, "scenario": scenario,
                            "rank_by": tc.rank_by, "seeds": [r["policy"] for r in cell],
                            "episodes_per_seed": [r["episodes"] for r in cell],
                            "metrics": metrics})
    return out


def _cell(metrics: dict[str, Any], name: str) -> str:
    """``mean ± std across seeds [mean std across episodes]``."""
    a = metrics.get(name) or {}
    text = format_number(a.get("mean"))
    if a.get("std_across_seeds") is not None:
        text += f" ± {format_number(a['std_across_seeds'])}"
    if a.get("std_across_episodes") is not None:
        text += f" [{format_number(a['std_across_episodes'])}]"
    return text


def seed_group_markdown(groups: Sequence[dict[str, Any]]) -> str:
    """The ``leaderboard.md`` section: mean ± std across seeds, and the mean std across
    episodes, per group, task and scenario."""
    if not groups:
        return ""
    lines = ["## Seed groups: spread across seeds", "",
             "Per group of trainings of one config with different seeds: the mean over the "
             "seeds of each seed's mean, ± the standard deviation across the seeds (ddof 1), "
             "and in brackets the mean over the seeds of the standard deviation across each "
             "seed's episodes.", "",
             "|group|task|scenario|seeds|return|rank_by|failure_rate|",
             "|---|---|---|---|---|---|---|"]
    for g in groups:
        m = g["metrics"]
        better = "higher" if METRICS[g["rank_by"]].higher_is_better else "lower"
        lines.append(f"|{g['group']}|{g['task']}|{g['scenario']}|{len(g['seeds'])}|"
                     f"{_cell(m, 'return')}|{g['rank_by']} ({better} is better): "
                     f"{_cell(m, g['rank_by'])}|{_cell(m, 'failure_rate')}|")
    return "\n".join(lines) + "\n"


def print_seed_groups(groups: Sequence[dict[str, Any]], console: Any) -> None:
    """The spread across seeds in the terminal (mean ± std across seeds [std across
    episodes])."""
    if not groups:
        return
    from rich import box
    from rich.table import Table

    table = Table(title="seed groups: mean ± std across seeds [mean std across episodes]",
                  title_justify="left", box=box.SIMPLE_HEAD, pad_edge=False)
    for col in ("group", "task", "scenario", "seeds", "return", "rank_by", "fail"):
        table.add_column(col, no_wrap=True)
    for g in groups:
        m = g["metrics"]
        table.add_row(g["group"], g["task"], g["scenario"], str(len(g["seeds"])),
                      _cell(m, "return"), f"{g['rank_by']} {_cell(m, g['rank_by'])}",
                      _cell(m, "failure_rate"))
    console.print(table)
