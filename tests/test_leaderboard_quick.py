"""``octarm leaderboard --quick`` end to end on the real envs and baselines.

No skip: a missing dependency or an unregistered env fails these tests."""

from __future__ import annotations

import csv
import json

import gymnasium as gym
import pytest

from octarm_gym.apps import cli
from octarm_gym.apps.leaderboard.runner import ensure_envs_registered
from octarm_gym.apps.run_dirs import resolve_latest
from octarm_gym.config import load_yaml

ENV_IDS = ("OctArm/ConfigTracking-v0", "OctArm/SelfMotion-v0", "OctArm/Teleop-v0")


def test_real_parts_are_there():
    import octarm_gym.baselines.registry  # noqa: F401  (an ImportError fails, not skips)

    ensure_envs_registered()
    assert [i for i in ENV_IDS if i not in gym.registry] == []


def test_a_bad_baseline_override_stops_the_run(tmp_path, capsys, monkeypatch):
    from octarm_gym.apps.leaderboard import runner

    monkeypatch.setattr(runner, "run_episodes", lambda *a, **k: pytest.fail("work started"))
    config = load_yaml("leaderboard.yaml")
    config["policies"]["computed_torque_pd"] = {"overrides": {"kp_bogus": 3}}
    path = tmp_path / "lb.yaml"
    path.write_text(json.dumps(config))  # JSON is YAML
    code = cli.main(["leaderboard", "--config", str(path), "--quick", "--out",
                     str(tmp_path / "out"), "--tasks", "tracking_sines"])
    err = capsys.readouterr().err.splitlines()
    assert code == 2 and len(err) == 1
    assert ("octarm: error: policy 'computed_torque_pd' on task 'tracking_sines' (overrides "
            "{'kp_bogus': 3}): baseline 'computed_torque_pd': unknown override(s) ['kp_bogus']; "
            "allowed keys are ['actuator_aware', 'integral_gain', 'integral_limit', 'kp', 'kv', "
            "'lead_bound', 'stiffness_feedback']") == err[0]
    assert not (tmp_path / "out").exists()


def test_quick_leaderboard_end_to_end(tmp_path, capsys):
    root = tmp_path / "results"
    code = cli.main(["leaderboard", "--quick", "--out", str(root), "--workers", "2",
                     "--no-progress"])
    printed = capsys.readouterr().out
    assert code == 0, printed
    out = resolve_latest(root)
    assert out.parent == root.resolve()
    assert f"results in {root}/{out.name}" in printed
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
