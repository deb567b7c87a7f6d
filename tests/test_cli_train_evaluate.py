"""``octarm train`` / ``evaluate`` / ``export`` as a user runs them: a resume continues the
run's own config, a seed group evaluates seed by seed with the spread across the seeds,
and careless input (a --set typo, a damaged model file, an unwritable output) is one line
``octarm: error: ...`` with exit code 2 before any work, leaving no empty run folder."""

from __future__ import annotations

import json
import shutil
import statistics

import pytest
from agents_fakes import tiny_config

from octarm_gym.agents.config import load_agent_config
from octarm_gym.agents.run_dir import RunDir
from octarm_gym.apps import cli
from octarm_gym.apps.run_dirs import resolve_latest
from octarm_gym.apps.seed_groups import format_number

UNWRITABLE = "/proc/self"  # a folder nobody can create files in, root included


def no_work(*args, **kwargs):
    pytest.fail("work started despite a user error")


def one_error_line(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("octarm: error: "), lines
    return lines[0]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A 512-step config file, and a seed group of two seeds trained from it with
    ``--set n_timesteps=256`` (checkpoints every 128 steps) under ``runs/``."""
    tmp = tmp_path_factory.mktemp("train")
    cfg = tiny_config("tracking", "ppo", steps=512, checkpoint_freq=128)
    (tmp / "tiny.yml").write_text(cfg.to_yaml())
    code = cli.main(["train", str(tmp / "tiny.yml"), "--seeds", "0-1", "--workers", "1",
                     "--set", "n_timesteps=256", "--out", str(tmp / "runs"), "--no-progress"])
    assert code == 0
    return tmp


def _copy_run(trained, dest):
    shutil.copytree(resolve_latest(trained / "runs") / "seed_0", dest)
    return RunDir(dest)


def test_resume_continues_the_runs_own_config_and_records_a_set(trained, tmp_path, capsys):
    run = _copy_run(trained, tmp_path / "run")
    shutil.rmtree(run.checkpoints / "step_000000256")  # as if killed after step 128
    resume = ["train", str(trained / "tiny.yml"), "--resume", "--out", str(run.path),
              "--no-progress"]
    capsys.readouterr()
    assert cli.main(resume) == 0
    assert "from step 128 to 256 steps" in capsys.readouterr().out
    info = run.read_info()
    # the run's budget (256, from its --set), not the file's 512
    assert load_agent_config(run.config).n_timesteps == 256 and info["n_timesteps"] == 256
    assert 256 <= info["steps"] < 512 and info["config"] == "tiny"
    assert info["resumes"][-1]["from_step"] == 128 and info["resumes"][-1]["changed"] == {}
    # a --set of the budget on a resume is applied and recorded
    steps = info["steps"]
    assert cli.main([*resume, "--set", f"n_timesteps={steps + 128}"]) == 0
    assert f"from step {steps}" in capsys.readouterr().out
    info = run.read_info()
    assert load_agent_config(run.config).n_timesteps == steps + 128
    assert info["n_timesteps"] == steps + 128 and info["steps"] >= steps + 128
    assert info["resumes"][-1]["changed"] == {"n_timesteps": {"from": 256, "to": steps + 128}}
    # any other --set is refused with one line, the run untouched
    files = (run.config.read_bytes(), run.info.read_bytes())
    assert cli.main([*resume, "--set", "learning_rate=0.1"]) == 2
    assert "learning_rate" in one_error_line(capsys)
    assert (run.config.read_bytes(), run.info.read_bytes()) == files


def test_evaluate_a_seed_group_evaluates_each_seed_and_prints_the_spread(trained, tmp_path,
                                                                          capsys):
    capsys.readouterr()
    code = cli.main(["evaluate", str(trained / "runs"), "--task", "tracking_sines",
                     "--episodes", "2", "--episode-seconds", "0.2", "--no-progress",
                     "--json", str(tmp_path / "out" / "eval.json")])
    out = capsys.readouterr().out
    assert code == 0, out
    doc = json.loads((tmp_path / "out" / "eval.json").read_text())
    rows = {r["policy"]: r for r in doc["rows"]}
    assert sorted(rows) == ["runs_seed0", "runs_seed1"]
    (group,) = doc["seed_groups"]
    assert sorted(group["seeds"]) == sorted(rows)
    means = [rows[p]["metrics"]["return"]["mean"] for p in group["seeds"]]
    spread = group["metrics"]["return"]
    assert spread["mean"] == pytest.approx(statistics.fmean(means), rel=1e-12)
    assert spread["std_across_seeds"] == pytest.approx(statistics.stdev(means), rel=1e-9)
    assert (spread["min"], spread["max"]) == (min(means), max(means))
    assert "spread across the seeds" in out
    assert (f"return: mean {format_number(spread['mean'])}, std "
            f"{format_number(spread['std_across_seeds'])}, min {format_number(min(means))}, "
            f"max {format_number(max(means))}") in out


def test_evaluate_errors_name_its_own_arguments_before_any_work(tmp_path, capsys,
                                                                  monkeypatch):
    from octarm_gym.apps.leaderboard import runner

    monkeypatch.setattr(runner, "run_episodes", no_work)
    (tmp_path / "empty").mkdir()
    (tmp_path / "notes.txt").write_text("x")
    for spec, why in ((tmp_path / "empty", "not a run directory of octarm train, a seed group"),
                      (tmp_path / "notes.txt", "not an .onnx file")):
        assert cli.main(["evaluate", str(spec), "--task", "tracking_sines"]) == 2
        line = one_error_line(capsys)
        assert f"RUN_OR_POLICY {spec}: " in line and why in line and "--runs" not in line
    assert cli.main(["evaluate", "zero", "--task", "tracking_sines", "--no-progress",
                     "--json", f"{UNWRITABLE}/x.json"]) == 2
    assert f"--json {UNWRITABLE}: cannot write there" in one_error_line(capsys)


def test_export_refuses_a_truncated_model_and_an_unwritable_out_before_any_work(
        trained, tmp_path, capsys, monkeypatch):
    from octarm_gym.agents import export

    run = _copy_run(trained, tmp_path / "run")
    monkeypatch.setattr(export, "export_policy", no_work)
    assert cli.main(["export", str(run.path), "--out", f"{UNWRITABLE}/x.onnx"]) == 2
    assert f"--out {UNWRITABLE}: cannot write there" in one_error_line(capsys)
    for model in [run.path / "model.zip", *run.checkpoints.glob("*/model.zip")]:
        model.write_bytes(model.read_bytes()[:500])
    assert cli.main(["export", str(run.path)]) == 2
    assert "model.zip wasn't a zip-file" in one_error_line(capsys)
    assert not (run.path / "policy.onnx").exists()


def test_a_set_typo_blames_the_set_with_the_nearest_key(tmp_path, capsys):
    code = cli.main(["train", "ppo_tracking", "--set", "n_timestep=3000",
                     "--out", str(tmp_path / "runs")])
    assert code == 2
    line = one_error_line(capsys)
    assert line == ("octarm: error: --set n_timestep: unknown key 'n_timestep' of "
                    "OctArm/ConfigTracking-v0; did you mean n_timesteps?")
    assert cli.main(["train", "ppo_tracking", "--set", "n_timesteps=-3",
                     "--out", str(tmp_path / "runs")]) == 2
    line = one_error_line(capsys)
    assert line.startswith("octarm: error: --set n_timesteps=-3: ") and ".yml" not in line
    assert not (tmp_path / "runs").exists()


def test_a_failed_start_leaves_no_run_folder_and_latest_where_it_was(trained, tmp_path,
                                                                      capsys):
    root = tmp_path / "runs"
    shutil.copytree(trained / "runs", root, symlinks=True)
    before = sorted(p.name for p in root.iterdir()), resolve_latest(root).name
    bad = ["train", str(trained / "tiny.yml"), "--set", "batch_size=1", "--no-progress"]
    assert cli.main([*bad, "--out", str(root)]) == 2  # SB3 rejects it when the model is built
    assert "ppo rejects the config" in one_error_line(capsys)
    assert (sorted(p.name for p in root.iterdir()), resolve_latest(root).name) == before
    assert cli.main([*bad, "--out", str(tmp_path / "new")]) == 2
    one_error_line(capsys)
    assert not (tmp_path / "new").exists()
