"""System identification: a hidden plant in the emulator, ``octarm hardware excite`` and
``octarm identify`` (equation error, then simulation error) recover it from 60 s of
excitation; one-line errors for bad logs; the written model loads as env params."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import yaml

import octarm_gym  # noqa: F401  (registers the envs)
from octarm_gym.apps.cli import main
from octarm_gym.hardware.actuation import ActuationChain
from octarm_gym.hardware.calibration import load_calibration
from octarm_gym.hardware.emulator import Emulator, EmulatorConfig, RigSimulator
from octarm_gym.hardware.excite import Excitation, design
from octarm_gym.hardware.identify_log import log_segments, read_logs
from octarm_gym.hardware.protocol import Command, Mode
from octarm_gym.hardware.runlog import RunLog, read_log
from octarm_gym.hardware.sensing import ArmSensor
from octarm_gym.model.identification import Plant, fit_equation_error, fit_simulation_error
from octarm_gym.model.model_file import load_model_file

TASK = "OctArm/ConfigTracking-v0"
RATE = 200
# masses +15 %, ke -10 %, kb +10 %, lag 70 ms instead of 50, regulators off by a few %, and
# the damping a real arm has (the nominal model has none)
HIDDEN = {"mass": 1.15, "ke": 0.9, "kb": 1.1, "time_constant": 0.07,
          "regulator_gain": [1.03, 0.97, 1.02], "damping_s": [3.0, 2.0, 1.5],
          "damping_k": [0.006, 0.004, 0.003]}


def _nominal_plant(cal):
    sim = gym.make(TASK).unwrapped
    chain = ActuationChain(cal, sim.nominal_params, sim.config["pneumatic"])
    plant = Plant(sim.nominal_params, chain.pneumatic.params, cal.regulators.gain,
                  cal.regulators.offset, sim.physics_dt)
    return sim, chain, plant


def _truth(rig: RigSimulator) -> np.ndarray:
    p, hid = rig.params, rig.hidden
    return np.concatenate([p.mass, p.ke, p.kb, p.damping_s, p.damping_k, hid.regulator_gain,
                           [hid.time_constant]])


@pytest.fixture(scope="module")
def excitation_log(tmp_path_factory):
    """60 s of excitation on the hidden-plant rig, in-process and in lockstep: each command
    is applied after the emulator's latency, the rig advances one period, its encoder counts
    are read back through the rig's sensing; logged as a deploy logs its cycles."""
    cal = load_calibration()
    rig = RigSimulator(EmulatorConfig.load(hidden=HIDDEN), cal)
    sim, chain, plant = _nominal_plant(cal)
    volts, report = design(Excitation(duration_s=60.0), plant, cal, chain.bias_voltages.copy(),
                           RATE)
    sensor = ArmSensor(cal, chain.radius, RATE)
    path = tmp_path_factory.mktemp("excite") / "run.jsonl"
    log = RunLog(path, {"task": TASK, "calibration": cal.name, "control_hz": RATE,
                        "q_names": list(sim.q_names)}, threaded=False)
    h = 1.0 / RATE
    for k, v in enumerate(volts):
        t = k * h
        rig.advance(t)
        rig.receive(Command(k + 1, int(round(t * 1e9)), Mode.RUN, v), t)
        rig.advance(t + h)
        q = sensor.read(rig.sample().counts).q
        log.cycle({"t": t, "step": k + 1, "mode": "RUN", "fresh": True, "v_sent": v, "q": q})
    log.close({"reason": "completed"})
    return path, _truth(rig), report


def test_hidden_block_changes_only_the_plant():
    cal = load_calibration()
    rig = RigSimulator(EmulatorConfig.load(hidden=HIDDEN), cal)
    nominal = RigSimulator(EmulatorConfig.load(), cal)
    assert np.allclose(rig.params.mass, 1.15 * nominal.params.mass)
    assert np.allclose(rig.params.ke, 0.9 * nominal.params.ke)
    assert rig.chain.pneumatic.params.time_constant == 0.07
    assert np.allclose(rig.reg.gain, cal.regulators.gain * np.repeat([1.03, 0.97, 1.02], 3))
    assert nominal.hidden is None and nominal.params == gym.make(TASK).unwrapped.nominal_params
    # a seed draws inside hidden_ranges, the same plant every time
    a = RigSimulator(EmulatorConfig.load(hidden={"seed": 3}), cal)
    b = RigSimulator(EmulatorConfig.load(hidden={"seed": 3}), cal)
    assert a.params == b.params and a.hidden.time_constant == b.hidden.time_constant
    ranges = EmulatorConfig.load().hidden_ranges
    factors = a.params.mass / nominal.params.mass
    assert np.all((ranges["mass"][0] <= factors) & (factors <= ranges["mass"][1]))
    assert not np.allclose(factors, 1.0)
    with pytest.raises(ValueError, match="needs a seed"):
        EmulatorConfig.load(hidden={"mass": [0.9, 1.1]})
    with pytest.raises(ValueError, match="unknown key"):
        EmulatorConfig.load(hidden={"masses": 1.1})


def test_excitation_stays_inside_the_limits():
    cal = load_calibration()
    _, chain, plant = _nominal_plant(cal)
    volts, report = design(Excitation(duration_s=20.0), plant, cal, chain.bias_voltages.copy(),
                           RATE)
    reg = cal.regulators
    assert np.all(volts >= reg.v_min) and np.all(volts <= reg.v_max)
    assert np.abs(np.diff(volts, axis=0)).max() * RATE <= reg.slew_rate.min()
    assert 0.3 < report["predicted_excursion"] <= 0.5  # of the room to the soft limits
    assert np.allclose(volts[0], chain.bias_voltages, atol=1e-9)  # fades in from the hold
    assert np.ptp(volts, axis=0).min() > 0.0  # every regulator moves


@pytest.mark.slow
def test_identify_recovers_the_hidden_plant(excitation_log):
    path, truth, _ = excitation_log
    plant, prior, segments = read_logs([path])
    assert np.all(prior == 1.0) and len(segments) == 1
    eq = fit_equation_error(plant, segments)
    # equation error alone: a start, the regulator gains already close
    err_eq = np.abs(eq.theta / truth - 1.0)
    assert np.all(err_eq[15:18] < 0.01), dict(zip(eq.names, err_eq.round(3)))
    assert np.all(err_eq < 0.3), dict(zip(eq.names, err_eq.round(3)))
    sim = fit_simulation_error(plant, segments, eq.theta, eq.delay_steps, max_windows=12)
    err = np.abs(sim.theta / truth - 1.0)
    report = dict(zip(sim.names, err.round(4)))
    damping = np.array(["damping" in name for name in sim.names])
    # within 5 %: masses, ke, kb, regulator gains, lag; the damping (a small force next to
    # the stiffness at these frequencies, least excited) within 15 %
    assert np.all(err[~damping] < 0.05) and np.all(err[damping] < 0.15), report
    assert np.all(err[~damping] <= err_eq[~damping] + 1e-3)  # the finish improves the start
    # the emulator applies a command 1 ms + jitter after it arrives: 2 physics steps
    assert 1.0 <= sim.delay_steps <= 2.5
    assert np.all(np.isfinite(sim.ci95)) and np.all(sim.ci95 > 0)
    assert np.all(sim.rms[0::2] < 1e-4) and np.all(sim.rms[1::2] < 5e-3)  # m, 1/m


@pytest.mark.slow
def test_identify_command_writes_a_model_the_envs_take(excitation_log, tmp_path, capsys):
    path, truth, _ = excitation_log
    out = tmp_path / "model" / "identified.yaml"
    assert main(["identify", str(path), "--out", str(out), "--equation-only"]) == 0
    text = capsys.readouterr().out
    assert "95 % interval" in text and "time_constant" in text and "residual RMS" in text
    doc = yaml.safe_load(out.read_text())
    assert set(doc) == {"gravity", "sections", "pneumatic"}
    params, pneumatic = load_model_file(out)
    assert set(pneumatic) == {"time_constant", "regulator_gain"}
    env = gym.make(TASK, params=str(out), actuation="pneumatic").unwrapped
    assert env.nominal_params.mass == pytest.approx(params.mass)
    assert env.nominal_params.mass != pytest.approx(gym.make(TASK).unwrapped.nominal_params.mass)
    assert env.config["pneumatic"]["time_constant"] == pytest.approx(pneumatic["time_constant"])


def _write_log(path, cycles):
    log = RunLog(path, {"task": TASK, "calibration": "octarm", "control_hz": RATE,
                        "q_names": ["s1", "k1", "s2", "k2", "s3", "k3"]}, threaded=False)
    for c in cycles:
        log.cycle(c)
    log.close({"reason": "completed"})


def test_bad_logs_are_one_line_errors(tmp_path, capsys):
    empty = tmp_path / "empty.jsonl"
    _write_log(empty, [])
    no_volts = tmp_path / "no_volts.jsonl"
    q = [0.38, 0.0, 0.34, 0.0, 0.38, 0.0]
    _write_log(no_volts, [{"t": k / RATE, "step": k + 1, "mode": "RUN", "q": q}
                          for k in range(1000)])
    short = tmp_path / "short.jsonl"
    _write_log(short, [{"t": k / RATE, "step": k + 1, "mode": "RUN", "q": q,
                        "v_sent": [5.0] * 9} for k in range(50)])
    foreign = tmp_path / "foreign.jsonl"
    foreign.write_text(json.dumps({"hello": 1}) + "\n")
    for log, needle in [(empty, "no control cycles"), (no_volts, "no voltages"),
                        (short, "no stretch"), (foreign, "not a run log"),
                        (tmp_path / "missing.jsonl", "does not exist")]:
        assert main(["identify", str(log), "--out", str(tmp_path / "m.yaml")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("octarm: error:") and needle in err[0], err
        assert not (tmp_path / "m.yaml").exists()
    assert main(["identify", str(empty), "--out", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err


def test_excite_command_on_the_lockstep_emulator(tmp_path, capsys):
    """``octarm hardware excite --lockstep`` against ``emulate --lockstep`` (a thread here):
    the run log of the deploy stack, RUN cycles with the voltages, no safety stop."""
    cfg = EmulatorConfig.load(hidden={"seed": 1})
    with Emulator(cfg, lockstep_hz=100) as emu:
        code = main(["hardware", "excite", "--target", emu.uri, "--lockstep", "--rate", "100",
                     "--duration", "3", "--preflight", "0.2", "--out", str(tmp_path),
                     "--no-progress"])
    assert code == 0, capsys.readouterr()
    run = tmp_path / "latest" / "run.jsonl"
    data = read_log(run)
    assert data["header"]["policy"] == "excitation"
    modes = [c["mode"] for c in data["cycles"]]
    assert modes.count("RUN") == 300 and data["footer"]["safe_reason"].startswith("shutdown")
    header, segments = log_segments(run)
    v = segments[0].v
    assert np.ptp(v, axis=0).min() > 0 and np.all(np.isfinite(segments[0].q))
    summary = json.loads((tmp_path / "latest" / "summary.json").read_text())
    assert not summary["terminated"] and summary["excitation"]["predicted_excursion"] <= 0.5


@pytest.mark.parametrize("argv", [
    ["deploy", "--policy", "computed_torque_pd", "--task", TASK, "--target", "udp://127.0.0.1:9"],
    ["train", "configs/agents/ppo_tracking.yml"],
    ["leaderboard", "--quick"],
    ["hardware", "emulate", "--bind", "127.0.0.1:0"],
])
def test_model_option_errors_are_one_line(argv, tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("sections: []\n")
    for model, needle in [(tmp_path / "missing.yaml", "no such model file"),
                          (bad, "non-empty list")]:
        assert main(argv + ["--model", str(model)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("octarm: error: --model") and needle in err[0]


def test_identified_gains_correct_the_calibration(tmp_path):
    from octarm_gym.hardware.identify_log import identified_calibration

    doc = yaml.safe_load(open(octarm_gym.config.config_path("model/octarm.yaml")))
    doc["pneumatic"] = {"time_constant": 0.06, "regulator_gain": [1.1, 1.0, 0.9]}
    path = tmp_path / "identified.yaml"
    path.write_text(yaml.safe_dump(doc))
    cal = load_calibration()
    got = identified_calibration(cal, path).regulators.gain
    assert np.allclose(got, cal.regulators.gain * np.repeat([1.1, 1.0, 0.9], 3))
    assert identified_calibration(cal, None) is cal
    emu = RigSimulator(EmulatorConfig.load(model=str(path), hidden={"regulator_gain": 2.0}), cal)
    assert np.allclose(emu.reg.gain, got * 2.0)  # the hidden plant scales the file's rig
    assert emu.chain.pneumatic.params.time_constant == 0.06
