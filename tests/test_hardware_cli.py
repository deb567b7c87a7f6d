"""``octarm deploy`` and ``octarm hardware emulate|replay``: one-line user errors before any
work, and an end-to-end deploy on the lockstep emulator over loopback."""

from __future__ import annotations

import json
import socket

import pytest
from hardware_helpers import SMC, TASK, thesis_start

from octarm_gym.apps.cli import main
from octarm_gym.hardware.emulator import Emulator, EmulatorConfig
from octarm_gym.hardware.runlog import read_log

DEPLOY = ["deploy", "--policy", SMC, "--task", TASK, "--target", "udp://127.0.0.1:9"]


@pytest.mark.parametrize("args,needle", [
    (["--target", "localhost:5005"], "URI"),
    (["--task", "OctArm/Nope-v0"], "unknown task"),
    (["--policy", "no_such_policy"], "no_such_policy"),
    (["--rate", "0"], "--rate"),
    (["--set", "boundary_layer_factor"], "KEY=VALUE"),
    (["--set", "no_such_key=1"], "no_such_key"),
    (["--calibration", "missing.yaml"], "missing.yaml"),
    (["--duration", "-1"], "--duration"),
])
def test_deploy_user_errors_are_one_line(args, needle, capsys, tmp_path):
    argv = DEPLOY + ["--out", str(tmp_path / "out")]
    for i in range(0, len(args), 2):  # replace or add the option
        if args[i] in argv:
            argv[argv.index(args[i]) + 1] = args[i + 1]
        else:
            argv += args[i:i + 2]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("octarm: error:") and needle in err[0]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("args,needle", [
    (["--target", "tcp://127.0.0.1:{port}"], "cannot connect to tcp://127.0.0.1:"),
    (["--set", "boundary_layer_factor=abc"], "expects a number"),
    (["--set", "boundary_layer_factor=-1"], "boundary_layer_factor must be > 0"),
])
def test_failed_deploys_are_one_line_and_leave_no_run_folder(args, needle, capsys, tmp_path):
    out = tmp_path / "out"
    argv = DEPLOY + [a.format(port=_free_port()) for a in args] + ["--out", str(out)]
    if "--target" in args:  # the last --target wins
        argv = argv[:argv.index("--target")] + argv[argv.index("--target") + 2:]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("octarm: error:") and needle in err[0], err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("argv,needle", [
    (["hardware", "emulate", "--bind", "localhost"], "--bind"),
    (["hardware", "emulate", "--bind", "127.0.0.1:0", "--loss", "2"], "--loss"),
    (["hardware", "emulate", "--bind", "127.0.0.1:0", "--stuck", "x"], "--stuck"),
    (["hardware", "emulate", "--bind", "127.0.0.1:0", "--initial", "upside"], "initial"),
    (["hardware", "replay", "missing.jsonl"], "missing.jsonl"),
    (["hardware"], "ACTION"),
])
def test_hardware_user_errors_are_one_line(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("octarm: error:") and needle in err[0]


def test_emulate_serves_for_a_duration(capsys):
    assert main(["hardware", "emulate", "--bind", "127.0.0.1:0", "--duration", "0.2"]) == 0
    out = capsys.readouterr().out
    assert "listening on udp://127.0.0.1:" in out and "served 0 commands" in out


@pytest.mark.parametrize("dry_run", [False, True])
def test_deploy_end_to_end_on_the_lockstep_emulator_then_replay(tmp_path, capsys, dry_run):
    cfg = EmulatorConfig.load()
    with Emulator(cfg, lockstep_hz=500, initial_q=thesis_start()) as emu:
        argv = ["deploy", "--policy", SMC, "--task", TASK, "--target", emu.uri,
                "--duration", "0.4", "--rate", "500", "--lockstep", "--preflight", "0.1",
                "--trajectory", "thesis_exp", "--set", "boundary_layer_factor=3",
                "--out", str(tmp_path), "--no-progress"] + (["--dry-run"] if dry_run else [])
        assert main(argv) == 0
    run = tmp_path / "latest"
    summary = json.loads((run / "summary.json").read_text())
    assert summary["steps"] == 200 and not summary["terminated"]
    assert summary["metrics"]["rms_config_error"] > 0
    assert "loop: 500.0 Hz achieved" in capsys.readouterr().out
    log = read_log(run / "run.jsonl")
    modes = {c["mode"] for c in log["cycles"]}
    assert modes == ({"HOLD"} if dry_run else {"HOLD", "RUN"})
    assert (run / "run.png").stat().st_size > 10_000
    assert main(["hardware", "replay", str(run / "run.jsonl"), "--out",
                 str(tmp_path / "again.png")]) == 0
    out = capsys.readouterr().out
    assert '"complete": true' in out and (tmp_path / "again.png").is_file()


SELF_MOTION = "OctArm/SelfMotion-v0"


@pytest.mark.parametrize("task_set,needle", [
    ([], "--task-set KEY=VALUE"),  # the task's default level is kinematic: say how to pass one
    (["level=bogus"], "--task-set level=bogus: level must be one of"),
    (["level"], "--task-set 'level': expected KEY=VALUE"),
    (["levl=dynamic"], "unknown keyword argument(s) ['levl']"),
    (["control_hz=100"], "use --rate"),
])
def test_deploy_task_keywords_errors_are_one_line(task_set, needle, capsys, tmp_path):
    out = tmp_path / "out"
    argv = ["deploy", "--policy", "zero", "--task", SELF_MOTION, "--target",
            "udp://127.0.0.1:9", "--out", str(out)]
    for item in task_set:
        argv += ["--task-set", item]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("octarm: error:") and needle in err[0], err
    assert not out.exists()


def test_deploy_passes_task_keywords_to_the_rig_task(tmp_path, capsys):
    with Emulator(EmulatorConfig.load(), lockstep_hz=500) as emu:
        argv = ["deploy", "--policy", "resolved_rate_self_motion", "--task", SELF_MOTION,
                "--task-set", "level=dynamic", "--target", emu.uri, "--duration", "0.2",
                "--rate", "500", "--lockstep", "--preflight", "0.1", "--out", str(tmp_path),
                "--no-progress"]
        assert main(argv) == 0, capsys.readouterr().err
    summary = json.loads((tmp_path / "latest" / "summary.json").read_text())
    assert summary["steps"] == 100 and not summary["terminated"]
    assert "rms_tip_drift" in summary["metrics"]
    header = read_log(tmp_path / "latest" / "run.jsonl")["header"]
    assert header["task_kwargs"] == {"level": "dynamic"}


def test_deploy_with_another_rig_key_says_so_in_one_line(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    with Emulator(EmulatorConfig.load(), lockstep_hz=500) as emu:  # holds the tests' key
        monkeypatch.setenv("OCTARM_RIG_KEY", "00" * 32)
        argv = ["deploy", "--policy", "zero", "--task", TASK, "--target", emu.uri,
                "--lockstep", "--rate", "500", "--out", str(out), "--no-progress"]
        assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("octarm: error: no authenticated answer from udp://"), err
    assert "rig key" in err[-1] and "$OCTARM_RIG_KEY" in err[-1] and "auth" in err[-1]
    assert not out.exists()
