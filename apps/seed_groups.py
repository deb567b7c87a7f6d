"""Seed groups: the trainings of one agent config with several seeds (``octarm train
--seeds 0-4``), and their summary.

Layout: the group is one run folder of ``octarm train`` (``runs/<config>/<timestamp>/``,
``latest`` pointing at it) holding one run directory per seed and the summary::

    <group>/seed_0/ ... <group>/seed_4/   run directories (agents/run_dir.py)
    <group>/summary.json                   seeds, each run's status, steps and final
                                           evaluation, and the mean and spread of the
                                           final evaluation metrics across the seeds
    <group>/summary.md                     the same as a table

``summary.json`` is written when the group starts and rewritten (atomically) each time a
seed's training ends, so an interrupted group still says which seeds finished.
``octarm leaderboard --runs <group>/*`` (or ``--runs <group>``) ranks every seed and adds
the spread across seeds (:mod:`octarm_gym.evaluation.seed_spread`).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from octarm_gym.evaluation.numbers import format_number, spread
from octarm_gym.files import atomic_write_text, write_json

__all__ = ["SUMMARY", "SUMMARY_MD", "GROUP_KIND", "parse_seeds", "read_summary", "seed_dir_name", "is_group",
           "group_runs", "group_of", "format_number", "spread", "summarize_group", "write_summary"]

SUMMARY = "summary.json"
SUMMARY_MD = "summary.md"
GROUP_KIND = "seed_group"
_SEED_DIR = re.compile(r"^seed_(\d+)$")
MAX_SEEDS = 10_000


def parse_seeds(text: str) -> list[int]:
    """``"0-4"``, ``"0,3,7"``, ``"0-2,10"`` -> the seeds in order; ValueError naming the
    problem (a negative seed, an empty or reversed range, a repeated seed)."""
    seeds: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d+)(?:\s*-\s*(\d+))?", part)
        if not m:
            raise ValueError(f"--seeds {text!r}: expected seeds like 0-4 or 0,1,5 (integers "
                             f">= 0), got {part!r}")
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) is not None else lo
        if hi < lo:
            raise ValueError(f"--seeds {text!r}: the range {part} is reversed")
        if hi - lo + len(seeds) >= MAX_SEEDS:
            raise ValueError(f"--seeds {text!r}: more than {MAX_SEEDS} seeds")
        seeds.extend(range(lo, hi + 1))
    repeated = sorted({s for s in seeds if seeds.count(s) > 1})
    if repeated:
        raise ValueError(f"--seeds {text!r}: seed(s) {repeated} given twice")
    return seeds


def seed_dir_name(seed: int) -> str:
    return f"seed_{seed}"


def read_summary(folder: Path) -> dict[str, Any] | None:
    """The seed-group summary in ``folder``, or None."""
    import json

    try:
        data = json.loads((folder / SUMMARY).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("kind") == GROUP_KIND else None


def is_group(folder: str | Path) -> bool:
    """Whether ``folder`` is a seed group (has a seed-group ``summary.json``)."""
    return Path(folder).is_dir() and read_summary(Path(folder)) is not None


def group_runs(folder: str | Path) -> list[Path]:
    """The run directories of a seed group that hold a run, in the order of its seeds."""
    folder = Path(folder)
    data = read_summary(folder) or {}
    out = []
    for seed in data.get("seeds", []):
        run = folder / seed_dir_name(int(seed))
        if (run / "config.yml").is_file():
            out.append(run)
    return out


def group_of(run_dir: str | Path) -> Path | None:
    """The seed group a run directory belongs to (its parent), or None."""
    p = Path(run_dir)
    if not _SEED_DIR.match(p.name):
        return None
    return p.parent if is_group(p.parent) else None


def summarize_group(config: str, seeds: Sequence[int],
                    runs: Mapping[int, Mapping[str, Any]]) -> dict[str, Any]:
    """The summary of a group: ``runs`` maps a seed to what its job returned (``status``,
    ``steps``, ``wall_seconds``, ``final_evaluation`` metrics, or ``error``)."""
    rows = []
    for seed in seeds:
        r = dict(runs.get(seed) or {"status": "not run"})
        rows.append({"seed": seed, "run_dir": seed_dir_name(seed), **r})
    metrics: list[str] = []
    for r in rows:
        for k in r.get("final_evaluation") or {}:
            if k not in metrics and k != "step":
                metrics.append(k)
    finals = {k: spread([(r.get("final_evaluation") or {}).get(k) for r in rows
                         if r.get("status") == "finished"]) for k in metrics}
    done = sum(r.get("status") == "finished" for r in rows)
    return {"kind": GROUP_KIND, "config": config, "seeds": list(seeds),
            "complete": done == len(rows), "finished": done, "runs": rows,
            "final_evaluation": finals}


def markdown(summary: Mapping[str, Any]) -> str:
    """``summary.md``: the seeds' runs, then mean and spread of the final evaluation."""
    lines = [f"# {summary['config']}: {len(summary['seeds'])} seed(s)", "",
             f"{summary['finished']} of {len(summary['seeds'])} training(s) finished.", "",
             "|seed|status|steps|wall_seconds|" + "|".join(summary["final_evaluation"]) + "|",
             "|---|---|---|---|" + "|".join("---" for _ in summary["final_evaluation"]) + "|"]
    for r in summary["runs"]:
        ev = r.get("final_evaluation") or {}
        status = r.get("status", "?") + (f" ({r['error']})" if r.get("error") else "")
        lines.append(f"|{r['seed']}|{status}|{r.get('steps', '-')}|"
                     f"{format_number(r.get('wall_seconds'))}|"
                     + "|".join(format_number(ev.get(k)) for k in summary["final_evaluation"]) + "|")
    lines += ["", "Final evaluation across the finished seeds (sample std, ddof 1):", "",
              "|metric|mean|std|min|max|n|", "|---|---|---|---|---|---|"]
    for k, s in summary["final_evaluation"].items():
        lines.append(f"|{k}|{format_number(s['mean'])}|{format_number(s['std'])}|{format_number(s['min'])}|"
                     f"{format_number(s['max'])}|{s['n']}|")
    return "\n".join(lines) + "\n"


def write_summary(folder: str | Path, summary: Mapping[str, Any]) -> Path:
    """``summary.json`` and ``summary.md`` into ``folder`` (atomically); the JSON's path."""
    folder = Path(folder)
    atomic_write_text(folder / SUMMARY_MD, markdown(summary))
    return write_json(folder / SUMMARY, summary)
