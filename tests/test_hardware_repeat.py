"""Deploys in a row against one running emulator: the first leaves the bridge vented, the
next re-arm it (``--arm``) and pass the pre-flight, ten times; a restarted emulator too."""

from __future__ import annotations

import pytest
from hardware_helpers import TASK, thesis_start

from octarm_gym.apps.cli import main
from octarm_gym.hardware.emulator import Emulator, EmulatorConfig
from octarm_gym.hardware.protocol import Mode


def _deploy(uri: str, out, *extra: str) -> list[str]:
    return ["deploy", "--policy", "zero", "--task", TASK, "--target", uri, "--lockstep",
            "--rate", "500", "--duration", "0.1", "--preflight", "0.05", "--no-progress",
            "--out", str(out), *extra]


def test_ten_deploys_in_a_row_against_one_emulator_then_one_after_a_restart(tmp_path, capsys):
    cfg = EmulatorConfig.load()
    with Emulator(cfg, lockstep_hz=500, initial_q=thesis_start()) as emu:
        assert main(_deploy(emu.uri, tmp_path)) == 0
        assert emu.rig.mode == Mode.VENT  # the run ended with a vent
        capsys.readouterr()
        # without --arm the vented bridge is refused in one line, before the run
        assert main(_deploy(emu.uri, tmp_path)) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "vented" in err[0] and "--arm" in err[0], err
        for _ in range(9):
            assert main(_deploy(emu.uri, tmp_path, "--arm")) == 0
            assert "stopped by the safety supervisor" not in capsys.readouterr().out
        rearmed = [k for _, k in emu.rig.events if k == "idle_restored"]
    assert len(rearmed) == 9
    with Emulator(cfg, lockstep_hz=500, initial_q=thesis_start()) as emu:  # a restart
        assert main(_deploy(emu.uri, tmp_path, "--arm")) == 0
    runs = [p for p in tmp_path.iterdir() if p.is_dir() and p.name != "latest"]
    assert sum((p / "summary.json").is_file() for p in runs) == 11


@pytest.mark.parametrize("watchdog", [False, True])
def test_a_latched_or_vented_bridge_is_re_armed_to_its_idle_outputs(watchdog):
    from octarm_gym.hardware.emulator import RigSimulator
    from octarm_gym.hardware.protocol import Command, CommandFlag

    rig = RigSimulator(EmulatorConfig.load(initial="start", latency_s=0.0, jitter_s=0.0))
    idle = rig.outputs.copy()
    rig.receive(Command(1, 0, Mode.VENT if not watchdog else Mode.RUN, idle, 0), 0.0)
    rig.advance(0.5 if watchdog else 0.05)  # latched by the bridge's watchdog, or vented
    assert rig.mode == Mode.VENT and rig.latched == watchdog
    rig.receive(Command(2, 0, Mode.HOLD, idle, int(CommandFlag.ARM)), rig.t)
    rig.advance(rig.t + 0.002)
    assert rig.mode == Mode.HOLD and not rig.latched
    assert (rig.outputs == idle).all() and (rig.q[0] == rig.q0).all()
