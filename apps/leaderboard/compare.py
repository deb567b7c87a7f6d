"""``octarm leaderboard compare RUN_A RUN_B``: what changed from one leaderboard run to another.

Read from the two runs' ``leaderboard.json`` (their ``summary`` rows, one per task, scenario
and policy: a *cell*). A common cell has *changed* when the bootstrap intervals of its task's
ranking metric (``rank_by``) in the two runs do not overlap; better or worse by the metric's
direction (:data:`~octarm_gym.evaluation.metrics.METRICS`). A cell whose mean moved while one
run has no interval for it (fewer than the config's ``bootstrap.min_episodes`` episodes, or no
value) is listed apart, as moved without an interval to judge it. Per policy, the failed
(and raised) episodes of the common cells in A and in B; and the cells of one run only. A
PARTIAL run is compared as it is, with a warning line; so are runs of different seeds or
intervals.

The result is printed (the markdown) and written as ``compare.md`` and ``compare.html`` (the
page styles and escaping of :mod:`.html`, tables sortable as there) into ``--out``, by default
RUN_B's run folder.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from octarm_gym.apps.leaderboard.html import _e, _num, document
from octarm_gym.apps.leaderboard.report import _fmt_agg
from octarm_gym.apps.run_dirs import LATEST, check_output_file, resolve_latest
from octarm_gym.evaluation.metrics import METRICS
from octarm_gym.evaluation.numbers import format_number
from octarm_gym.files import atomic_write_text

__all__ = ["LeaderboardRun", "CellChange", "PolicyFailures", "Comparison", "load_run",
           "output_dir", "compare_runs", "markdown", "page", "write_comparison", "JSON_FILE",
           "MD_FILE", "HTML_FILE"]

JSON_FILE = "leaderboard.json"
MD_FILE = "compare.md"
HTML_FILE = "compare.html"

Cell = tuple[str, str, str]  # (task, scenario, policy)


@dataclass(frozen=True)
class LeaderboardRun:
    """One run folder: as the user named it, the folder it is, its leaderboard JSON."""

    given: str
    folder: Path
    doc: dict[str, Any]

    @property
    def rows(self) -> dict[Cell, dict[str, Any]]:
        return {(r["task"], r["scenario"], r["policy"]): r for r in self.doc["summary"]}

    @property
    def meta(self) -> dict[str, Any]:
        return self.doc.get("metadata") or {}

    def describe(self) -> str:
        """``given (folder; date, commit, status)``."""
        git = self.meta.get("git")
        parts = [str(self.meta.get("date") or "no date")]
        if git:
            parts.append(f"commit {git['commit'][:10]}{'+dirty' if git.get('dirty') else ''}")
        parts.append(str(self.doc.get("status", "COMPLETE")))
        return f"{self.given} ({self.folder}; {', '.join(parts)})"


@dataclass(frozen=True)
class CellChange:
    """A common cell's ranking metric in A and B (the summary rows' aggregates)."""

    cell: Cell
    metric: str
    a: dict[str, Any]
    b: dict[str, Any]

    @property
    def verdict(self) -> str:
        """``better``/``worse`` (B against A, by the metric's direction), or ``moved``."""
        info = METRICS.get(self.metric)
        if info is None or self.a.get("mean") is None or self.b.get("mean") is None:
            return "moved"
        up = self.b["mean"] > self.a["mean"]
        return "better" if up == info.higher_is_better else "worse"

    @property
    def delta(self) -> float | None:
        if self.a.get("mean") is None or self.b.get("mean") is None:
            return None
        return self.b["mean"] - self.a["mean"]


@dataclass(frozen=True)
class PolicyFailures:
    """A policy whose failed or raised episodes differ over the common cells."""

    policy: str
    failed: tuple[int, int]  # A, B
    raised: tuple[int, int]
    cells: list[tuple[Cell, str, str]]  # cell, "k/n" in A, in B (those that differ)


@dataclass
class Comparison:
    a: LeaderboardRun
    b: LeaderboardRun
    warnings: list[str] = field(default_factory=list)
    changed: list[CellChange] = field(default_factory=list)  # beyond the intervals
    unjudged: list[CellChange] = field(default_factory=list)  # moved, no interval to judge
    failures: list[PolicyFailures] = field(default_factory=list)
    only_a: list[Cell] = field(default_factory=list)
    only_b: list[Cell] = field(default_factory=list)
    common: int = 0


# ---------------------------------------------------------------- input

def _run_folder(given: str | Path) -> Path:
    """The run folder ``given`` names: itself, or what a ``latest`` link (a symlink, or a text
    file naming the folder) or a root holding runs (its ``latest``) points at."""
    path = Path(given)
    if path.is_symlink() and not path.exists():
        raise ValueError(f"{given}: a link to {path.readlink()}, which does not exist")
    if not path.exists():
        raise ValueError(f"{given}: no such run folder")
    if path.is_file():
        if path.name != LATEST:
            raise ValueError(f"{given}: is a file, not a run folder (give the folder that "
                             f"holds {JSON_FILE}, or a '{LATEST}' link)")
        target = resolve_latest(path.parent)
        if target is None or not target.is_dir():
            raise ValueError(f"{given}: names the run folder {target}, which does not exist")
        return target
    if not (path / JSON_FILE).exists():
        target = resolve_latest(path)
        if target is not None and (target / JSON_FILE).is_file():
            return target  # a root of runs: its newest complete one
        raise ValueError(f"{given}: no {JSON_FILE} in this folder (not a leaderboard run "
                         "folder)")
    return path


def load_run(given: str | Path) -> LeaderboardRun:
    """Read a run folder (or ``latest`` link) and its leaderboard JSON; ValueError/OSError
    naming the path for anything that is not one."""
    folder = _run_folder(given)
    path = folder / JSON_FILE
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from None
    rows = doc.get("summary") if isinstance(doc, dict) else None
    if not isinstance(rows, list) or not all(
            isinstance(r, dict) and {"task", "scenario", "policy", "rank_by", "metrics"} <= set(r)
            for r in rows):
        raise ValueError(f"{path}: not a leaderboard JSON (no 'summary' rows of task, "
                         "scenario, policy, rank_by and metrics)")
    return LeaderboardRun(str(given), folder.resolve(), doc)


def output_dir(out: str | Path | None, b: LeaderboardRun) -> Path:
    """Where the comparison is written (default: RUN_B's folder), checked writable."""
    folder = Path(out) if out is not None else b.folder
    for name in (MD_FILE, HTML_FILE):
        check_output_file(folder / name, "--out")
    return folder


# ---------------------------------------------------------------- the comparison

def _overlap(a: dict[str, Any], b: dict[str, Any]) -> bool | None:
    """Whether the two bootstrap intervals overlap; None when one is missing."""
    if None in (a.get("ci_low"), a.get("ci_high"), b.get("ci_low"), b.get("ci_high")):
        return None
    return not (a["ci_high"] < b["ci_low"] or b["ci_high"] < a["ci_low"])


def _counts(row: dict[str, Any]) -> tuple[int, int, int]:
    """Failed, raised and ranked episodes of a summary row."""
    n = int(row.get("episodes") or 0)
    rate = (row["metrics"].get("failure_rate") or {}).get("mean") or 0.0
    return int(round(rate * n)), sum((row.get("errors") or {}).values()), n


def _fraction(row: dict[str, Any]) -> str:
    failed, raised, n = _counts(row)
    return f"{failed}/{n}" + (f" +{raised} raised" if raised else "")


def _run_warnings(a: LeaderboardRun, b: LeaderboardRun) -> list[str]:
    out = [f"RUN_{name} is {run.doc['partial'] if run.doc.get('partial') else 'PARTIAL'}; "
           "its cells cover the episodes that ran"
           for name, run in (("A", a), ("B", b)) if run.doc.get("status") == "PARTIAL"]
    seeds = a.meta.get("seeds"), b.meta.get("seeds")
    if seeds[0] != seeds[1]:
        out.append(f"the runs have different seeds (A: {seeds[0]}, B: {seeds[1]}): their "
                   "cells are not the same episodes")
    boot = [((r.meta.get("config") or {}).get("bootstrap") or {}) for r in (a, b)]
    if boot[0].get("confidence") != boot[1].get("confidence"):
        out.append(f"the runs' intervals differ (confidence A: {boot[0].get('confidence')}, "
                   f"B: {boot[1].get('confidence')})")
    return out


def compare_runs(a: LeaderboardRun, b: LeaderboardRun) -> Comparison:
    """Every common cell judged on its task's ranking metric; failures per policy; the cells
    of one run only."""
    rows_a, rows_b = a.rows, b.rows
    c = Comparison(a, b, warnings=_run_warnings(a, b))
    c.only_a = [k for k in rows_a if k not in rows_b]
    c.only_b = [k for k in rows_b if k not in rows_a]
    common = [k for k in rows_a if k in rows_b]
    c.common = len(common)
    other_metric: dict[str, tuple[str, str]] = {}
    per_policy: dict[str, list[tuple[Cell, dict[str, Any], dict[str, Any]]]] = {}
    for key in common:
        ra, rb = rows_a[key], rows_b[key]
        per_policy.setdefault(key[2], []).append((key, ra, rb))
        if ra["rank_by"] != rb["rank_by"]:
            other_metric[key[0]] = (ra["rank_by"], rb["rank_by"])
            continue
        metric = ra["rank_by"]
        ma, mb = ra["metrics"].get(metric) or {}, rb["metrics"].get(metric) or {}
        change = CellChange(key, metric, ma, mb)
        overlap = _overlap(ma, mb)
        if overlap is False:
            c.changed.append(change)
        elif overlap is None and ma.get("mean") != mb.get("mean"):
            c.unjudged.append(change)
    c.warnings += [f"task {task} ranks by {ma} in A and by {mb} in B: its cells are not "
                   "compared" for task, (ma, mb) in other_metric.items()]
    for policy, cells in per_policy.items():
        ca = [_counts(ra) for _, ra, _ in cells]
        cb = [_counts(rb) for _, _, rb in cells]
        failed = (sum(x[0] for x in ca), sum(x[0] for x in cb))
        raised = (sum(x[1] for x in ca), sum(x[1] for x in cb))
        differ = [(key, _fraction(ra), _fraction(rb)) for (key, ra, rb), xa, xb
                  in zip(cells, ca, cb) if xa[:2] != xb[:2]]
        if differ:  # also a gain in one cell and a loss in another
            c.failures.append(PolicyFailures(policy, failed, raised, differ))
    return c


# ---------------------------------------------------------------- outputs

def _where(cell: Cell) -> str:
    return f"{cell[0]}/{cell[1]}"


def _change_text(ch: CellChange) -> str:
    if ch.delta is None:
        return f"{ch.verdict} (a value in one run only)"
    rel = f", {ch.delta / abs(ch.a['mean']):+.0%}" if ch.a["mean"] else ""
    return f"{ch.verdict} ({format_number(ch.delta)}{rel})"


def _failure_text(f: PolicyFailures) -> str:
    d = f.failed[1] - f.failed[0]
    text = (f"{'gained' if d > 0 else 'lost'} {abs(d)} failure(s)" if d
            else "the same failures")
    if f.raised[0] != f.raised[1]:
        text += f"; raised in {f.raised[0]} -> {f.raised[1]} episode(s)"
    return text


HEADS = {
    "change": ("task", "scenario", "policy", "metric", "A", "B", "B vs A"),
    "failures": ("policy", "failed A", "failed B", "change", "cells (A -> B)"),
    "only": ("run", "task", "scenario", "policy"),
}


def _change_rows(changes: Sequence[CellChange]) -> list[list[str]]:
    return [[*ch.cell, ch.metric, _fmt_agg(ch.a), _fmt_agg(ch.b), _change_text(ch)]
            for ch in changes]


def _failure_rows(c: Comparison) -> list[list[str]]:
    return [[f.policy, str(f.failed[0]), str(f.failed[1]), _failure_text(f),
             ", ".join(f"{_where(k)} {x} -> {y}" for k, x, y in f.cells)] for f in c.failures]


def _only_rows(c: Comparison) -> list[list[str]]:
    return [["only in A", *k] for k in c.only_a] + [["only in B", *k] for k in c.only_b]


def _sections(c: Comparison) -> list[tuple[str, str, str, list[list[str]], list[CellChange]]]:
    """(title, what it means, table kind, rows, the rows' cell changes) of each part."""
    conf = ((c.b.meta.get("config") or {}).get("bootstrap") or {}).get("confidence")
    level = f"{conf:.0%} " if isinstance(conf, float) else ""
    return [
        (f"Changed beyond the confidence intervals ({len(c.changed)})",
         f"Cells whose {level}bootstrap intervals of the task's ranking metric do not overlap "
         "in A and B.", "change", _change_rows(c.changed), c.changed),
        (f"Moved, no interval to judge ({len(c.unjudged)})",
         "Cells whose mean of the ranking metric differs while A or B has no interval for it "
         "(fewer episodes than the config's bootstrap min_episodes, or no value).", "change",
         _change_rows(c.unjudged), c.unjudged),
        (f"Policies that gained or lost failures ({len(c.failures)})",
         "Failed (and raised) episodes over the cells of both runs.", "failures",
         _failure_rows(c), []),
        (f"Cells in one run only ({len(c.only_a) + len(c.only_b)})",
         "Not compared: a task, scenario or policy of one run only.", "only", _only_rows(c), []),
    ]


def _header(c: Comparison) -> list[str]:
    same = c.common - len(c.changed) - len(c.unjudged)
    return [f"A: {c.a.describe()}", f"B: {c.b.describe()}",
            *(f"warning: {w}" for w in c.warnings),
            f"{c.common} common cell(s): {len(c.changed)} changed beyond their intervals, "
            f"{len(c.unjudged)} moved without an interval, {same} unchanged; "
            f"{len(c.only_a)} only in A, {len(c.only_b)} only in B."]


def markdown(c: Comparison) -> str:
    """``compare.md`` (and what the command prints)."""
    lines = ["# Leaderboard comparison", ""]
    for line in _header(c):  # paragraphs: the warning lines print as they are
        lines += [line, ""]
    for title, note, kind, rows, _ in _sections(c):
        lines += [f"## {title}", "", note, ""]
        if rows:
            head = HEADS[kind]
            lines += ["|" + "|".join(head) + "|", "|" + "|".join("---" for _ in head) + "|",
                      *("|" + "|".join(r) + "|" for r in rows), ""]
        else:
            lines += ["None.", ""]
    return "\n".join(lines)


EXTRA_CSS = "tr.worse td{background:#fde2e2}tr.better td{background:#e2f5e2}"


NUMERIC = {"change": (4, 5, 6), "failures": (1, 2), "only": ()}  # columns sorted by value


def _html_table(kind: str, rows: list[list[str]], changes: Sequence[CellChange]) -> str:
    """One sortable table; a change row is coloured by its verdict, numbers sort by value."""
    numeric = NUMERIC[kind]
    head = "".join(f"<th>{_e(h)}</th>" if j in numeric else f'<th class="name">{_e(h)}</th>'
                   for j, h in enumerate(HEADS[kind]))
    body = []
    for i, r in enumerate(rows):
        ch = changes[i] if changes else None
        values: list[Any] = ([ch.a.get("mean"), ch.b.get("mean"), ch.delta] if ch is not None
                             else [float(r[j]) for j in numeric])
        by_col = dict(zip(numeric, values))
        cells = "".join(f'<td data-v="{_num(by_col[j])}">{_e(text)}</td>' if j in numeric
                        else f'<td class="name" data-v="{_e(text)}">{_e(text)}</td>'
                        for j, text in enumerate(r))
        policy = ch.cell[2] if ch is not None else r[3] if kind == "only" else r[0]
        body.append(f'<tr class="{ch.verdict if ch else ""}" data-policy="{_e(policy)}">'
                    f"{cells}</tr>")
    return (f'<div class="scroll"><table class="sortable compare" data-kind="{kind}"><thead>'
            f'<tr>{head}</tr></thead><tbody>{"".join(body)}</tbody></table></div>')


def page(c: Comparison) -> str:
    """``compare.html``: the same sections as :func:`markdown`, one sortable table each."""
    parts = ["<h1>Leaderboard comparison</h1>"]
    for line in _header(c):
        cls = "partial" if line.startswith("warning:") else "note"
        parts.append(f'<p class="{cls}">{_e(line)}</p>')
    for title, note, kind, rows, changes in _sections(c):
        parts.append(f'<h2>{_e(title)}</h2><p class="note">{_e(note)}</p>')
        parts.append(_html_table(kind, rows, changes) if rows else "<p>None.</p>")
    return document("OctArm Gym leaderboard comparison", "".join(parts), EXTRA_CSS)


def write_comparison(out: Path, c: Comparison) -> list[Path]:
    """Write ``compare.md`` and ``compare.html`` into ``out``; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / MD_FILE, markdown(c))
    atomic_write_text(out / HTML_FILE, page(c))
    return [out / MD_FILE, out / HTML_FILE]
