"""``octarm leaderboard --quick`` end to end on the real envs and baselines."""

from __future__ import annotations

import csv
import importlib
import json

import gymnasium as gym
import pytest

from octarm_gym.apps import cli
from octarm_gym.config import load_yaml
from octarm_gym.apps.leaderboard.runner import ensure_envs_registered

ENV_IDS = ("OctArm/ConfigTracking-v0", "OctArm/SelfMotion-v0", "OctArm/Teleop-v0")


def _real_parts_missing() -> str | None:
    try:
        importlib.import_module("octarm_gym.baselines.registry")
        ensure_envs_registered()
    except ImportError as exc:
        return f"not built yet: {exc}"
    missing = [i for i in ENV_IDS if i not in gym.registry]
    return f"env ids not registered: {missing}" if missing else None


pytestmark = pytest.mark.skipif(_real_parts_missing() is not None,
                                reason=str(_real_parts_missing()))


def test_quick_leaderboard_end_to_end(tmp_path, capsys):
    out = tmp_path / "results"
    code = cli.main(["leaderboard", "--quick", "--out", str(out), "--workers", "2",
                     "--no-progress"])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert f"results in {out}" in printed
    for name in ("leaderboard.md", "leaderboard.json", "leaderboard.csv"):
        assert (out / name).stat().st_size > 0
    doc = json.loads((out / "leaderboard.json").read_text())
    meta = doc["metadata"]
    assert meta["complete"] and meta["episodes_done"] == meta["episodes_planned"]
    config = load_yaml("leaderboard.yaml")
    tasks = set(config["tasks"])
    assert {e["task"] for e in doc["episodes"]} == tasks
    # no episode crashed on an exception (a failure must be the arm's, not the code's)
    errors = [(e["task"], e["scenario"], e["policy"], e["failure_reason"])
              for e in doc["episodes"] if (e["failure_reason"] or "").startswith("error:")]
    assert not errors
    rows = list(csv.DictReader((out / "leaderboard.csv").open()))
    assert len(rows) == len(doc["episodes"])
    # the thesis's comparison is in the table: sliding mode vs computed-torque PD,
    # nominal and mismatched
    cells = {(r["task"], r["scenario"], r["policy"]) for r in doc["summary"]}
    for scenario in ("nominal", "mismatch"):
        for policy in ("sliding_mode", "computed_torque_pd"):
            assert ("tracking_thesis", scenario, policy) in cells
    md = (out / "leaderboard.md").read_text()
    assert "|policy|task|scenario|mean_return|std_return|" in md
    thesis = md.split("## Thesis Chapter 3")[1]
    for scenario in ("nominal", "mismatch"):
        for policy in ("sliding_mode", "computed_torque_pd"):
            assert f"|{policy}|tracking_thesis|{scenario}|" in thesis
    plots = {p.name for p in (out / "plots").glob("*.png")}
    for task in tasks:
        assert f"curves_{task}.png" in plots and f"bar_{task}_return.png" in plots


def test_real_episodes_identical_for_1_and_2_workers():
    from octarm_gym.apps.leaderboard.config import load_config
    from octarm_gym.apps.leaderboard.policies import default_registry
    from octarm_gym.apps.leaderboard.runner import build_plan, run_episodes

    registry = default_registry()
    cfg = load_config(None, registry).select(
        registry, tasks=["tracking_thesis", "teleop"], scenarios=["mismatch", "noise"],
        policies=["computed_torque_pd", "teleop_feedback_linearization", "random"],
        seeds=[3, 4], episode_seconds=0.2)
    plan = build_plan(cfg, registry)
    assert len(plan.specs) == 2 * 2 * 2 * 2
    one = run_episodes(plan.specs, workers=1, progress=False).results
    two = run_episodes(plan.specs, workers=2, progress=False).results
    assert [(r.task, r.scenario, r.policy, r.seed, r.metrics, r.curve) for r in one] == \
        [(r.task, r.scenario, r.policy, r.seed, r.metrics, r.curve) for r in two]
    assert all(r.metrics["steps"] > 0 for r in one)
    # mismatch and noise are drawn per seed: two seeds, two different episodes
    a, b = (r for r in one if r.scenario == "mismatch" and r.policy == "computed_torque_pd")
    assert a.metrics["rms_config_error"] != b.metrics["rms_config_error"]
