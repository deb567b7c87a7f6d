"""The leaderboard's ranking as shown (headers say what the order is) and its plots (failed
episodes marked, error bars only with a spread, units on the axes)."""

from __future__ import annotations

import pytest
from leaderboard_fakes import fake_config, fake_registry
from matplotlib.collections import LineCollection
from rich.console import Console

from octarm_gym.apps.leaderboard import report
from octarm_gym.apps.leaderboard.config import parse_config
from octarm_gym.apps.leaderboard.runner import EpisodeResult, build_plan, run_episodes
from octarm_gym.evaluation.ranking import summarize_results


def teleop_run(seeds):
    """zero (never fails) and runaway (leaves the limits) on the fake teleop task."""
    registry = fake_registry(extra=True)
    cfg = parse_config(fake_config(episode_seconds=2.0), registry).select(
        registry, tasks=["teleop"], scenarios=["nominal", "noise"],
        policies=["runaway", "zero"], seeds=seeds)
    plan = build_plan(cfg, registry)
    return plan, run_episodes(plan.specs, progress=False).results


@pytest.fixture(scope="module")
def one_seed():
    plan, results = teleop_run([0])
    for r in results:  # the failing policy looks better on the ranking metric
        if r.policy == "runaway":
            r.metrics["rms_e2"] = 1e-6
    return plan, results, summarize_results(plan, results)


def test_ranking_header_says_failure_rate_first_and_the_order_follows_it(one_seed):
    plan, results, rows = one_seed
    assert {r.policy for r in results if r.failed} == {"runaway"}
    for scenario in ("nominal", "noise"):
        ranked = [r["policy"] for r in rows if r["scenario"] == scenario]
        assert ranked == ["zero", "runaway"]  # despite runaway's smaller rms_e2
    header = "ranked by failure rate first, then rms_e2 (lower is better)"
    console = Console(record=True, width=200, file=open("/dev/null", "w"))  # noqa: SIM115
    report.print_tables(plan, rows, console)
    assert f"teleop (teleop): {header}" in " ".join(console.export_text().split())
    meta = {"date": "d", "command": "c", "versions": {}, "git": None, "complete": True}
    md = report.markdown(plan, rows, meta)
    assert "ranked by failure rate first, then `rms_e2` (lower is better)" in md
    assert "ranked per scenario by failure rate first" in md


def test_bar_chart_marks_failures_and_has_no_error_bars_for_one_episode(one_seed):
    plan, _, rows = one_seed
    fig = report.bar_chart("teleop", "rms_e2", rows, ["nominal", "noise"], ["zero", "runaway"])
    ax = fig.axes[0]
    bars = ax.patches
    assert len(bars) == 4  # 2 policies x 2 scenarios, scenario by scenario
    assert [bool(b.get_hatch()) for b in bars] == [False, True, False, True]
    notes = [t.get_text() for t in ax.texts]
    assert notes == ["1/1 failed", "1/1 failed"]
    assert not any(isinstance(c, LineCollection) for c in ax.collections)  # no error bars
    assert not ax.lines  # and no caps
    legend = ax.get_legend()
    assert [t.get_text() for t in legend.get_texts()] == [
        "nominal", "noise", "failed episodes\n(metric until the failure)"]
    assert [bool(h.get_hatch()) for h in legend.legend_handles] == [False, False, True]
    assert ax.get_ylabel() == "RMS e2 (master-slave) [m]" and ax.get_xlabel() == "policy"
    for metric in ("return", "failure_rate", "min_beta", "chattering"):
        label = report.bar_chart("teleop", metric, rows, ["nominal"], ["zero"]).axes[0]
        assert label.get_ylabel().endswith("]")  # a unit on every axis, [-] if none


def test_bar_chart_error_bars_with_several_episodes():
    plan, results = teleop_run([0, 1])
    rows = summarize_results(plan, results)
    ax = report.bar_chart("teleop", "rms_e2", rows, ["nominal"], ["zero", "runaway"]).axes[0]
    (bars,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert len(bars.get_segments()) == 2


def _result(policy, curve, failed, seed_index=0):
    metrics = {"failed": failed, "failure_reason": "left limits" if failed else None}
    return EpisodeResult((0, 0, 0, seed_index), "t", "teleop", "nominal", policy, seed_index,
                         seed_index, metrics, curve)


def test_curve_chart_marks_a_policy_that_failed_at_its_first_step():
    results = [
        _result("good", {"t": [0.01, 0.02, 0.03], "error": [0.3, 0.2, 0.1]}, False),
        _result("step1", {"t": [0.01], "error": [0.5]}, True),  # a curve of one point
        _result("never", None, True),  # failed before its first step
    ]
    ax = report.curve_chart("t", "teleop", "nominal", ["good", "step1", "never"],
                            results).axes[0]
    legend = ax.get_legend()
    texts = [t.get_text() for t in legend.get_texts()]
    assert texts == ["good (mean of 1)", "step1 (mean of 1, 1 FAILED)",
                     "never (1 episode(s), 1 FAILED, no steps)"]
    handles = legend.legend_handles
    assert [h.get_marker() for h in handles] == ["None", "x", "x"]
    # the one-point curve is drawn (a marker), and its failure marked with an x there
    xs = [(tuple(line.get_xdata()), line.get_marker()) for line in ax.lines]
    assert ((0.01,), ".") in xs and ((0.01,), "x") in xs
    assert ax.get_xlabel() == "time [s]" and ax.get_ylabel() == "||e2|| [m]"
