"""A host that cannot keep the loop's deadlines is refused at the pre-flight with the reason
(what it missed, its load) and the knobs; the real-time loop's interpreter settings."""

from __future__ import annotations

import gc
import sys
import time

import pytest
from hardware_helpers import RATE, TASK, thesis_start

from octarm_gym.hardware.emulator import Emulator, EmulatorConfig
from octarm_gym.hardware.env import OctArmEnv, PreflightError
from octarm_gym.hardware.inprocess import InProcessLink
from octarm_gym.hardware.runner import quiet_interpreter, run_policy


def test_a_host_missing_its_deadlines_is_refused_with_the_load_and_the_knobs():
    emu = Emulator(EmulatorConfig.load(), lockstep_hz=RATE, initial_q=thesis_start())
    env = OctArmEnv(TASK, transport=InProcessLink(emu), control_hz=RATE,
                    trajectory="thesis_exp")  # the wall clock

    def slow(obs):  # longer than a period (2 ms) on any machine: every deadline missed
        time.sleep(0.003)
        return obs[:6] * 0.0

    with pytest.raises(PreflightError) as info:
        run_policy(env, slow, duration_s=0.1, preflight_s=0.1)
    text = str(info.value)
    assert "missed" in text and "load average" in text and "--realtime" in text, text
    assert "--rate" in text
    assert emu.rig.mode.name == "VENT"  # refused: vented, nothing but HOLD was sent before


def test_the_real_time_loop_runs_without_cyclic_gc_and_with_a_short_switch_interval():
    before = (gc.isenabled(), sys.getswitchinterval())
    with quiet_interpreter():
        assert not gc.isenabled() and sys.getswitchinterval() < 1e-3
    assert (gc.isenabled(), sys.getswitchinterval()) == before
