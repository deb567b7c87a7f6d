"""Sensing (lengths <-> (s, k, phi), encoders, the velocity filter) and the actuation chain
(generalized forces <-> voltages) of the hardware layer."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from octarm_gym.config import load_yaml
from octarm_gym.envs.config import load_task_config
from octarm_gym.hardware.actuation import ActuationChain
from octarm_gym.hardware.calibration import calibration_from_dict, load_calibration
from octarm_gym.hardware.sensing import (
    PSI,
    ArmSensor,
    VelocityFilter,
    planar_config,
    section_config,
    section_lengths,
)
from octarm_gym.model.actuation import COS_PSI, PneumaticActuation, PneumaticParams
from octarm_gym.model.params import default_params

D = np.array([0.05, 0.042, 0.035])
PNEU = load_task_config("tracking")["pneumatic"]


def test_actuator_layout_is_the_models():
    np.testing.assert_allclose(np.cos(PSI), COS_PSI, atol=1e-15)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.2, 0.6), min_size=3, max_size=3),
       st.lists(st.floats(0.0, 10.0), min_size=3, max_size=3),
       st.lists(st.floats(-3.1, 3.1), min_size=3, max_size=3))
def test_inverse_kinematics_of_the_lengths(s, k, phi):
    s, k, phi = map(np.array, (s, k, phi))
    l = section_lengths(s, k, phi, D)
    s2, k2, phi2 = section_config(l, D)
    np.testing.assert_allclose(s2, s, rtol=1e-12)
    np.testing.assert_allclose(k2, k, atol=1e-11)
    bent = k > 1e-6
    dphi = np.angle(np.exp(1j * (phi2 - phi)))
    np.testing.assert_allclose(dphi[bent], 0.0, atol=1e-6)


def test_the_usual_formula_with_actuator_one_at_ninety_degrees():
    """phi = atan2(sqrt(3)(l2 + l3 - 2 l1), 3 (l2 - l3)) is the layout theta_1 = 90 deg."""
    rng = np.random.default_rng(0)
    theta = np.pi / 2 + PSI
    s, k, phi = rng.uniform(0.3, 0.5, 50), rng.uniform(0.1, 8, 50), rng.uniform(-3, 3, 50)
    l = section_lengths(s[:, None], k[:, None], phi[:, None], D[:1], theta)[:, 0]
    l1, l2, l3 = l[:, 0], l[:, 1], l[:, 2]
    usual = np.arctan2(np.sqrt(3) * (l2 + l3 - 2 * l1), 3 * (l2 - l3))
    np.testing.assert_allclose(np.angle(np.exp(1j * (usual - phi))), 0, atol=1e-9)
    np.testing.assert_allclose(section_config(l[:, None, :], D[:1], theta)[2][:, 0], usual,
                               atol=1e-9)
    k_usual = 2 * np.sqrt(l1**2 + l2**2 + l3**2 - l1 * l2 - l1 * l3 - l2 * l3) / (D[0] * l.sum(1))
    np.testing.assert_allclose(k_usual, k, rtol=1e-9)


def test_straight_sections_are_exact():
    l = section_lengths(np.full(3, 0.4), np.zeros(3), np.full(3, 1.0), D)
    s, k, phi = section_config(l, D)
    assert np.all(k < 1e-13) and np.all(np.isfinite(phi)) and np.allclose(s, 0.4)
    q, k_perp = planar_config(l, D)
    assert np.all(np.abs(q[1::2]) < 1e-13) and np.all(np.abs(k_perp) < 1e-13)
    # near straight: no loss of digits (the square-root form would give ~4e-7 here)
    l = section_lengths(np.full(3, 0.4), np.full(3, 1e-9), np.zeros(3), D)
    np.testing.assert_allclose(section_config(l, D)[1], 1e-9, rtol=1e-5)


def test_planar_config_inverts_the_models_actuator_lengths():
    act = PneumaticActuation(PneumaticParams.from_dict(PNEU, 3), default_params().tau_max)
    q = np.array([[0.33, 1.5, 0.36, -1.7, 0.4, 3.5], [0.38, 0.0, 0.34, 0.0, 0.38, -6.0]])
    q2, k_perp = planar_config(act.actuator_lengths(q), act.params.radius)
    np.testing.assert_allclose(q2, q, atol=1e-12)
    np.testing.assert_allclose(k_perp, 0, atol=1e-12)
    # the spatial forward map with phi = 0 (k >= 0) or pi (k < 0) is the model's
    s, k = q[:, 0::2], q[:, 1::2]
    l = section_lengths(s, np.abs(k), np.where(k < 0, np.pi, 0.0), act.params.radius)
    np.testing.assert_allclose(l, act.actuator_lengths(q), atol=1e-14)


def test_encoder_counts_round_trip_within_half_a_count():
    enc = load_calibration().encoders
    l = np.random.default_rng(1).uniform(0.25, 0.6, 9)
    back = enc.lengths(enc.counts(l))
    assert np.all(np.abs(back - l) <= 0.5 * enc.metres_per_count + 1e-15)


def test_velocity_filter_tracks_a_ramp_and_reports_its_lag():
    rate = 500.0
    f = VelocityFilter(2, rate, 100.0, 2)
    slope = np.array([0.1, -3.0])
    for i in range(400):
        v = f.update(slope * i / rate, i / rate)
    np.testing.assert_allclose(v, slope, rtol=1e-9)  # unit DC gain: a ramp's rate exactly
    # a slow sine comes out delayed by lag(): compare with the analytic rate shifted
    f = VelocityFilter(1, rate, 100.0, 2)
    w = 2 * np.pi * 2.0
    t = np.arange(2000) / rate
    est = np.array([f.update(np.array([np.sin(w * ti)]), ti)[0] for ti in t])
    lag = f.lag()
    err = est[1000:] - w * np.cos(w * (t[1000:] - lag))
    assert np.max(np.abs(err)) < 0.01 * w
    assert 0.002 < lag < 0.004  # 2nd order at 100 Hz: ~2.2 ms, plus half a 2 ms sample


def test_velocity_filter_rejects_a_cutoff_above_nyquist():
    with pytest.raises(ValueError, match="Nyquist"):
        VelocityFilter(6, 100.0, 60.0)


def test_arm_sensor_flags_out_of_range_and_non_planar_lengths():
    cal = load_calibration()
    act = PneumaticActuation(PneumaticParams.from_dict(PNEU, 3), default_params().tau_max)
    q = np.array([0.33, 1.5, 0.36, 1.7, 0.4, 3.5])
    counts = cal.encoders.counts(act.actuator_lengths(q).reshape(-1))
    sensor = ArmSensor(cal, act.params.radius, 500)
    good = sensor.read(counts)
    assert good.problems == ()
    np.testing.assert_allclose(good.q, q, atol=2e-3)
    stuck = counts.copy()
    stuck[4] += 2000  # section 2, actuator 1: 4 cm longer than its twin
    assert any("not planar" in p for p in sensor.read(stuck).problems)
    broken = counts.copy()
    broken[0] = -10 ** 6
    assert any("encoder 0" in p for p in sensor.read(broken).problems)


def test_actuation_chain_round_trip_and_shared_allocation():
    cal = load_calibration()
    p = default_params()
    chain = ActuationChain(cal, p, PNEU)
    act = PneumaticActuation(PneumaticParams.from_dict(PNEU, 3), p.tau_max)
    q = np.array([0.33, 1.5, 0.36, 1.7, 0.4, 3.5])
    tau = np.array([-20.0, 2.0, 15.0, -1.0, 5.0, 0.5])
    v = chain.voltages_for(q, tau)
    assert np.all((v >= cal.regulators.v_min) & (v <= cal.regulators.v_max))
    np.testing.assert_allclose(chain.generalized_forces(q, v), tau, atol=1e-9)
    # the same allocation as the simulator's pneumatic mode
    np.testing.assert_allclose(chain.pressures_for(q, tau),
                               act.pressures(act.allocate(q, tau)).reshape(-1))
    np.testing.assert_allclose(chain.pressures(chain.bias_voltages), act.params.p_bias)


def test_calibration_errors_name_the_key(tmp_path):
    data = load_yaml("hardware/octarm.yaml")
    data["regulators"]["v_vent"] = 20.0
    with pytest.raises(ValueError, match="v_vent"):
        calibration_from_dict(data)
    data = load_yaml("hardware/octarm.yaml")
    data["limits"]["k_soft"] = [9.0, 8.0, 10.0]
    with pytest.raises(ValueError, match="k_soft < k_hard"):
        calibration_from_dict(data)
    data = load_yaml("hardware/octarm.yaml")
    data["typo"] = 1
    with pytest.raises(ValueError, match="typo"):
        calibration_from_dict(data)
    with pytest.raises(ValueError, match="does not exist"):
        load_calibration(tmp_path / "missing.yaml")
    with pytest.raises(ValueError, match="unknown calibration"):
        load_calibration("no_such_rig")


def test_a_calibration_file_error_names_the_file_line_and_key(tmp_path):
    from octarm_gym.config import config_path

    text = config_path("hardware/octarm.yaml").read_text()
    lines = text.splitlines()
    n = next(i for i, line in enumerate(lines) if line.strip().startswith("velocity_filter_order:"))
    lines[n] = lines[n].split(":")[0] + ": 0"
    (tmp_path / "rig.yaml").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=rf"^{tmp_path}/rig.yaml:{n + 1}: key "
                                         r"'sensing.velocity_filter_order': Input should be "
                                         r"greater than 0, got 0$"):
        load_calibration(tmp_path / "rig.yaml")


def test_the_calibrations_pneumatic_block_takes_the_tasks_actuator_keys():
    from octarm_gym.hardware.calibration import ACTUATOR_KEYS

    assert ACTUATOR_KEYS == tuple(PNEU)  # one list: the model file's, its regulator gain aside
    data = load_yaml("hardware/octarm.yaml")
    for key in PNEU:
        assert calibration_from_dict({**data, "pneumatic": {key: PNEU[key]}}).pneumatic == {
            key: PNEU[key]}
    with pytest.raises(ValueError, match=r"key 'pneumatic.regulator_gain': unknown key"):
        calibration_from_dict({**data, "pneumatic": {"regulator_gain": 1.0}})
