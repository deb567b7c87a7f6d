"""``leaderboard.html``: the run as one self-contained page (no network, opens from disk).

Built from the same in-memory results as ``leaderboard.md`` (the summary rows, the episodes,
the metadata), with the plots :func:`~octarm_gym.apps.leaderboard.report.write_plots` wrote
inlined as data URIs. Per task and scenario a table sortable by a click on its header (plain
inline JavaScript); rows with failed episodes are hatched and say ``k/n failed``, rows where
the policy raised are cross-hatched red and say ERROR, as in the bar charts. A trained row
names its kind (residual to which baseline, or direct; the actuation it was trained with),
read from its run's ``run.json`` and ``config.yml``. A ``<details>`` per policy lists its
episodes; the run's metadata (versions, commit, seeds) closes the page.
"""

from __future__ import annotations

import base64
import json
from collections.abc import Sequence
from html import escape
from pathlib import Path
from typing import Any

from octarm_gym.apps.leaderboard.report import (
    PLOTS_DIR,
    error_lines,
    nonfinite_lines,
    partial_note,
    rig_note,
    solve_time_lines,
    table_cells,
    table_columns,
)
from octarm_gym.apps.leaderboard.runner import EpisodeResult, Plan
from octarm_gym.evaluation.metrics import KEY_METRICS
from octarm_gym.evaluation.numbers import format_number
from octarm_gym.evaluation.ranking import ranking_text
from octarm_gym.files import atomic_write_text

HTML_FILE = "leaderboard.html"

CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em;color:#222;max-width:1400px}
h1{margin-bottom:.2em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.4em 0 1em;font-size:13px}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:right;white-space:nowrap}
th{background:#eef;cursor:pointer;user-select:none}th.sorted-asc::after{content:" \\25B2"}
th.sorted-desc::after{content:" \\25BC"}
td.name,th.name{text-align:left}
tr.failed td{background:repeating-linear-gradient(45deg,#fff,#fff 5px,#e4e4e4 5px,#e4e4e4 7px)}
tr.error td{background:repeating-linear-gradient(45deg,#fff0f0,#fff0f0 4px,#f6b5b5 4px,
#f6b5b5 6px),repeating-linear-gradient(-45deg,#fff0f0,#fff0f0 4px,#f6b5b5 4px,#f6b5b5 6px)}
.mark{font-weight:bold;font-size:11px;padding:0 4px;border-radius:3px;margin-left:4px}
.mark.failed{border:1px solid #555}.mark.error{color:#fff;background:#c00}
.partial{background:#fe8;border:1px solid #c90;padding:.5em 1em;font-weight:bold}
.kind{color:#555;font-size:12px;text-align:left}td.kind{white-space:normal;min-width:14em}
table.meta td{white-space:normal}
pre{white-space:pre-wrap;word-break:break-all}
img{max-width:100%;border:1px solid #ddd;margin:4px}
div.scroll{overflow-x:auto}details{margin:.3em 0}summary{cursor:pointer}.note{color:#444}
"""

# sort by the clicked column: numbers by value (data-v), text otherwise; "-" always last
JS = """
document.querySelectorAll('table.sortable').forEach(function(t){
  t.querySelectorAll('th').forEach(function(th,i){
    th.addEventListener('click',function(){
      var asc=!th.classList.contains('sorted-asc');
      t.querySelectorAll('th').forEach(function(h){h.classList.remove('sorted-asc','sorted-desc')});
      th.classList.add(asc?'sorted-asc':'sorted-desc');
      var body=t.tBodies[0],rows=Array.prototype.slice.call(body.rows);
      function key(r){var c=r.cells[i],v=c.getAttribute('data-v');
        if(v===null||v==='')return null;var n=parseFloat(v);return isNaN(n)?v:n;}
      rows.sort(function(a,b){var x=key(a),y=key(b);
        if(x===null)return y===null?0:1;if(y===null)return -1;
        var c=(typeof x==='number'&&typeof y==='number')?x-y:String(x).localeCompare(String(y));
        return asc?c:-c;});
      rows.forEach(function(r){body.appendChild(r)});
    });
  });
});
"""


def _e(value: Any) -> str:
    return escape(str(value), quote=True)


def _num(value: Any) -> str:
    return "" if value is None else repr(float(value))


def _data_uri(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def learned_kind(run: str | Path) -> str:
    """A trained run's kind, from its ``run.json`` and ``config.yml``: the algorithm,
    residual to which baseline (and its scale) or direct, and the actuation it acts on."""
    import yaml

    from octarm_gym.agents.run_dir import RunDir

    path = Path(run)
    if not path.is_dir():
        return f"exported policy ({path.suffix.lstrip('.') or 'file'})"
    info = RunDir(path).read_info()
    parts = [str(info.get("algo") or "trained").upper()]
    res = info.get("residual")
    parts.append(f"residual to {res['residual_to']} (scale {res['residual_scale']:g})"
                 if res else "direct action (not residual)")
    env_kwargs: dict[str, Any] = {}
    config = path / "config.yml"
    if config.is_file():
        data = yaml.safe_load(config.read_text()) or {}
        for key, value in data.items():
            if key != "octarm" and isinstance(value, dict):
                env_kwargs = dict(value.get("env_kwargs") or {})
    parts.append(f"{env_kwargs.get('actuation', 'torque')} actuation")
    return ", ".join(parts)


def policy_kinds(meta: dict[str, Any]) -> dict[str, str]:
    """Each policy's kind as shown: ``baseline``/``floor``/``user``, or a trained run's
    :func:`learned_kind` (its run found by name among the config's ``trained`` paths)."""
    runs = {Path(p).name: p for p in (meta.get("config") or {}).get("trained") or []}
    out: dict[str, str] = {}
    for name, pol in (meta.get("policies") or {}).items():
        kind = pol.get("kind", "")
        if kind == "trained":
            run = runs.get(name)
            try:
                kind = "learned: " + (learned_kind(run) if run else pol.get("description", ""))
            except (OSError, ValueError, KeyError, TypeError) as exc:
                kind = f"learned ({exc})"
        out[name] = kind
    return out


def _mark(row: dict[str, Any]) -> tuple[str, str]:
    """The row's CSS class and its mark, as in the bar charts."""
    if row.get("status") == "error":
        n = sum((row.get("errors") or {}).values())
        return "error", f'<span class="mark error">ERROR: {n} raised</span>'
    n = int(row.get("episodes") or 0)
    failed = int(round((row["metrics"]["failure_rate"]["mean"] or 0.0) * n))
    if failed:
        return "failed", f'<span class="mark failed">{failed}/{n} failed</span>'
    return "", ""


def _sort_values(row: dict[str, Any]) -> list[Any]:
    m = row["metrics"]
    return [m["return"]["mean"], m["return"]["std"],
            *((m.get(k) or {}).get("mean") for k in KEY_METRICS[row["family"]]),
            m["failure_rate"]["mean"], row["episodes"]]


def scenario_table(task: str, scenario: str, family: str, rows: Sequence[dict[str, Any]],
                   kinds: dict[str, str]) -> str:
    """One task and scenario: a sortable table, one row per policy."""
    cols = table_columns(family)[3:]  # without policy, task, scenario
    head = ('<th>#</th><th class="name">policy</th><th class="name">kind</th>'
            + "".join(f"<th>{_e(c)}</th>" for c in cols))
    body = []
    for r in rows:
        cls, mark = _mark(r)
        rank = r.get("rank")
        cells = [f'<td data-v="{_num(rank)}">{_e("ERROR" if rank is None else rank)}</td>',
                 f'<td class="name" data-v="{_e(r["policy"])}">{_e(r["policy"])}{mark}</td>',
                 f'<td class="kind" data-v="{_e(kinds.get(r["policy"], ""))}">'
                 f'{_e(kinds.get(r["policy"], ""))}</td>']
        for text, value in zip(table_cells(r)[3:], _sort_values(r)):
            cells.append(f'<td data-v="{_num(value)}">{_e(text)}</td>')
        body.append(f'<tr class="{cls}" data-policy="{_e(r["policy"])}">{"".join(cells)}</tr>')
    return (f'<div class="scroll"><table class="sortable board" data-task="{_e(task)}" '
            f'data-scenario="{_e(scenario)}"><thead><tr>{head}</tr></thead>'
            f'<tbody>{"".join(body)}</tbody></table></div>')


def _plots(out: Path, task: str, family: str) -> list[str]:
    """The task's plots (as :func:`~report.write_plots` names them) that exist, inlined."""
    names = [f"bar_{task}_{m}.png" for m in ("return", *KEY_METRICS[family], "failure_rate")]
    names.append(f"curves_{task}.png")
    return [f'<img alt="{_e(n)}" src="{_data_uri(out / PLOTS_DIR / n)}">'
            for n in names if (out / PLOTS_DIR / n).is_file()]


def policy_view(policy: str, kind: str, results: Sequence[EpisodeResult],
                rank_by: dict[str, str]) -> str:
    """A ``<details>`` of ``policy``'s episodes: seed, status, failure reason, task metric."""
    eps = [r for r in results if r.policy == policy]
    failed = sum(r.failed for r in eps)
    raised = sum(r.errored for r in eps)
    rows = []
    for r in eps:
        metric = rank_by.get(r.task, "return")
        why = r.metrics.get("failure_reason") or r.metrics.get("error") or ""
        cls = "error" if r.errored else "failed" if r.failed else ""
        rows.append(f'<tr class="{cls}"><td class="name">{_e(r.task)}</td>'
                    f'<td class="name">{_e(r.scenario)}</td><td>{_e(r.seed)}</td>'
                    f'<td class="name">{_e(r.metrics.get("status", ""))}</td>'
                    f'<td class="name">{_e(why)}</td><td class="name">{_e(metric)}</td>'
                    f'<td>{_e(format_number(r.metrics.get(metric)))}</td>'
                    f'<td>{_e(r.metrics.get("steps", ""))}</td></tr>')
    summary = (f"{_e(policy)} <span class=\"kind\">{_e(kind)}</span>: {len(eps)} episode(s)"
               + (f", {failed} failed" if failed else "") + (f", {raised} ERROR" if raised else ""))
    return (f'<details class="policy" data-policy="{_e(policy)}"><summary>{summary}</summary>'
            '<div class="scroll"><table class="sortable episodes"><thead><tr><th class="name">task</th>'
            '<th class="name">scenario</th><th>seed</th><th class="name">status</th>'
            '<th class="name">failure reason</th><th class="name">task metric</th>'
            '<th>value</th><th>steps</th></tr></thead>'
            f'<tbody>{"".join(rows)}</tbody></table></div></details>')


def metadata_section(meta: dict[str, Any]) -> str:
    """Date, command, commit, seeds, episode length, versions, machine."""
    git = meta.get("git")
    items = [("date", meta.get("date")), ("command", meta.get("command")),
             ("commit", f"{git['commit']}{' (dirty)' if git['dirty'] else ''}" if git else None),
             ("seeds", meta.get("seeds")), ("episodes per cell", meta.get("episodes_per_cell")),
             ("episode seconds", meta.get("episode_seconds")),
             ("episodes done / planned",
              f"{meta.get('episodes_done')} / {meta.get('episodes_planned')}"),
             ("workers", meta.get("workers")), ("wall seconds", meta.get("wall_seconds")),
             ("python", meta.get("python")), ("platform", meta.get("platform")),
             *((f"version {k}", v) for k, v in (meta.get("versions") or {}).items()),
             ("not applicable (skipped)", ", ".join(
                 f"{s['policy']} on {s['task']}" for s in meta.get("skipped_not_applicable") or [])
              or None),
             ("scenarios not run (not applicable)", ", ".join(
                 f"{s['scenario']} on {s['task']}" for s in meta.get("skipped_scenarios") or [])
              or None)]
    body = "".join(f'<tr><th class="name">{_e(k)}</th><td class="name">'
                   f'{_e("-" if v is None else v)}</td></tr>' for k, v in items)
    config = json.dumps(meta.get("config"), indent=1, default=str)
    return (f'<h2 id="metadata">Run metadata</h2><div class="scroll"><table class="meta">'
            f"{body}</table></div>"
            f"<details><summary>config</summary><pre>{_e(config)}</pre></details>")


def page(out: Path, plan: Plan, rows: Sequence[dict[str, Any]],
         results: Sequence[EpisodeResult], meta: dict[str, Any]) -> str:
    """The whole page as a string."""
    cfg = plan.config
    kinds = policy_kinds(meta)
    partial = partial_note(meta)
    parts = ["<h1>OctArm Gym leaderboard</h1>"]
    if partial:
        parts.append(f'<p class="partial">{_e(partial)}. Tasks that never ran are left out.</p>')
    parts.append(f'<p class="note">{cfg.episodes} episode(s) of {cfg.episode_seconds:g} s per '
                 f"cell, seeds {_e(list(cfg.episode_seeds))}; values are means, with "
                 f"{cfg.bootstrap.confidence:.0%} bootstrap intervals in brackets when a cell "
                 f"has &gt;= {cfg.bootstrap.min_episodes} episodes. Rows are ranked per "
                 "scenario by failure rate first, then the task's ranking metric; hatched rows "
                 "had failed episodes (their metrics cover the time until the failure), red "
                 "cross-hatched rows raised (ERROR, not ranked). Click a header to sort.</p>")
    rigs = [s for s in cfg.scenarios
            if cfg.rig_options(s) is not None and any(r["scenario"] == s for r in rows)]
    if rigs:
        parts.append(f'<p class="note">{_e(rig_note(plan, rigs))}</p>')
    for task, tc in cfg.tasks.items():
        family = plan.families[task]
        task_rows = [r for r in rows if r["task"] == task]
        if not task_rows:
            continue
        parts.append(f'<h2 id="task-{_e(task)}">{_e(task)}</h2><p class="note">'
                     f"<code>{_e(tc.env_id)}</code> {_e(tc.kwargs or '')} ({_e(family)}); "
                     f"{_e(ranking_text(tc.rank_by))}.</p>")
        for scenario in cfg.scenarios:
            s_rows = [r for r in task_rows if r["scenario"] == scenario]
            if s_rows:
                parts.append(f"<h3>{_e(task)} / {_e(scenario)}</h3>"
                             + scenario_table(task, scenario, family, s_rows, kinds))
        notes = [*(f"ERROR: {t}" for t in error_lines(task_rows)), *nonfinite_lines(task_rows),
                 *solve_time_lines(task_rows)]
        if notes:
            parts.append("<ul>" + "".join(f"<li>{_e(n)}</li>" for n in notes) + "</ul>")
        parts += _plots(out, task, family)
    rank_by = {t: tc.rank_by for t, tc in cfg.tasks.items()}
    parts.append('<h2 id="policies">Policies and their episodes</h2>')
    for policy in dict.fromkeys(r.policy for r in results):
        parts.append(policy_view(policy, kinds.get(policy, ""), results, rank_by))
    parts.append(metadata_section(meta))
    return document("OctArm Gym leaderboard", "".join(parts))


def document(title: str, body: str, css: str = "") -> str:
    """A self-contained page: ``body`` with the inline styles (:data:`CSS` + ``css``) and
    the table-sorting script."""
    return ('<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
            f"<title>{_e(title)}</title>"
            f"<style>{CSS}{css}</style></head><body>{body}"
            f"<script>{JS}</script></body></html>\n")


def write_html(out: str | Path, plan: Plan, rows: Sequence[dict[str, Any]],
               results: Sequence[EpisodeResult], meta: dict[str, Any]) -> Path:
    """Write ``leaderboard.html`` into ``out`` (after the plots, which it inlines)."""
    path = Path(out) / HTML_FILE
    atomic_write_text(path, page(Path(out), plan, rows, results, meta))
    return path
