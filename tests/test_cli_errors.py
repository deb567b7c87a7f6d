"""Every user error of every ``octarm`` command: one line ``octarm: error: ...``, exit code 2,
nothing run (the leaderboard's episodes, the reproductions and the demo's simulation are
replaced by functions that fail the test)."""

from __future__ import annotations

import pytest
import yaml
from leaderboard_fakes import fake_config, fake_registry

from octarm_gym.apps import cli
from octarm_gym.apps.errors import UsageError, user_input


def no_work(*args, **kwargs):
    pytest.fail("work started despite a user error")


@pytest.fixture
def files(tmp_path, monkeypatch):
    """Config files good and bad, a plain file, a root with a `latest`; no work possible."""
    from octarm_gym.apps.leaderboard import policies, runner
    from octarm_gym.apps.reproduce import chapter3, chapter4, chapter5
    from octarm_gym.model import dynamics

    monkeypatch.setattr(policies, "default_registry", lambda: fake_registry())
    monkeypatch.setattr(runner, "run_episodes", no_work)
    for mod in (chapter3, chapter4, chapter5):
        monkeypatch.setattr(mod, "run", no_work)
    monkeypatch.setattr(dynamics.PlanarPCC, "step", no_work)
    paths = {}

    def write(name, text):
        paths[name] = tmp_path / name
        paths[name].write_text(text)

    write("good.yaml", yaml.safe_dump(fake_config(), sort_keys=False))
    write("syntax.yaml", "tasks:\n  a: [1, 2\n  b: 3\n")
    write("list.yaml", "- 1\n- 2\n")
    write("shape.yaml", yaml.safe_dump(fake_config(tasks=3)))
    write("key.yaml", yaml.safe_dump(fake_config(episdoes=3)))
    bad = fake_config()
    bad["policies"]["p_control"] = {"overrides": {"gian": 5.0}}
    write("override.yaml", yaml.safe_dump(bad))
    bad = fake_config()
    bad["scenarios"]["pneumatic"] = {"actuaton": "pneumatic"}
    write("envkw.yaml", yaml.safe_dump(bad))
    write("noquick.yaml", yaml.safe_dump({k: v for k, v in fake_config().items()
                                          if k != "quick"}))
    write("afile", "x")
    (tmp_path / "root").mkdir()
    (tmp_path / "root" / "latest").symlink_to("nowhere")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "summary.json").write_text("{not json")
    monkeypatch.chdir(tmp_path)
    return tmp_path


LB = ["leaderboard", "--config", "good.yaml", "--no-progress", "--out", "out"]

CASES = [
    # top level
    (["demoo"], "invalid choice: 'demoo'"),
    (["--bogus"], "unrecognized arguments: --bogus"),
    # demo
    (["demo", "--seconds", "x"], "demo: argument --seconds: invalid float value: 'x'"),
    (["demo", "--seconds", "-1"], "--seconds must be a finite number > 0, got -1.0"),
    (["demo", "--seconds", "inf"], "--seconds must be a finite number > 0, got inf"),
    (["demo", "--every", "nan"], "--every must be a finite number > 0, got nan"),
    # leaderboard: options
    ([*LB, "--workers", "x"], "leaderboard: argument --workers: invalid int value: 'x'"),
    ([*LB, "--workers", "0"], "--workers must be >= 1, got 0"),
    ([*LB, "--episodes", "0"], "episodes must be an integer >= 1, got 0"),
    ([*LB, "--episode-seconds", "fast"], "argument --episode-seconds: invalid float value"),
    ([*LB, "--seeds", "1", "1"], "seeds must be distinct"),
    ([*LB, "--seeds", "-1"], "seeds: seeds must be integers >= 0, got -1"),
    ([*LB, "--episodes", "3", "--seeds", "0", "1"], "3 episodes need at least 3 seeds"),
    ([*LB, "--episode-seconds", "inf"], "episode_seconds must be a finite number > 0, got inf"),
    ([*LB, "--episode-seconds", "0"], "episode_seconds must be a finite number > 0, got 0.0"),
    ([*LB, "--tasks"], "argument --tasks: expected at least one argument"),
    ([*LB, "--tasks", "walking"], "unknown task ['walking']; valid tasks are"),
    ([*LB, "--policies", "ppo"], "unknown policy ['ppo']; valid policies are"),
    ([*LB, "--scenarios", "windy"], "unknown scenario ['windy']; valid scenarios are"),
    ([*LB, "--out"], "argument --out: expected one argument"),
    # leaderboard: config files
    ([*LB, "--config", "missing.yaml"], "leaderboard config not found: missing.yaml"),
    ([*LB, "--config", "syntax.yaml"], "syntax.yaml:3:4: invalid YAML: expected ',' or ']'"),
    ([*LB, "--config", "list.yaml"], "expected a YAML mapping at the top level, got list"),
    ([*LB, "--config", "shape.yaml"],
     "shape.yaml:51: key 'tasks': Input should be a valid dictionary, got 3"),
    ([*LB, "--config", "key.yaml"], "key.yaml:17: key 'episdoes': unknown key; did you mean"),
    ([*LB, "--config", "override.yaml"],
     "(overrides {'gian': 5.0}): TypeError: PPolicy.__init__() got an unexpected keyword"),
    ([*LB, "--config", "envkw.yaml"], "scenario 'pneumatic': cannot make"),
    ([*LB, "--config", "noquick.yaml", "--quick"], "no 'quick' profile in the config"),
    # leaderboard: output paths
    ([*LB, "--out", "afile"], "--out afile: afile exists and is not a folder"),
    ([*LB, "--out", "afile/sub"], "--out afile/sub: afile exists and is not a folder"),
    ([*LB, "--out", "/proc/x"], "--out /proc/x: cannot create the folder"),
    ([*LB, "--force", "--out", "/proc/self"], "--out /proc/self: cannot write there"),
    ([*LB, "--force", "--out", "root"], "this folder holds timestamped runs"),
    # reproduce
    (["reproduce"], "reproduce: the following arguments are required: chapter"),
    (["reproduce", "chapter9"], "argument chapter: invalid choice: 'chapter9'"),
    (["reproduce", "chapter4", "--out", "afile"], "--out afile: afile exists and is not a"),
    (["reproduce", "all", "--out", "/proc/x"], "--out /proc/x: cannot create the folder"),
    (["reproduce", "all", "--force", "--out", "/proc/self"], "cannot write there"),
    (["reproduce", "chapter5", "--force", "--out", "run"], "run/summary.json is not a readable"),
    (["reproduce", "chapter3", "--quick", "--bogus"], "unrecognized arguments: --bogus"),
    (["reproduce", "chapter3", "--model", "maple"], "argument --model: invalid choice: 'maple'"),
    (["reproduce", "all", "--model", "appendix_d"], "--model appendix_d applies to chapter3 only"),
]


@pytest.mark.parametrize("argv, message", CASES, ids=[" ".join(c[0]) for c in CASES])
def test_user_error_is_one_line_exit_2_before_any_work(files, capsys, argv, message):
    code = cli.main(argv)
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert code == 2, captured
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("octarm: error: ")
    assert message in lines[0]
    assert captured.out == ""
    assert not (files / "out").exists()  # not even the output folder


def test_user_input_turns_library_errors_into_usage_errors(tmp_path):
    with pytest.raises(UsageError, match=r"^.*nope\.yaml: No such file or directory$"):
        with user_input():
            open(tmp_path / "nope.yaml")  # noqa: SIM115
    with pytest.raises(UsageError, match="^bad value$"):
        with user_input():
            raise ValueError("bad\n  value")  # one line, whatever the source
    with pytest.raises(RuntimeError):  # not a user error: keeps its traceback
        with user_input():
            raise RuntimeError("a bug")


def test_a_bug_is_not_reported_as_a_user_error(files, monkeypatch):
    from octarm_gym.apps.reproduce import chapter4

    def broken(*args, **kwargs):
        raise ValueError("a bug inside the work")

    monkeypatch.setattr(chapter4, "run", broken)
    with pytest.raises(ValueError, match="a bug inside the work"):
        cli.main(["reproduce", "chapter4", "--no-progress", "--out", "out"])
