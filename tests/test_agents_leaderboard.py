"""Learned agents on the leaderboard: a trained run (``--runs``) and a user factory
(``--policy module:callable``) rank beside the baselines on the same episodes (through the
worker processes); ``octarm evaluate`` is the same code path; the training evaluator scores
with the leaderboard's metrics beside the strongest baseline."""

from __future__ import annotations

import json

import pytest
from agents_fakes import make_policy, tiny_config

from octarm_gym.apps import cli
from octarm_gym.apps.run_dirs import resolve_latest


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    from octarm_gym.agents.train import train

    cfg = tiny_config("tracking", "ppo", steps=512)
    return train(cfg, tmp_path_factory.mktemp("agent") / "my_agent", progress=False).run_dir


@pytest.mark.slow
@pytest.mark.training
def test_a_trained_run_and_a_user_policy_join_the_leaderboard(run_dir, tmp_path, capsys):
    root = tmp_path / "results"
    code = cli.main(["leaderboard", "--quick", "--tasks", "tracking_sines", "teleop",
                     "--scenarios", "nominal", "--episode-seconds", "0.5",
                     "--policies", "computed_torque_pd", "zero",
                     "--runs", str(run_dir), "--policy", "agents_fakes:make_policy",
                     "--out", str(root), "--workers", "2", "--no-progress"])
    printed = capsys.readouterr().out
    assert code == 0, printed
    doc = json.loads((resolve_latest(root) / "leaderboard.json").read_text())
    cells = {(r["task"], r["policy"]): r for r in doc["summary"]}
    for policy in ("my_agent", "make_policy", "computed_torque_pd", "zero"):
        assert ("tracking_sines", policy) in cells, policy
    # the tracking agent is skipped on teleop (another task); the user factory applies to all
    assert ("teleop", "my_agent") not in cells and ("teleop", "make_policy") in cells
    kinds = doc["metadata"]["policies"]
    assert kinds["my_agent"]["kind"] == "trained" and kinds["make_policy"]["kind"] == "user"
    assert {"task": "teleop", "policy": "my_agent"} in doc["metadata"]["skipped_not_applicable"]
    # the user policy is the constant 0: the same episodes as the zero baseline
    user, zero = cells[("tracking_sines", "make_policy")], cells[("tracking_sines", "zero")]
    assert user["metrics"]["return"]["mean"] == zero["metrics"]["return"]["mean"]
    assert "my_agent" in printed and "make_policy" in printed

    # octarm evaluate: the same plan and runner, the same numbers for the same episode
    out = tmp_path / "eval.json"
    assert cli.main(["evaluate", str(run_dir), "--task", "tracking_sines", "--episodes", "1",
                     "--episode-seconds", "0.5", "--json", str(out), "--no-progress"]) == 0
    row = json.loads(out.read_text())["rows"][0]
    assert row["metrics"] == cells[("tracking_sines", "my_agent")]["metrics"]


def test_evaluate_reports_why_a_run_does_not_fit(run_dir, capsys):
    assert cli.main(["evaluate", str(run_dir), "--task", "tracking_thesis"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "control_dt" in err[0]  # trained at 100 Hz, the task is 1 kHz
    assert cli.main(["evaluate", "no_such_policy", "--task", "tracking_sines"]) == 2
    assert "no_such_policy" in capsys.readouterr().err
    assert cli.main(["leaderboard", "--quick", "--policy", "agents_fakes:nope"]) == 2
    assert "nope" in capsys.readouterr().err


def test_the_training_evaluator_uses_the_leaderboard_beside_the_best_baseline(tmp_path):
    from octarm_gym.apps.leaderboard.training_eval import LeaderboardEvaluator

    cfg = tiny_config("tracking", "ppo", eval_task="tracking_sines", eval_episodes=1,
                      eval_episode_seconds=0.5)
    cache = tmp_path / "reference.json"
    ev = LeaderboardEvaluator(cfg, cache=cache, workers=1)
    # the best baseline on the evaluation episodes is a model-based controller, never a floor
    assert ev.reference_name.startswith(("computed_torque", "sliding_mode"))
    assert ev.reference_name not in ("zero", "random")
    result = ev(make_policy)
    assert {"return", "failure_rate", "rms_config_error", "ref_rms_config_error"} <= set(
        result.metrics)
    assert result.rank == (result.metrics["failure_rate"], result.metrics["rms_config_error"])
    assert result.metrics["rms_config_error"] > result.metrics["ref_rms_config_error"]
    assert ev.reference_name in result.summary
    again = LeaderboardEvaluator(cfg, cache=cache, workers=1)  # from the cache
    assert again.reference == ev.reference
    bad = tiny_config("tracking", "ppo", eval_task="tracking_thesis")
    with pytest.raises(ValueError, match="control_dt"):
        LeaderboardEvaluator(bad)


def _config_with_trained(tmp_path, trained):
    import yaml

    from octarm_gym.config import load_yaml

    data = load_yaml("leaderboard.yaml")
    data["trained"] = trained
    path = tmp_path / "lb.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.slow
@pytest.mark.training
def test_the_configs_trained_agents_rank_by_default_and_no_trained_leaves_them_out(
        run_dir, tmp_path, capsys):
    # a path relative to the config file's folder
    import shutil

    shutil.copytree(run_dir, tmp_path / "agents" / "shipped_agent")
    config = _config_with_trained(tmp_path, ["agents/shipped_agent"])
    common = ["leaderboard", "--config", str(config), "--quick", "--tasks", "tracking_sines",
              "--scenarios", "nominal", "--episode-seconds", "0.3", "--workers", "1",
              "--no-progress"]
    for flag, expected in (([], True), (["--no-trained"], False)):
        root = tmp_path / f"results{len(flag)}"
        assert cli.main([*common, *flag, "--out", str(root)]) == 0, capsys.readouterr()
        doc = json.loads((resolve_latest(root) / "leaderboard.json").read_text())
        policies = {r["policy"] for r in doc["summary"]}
        assert ("shipped_agent" in policies) is expected, policies
        assert "computed_torque_pd" in policies  # beside the config's policies, not instead
        if expected:
            assert doc["metadata"]["policies"]["shipped_agent"]["kind"] == "trained"
    # named explicitly with --policies: the agent alone beside the chosen ones
    root = tmp_path / "results_named"
    assert cli.main([*common, "--policies", "zero", "shipped_agent", "--out", str(root)]) == 0
    doc = json.loads((resolve_latest(root) / "leaderboard.json").read_text())
    assert {r["policy"] for r in doc["summary"]} == {"zero", "shipped_agent"}


@pytest.mark.parametrize("trained, needle", [(["no_such_agent"], "no_such_agent"),
                                             ("ppo_tracking", "key 'trained': Input should be a valid list"),
                                             ([3], "key 'trained.0': Input should be a valid string")])
def test_a_bad_trained_entry_is_one_line_before_any_episode(tmp_path, capsys, trained, needle):
    config = _config_with_trained(tmp_path, trained)
    out = tmp_path / "results"
    assert cli.main(["leaderboard", "--config", str(config), "--quick", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("octarm: error:") and needle in err[0], err
    assert not out.exists()


def test_the_shipped_agents_are_complete_runs_the_packaged_config_ranks():
    """Every agent of the packaged config's ``trained`` list is a shipped run with its model,
    normalization statistics and training curve: a finished run, or the best (validation)
    checkpoint of a stopped one, which its ``run.json`` records as shipped."""
    from octarm_gym.agents.run_dir import RunDir
    from octarm_gym.agents.zoo import ZOO_DIR, shipped_names
    from octarm_gym.apps.leaderboard.config import load_config
    from octarm_gym.apps.leaderboard.policies import default_registry

    cfg = load_config(None, default_registry())
    assert cfg.trained, "the packaged leaderboard ranks no learned agent"
    names = shipped_names()
    for path in cfg.trained:
        run = RunDir(path)
        assert run.path.parent == ZOO_DIR and run.path.name in names
        info = run.read_info()
        shipped = info.get("shipped") or {}
        assert info["status"] == "finished" or (
            shipped.get("checkpoint") == "best" and shipped.get("step")), (run.path, info["status"])
        for name in ("model.zip", "vecnormalize.pkl", "config.yml", "training_curve.png"):
            assert (run.path / name).is_file(), (run.path, name)
