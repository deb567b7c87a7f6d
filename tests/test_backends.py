"""The backends' user errors, without Ray: ``--backend ray`` where Ray is not installed, bad
``--seeds``, ``--trials``, ``--workers``, ``--address`` without Ray, a search space that does
not fit the config: each one line ``octarm: error: ...``, exit code 2, before any work (no
training starts, no folder is written)."""

from __future__ import annotations

import sys

import pytest
from agents_fakes import tiny_config, write_evaluated_config

from octarm_gym.apps import cli
from octarm_gym.apps.backends import RAY_INSTALL, ProcessBackend


def no_work(*args, **kwargs):
    pytest.fail("work started despite a user error")


@pytest.fixture
def setup(tmp_path, monkeypatch):
    from octarm_gym.agents import train as agents_train
    from octarm_gym.apps.leaderboard import runner

    monkeypatch.setattr(agents_train, "train", no_work)
    monkeypatch.setattr(runner, "run_episodes", no_work)
    write_evaluated_config(tmp_path, 256)
    (tmp_path / "noeval.yml").write_text(tiny_config("tracking", "ppo", steps=256).to_yaml())
    (tmp_path / "space.yml").write_text("learning_rate: {type: float, low: 1.0e-4, high: 1.0e-3}\n")
    (tmp_path / "badkey.yml").write_text("no_such_key: {type: float, low: 0.1, high: 0.2}\n")
    (tmp_path / "badval.yml").write_text("n_epochs: {type: categorical, choices: [1, many]}\n")
    (tmp_path / "a_file").write_text("x")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _one_line_error(capsys, argv, *expected):
    code = cli.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith("octarm: error: ")
    for text in expected:
        assert text in err[0], err[0]
    return err[0]


@pytest.mark.parametrize("argv", [
    ["leaderboard", "--quick", "--backend", "ray"],
    ["train", "tiny.yml", "--seeds", "0-1", "--backend", "ray"],
    ["tune", "tiny.yml", "--trials", "2", "--space", "space.yml", "--backend", "ray"],
])
def test_backend_ray_without_ray_says_how_to_install_it(setup, capsys, monkeypatch, argv):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    _one_line_error(capsys, argv, "needs Ray", RAY_INSTALL)
    assert not (setup / "runs").exists() and not (setup / "tune").exists()
    assert not (setup / "results").exists()


@pytest.mark.parametrize(("argv", "expected"), [
    (["train", "tiny.yml", "--seeds", "3-1"], "reversed"),
    (["train", "tiny.yml", "--seeds", "0,x"], "expected seeds like 0-4"),
    (["train", "tiny.yml", "--seeds", "0,0"], "given twice"),
    (["train", "tiny.yml", "--seeds", "0-1", "--seed", "3"], "not allowed with"),
    (["train", "tiny.yml", "--seeds", "0-1", "--workers", "0"], "--workers must be >= 1"),
    (["train", "tiny.yml", "--seeds", "0-1", "--address", "auto"], "--address needs --backend ray"),
    (["train", "tiny.yml", "--seeds", "0-1", "--backend", "dask"], "invalid choice"),
    (["train", "tiny.yml", "--backend", "ray"], "apply to --seeds"),
    (["train", "tiny.yml", "--seeds", "0-1", "--out", "a_file"], "a_file"),
    (["train", "no_such.yml", "--seeds", "0-1"], "not found"),
    (["tune", "tiny.yml", "--trials", "0", "--space", "space.yml"], "--trials must be between"),
    (["tune", "tiny.yml", "--trials", "two"], "invalid int value"),
    (["tune", "tiny.yml"], "--trials"),
    (["tune", "tiny.yml", "--trials", "2", "--space", "nope.yml"], "no such file"),
    (["tune", "tiny.yml", "--trials", "2", "--space", "a_file"], "expected a mapping of config keys"),
    (["tune", "tiny.yml", "--trials", "2", "--space", "badkey.yml"], "no_such_key"),
    (["tune", "tiny.yml", "--trials", "2", "--space", "badval.yml"], "n_epochs='many' does not fit"),
    (["tune", "tiny.yml", "--trials", "2", "--space", "space.yml", "--metric", "rms_e2"],
     "--metric 'rms_e2'"),
    (["tune", "noeval.yml", "--trials", "2", "--space", "space.yml"], "octarm.eval_freq > 0"),
    (["tune", "tiny.yml", "--trials", "2", "--space", "space.yml", "--out", "a_file"], "a_file"),
    (["tune", "tiny.yml", "--trials", "2", "--space", "space.yml", "--workers", "0"],
     "--workers must be >= 1"),
])
def test_bad_inputs_are_one_line_before_any_work(setup, capsys, argv, expected):
    _one_line_error(capsys, argv, expected)
    assert not (setup / "runs").exists() and not (setup / "tune").exists()


def test_the_process_backend_reports_a_raising_job_and_runs_the_rest():
    outcomes = sorted(ProcessBackend(1).map(_maybe_raise, [1, 0, 2]))
    assert outcomes == [(0, 1.0, None), (1, None, "ZeroDivisionError: division by zero"),
                        (2, 0.5, None)]


def _maybe_raise(x: int) -> float:
    return 1 / x
