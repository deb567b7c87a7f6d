"""Multi-seed training (``octarm train CONFIG --seeds``) on the process backend: one run
directory per seed and a summary whose mean and spread are those of the runs' final
evaluations; ``octarm leaderboard --runs <group>/*`` ranks every seed and reports the spread
across the seeds beside the spread across episodes."""

from __future__ import annotations

import json
import math
import statistics

import pytest
from agents_fakes import write_evaluated_config

from octarm_gym.agents.run_dir import RunDir
from octarm_gym.apps import cli
from octarm_gym.apps.run_dirs import resolve_latest
from octarm_gym.apps.seed_groups import parse_seeds

pytestmark = [pytest.mark.slow, pytest.mark.training]


def test_seed_lists_parse_and_bad_ones_name_the_problem():
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("3, 0-1,9") == [3, 0, 1, 9]
    for bad, why in (("4-1", "reversed"), ("0,0", "given twice"), ("-1", "expected"),
                     ("a", "expected"), ("", "expected")):
        with pytest.raises(ValueError, match=why):
            parse_seeds(bad)


@pytest.fixture(scope="module")
def group(tmp_path_factory):
    """Two seeds x 1024 steps of a tiny PPO config, evaluated on the leaderboard's task."""
    tmp = tmp_path_factory.mktemp("seeds")
    code = cli.main(["train", str(write_evaluated_config(tmp, 1024)), "--seeds", "0-1",
                     "--workers", "1", "--out", str(tmp / "runs"), "--no-progress"])
    assert code == 0
    return resolve_latest(tmp / "runs")


def test_two_seeds_write_two_run_directories_and_their_summary(group):
    runs = [RunDir(group / f"seed_{s}") for s in (0, 1)]
    infos = [r.read_info() for r in runs]
    assert [i["status"] for i in infos] == ["finished", "finished"]
    assert all(i["steps"] >= 1024 and (r.path / "model.zip").is_file()
               for i, r in zip(infos, runs))
    # each run trained with its own seed, everything else equal
    seeds = [r.config.read_text().split("seed: ")[1].split(",")[0] for r in runs]
    assert seeds == ["0", "1"]
    finals = [i["last_evaluation"] for i in infos]
    assert finals[0]["return"] != finals[1]["return"]  # different seeds, different agents
    summary = json.loads((group / "summary.json").read_text())
    assert summary["complete"] and summary["seeds"] == [0, 1] and summary["finished"] == 2
    assert [r["status"] for r in summary["runs"]] == ["finished", "finished"]
    for metric in ("return", "failure_rate", "rms_config_error"):
        values = [f[metric] for f in finals]
        agg = summary["final_evaluation"][metric]
        assert agg["n"] == 2 and agg["mean"] == pytest.approx(statistics.fmean(values), rel=1e-12)
        assert agg["std"] == pytest.approx(statistics.stdev(values), rel=1e-12, abs=1e-15)
    assert "|return|" in (group / "summary.md").read_text()
    # the baselines' reference was computed once for the group and shared
    assert all((r.path / "reference.json").read_bytes() == (group / "reference.json").read_bytes()
               for r in runs)


def test_the_leaderboard_reports_the_spread_across_seeds(group, tmp_path, capsys):
    root = tmp_path / "results"
    code = cli.main(["leaderboard", "--tasks", "tracking_sines", "--scenarios", "nominal",
                     "--episodes", "2", "--episode-seconds", "0.2", "--policies", "zero",
                     "--no-trained", "--runs", *map(str, sorted(group.iterdir())),
                     "--out", str(root), "--workers", "1", "--no-progress"])
    printed = capsys.readouterr().out
    assert code == 0, printed
    doc = json.loads((resolve_latest(root) / "leaderboard.json").read_text())
    name = group.parent.name  # the root of the timestamped group folder
    seeds = [f"{name}_seed0", f"{name}_seed1"]
    rows = {r["policy"]: r for r in doc["summary"]}
    assert set(seeds) <= set(rows) and "zero" in rows
    (g,) = doc["seed_groups"]
    assert g["group"] == name and g["seeds"] == seeds and g["episodes_per_seed"] == [2, 2]
    for metric in ("return", "rms_config_error"):
        means = [rows[s]["metrics"][metric]["mean"] for s in seeds]
        stds = [rows[s]["metrics"][metric]["std"] for s in seeds]
        agg = g["metrics"][metric]
        assert agg["mean"] == pytest.approx(statistics.fmean(means), rel=1e-12)
        assert agg["std_across_seeds"] == pytest.approx(statistics.stdev(means), rel=1e-12)
        assert agg["std_across_episodes"] == pytest.approx(statistics.fmean(stds), rel=1e-12)
        assert math.isfinite(agg["std_across_seeds"]) and agg["std_across_seeds"] > 0
    md = (resolve_latest(root) / "leaderboard.md").read_text()
    assert "## Seed groups: spread across seeds" in md and f"|{name}|tracking_sines|" in md
    assert "seed groups" in printed
    # the group folder itself names the same runs
    again = tmp_path / "again"
    assert cli.main(["leaderboard", "--tasks", "tracking_sines", "--scenarios", "nominal",
                     "--episodes", "2", "--episode-seconds", "0.2", "--policies", "zero",
                     "--no-trained", "--runs", str(group), "--out", str(again),
                     "--workers", "1", "--no-progress"]) == 0
    doc2 = json.loads((resolve_latest(again) / "leaderboard.json").read_text())
    assert doc2["seed_groups"] == doc["seed_groups"]
