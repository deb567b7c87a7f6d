"""The emulated rig without sockets (bridge logic, its watchdog, end stops, encoders), the
run log's flushing, and one real-time loopback run whose checks do not depend on the load."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hardware_helpers import TASK, smc_act, thesis_start

from octarm_gym.hardware.calibration import load_calibration
from octarm_gym.hardware.emulator import Emulator, EmulatorConfig, RigSimulator
from octarm_gym.hardware.env import OctArmEnv, PreflightError
from octarm_gym.hardware.protocol import Command, CommandFlag, Mode, Status
from octarm_gym.hardware.runlog import RunLog, read_log
from octarm_gym.hardware.runner import run_policy

CAL = load_calibration()
V = CAL.regulators


def _cmd(seq, mode=Mode.RUN, volts=None, flags=0):
    return Command(seq, 0, mode, np.full(9, 5.0) if volts is None else volts, flags)


def _rig(**cfg) -> RigSimulator:
    return RigSimulator(EmulatorConfig.load(**cfg), CAL)


def test_idle_rig_rests_at_the_bias_and_reports_idle():
    rig = _rig(initial="rest")
    rig.advance(0.5)
    st = rig.sample()
    assert st.status & Status.IDLE and not st.status & Status.VENTED
    np.testing.assert_allclose(rig.q[0], rig.params.q_rest, atol=1e-9)  # an equilibrium
    lengths = CAL.encoders.lengths(st.counts)
    assert np.all(np.abs(lengths - rig.lengths()) <= 0.5 * CAL.encoders.metres_per_count + 1e-12)


def test_a_held_start_stays_put():
    q0 = thesis_start()
    rig = _rig(initial="start")
    np.testing.assert_allclose(rig.q[0], q0)
    rig.advance(1.0)
    np.testing.assert_allclose(rig.q[0], q0, atol=1e-6)


def test_the_bridge_watchdog_vents_and_latches_until_armed():
    rig = _rig(bridge_watchdog_s=0.1, latency_s=0.0, jitter_s=0.0)
    rig.receive(_cmd(1), 0.0)
    rig.advance(0.099)
    assert rig.mode == Mode.RUN and not rig.latched
    rig.advance(0.2)
    assert rig.latched and rig.watchdog_expired
    assert [t for t, k in rig.events if k == "watchdog"] == [pytest.approx(0.1)]
    np.testing.assert_array_equal(rig.outputs, V.v_vent)
    rig.receive(_cmd(2), rig.t)  # RUN while latched: ignored
    rig.advance(rig.t + 0.01)
    np.testing.assert_array_equal(rig.outputs, V.v_vent)
    assert rig.sample().status & Status.LATCHED
    rig.receive(_cmd(3, Mode.HOLD, flags=CommandFlag.ARM), rig.t)
    rig.receive(_cmd(4, volts=np.full(9, 6.0)), rig.t)
    rig.advance(rig.t + 0.01)
    assert not rig.latched and rig.mode == Mode.RUN
    np.testing.assert_array_equal(rig.outputs, 6.0)


def test_commands_are_clamped_stale_ones_ignored_estop_latches():
    rig = _rig(latency_s=0.0, jitter_s=0.0)
    rig.receive(_cmd(5, volts=np.full(9, 50.0)), 0.0)
    rig.advance(0.002)
    np.testing.assert_array_equal(rig.outputs, V.v_max)
    assert rig.sample().status & Status.CLAMPED
    rig.receive(_cmd(4, volts=np.full(9, 1.0)), rig.t)  # older than 5: ignored
    rig.advance(rig.t + 0.002)
    np.testing.assert_array_equal(rig.outputs, V.v_max)
    assert rig.echo == 5 and rig.sample().status & Status.BAD_COMMAND
    rig.receive(_cmd(6, Mode.ESTOP), rig.t)
    rig.advance(rig.t + 0.002)
    assert rig.latched and rig.mode == Mode.ESTOP
    assert rig.sample().status & Status.VENTED


def test_commands_apply_after_the_latency():
    rig = _rig(latency_s=0.003, jitter_s=0.0)
    rig.receive(_cmd(1, volts=np.full(9, 7.0)), 0.0)
    rig.advance(0.002)
    assert not np.allclose(rig.outputs, 7.0)
    rig.advance(0.003)
    np.testing.assert_array_equal(rig.outputs, 7.0)


def test_vented_arm_rests_on_its_end_stops():
    rig = _rig(latency_s=0.0, jitter_s=0.0, bridge_watchdog_s=5.0)
    rig.receive(_cmd(1, Mode.VENT), 0.0)
    for i in range(40):  # keep the bridge watchdog fed
        rig.receive(_cmd(2 + i, Mode.VENT), i * 0.05)
        rig.advance((i + 1) * 0.05)
    q = rig.q[0]
    assert np.all(q >= rig.q_min - 1e-12) and np.all(q <= rig.q_max + 1e-12)
    np.testing.assert_allclose(q[0::2], rig.params.s_min)  # extensors deflated: shortest
    assert np.all(np.isfinite(rig.qd))


def test_emulator_config_errors_name_the_field(tmp_path):
    with pytest.raises(ValueError, match="faults.loss"):
        EmulatorConfig.load(faults={"loss": 2.0})
    with pytest.raises(ValueError, match="unknown"):
        EmulatorConfig.load({"rate": 3})
    with pytest.raises(ValueError, match="not a file"):
        EmulatorConfig.load(tmp_path)
    with pytest.raises(ValueError, match="initial"):
        RigSimulator(EmulatorConfig.load(initial=[1.0, 2.0]), CAL)


def test_run_log_flushes_at_the_stated_interval_with_an_injected_clock(tmp_path):
    now = {"t": 0.0}
    path = tmp_path / "log.jsonl"
    log = RunLog(path, {"task": TASK}, flush_s=0.5, threaded=False, clock=lambda: now["t"])
    for k in range(1, 500):
        now["t"] = k * 0.002
        log.cycle({"t": now["t"], "q": np.arange(6.0), "x": float("nan")})
        on_disk = path.read_text().count('"type":"cycle"')
        # everything older than the flush interval is on the disk
        assert on_disk >= int((now["t"] - 0.5) / 0.002)
    log.close({"reason": "done"})
    data = read_log(path)
    assert len(data["cycles"]) == 499 and data["footer"]["reason"] == "done"
    assert data["cycles"][0]["x"] is None  # non-finite numbers stay strict JSON


def test_a_torn_last_line_is_ignored_and_foreign_files_refused(tmp_path):
    path = tmp_path / "log.jsonl"
    log = RunLog(path, {"task": TASK}, threaded=True)
    log.cycle({"t": 0.0})
    log.close({"reason": "done"})
    with path.open("a") as fh:
        fh.write('{"type":"cycle","t":0.0')  # a crash mid-write
    assert len(read_log(path)["cycles"]) == 1
    other = tmp_path / "other.jsonl"
    other.write_text('{"a": 1}\n')
    with pytest.raises(ValueError, match="not a run log"):
        read_log(other)
    with pytest.raises(ValueError, match="does not exist"):
        read_log(tmp_path / "missing.jsonl")


def test_a_real_time_run_ends_vented_whatever_the_load():
    """Wall clock on both sides, the emulator in a thread of this process. Nothing here
    depends on the machine's load (the loop timing is benchmarks/bench_hardware.py): on a
    loaded host the watchdog may stop the run, or the pre-flight refuse it, but the loop
    runs, every command stays inside the limits and the rig ends vented."""
    rate = 200
    cfg = EmulatorConfig.load(initial="start")
    with Emulator(cfg, bind="127.0.0.1:0") as emu:
        env = OctArmEnv(TASK, transport=emu.uri, control_hz=rate, trajectory="thesis_exp")
        act, reset = smc_act(env)
        try:
            res = run_policy(env, act, duration_s=0.5, preflight_s=0.1, reset_policy=reset)
        except PreflightError as exc:  # a loaded host: refused with the reason
            assert "watchdog" in str(exc) or "deadline" in str(exc), exc
        else:
            assert res.steps + res.preflight_steps > 0 and res.timing["ticks"] > 0
            assert res.terminated or res.steps == rate // 2
        deadline = time.monotonic() + 30.0  # a hang guard only
        while emu.rig.mode != Mode.VENT and time.monotonic() < deadline:
            time.sleep(0.01)
        assert emu.rig.mode == Mode.VENT
        np.testing.assert_array_equal(emu.rig.outputs, V.v_vent)
    assert emu.rig.clamped_commands == 0


def test_an_emulator_config_file_error_names_the_file_line_and_key(tmp_path):
    from octarm_gym.hardware.emulator import EmulatorConfig

    path = tmp_path / "emu.yaml"
    path.write_text("latency_s: 0.002\nhidden:\n  seed: 2\n  mas: 1.1\nfaults:\n  loss: 1.5\n")
    with pytest.raises(ValueError, match=rf"^{path}:4: key 'hidden.mas': unknown key; did you "
                                         "mean 'mass'\\?$"):
        EmulatorConfig.load(path)
    path.write_text("latency_s: 0.002\nfaults:\n  loss: 1.5\n")
    with pytest.raises(ValueError, match=rf"^{path}:3: key 'faults.loss': Input should be less "
                                         "than or equal to 1, got 1.5$"):
        EmulatorConfig.load(path)
    assert EmulatorConfig.load(path, faults={"loss": 0.5}).faults.loss == 0.5  # overrides win
