"""Deploying on the lockstep emulator over the in-process link (virtual clock, no sockets:
independent of the machine's speed and load): tracking accuracy against the simulator, packet loss, a stall and the
watchdog, Ctrl-C, a stuck encoder, corrupt packets, pre-flight refusals, and the task
mirror that makes the rig's observation the simulated task's."""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import pytest
from hardware_helpers import (
    RATE,
    SMC,
    SMC_OVERRIDES,
    TASK,
    lockstep,
    rms,
    simulated_rms,
    smc_act,
    thesis_start,
)

from octarm_gym.baselines import make_baseline
from octarm_gym.config import load_yaml
from octarm_gym.hardware.calibration import calibration_from_dict
from octarm_gym.hardware.env import OctArmEnv, PreflightError
from octarm_gym.hardware.protocol import Mode
from octarm_gym.hardware.runlog import read_log
from octarm_gym.hardware.runner import run_policy
from octarm_gym.hardware.task import TaskMirror

SECONDS = 2.0


def test_sliding_mode_on_the_emulator_tracks_within_2x_of_the_simulator():
    sim_s, sim_k = simulated_rms(SECONDS)
    with lockstep(initial_q=thesis_start()) as (emu, env):
        act, reset = smc_act(env)
        res = run_policy(env, act, duration_s=SECONDS, preflight_s=0.3, reset_policy=reset)
    assert not res.terminated and res.steps == SECONDS * RATE
    hw_s, hw_k = rms(res.infos)
    assert hw_s <= 2 * sim_s and hw_k <= 2 * sim_k, (hw_s, sim_s, hw_k, sim_k)
    # it really tracks: well below the trajectory's own amplitude (0.05 m, 0.2 1/m)
    assert hw_s < 0.025 and hw_k < 0.15
    assert res.timing["achieved_hz"] == pytest.approx(RATE)
    assert res.counts.get("missed_state", 0) == 0


def test_ten_percent_packet_loss_keeps_it_running():
    with lockstep(initial_q=thesis_start(), host_loss=0.10) as (emu, env):
        act, reset = smc_act(env)
        res = run_policy(env, act, duration_s=2.0, preflight_s=0.2, reset_policy=reset)
        lost = env.transport.injector.counts["lost"]
    assert not res.terminated and res.steps == 2.0 * RATE
    # commands and states each lost with p = 0.1: ~19 % of the periods without a state
    n = res.preflight_steps + res.steps
    assert 0.12 * n < res.counts["missed_state"] < 0.27 * n
    assert lost > 0.15 * n
    s, k = rms(res.infos)
    assert s < 0.03 and k < 0.2


def test_a_stall_trips_the_watchdog_and_vents_within_the_stated_time():
    n = load_yaml("hardware/octarm.yaml")["watchdog"]["missed_periods"]
    period = 1.0 / RATE
    stall_at, stall_s, bridge_wd = 0.6, 0.05, 0.03
    faults = {"stall_at_s": stall_at, "stall_s": stall_s}
    with lockstep(faults, initial_q=thesis_start(), bridge_watchdog_s=bridge_wd) as (emu, env):
        act, reset = smc_act(env)
        obs, _ = env.reset()
        records = []
        for _ in range(int((stall_at + stall_s) * RATE) + 30):
            obs, _, term, _, info = env.step(act(obs))
            records.append((env.clock.now(), info["fresh_state"], info["mode"]))
        assert emu.rig.mode == Mode.VENT
        rig_events = list(emu.rig.events)
    last_valid = max(t for t, fresh, _ in records if fresh and t < stall_at + stall_s)
    first_vent = min(t for t, _, mode in records if mode == "VENT")
    # the vent command leaves at most missed_periods (+ one tick) after the last valid state
    assert first_vent - last_valid <= (n + 1) * period + 1e-9
    assert first_vent > stall_at  # and not before the stall
    assert env.counts["trip_watchdog"] == 1
    # the bridge's own watchdog vented during the stall (its outputs at v_vent) ...
    wd = [t for t, kind in rig_events if kind == "watchdog"]
    assert wd and stall_at < wd[0] <= stall_at + bridge_wd + 2 * period
    np.testing.assert_array_equal(emu.rig.outputs, env.cal.regulators.v_vent)


@pytest.mark.parametrize("where", ["policy", "transport"])
def test_ctrl_c_mid_run_vents_and_leaves_a_complete_log(tmp_path, where):
    log = tmp_path / "run.jsonl"
    with lockstep(initial_q=thesis_start(), log=log) as (emu, env):
        act, reset = smc_act(env)
        calls = {"policy": 0, "poll": 0}

        def interrupted(obs):
            calls["policy"] += 1
            if where == "policy" and calls["policy"] == 400:
                raise KeyboardInterrupt
            return act(obs)

        if where == "transport":  # Ctrl-C while the env waits for the state
            inner = env.transport.poll

            def poll(timeout):
                calls["poll"] += 1
                if calls["poll"] == 400:
                    raise KeyboardInterrupt
                return inner(timeout)

            env.transport.poll = poll
        res = run_policy(env, interrupted, duration_s=SECONDS, preflight_s=0.2,
                         reset_policy=reset)
        assert res.interrupted and 0 < res.steps < SECONDS * RATE
        assert emu.rig.mode == Mode.VENT
        np.testing.assert_array_equal(emu.rig.outputs, env.cal.regulators.v_vent)
    data = read_log(log)
    assert data["footer"] is not None and data["footer"]["reason"].startswith("KeyboardInterrupt")
    assert len(data["cycles"]) == data["footer"]["cycles"] == res.preflight_steps + res.steps
    assert [c["step"] for c in data["cycles"][-res.steps:]] == list(range(1, res.steps + 1))
    kinds = [e["kind"] for e in data["events"]]
    assert "trip_interrupt" in kinds and "vent_sent" in kinds


@pytest.mark.parametrize("seed", [0, 1])
def test_random_policies_never_send_voltages_outside_the_limits(seed):
    """End to end: wild actions (huge, bang-bang, NaN, inf) through the env; the bridge never
    has to clamp a command, and every command the host sent is inside the limits."""
    rng = np.random.default_rng(seed)
    reg = None
    with lockstep(initial_q=thesis_start()) as (emu, env):
        reg = env.cal.regulators
        obs, _ = env.reset()
        sent = []
        for _ in range(300):
            kind = rng.integers(4)
            a = (rng.uniform(-5, 5, 6) if kind == 0 else np.sign(rng.standard_normal(6))
                 if kind == 1 else rng.uniform(-1, 1, 6))
            if kind == 3 and rng.random() < 0.05:
                a[rng.integers(6)] = rng.choice([np.nan, np.inf, -np.inf])
            obs, _, term, _, info = env.step(a)
            sent.append(info["voltages"])
        clamped = emu.rig.clamped_commands
    v = np.array(sent)
    assert np.all(np.isfinite(v)) and np.all(v >= reg.v_min) and np.all(v <= reg.v_max)
    assert clamped == 0


def test_a_stuck_encoder_trips_the_sensor_check():
    faults = {"stuck_channel": 4, "stuck_value_m": 0.30, "stuck_at_s": 0.5}
    with lockstep(faults, initial_q=thesis_start()) as (emu, env):
        act, reset = smc_act(env)
        res = run_policy(env, act, duration_s=1.0, preflight_s=0.2, reset_policy=reset)
        assert emu.rig.mode == Mode.VENT
    assert res.terminated and res.reason.startswith("sensor")
    assert "not planar" in res.reason


def test_corrupt_states_are_rejected_and_counted():
    with lockstep({"corrupt": 0.05, "seed": 5}, initial_q=thesis_start()) as (emu, env):
        act, reset = smc_act(env)
        res = run_policy(env, act, duration_s=1.0, preflight_s=0.2, reset_policy=reset)
        rejected = dict(env.transport.rejected)
    assert not res.terminated
    assert sum(rejected.values()) == res.counts["bad_packet"] > 0
    assert emu.rig.faults.counts["corrupted"] == sum(rejected.values())


def test_preflight_refuses_an_arm_outside_the_hard_limits():
    q = thesis_start()
    q[0] = 0.26  # inside the arm's travel, outside the calibration's hard limits
    with lockstep(initial_q=q) as (emu, env):
        with pytest.raises(PreflightError, match="hard limits"):
            env.reset()
        assert all(m != Mode.RUN for m in [emu.rig.mode])


def test_preflight_refuses_a_latched_bridge_unless_armed():
    with lockstep(initial_q=thesis_start()) as (emu, env):
        emu.rig.latched = True
        with pytest.raises(PreflightError, match="--arm"):
            env.reset()
    with lockstep(initial_q=thesis_start()) as (emu, env):
        emu.rig.latched = True
        env.arm = True
        env.reset()
        assert not emu.rig.latched


def test_preflight_fails_fast_without_a_bridge(unused_udp_port):
    data = load_yaml("hardware/octarm.yaml")
    data["run"]["connect_timeout_s"] = 0.3
    env = OctArmEnv(TASK, transport=f"udp://127.0.0.1:{unused_udp_port}",
                    calibration=calibration_from_dict(data), control_hz=RATE)
    t0 = time.monotonic()
    with pytest.raises(PreflightError, match="no valid state"):
        env.reset()
    assert time.monotonic() - t0 < 30.0  # a hang guard: the timeout is 0.3 s


@pytest.fixture
def unused_udp_port() -> int:
    import socket

    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_the_hardware_env_has_the_simulated_tasks_spaces_and_policy_attributes():
    with lockstep(initial_q=thesis_start()) as (emu, env):
        sim = gym.make(TASK, trajectory="thesis_exp", control_hz=RATE)
        assert env.observation_space == sim.observation_space
        assert env.action_space == sim.action_space
        assert env.obs_slices == sim.unwrapped.obs_slices
        np.testing.assert_array_equal(env.action_scale, sim.unwrapped.action_scale)
        assert env.control_dt == sim.unwrapped.control_dt
        make_baseline(SMC, env, **SMC_OVERRIDES)  # builds from the same attributes


@pytest.mark.parametrize("env_id,kwargs", [(TASK, {"trajectory": "thesis_exp"}),
                                           ("OctArm/Teleop-v0", {})])
def test_the_mirror_reproduces_the_simulated_observation_reward_and_info(env_id, kwargs):
    sim = gym.make(env_id, control_hz=RATE, **kwargs)
    mirror = TaskMirror(env_id, control_hz=RATE, **kwargs)
    obs, _ = sim.reset(seed=3)
    u = sim.unwrapped
    m_obs, _ = mirror.reset(u.state["q"][0], u.state["qd"][0], seed=3)
    np.testing.assert_allclose(m_obs, obs, atol=1e-12)
    rng = np.random.default_rng(0)
    for _ in range(5):
        a = rng.uniform(-0.2, 0.2, 6).astype(np.float32)
        obs, r, _, _, info = sim.step(a)
        st = u.state
        m_obs, m_r, m_info = mirror.observe(st["q"][0], st["qd"][0], float(st["time"][0]), a,
                                            info["tau"], info["tau_command"], False, None)
        np.testing.assert_allclose(m_obs, obs, atol=1e-12)
        assert m_r == pytest.approx(r, abs=1e-12)
        assert set(m_info) == set(info)


def test_simulator_only_kwargs_are_refused():
    with pytest.raises(ValueError, match="simulator"):
        TaskMirror(TASK, noise_snr_db=40)
    with pytest.raises(ValueError, match="velocities"):
        TaskMirror("OctArm/SelfMotion-v0", level="kinematic")
