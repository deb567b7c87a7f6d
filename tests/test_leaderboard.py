"""The leaderboard runner, report and CLI on the fakes of leaderboard_fakes (tiny episodes)."""

from __future__ import annotations

import argparse
import csv
import json
from datetime import datetime
from pathlib import Path

import pytest
import yaml
from leaderboard_fakes import fake_config, fake_registry
from rich.console import Console

from octarm_gym.apps import cli, run_dirs
from octarm_gym.apps.commands import leaderboard as command
from octarm_gym.apps.leaderboard.config import parse_config
from octarm_gym.apps.leaderboard.runner import build_plan, run_episodes
from octarm_gym.apps.run_dirs import resolve_latest
from octarm_gym.evaluation.ranking import summarize_results


def plan_for(registry=None, **select):
    registry = registry or fake_registry(extra=True)
    cfg = parse_config(fake_config(), registry).select(registry, **select)
    return build_plan(cfg, registry)


def comparable(results):
    return [(r.task, r.scenario, r.policy, r.seed_index, r.seed, r.metrics, r.curve)
            for r in results]


def test_plan_skips_policies_not_applicable():
    plan = plan_for(fake_registry())
    assert plan.families == {"tracking_sines": "tracking", "self_motion": "self_motion",
                             "teleop": "teleop"}
    assert set(plan.skipped) == {("self_motion", "tracking_only"), ("teleop", "tracking_only")}
    # 3 tasks x 4 scenarios x 2 seeds x (4 policies on tracking, 3 elsewhere)
    assert len(plan.specs) == 4 * 2 * (4 + 3 + 3)
    assert [s.order for s in plan.specs] == sorted(s.order for s in plan.specs)
    spec = next(s for s in plan.specs if s.scenario == "mismatch" and s.task == "teleop")
    assert spec.env_kwargs == {"mismatch": {"mass": [0.8, 1.2]}, "episode_seconds": 0.3}
    spec = next(s for s in plan.specs if s.scenario == "noise" and s.task == "tracking_sines")
    assert spec.env_kwargs == {"trajectory": "sines", "noise_snr_db": 40, "episode_seconds": 0.3}
    # every policy sees the same seeds
    seeds = {(s.task, s.scenario, s.policy): s.seed for s in plan.specs if s.seed_index == 1}
    assert set(seeds.values()) == {1}


def test_task_runs_only_its_scenarios():
    registry = fake_registry()
    data = fake_config()
    data["tasks"]["teleop"]["scenarios"] = ["nominal", "noise"]
    plan = build_plan(parse_config(data, registry), registry)
    assert {s.scenario for s in plan.specs if s.task == "teleop"} == {"nominal", "noise"}
    assert {s.scenario for s in plan.specs if s.task == "self_motion"} == set(data["scenarios"])
    assert plan.skipped_scenarios == [("teleop", "mismatch"), ("teleop", "pneumatic")]
    # --scenarios pneumatic: teleop has nothing to run, the others do
    cfg = parse_config(data, registry).select(registry, scenarios=["pneumatic"])
    plan = build_plan(cfg, registry)
    assert {s.task for s in plan.specs} == {"tracking_sines", "self_motion"}
    assert plan.families["teleop"] == "teleop"
    data["tasks"]["teleop"]["scenarios"] = ["nominal", "windy"]
    with pytest.raises(ValueError, match="unknown scenario .*'windy'.*valid scenarios are"):
        parse_config(data, registry)


def test_env_that_cannot_be_made_fails_before_any_episode():
    registry = fake_registry()
    data = fake_config()
    data["scenarios"]["pneumatic"] = {"actuation": "hydraulic"}
    cfg = parse_config(data, registry)
    with pytest.raises(ValueError, match="scenario 'pneumatic': cannot make .*hydraulic"):
        build_plan(cfg, registry)
    data["scenarios"]["pneumatic"] = {"actuaton": "pneumatic"}
    with pytest.raises(ValueError, match="unexpected keyword argument 'actuaton'"):
        build_plan(parse_config(data, registry), registry)
    data = fake_config()
    data["tasks"]["teleop"]["rank_by"] = "rms_config_error"
    with pytest.raises(ValueError, match="not a metric of 'teleop' tasks"):
        build_plan(parse_config(data, registry), registry)


def test_bad_policy_override_stops_the_plan_before_any_episode():
    registry = fake_registry()
    data = fake_config()
    data["policies"]["p_control"] = {"overrides": {"gian": 5.0}}
    with pytest.raises(ValueError, match=r"policy 'p_control' on task 'tracking_sines' "
                       r"\(overrides \{'gian': 5.0\}\): TypeError: .*keyword argument 'gian'"):
        build_plan(parse_config(data, registry), registry)
    # a policy not applicable to a task is not made on it
    data["policies"]["p_control"] = {}
    data["policies"]["tracking_only"] = {"overrides": {"gain": 2.0}}
    plan = build_plan(parse_config(data, registry), registry)
    assert {s.task for s in plan.specs if s.policy == "tracking_only"} == {"tracking_sines"}


def test_raising_policy_fails_its_episode_only_and_results_match_for_1_and_2_workers():
    plan = plan_for(tasks=["tracking_sines"], scenarios=["nominal", "noise"],
                    policies=["p_control", "random", "flaky", "runaway"], seeds=[0, 1, 2])
    assert len(plan.specs) == 2 * 4 * 3
    one = run_episodes(plan.specs, workers=1, progress=False)
    two = run_episodes(plan.specs, workers=2, progress=False)
    assert not one.interrupted and not two.interrupted
    assert len(one.results) == len(plan.specs)
    assert comparable(one.results) == comparable(two.results)  # identical, in spec order
    by = {(r.scenario, r.policy, r.seed): r for r in one.results}
    # the flaky policy raises at step 3 of the seed-1 episodes: those fail, with the text
    for scenario in ("nominal", "noise"):
        bad = by[(scenario, "flaky", 1)]
        assert bad.errored and not bad.failed and bad.metrics["steps"] == 2
        assert bad.metrics["error"] == "RuntimeError: flaky policy broke at step 3"
        assert "RuntimeError" in bad.traceback
        for seed in (0, 2):
            assert not by[(scenario, "flaky", seed)].failed
    # the runaway policy needs 1.5 s to leave the fake's limits: within 0.3 s it only
    # tracks badly, which is not a failure
    assert not any(by[(s, "runaway", k)].failed for s in ("nominal", "noise") for k in (0, 1, 2))
    # the random policy is seeded per episode: different seeds, different actions
    assert (by[("nominal", "random", 0)].metrics["chattering"]
            != by[("nominal", "random", 1)].metrics["chattering"])


def test_termination_with_reason_is_a_failure():
    registry = fake_registry(extra=True)
    cfg = parse_config(fake_config(episode_seconds=2.0), registry).select(
        registry, tasks=["teleop"], scenarios=["nominal"], policies=["runaway", "zero"],
        seeds=[0])
    out = run_episodes(build_plan(cfg, registry).specs, progress=False)
    runaway, zero = out.results
    assert runaway.policy == "runaway" and runaway.failed
    assert runaway.metrics["failure_reason"].startswith("left limits: q")
    assert runaway.metrics["steps"] < 200
    assert not zero.failed and zero.metrics["steps"] == 200
    rows = summarize_results(build_plan(cfg, registry), out.results)
    assert [r["policy"] for r in rows] == ["zero", "runaway"]  # failures rank last
    assert rows[1]["failures"] == {"left limits": 1}


def test_interrupt_keeps_finished_episodes():
    plan = plan_for(tasks=["tracking_sines"], scenarios=["nominal"], policies=["zero"],
                    seeds=[0, 1, 2, 3])
    seen = []

    def stop_after_two(res):
        seen.append(res)
        if len(seen) == 2:
            raise KeyboardInterrupt

    out = run_episodes(plan.specs, progress=False, on_result=stop_after_two)
    assert out.interrupted and [r.seed for r in out.results] == [0, 1]


def args_for(tmp_path: Path, *extra: str) -> argparse.Namespace:
    cfg_path = tmp_path / "lb.yaml"
    if not cfg_path.exists():
        cfg_path.write_text(yaml.safe_dump(fake_config(), sort_keys=False))
    return cli.build_parser().parse_args(
        ["leaderboard", "--config", str(cfg_path), "--no-progress", *extra])


def quiet() -> Console:
    return Console(file=open("/dev/null", "w"), width=200)  # noqa: SIM115


def test_quick_leaderboard_writes_all_files(tmp_path):
    root = tmp_path / "results"
    args = args_for(tmp_path, "--quick", "--out", str(root), "--workers", "2")
    console = Console(record=True, width=250, file=open("/dev/null", "w"))  # noqa: SIM115
    assert command.run(args, registry=fake_registry(), console=console) == 0
    shown = " ".join(console.export_text().split())  # the table titles may wrap
    out = resolve_latest(root)
    assert out is not None and out.parent == root
    assert ("tracking_sines (tracking): ranked by failure rate first, then rms_config_error "
            "(lower is better)") in shown
    assert f"results in {out}" in shown
    for name in ("leaderboard.md", "leaderboard.json", "leaderboard.csv"):
        assert (out / name).is_file()
    doc = json.loads((out / "leaderboard.json").read_text())
    meta = doc["metadata"]
    assert meta["complete"] and meta["seeds"] == [0] and meta["workers"] == 2
    for dist in ("octarm-gym", "numpy", "scipy", "gymnasium", "stable-baselines3", "torch",
                 "numba"):
        assert dist in meta["versions"]
    assert {"date", "command", "git", "python", "config"} <= set(meta)
    # quick: 2 scenarios x 1 seed x (4 + 3 + 3) applicable policies
    assert len(doc["episodes"]) == 2 * 10 == meta["episodes_planned"]
    assert len(doc["summary"]) == 20 and len(doc["curves"]) == 20
    rows = list(csv.DictReader((out / "leaderboard.csv").open()))
    assert len(rows) == 20
    assert {"task", "scenario", "policy", "seed", "failed", "return", "chattering",
            "rms_config_error", "rms_tip_drift", "rms_e2", "min_beta"} <= set(rows[0])
    md = (out / "leaderboard.md").read_text()
    assert "|policy|task|scenario|mean_return|std_return|rms_config_error|" in md
    tracking_section = md.split("## tracking_sines")[1].split("## ")[0]
    assert tracking_section.count("|p_control|tracking_sines|nominal|") == 1
    assert "Not applicable (skipped): tracking_only on self_motion" in md
    comparison = md.split("## P control vs zero")[1].split("\n\n")[2].splitlines()
    assert [line.split("|")[1:4] for line in comparison[2:]] == [
        ["zero", "tracking_sines", "nominal"], ["p_control", "tracking_sines", "nominal"],
        ["zero", "tracking_sines", "noise"], ["p_control", "tracking_sines", "noise"]]
    plots = sorted(p.name for p in (out / "plots").iterdir())
    assert "bar_tracking_sines_rms_config_error.png" in plots
    assert "bar_teleop_min_beta.png" in plots
    assert {"curves_tracking_sines.png", "curves_self_motion.png", "curves_teleop.png"} \
        <= set(plots)
    assert all((out / "plots" / p).read_bytes()[:4] == b"\x89PNG" for p in plots)
    assert not list(out.rglob("*.tmp"))  # atomic writes leave no temporaries


def test_existing_results_are_never_silently_overwritten(tmp_path):
    root = tmp_path / "results"
    base = ["--out", str(root), "--tasks", "teleop", "--scenarios", "nominal",
            "--policies", "zero", "--seeds", "0", "--episode-seconds", "0.05", "--workers", "1"]
    reg = fake_registry()

    def policies_in(run):
        doc = json.loads((run / "leaderboard.json").read_text())
        return {e["policy"] for e in doc["episodes"]}

    assert command.run(args_for(tmp_path, *base), registry=reg, console=quiet()) == 0
    first = resolve_latest(root)
    assert first.parent == root and policies_in(first) == {"zero"}
    first_bytes = (first / "leaderboard.json").read_bytes()
    # a second run (in the same second or not): its own folder; the first is untouched
    assert command.run(args_for(tmp_path, *base[:-2], "--policies", "random"), registry=reg,
                       console=quiet()) == 0
    second = resolve_latest(root)
    assert second != first and second.parent == root and policies_in(second) == {"random"}
    assert (first / "leaderboard.json").read_bytes() == first_bytes
    assert sorted(p.name for p in root.iterdir()) == sorted([first.name, second.name, "latest"])
    assert not (root / "leaderboard.json").exists()  # never the root itself
    # --force writes into the folder given: no timestamped subfolder, `latest` unchanged
    forced = [*base[:-2], "--policies", "random", "--force", "--out", str(first)]
    assert command.run(args_for(tmp_path, *forced), registry=reg, console=quiet()) == 0
    assert policies_in(first) == {"random"}
    assert sorted(p.name for p in first.iterdir()) == sorted(
        ["leaderboard.json", "leaderboard.csv", "leaderboard.md", "leaderboard.html", "plots"])
    assert resolve_latest(root) == second


def test_run_folders_are_timestamped_and_collision_proof(tmp_path):
    now = datetime(2026, 12, 14, 10, 15, 0)
    root = tmp_path / "results"
    first = run_dirs.reserve_run_dir(root, now=now)
    assert first == root / "2026-12-14T101500" and first.is_dir()
    # the same second again (another process, or a fast machine): a counter suffix
    assert run_dirs.reserve_run_dir(root, now=now) == root / "2026-12-14T101500-1"
    assert run_dirs.reserve_run_dir(root, now=now) == root / "2026-12-14T101500-2"
    assert run_dirs.update_latest(first) == root / "latest"
    assert run_dirs.resolve_latest(root) == first.resolve()
    run_dirs.update_latest(root / "2026-12-14T101500-2")
    assert run_dirs.resolve_latest(root).name == "2026-12-14T101500-2"
    # --force: the folder itself, created if new; a root of runs is refused
    assert run_dirs.reserve_run_dir(tmp_path / "mine", force=True) == tmp_path / "mine"
    assert run_dirs.reserve_run_dir(root / "latest", force=True) == root / "latest"
    with pytest.raises(ValueError, match="holds timestamped runs"):
        run_dirs.reserve_run_dir(root, force=True)
    (tmp_path / "x").write_text("x")
    for force in (False, True):
        with pytest.raises(ValueError, match="exists and is not a folder"):
            run_dirs.reserve_run_dir(tmp_path / "x", force=force)


def test_latest_falls_back_to_a_text_file_without_symlinks(tmp_path, monkeypatch):
    run = run_dirs.reserve_run_dir(tmp_path, now=datetime(2026, 1, 2, 3, 4, 5))

    def no_symlinks(*args, **kwargs):
        raise OSError("symlinks not supported")

    monkeypatch.setattr(run_dirs.os, "symlink", no_symlinks)
    assert run_dirs.update_latest(run) == tmp_path / "latest"
    assert (tmp_path / "latest").read_text() == "2026-01-02T030405\n"
    assert run_dirs.resolve_latest(tmp_path) == run


@pytest.mark.parametrize("option, name, valid", [
    ("--tasks", "walking", "valid tasks are ['tracking_sines', 'self_motion', 'teleop']"),
    ("--policies", "ppo", "valid policies are ['p_control', 'tracking_only', 'zero', 'random']"),
    ("--scenarios", "windy", "valid scenarios are ['nominal', 'mismatch', 'noise', 'pneumatic']"),
])
def test_cli_unknown_names_fail_at_once(tmp_path, monkeypatch, capsys, option, name, valid):
    from octarm_gym.apps.leaderboard import policies, runner

    monkeypatch.setattr(policies, "default_registry", lambda: fake_registry())
    monkeypatch.setattr(runner, "build_plan", lambda *a: pytest.fail("work started"))
    cfg_path = tmp_path / "lb.yaml"
    cfg_path.write_text(yaml.safe_dump(fake_config(), sort_keys=False))
    out = tmp_path / "results"
    code = cli.main(["leaderboard", "--config", str(cfg_path), "--out", str(out), option, name])
    assert code == 2
    err = capsys.readouterr().err
    assert f"octarm: error: unknown {option[2:-1].replace('ie', 'y')}" in err
    assert valid in err
    assert not out.exists()
