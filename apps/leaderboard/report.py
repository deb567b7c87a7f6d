"""Rank the results and write them: terminal tables, ``leaderboard.{md,json,csv}``, plots.

Ranking, per task and scenario: by failure rate (lower first), then the task's ``rank_by``
metric (its direction from :data:`~octarm_gym.evaluation.metrics.METRICS`), then the order
of the policies in the config. A cell where the policy (or the env) raised is not ranked: its
row has status ``error`` (rank None), comes after the ranked rows and is marked ERROR in every
output; its metrics cover the episodes that did not raise. ``leaderboard.md`` follows the shape
of rl-baselines3-zoo's ``benchmark.md``: one row per policy and scenario. A run stopped early
(Ctrl-C) says PARTIAL, with the episodes done and planned, at the top of every output, and
leaves out the tasks that never ran. Every file is written atomically (a temporary file in the
same folder, then ``os.replace``).
"""

from __future__ import annotations

import csv
import io
import json
import math
import platform
import subprocess
import sys
from collections.abc import Sequence
from datetime import datetime
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

import numpy as np

from octarm_gym.apps.leaderboard.runner import EpisodeResult, Plan
from octarm_gym.evaluation.metrics import ERROR_SIGNAL_LABEL, KEY_METRICS, METRICS
from octarm_gym.evaluation.numbers import format_number
from octarm_gym.evaluation.ranking import ranking_text
from octarm_gym.files import atomic_write_bytes, atomic_write_text, to_jsonable

OUTPUT_FILES = ("leaderboard.md", "leaderboard.json", "leaderboard.csv")
PLOTS_DIR = "plots"
VERSIONED = ("octarm-gym", "numpy", "scipy", "gymnasium", "stable-baselines3", "torch",
             "numba", "matplotlib", "rich", "pyyaml")
# fixed leading CSV columns; the metrics follow in METRICS order
CSV_HEAD = ("task", "family", "scenario", "policy", "seed_index", "seed", "status", "failed",
            "failure_reason", "error", "steps", "seconds", "nonfinite_actions")


# ---------------------------------------------------------------- metadata

def _git_commit() -> dict[str, Any] | None:
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], check=True,
                                capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], check=True, capture_output=True,
                               text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit, "dirty": bool(dirty)}


def _command_line() -> list[str]:
    argv = list(sys.argv)
    if argv and Path(argv[0]).name == "octarm":
        argv[0] = "octarm"
    return argv


def versions() -> dict[str, str | None]:
    """Installed versions of the package and its main dependencies (None if absent)."""
    out: dict[str, str | None] = {}
    for dist in VERSIONED:
        try:
            out[dist] = importlib_metadata.version(dist)
        except importlib_metadata.PackageNotFoundError:
            out[dist] = None
    return out


def collect_metadata(plan: Plan, command: Sequence[str] | None, workers: int,
                     wall_seconds: float, interrupted: bool, n_results: int) -> dict[str, Any]:
    cfg = plan.config
    return {
        "date": datetime.now().astimezone().isoformat(timespec="seconds"),
        "command": " ".join(command if command is not None else _command_line()),
        "versions": versions(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "git": _git_commit(),
        "seeds": list(cfg.episode_seeds),
        "episodes_per_cell": cfg.episodes,
        "episode_seconds": cfg.episode_seconds,
        "workers": workers,
        "wall_seconds": round(wall_seconds, 3),
        "complete": not interrupted and n_results == len(plan.specs),
        "episodes_planned": len(plan.specs),
        "episodes_done": n_results,
        "skipped_not_applicable": [{"task": t, "policy": p} for t, p in plan.skipped],
        "skipped_scenarios": [{"task": t, "scenario": s} for t, s in plan.skipped_scenarios],
        "policies": {s.policy: {"kind": s.entry.kind, "description": s.entry.description}
                     for s in plan.specs},
        "config": cfg.to_dict(),
    }


# ---------------------------------------------------------------- tables

def _fmt_agg(agg: dict[str, Any] | None, ci: bool = True) -> str:
    if not agg or agg.get("mean") is None:
        return "-"
    text = format_number(agg["mean"])
    if ci and agg.get("ci_low") is not None:
        text += f" [{format_number(agg['ci_low'])}, {format_number(agg['ci_high'])}]"
    return text


def table_columns(family: str) -> list[str]:
    return ["policy", "task", "scenario", "mean_return", "std_return",
            *KEY_METRICS[family], "failure_rate", "episodes"]


def table_cells(row: dict[str, Any]) -> list[str]:
    m = row["metrics"]
    ret = m["return"]
    return [row["policy"], row["task"], row["scenario"], format_number(ret["mean"]),
            format_number(ret["std"]),
            *(_fmt_agg(m.get(k)) for k in KEY_METRICS[row["family"]]),
            format_number(m["failure_rate"]["mean"]), str(row["episodes"])]


# ---------------------------------------------------------------- outputs

def partial_note(meta: dict[str, Any]) -> str | None:
    """``PARTIAL: k of n episodes done ...`` for a run stopped early, else None."""
    if meta["complete"]:
        return None
    return (f"PARTIAL: {meta['episodes_done']} of {meta['episodes_planned']} planned episodes "
            "done (the run was interrupted)")


def _cell(row: dict[str, Any]) -> str:
    return f"{row['task']}/{row['scenario']}"


def error_lines(rows: Sequence[dict[str, Any]]) -> list[str]:
    """One line per (policy, exception text): how many episodes raised it, and where."""
    found: dict[tuple[str, str], list[tuple[str, int]]] = {}
    for r in rows:
        for text, n in r.get("errors", {}).items():
            found.setdefault((r["policy"], text), []).append((_cell(r), n))
    return [f"{policy} raised in {sum(n for _, n in cells)} episode(s) "
            f"({', '.join(c for c, _ in cells)}): {text}"
            for (policy, text), cells in found.items()]


def nonfinite_lines(rows: Sequence[dict[str, Any]]) -> list[str]:
    """One line per policy that sent non-finite actions: how many steps, and where."""
    found: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        if r.get("nonfinite_actions"):
            found.setdefault(r["policy"], []).append(r)
    return [f"{policy} sent NaN or infinite actions in {sum(r['nonfinite_actions'] for r in rs)}"
            f" of {sum(r['steps'] for r in rs)} steps "
            f"({', '.join(_cell(r) for r in rs)}); the env applied NaN as 0, inf as the bound"
            for policy, rs in found.items()]


def solve_time_lines(rows: Sequence[dict[str, Any]]) -> list[str]:
    """One line per cell whose policy recorded solve times (an optimizing controller): the
    mean over its episodes of each episode's p50 and p99 solve time per step."""
    lines = []
    for r in rows:
        p50, p99 = (r["metrics"].get(k) or {} for k in ("solve_time_p50", "solve_time_p99"))
        if p50.get("mean") is not None:
            lines.append(f"{r['policy']} ({_cell(r)}): solve time per step p50 "
                         f"{format_number(p50['mean'])} ms, p99 {format_number(p99.get('mean'))}"
                         " ms (mean over the episodes)")
    return lines


def _md_table(family: str, rows: Sequence[dict[str, Any]]) -> list[str]:
    cols = table_columns(family)
    lines = ["|" + "|".join(cols) + "|", "|" + "|".join("-" * max(3, len(c)) for c in cols) + "|"]
    for r in rows:
        cells = table_cells(r)
        if r.get("status") == "error":
            cells[0] = f"{cells[0]} **ERROR**"
            cells[-1] = f"{cells[-1]} + {sum(r['errors'].values())} raised"
        lines.append("|" + "|".join(cells) + "|")
    return lines


def rig_note(plan: Plan, scenarios: Sequence[str]) -> str:
    """The one sentence of ``leaderboard.md`` on what the rig ``scenarios``' rows add."""
    names = ", ".join(f"`{s}`" for s in scenarios)
    counts = sorted({len(plan.config.scenario_seeds(s)) for s in scenarios})
    return (f"Rows of {names} run each policy through the OctArm's deploy stack (encoder "
            "counts, the velocity filter, the allocation to regulator voltages, the safety "
            "supervisor, a transport) against the lockstep emulator, whose plant differs from "
            "the nominal model the policies know by a hidden calibration drawn per seed: they "
            "show what a policy does on the arm itself, a safety stop counting as a failure "
            f"({'/'.join(map(str, counts))} episode(s) per cell).")


def markdown(plan: Plan, rows: Sequence[dict[str, Any]], meta: dict[str, Any]) -> str:
    """``leaderboard.md``: per task, the benchmark.md-shaped table."""
    cfg = plan.config
    partial = partial_note(meta)
    lines = ["# OctArm Gym leaderboard", ""]
    if partial:
        lines += [f"**{partial}.** Tasks that never ran are left out; a cell's `episodes` "
                  "column says how many of its episodes ran.", ""]
    lines += [f"Generated {meta['date']} by `{meta['command']}`"
              f" (octarm-gym {meta['versions'].get('octarm-gym')}"
              + (f", commit {meta['git']['commit'][:10]}"
                 f"{'+dirty' if meta['git']['dirty'] else ''}" if meta.get("git") else "")
              + ").",
              ("Planned: " if partial else "")
              + f"{cfg.episodes} episode(s) of {cfg.episode_seconds:g} s per cell, seeds "
              f"{list(cfg.episode_seeds)}; metric values are means, with "
              f"{cfg.bootstrap.confidence:.0%} bootstrap intervals in brackets when a cell has "
              f">= {cfg.bootstrap.min_episodes} episodes. Rows are ranked per scenario by "
              "failure rate first, then the task's ranking metric; a failed episode's metrics "
              "cover the time until it failed. Rows marked ERROR (the policy raised) are not "
              "ranked: they follow the ranked rows.", ""]
    rigs = [s for s in cfg.scenarios
            if cfg.rig_options(s) is not None and any(r["scenario"] == s for r in rows)]
    if rigs:
        lines += [rig_note(plan, rigs), ""]
    not_run = [task for task in cfg.tasks if not any(r["task"] == task for r in rows)]
    for task, tc in cfg.tasks.items():
        family = plan.families[task]
        task_rows = [r for r in rows if r["task"] == task]
        if partial and not task_rows:
            continue
        lines += [f"## {task}", "",
                  f"`{tc.env_id}`" + (f" {tc.kwargs}" if tc.kwargs else "")
                  + f" ({family}); {ranking_text(tc.rank_by, '`')}.", ""]
        lines += [*_md_table(family, task_rows), ""]
        errors = error_lines(task_rows)
        if errors:
            lines += ["ERROR (not ranked; the exception's text per policy):", "",
                      *(f"- {line}" for line in errors), ""]
        nonfinite = nonfinite_lines(task_rows)
        if nonfinite:
            lines += ["Non-finite actions:", "", *(f"- {line}" for line in nonfinite), ""]
        timed = solve_time_lines(task_rows)
        if timed:
            lines += ["Solve times:", "", *(f"- {line}" for line in timed), ""]
    for comp in cfg.comparisons:
        chosen = [r for s in comp.scenarios for p in comp.policies for r in rows
                  if r["task"] == comp.task and r["scenario"] == s and r["policy"] == p]
        if not chosen:
            continue
        family = plan.families[comp.task]
        lines += [f"## {comp.title}", "",
                  f"Rows of `{comp.task}` side by side (comparison `{comp.name}`).", "",
                  *_md_table(family, chosen), ""]
    skipped = meta.get("skipped_not_applicable") or []
    if skipped:
        lines += ["Not applicable (skipped): "
                  + ", ".join(f"{s['policy']} on {s['task']}" for s in skipped) + ".", ""]
    skipped = meta.get("skipped_scenarios") or []
    if skipped:
        lines += ["Scenarios not run (not applicable to the task): "
                  + ", ".join(f"{s['scenario']} on {s['task']}" for s in skipped) + ".", ""]
    if partial and not_run:
        lines += ["Not run (interrupted before their first episode): "
                  + ", ".join(not_run) + ".", ""]
    return "\n".join(lines)


def to_json(rows: Sequence[dict[str, Any]], results: Sequence[EpisodeResult],
            meta: dict[str, Any], seed_groups: Sequence[dict[str, Any]] = ()) -> str:
    episodes = [{**r.row(), **({"traceback": r.traceback} if r.traceback else {})}
                for r in results]
    curves = [{"task": r.task, "scenario": r.scenario, "policy": r.policy,
               "seed_index": r.seed_index, "seed": r.seed,
               **{k: [float(f"{v:.6g}") for v in vals] for k, vals in r.curve.items()}}
              for r in results if r.curve]  # 6 significant digits: plots, not analysis
    partial = partial_note(meta)
    doc = {"status": "PARTIAL" if partial else "COMPLETE",
           **({"partial": partial} if partial else {}),
           "episodes_done": meta["episodes_done"], "episodes_planned": meta["episodes_planned"],
           "metadata": meta, "summary": list(rows), "episodes": episodes, "curves": curves}
    if seed_groups:  # trained runs of seed groups: the spread across seeds (seed_spread)
        doc["seed_groups"] = list(seed_groups)
    return json.dumps(to_jsonable(doc), indent=1, allow_nan=False) + "\n"


def to_csv(results: Sequence[EpisodeResult], meta: dict[str, Any] | None = None) -> str:
    """One row per episode; a partial run's first line is the comment ``# PARTIAL: ...``."""
    present = {k for r in results for k in r.metrics}
    cols = list(CSV_HEAD) + [k for k in METRICS if k in present and k not in CSV_HEAD]
    cols += sorted(present - set(cols))
    buf = io.StringIO()
    partial = partial_note(meta) if meta is not None else None
    if partial:
        buf.write(f"# {partial}\n")
    writer = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for r in results:
        row = to_jsonable(r.row())
        writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in cols})
    return buf.getvalue()


def _save_figure(fig: Any, path: Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    atomic_write_bytes(path, buf.getvalue())


def _wrap(name: str, width: int = 14) -> str:
    """A policy name broken at underscores into lines of about ``width`` characters."""
    lines: list[str] = []
    for part in name.split("_"):
        if lines and len(lines[-1]) + 1 + len(part) <= width:
            lines[-1] += "_" + part
        else:
            lines.append(part)
    return "_\n".join(lines)


def _axis_label(metric: str) -> str:
    info = METRICS[metric]
    return f"{info.label} [{info.unit}]"


def _new_figure(figsize: tuple[float, float]) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


FAILED_HATCH = "////"
ERROR_HATCH = "xxx"


def bar_chart(task: str, metric: str, rows: Sequence[dict[str, Any]],
              scenarios: Sequence[str], policies: Sequence[str], note: str | None = None) -> Any:
    """``metric`` per policy (groups) and scenario (colors), as a matplotlib Figure.

    Bars of cells with failed episodes are hatched and annotated ``k/n failed`` (their
    metrics cover only the time until the failure); a cell without a value says so. A cell
    where the policy raised (status ``error``) is cross-hatched and annotated ``ERROR``. Error
    bars (the bootstrap interval, else the standard deviation) only for cells of more than
    one episode. ``note``: added to the title (e.g. PARTIAL).
    """
    from matplotlib.patches import Patch

    legend_width = 2.2  # inches, right of the axes
    fig_width = max(5.0, 1.1 * len(policies) + 2) + legend_width
    fig = _new_figure((fig_width, 3.6))
    ax = fig.add_subplot()
    width = 0.8 / max(1, len(scenarios))
    x = np.arange(len(policies))
    by = {(r["scenario"], r["policy"]): r for r in rows}
    handles = []
    any_failed = any_error = False
    for i, scenario in enumerate(scenarios):
        xs = x + (i - (len(scenarios) - 1) / 2) * width
        means, lo, hi, spread, failed, n_eps, raised = [], [], [], [], [], [], []
        for p in policies:
            row = by.get((scenario, p)) or {}
            agg = row.get("metrics", {}).get(metric) or {}
            m = agg.get("mean")
            means.append(np.nan if m is None else m)
            n = int(row.get("episodes") or 0)
            rate = (row.get("metrics", {}).get("failure_rate") or {}).get("mean") or 0.0
            failed.append(int(round(rate * n)))
            n_eps.append(n)
            raised.append(sum((row.get("errors") or {}).values()))
            if m is not None and n > 1 and agg.get("ci_low") is not None:
                lo.append(max(0.0, m - agg["ci_low"])), hi.append(max(0.0, agg["ci_high"] - m))
            elif m is not None and n > 1 and agg.get("std") is not None:
                lo.append(agg["std"]), hi.append(agg["std"])
            else:
                lo.append(np.nan), hi.append(np.nan)
            spread.append(n > 1 and m is not None and np.isfinite(lo[-1]))
        bars = ax.bar(xs, means, width, label=scenario)
        handles.append(Patch(facecolor=bars.patches[0].get_facecolor(), label=scenario))
        for bar, xi, m, up, k, n, e in zip(bars.patches, xs, means, hi, failed, n_eps, raised):
            y = (m + (up if np.isfinite(up) else 0.0)) if np.isfinite(m) else 0.0  # above the bar
            if e > 0:
                any_error = True
                bar.set_hatch(ERROR_HATCH)
                bar.set_edgecolor("red")
                ax.annotate(f"ERROR: {e} raised", (xi, max(y, 0.0)), xytext=(0, 2),
                            textcoords="offset points", ha="center", va="bottom",
                            rotation=90, fontsize=6, color="red")
                continue
            if k > 0:
                any_failed = True
                bar.set_hatch(FAILED_HATCH)
                bar.set_edgecolor("black")
                bar.set_linewidth(0.5)
            if n == 0:
                continue
            if k > 0 or not np.isfinite(m):
                text = f"{k}/{n} failed" if np.isfinite(m) else f"{k}/{n} failed, no value"
                ax.annotate(text, (xi, max(y, 0.0)), xytext=(0, 2), textcoords="offset points",
                            ha="center", va="bottom", rotation=90, fontsize=6)
        mask = np.asarray(spread, bool)
        if mask.any():
            ax.errorbar(xs[mask], np.asarray(means)[mask],
                        yerr=[np.asarray(lo)[mask], np.asarray(hi)[mask]], fmt="none",
                        ecolor="black", elinewidth=0.8, capsize=2)
    if any_failed:
        handles.append(Patch(facecolor="white", edgecolor="black", hatch=FAILED_HATCH,
                             label="failed episodes\n(metric until the failure)"))
    if any_error:
        handles.append(Patch(facecolor="white", edgecolor="red", hatch=ERROR_HATCH,
                             label="ERROR: the policy\nraised (not ranked)"))
    ax.set_xticks(x, [_wrap(p) for p in policies], fontsize=8)
    ax.set_xlabel("policy", fontsize=8)
    ax.set_ylabel(_axis_label(metric), fontsize=8)
    ax.set_title(f"{task}: {metric}" + (f" ({note})" if note else ""), fontsize=9)
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(axis="y", alpha=0.3)
    ax.margins(y=0.25)  # room for the annotations
    fig.subplots_adjust(left=0.8 / fig_width, right=1 - (legend_width + 0.1) / fig_width,
                        top=0.91, bottom=0.24)  # no tight_layout: slow
    return fig


def curve_chart(task: str, family: str, scenario: str, policies: Sequence[str],
                results: Sequence[EpisodeResult], note: str | None = None) -> Any:
    """The error signal over time of ``policies`` (mean over episodes, min-max band).

    A failed episode's curve ends with an ``x`` at its failure, and its policy's legend
    entry says how many episodes failed, so a policy that failed at its first step (a
    curve of one point) is still visible and marked.
    """
    from matplotlib.lines import Line2D

    fig = _new_figure((6.0, 3.6))
    ax = fig.add_subplot()
    handles = []
    for policy in policies:
        eps = [r for r in results if r.task == task and r.scenario == scenario
               and r.policy == policy]
        curves = [r.curve for r in eps if r.curve]
        n_failed = sum(r.failed for r in eps)
        tag = f", {n_failed} FAILED" if n_failed else ""
        if not curves:
            handles.append(Line2D([], [], ls="none", marker="x", color="black",
                                  label=f"{policy} ({len(eps)} episode(s){tag}, no steps)"))
            continue
        longest = max(curves, key=lambda c: len(c["t"]))
        t = np.asarray(longest["t"])
        stack = np.full((len(curves), len(t)), np.nan)
        for i, c in enumerate(curves):  # shorter (failed) episodes: NaN after their end
            stack[i, : len(c["error"])] = c["error"][: len(t)]
        mean = np.nanmean(stack, axis=0)
        (line,) = ax.plot(t, mean, lw=1.2, marker="." if len(t) == 1 else None)
        if len(curves) > 1:
            ax.fill_between(t, np.nanmin(stack, axis=0), np.nanmax(stack, axis=0),
                            color=line.get_color(), alpha=0.15, lw=0)
        ends = [(r.curve["t"][-1], r.curve["error"][-1]) for r in eps if r.failed and r.curve]
        if ends:
            ax.plot(*np.asarray(ends).T, ls="none", marker="x", ms=7, mew=1.5,
                    color=line.get_color())
        # the legend entry: the line, with the failure marker if an episode failed
        handles.append(Line2D([], [], color=line.get_color(), lw=1.2,
                              marker="x" if n_failed else None, ms=7, mew=1.5,
                              label=f"{policy} (mean of {len(curves)}{tag})"))
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ERROR_SIGNAL_LABEL[family])
    ax.set_title(f"{task} ({scenario}): best {len(policies)} policies; x = failure"
                 + (f" ({note})" if note else ""), fontsize=9)
    ax.legend(handles=handles, fontsize=7)
    ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.13, right=0.98, top=0.91, bottom=0.14)
    return fig


def write_plots(out: Path, plan: Plan, rows: Sequence[dict[str, Any]],
                results: Sequence[EpisodeResult], note: str | None = None) -> list[Path]:
    """Bar charts per task and metric (:func:`bar_chart`); error curves of the top 3 ranked
    (:func:`curve_chart`). ``note``: added to every title (e.g. PARTIAL)."""
    cfg = plan.config
    paths: list[Path] = []
    plots = out / PLOTS_DIR
    for task in cfg.tasks:
        family = plan.families[task]
        task_rows = [r for r in rows if r["task"] == task]
        if not task_rows:
            continue
        scenarios = [s for s in cfg.scenarios if any(r["scenario"] == s for r in task_rows)]
        policies = [p for p in cfg.policies if any(r["policy"] == p for r in task_rows)]
        for metric in ("return", *KEY_METRICS[family], "failure_rate"):
            path = plots / f"bar_{task}_{metric}.png"
            _save_figure(bar_chart(task, metric, task_rows, scenarios, policies, note), path)
            paths.append(path)
        ref = "nominal" if "nominal" in scenarios else scenarios[0]
        best = [r["policy"] for r in sorted(task_rows, key=lambda r: r["rank"] or math.inf)
                if r["scenario"] == ref and r["rank"] is not None][:3]
        path = plots / f"curves_{task}.png"
        _save_figure(curve_chart(task, family, ref, best, results, note), path)
        paths.append(path)
    return paths


def write_outputs(out: str | Path, plan: Plan, rows: Sequence[dict[str, Any]],
                  results: Sequence[EpisodeResult], meta: dict[str, Any],
                  plots: bool = True) -> list[Path]:
    """Write leaderboard.md/.json/.csv and the plots into ``out``; returns the paths."""
    from octarm_gym.evaluation.seed_spread import seed_group_markdown, seed_group_rows

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    groups = seed_group_rows(plan, rows)
    atomic_write_text(out / "leaderboard.json", to_json(rows, results, meta, groups))
    atomic_write_text(out / "leaderboard.csv", to_csv(results, meta))
    md = markdown(plan, rows, meta)
    if groups:
        md = md.rstrip("\n") + "\n\n" + seed_group_markdown(groups)
    atomic_write_text(out / "leaderboard.md", md)
    paths = [out / name for name in OUTPUT_FILES]
    if plots:
        note = None if meta["complete"] else \
            f"PARTIAL {meta['episodes_done']}/{meta['episodes_planned']}"
        paths += write_plots(out, plan, rows, results, note)
    return paths


# short column headers of the terminal tables
SHORT = {"rms_config_error": "RMS err", "max_config_error": "max err",
         "control_effort_normalized": "effort", "chattering": "chatter",
         "rms_tip_drift": "RMS drift", "final_shape_error": "shape err", "rms_e1": "RMS e1",
         "rms_e2": "RMS e2", "min_beta": "min beta"}


def print_tables(plan: Plan, rows: Sequence[dict[str, Any]], console: Any) -> None:
    """The ranked table of each task, in the terminal (means; the files have the CIs)."""
    from rich import box
    from rich.table import Table

    for task, tc in plan.config.tasks.items():
        family = plan.families[task]
        task_rows = [r for r in rows if r["task"] == task]
        if not task_rows:
            continue
        table = Table(title=f"{task} ({family}): {ranking_text(tc.rank_by)}", title_justify="left",
                      box=box.SIMPLE_HEAD, pad_edge=False)
        table.add_column("scenario", no_wrap=True)
        table.add_column("#", justify="right")
        table.add_column("policy", no_wrap=True)
        table.add_column("return", justify="right", no_wrap=True)
        for k in KEY_METRICS[family]:
            table.add_column(SHORT.get(k, k), justify="right", no_wrap=True)
        table.add_column("fail", justify="right")
        table.add_column("n", justify="right")
        last = None
        for i, r in enumerate(task_rows):
            m = r["metrics"]
            ret = m["return"]
            ret_text = format_number(ret["mean"])
            if r["episodes"] > 1 and ret["std"] is not None:
                ret_text += f" ± {format_number(ret['std'])}"
            end = i + 1 < len(task_rows) and task_rows[i + 1]["scenario"] != r["scenario"]
            rank = "ERROR" if r["rank"] is None else str(r["rank"])
            table.add_row(r["scenario"] if r["scenario"] != last else "", rank,
                          r["policy"], ret_text,
                          *(format_number((m.get(k) or {}).get("mean")) for k in KEY_METRICS[family]),
                          format_number(m["failure_rate"]["mean"]),
                          str(r["episodes"]) + (f"+{sum(r['errors'].values())} raised"
                                                if r["rank"] is None else ""),
                          end_section=end)
            last = r["scenario"]
        console.print(table)
