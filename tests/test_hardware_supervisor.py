"""The safety supervisor, with an injected clock: voltage and slew limits under any policy
output (property test), the watchdog's stated trip time, soft/hard configuration limits,
the ramp-in, and latching."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from octarm_gym.envs.config import load_task_config
from octarm_gym.hardware.actuation import ActuationChain
from octarm_gym.hardware.calibration import load_calibration
from octarm_gym.hardware.protocol import Mode, Status
from octarm_gym.hardware.supervisor import Flag, SafetySupervisor, Watchdog
from octarm_gym.model.params import default_params

CAL = load_calibration()
REG = CAL.regulators
PERIOD = 0.002
CHAIN = ActuationChain(CAL, default_params(), load_task_config("tracking")["pneumatic"])
Q_OK = np.array([0.38, 1.5, 0.34, 1.5, 0.38, 3.5])  # thesis (3.25) at t = 0, inside the soft box


def _supervisor(events=None) -> SafetySupervisor:
    return SafetySupervisor(CAL, CHAIN.bias_voltages, PERIOD,
                            on_event=None if events is None else
                            (lambda t, k, d: events.append((t, k))))


voltages = st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=9, max_size=9),
    st.lists(st.floats(-5.0, 15.0), min_size=9, max_size=9))
configs = st.one_of(
    st.just(Q_OK.tolist()),
    st.lists(st.floats(-20.0, 20.0), min_size=6, max_size=6),
    st.lists(st.floats(allow_nan=True), min_size=6, max_size=6))
cycles = st.lists(st.tuples(voltages, configs, st.booleans(), st.integers(0, 127),
                            st.integers(0, 3), st.booleans()), min_size=1, max_size=60)


@settings(max_examples=300, deadline=None)
@given(cycles, st.booleans())
def test_no_command_ever_leaves_the_voltage_limits(seq, dry_run):
    sup = _supervisor()
    sup.begin(0.0, CHAIN.bias_voltages, suppressed=dry_run)
    prev = None
    for k, (v, q, fresh, status, bad, sensor_fault) in enumerate(seq, start=1):
        problems = ("encoder 3 reads 9 m",) if sensor_fault else ()
        d = sup.cycle(k * PERIOD, np.array(v), np.array(q), fresh, problems, status, 0, bad)
        assert d.voltages.shape == (9,) and np.all(np.isfinite(d.voltages))
        assert np.all(d.voltages >= REG.v_min) and np.all(d.voltages <= REG.v_max)
        assert d.mode in (Mode.RUN, Mode.HOLD, Mode.VENT)
        if dry_run:
            assert d.mode != Mode.RUN
        if d.mode == Mode.RUN and prev is not None:
            assert np.all(np.abs(d.voltages - prev) <= REG.slew_rate * PERIOD + 1e-9)
        if sup.safe:
            assert d.mode != Mode.RUN  # latched: never back to RUN without a new begin()
        if d.mode in (Mode.RUN, Mode.HOLD):
            prev = d.voltages


def _run(sup: SafetySupervisor, n: int, t0: float = 0.0, fresh=True, q=Q_OK, v=None):
    v = CHAIN.bias_voltages if v is None else v
    return [sup.cycle(t0 + k * PERIOD, v, q, fresh) for k in range(1, n + 1)]


def test_watchdog_trips_after_the_stated_number_of_silent_periods():
    n = CAL.watchdog.missed_periods
    sup = _supervisor()
    sup.begin(0.0, CHAIN.bias_voltages, suppressed=False)
    assert all(d.mode == Mode.RUN for d in _run(sup, 20))
    t_last = 20 * PERIOD  # the last valid state
    silent = _run(sup, n + 1, t0=t_last, fresh=False)
    modes = [d.mode for d in silent]
    # periods 1 .. n-1 without a state: still running; at n periods: vent (no hold)
    assert modes[:n - 1] == [Mode.RUN] * (n - 1)
    assert modes[n - 1] == Mode.VENT and silent[n - 1].flags & Flag.WATCHDOG
    assert sup.counts["trip_watchdog"] == 1
    assert np.array_equal(silent[n - 1].voltages, REG.v_vent)


def test_watchdog_counts_bad_packets_in_a_window_and_the_echo_lag():
    w = Watchdog(missed_periods=10, bad_packets=5, bad_window=50, echo_lag_periods=3,
                 period=PERIOD)
    w.start(0.0)
    for k in range(4):
        w.valid_state(k * PERIOD)
        w.bad_packets(k * PERIOD, 1)
    assert w.check(4 * PERIOD) is None
    w.bad_packets(4 * PERIOD, 1)
    assert "invalid packets" in w.check(4 * PERIOD)
    w.start(1.0)  # old bad packets leave the window
    w.bad_packets(1.0, 4)
    assert w.check(1.0 + 60 * PERIOD) is not None  # silent too long by then
    w.start(2.0)
    assert w.check(2.0, echo_lag=3) is None and "periods old" in w.check(2.0, echo_lag=4)


def test_hard_limit_holds_then_vents_and_latches():
    events = []
    sup = _supervisor(events)
    sup.begin(0.0, CHAIN.bias_voltages, suppressed=False)
    _run(sup, 5)
    out = Q_OK.copy()
    out[0] = CAL.limits.s_hard[0, 1] + 0.01
    ds = _run(sup, 60, t0=5 * PERIOD, q=out)
    hold_n = int(round(CAL.limits.safe_hold_s / PERIOD))
    assert [d.mode for d in ds[:hold_n]] == [Mode.HOLD] * hold_n
    assert all(d.mode == Mode.VENT for d in ds[hold_n:])
    assert ("trip_hard_limit" in [k for _, k in events])
    # back inside the limits: still vented until a new begin() (a new pre-flight)
    assert _run(sup, 3, t0=1.0)[-1].mode == Mode.VENT
    sup.begin(2.0, CHAIN.bias_voltages, suppressed=False)
    assert _run(sup, 1, t0=2.0)[0].mode == Mode.RUN


def test_soft_region_scales_the_amplitude_toward_the_bias():
    sup = _supervisor()
    sup.begin(0.0, CHAIN.bias_voltages, suppressed=False)
    lim = CAL.limits
    q = Q_OK.copy()
    q[2] = 0.5 * (lim.s_soft[1, 1] + lim.s_hard[1, 1])  # half-way into the soft band
    target = CHAIN.bias_voltages + 0.5
    ds = _run(sup, 400, q=q, v=target)
    d = ds[-1]
    assert d.flags & Flag.SOFT_LIMIT and d.soft == pytest.approx(0.5)
    np.testing.assert_allclose(d.voltages, CHAIN.bias_voltages + 0.25, atol=1e-9)
    assert sup.counts["soft_limit"] == 1  # one event per entry, not per cycle


def test_ramp_in_starts_from_the_held_outputs():
    sup = _supervisor()
    held = CHAIN.bias_voltages - 1.0
    sup.begin(0.0, held, suppressed=False)
    target = CHAIN.bias_voltages + 1.0
    ramp_n = int(round(CAL.run.ramp_s / PERIOD))
    ds = _run(sup, ramp_n + 5, v=target)
    assert ds[0].flags & Flag.RAMP and ds[0].ramp == pytest.approx(1 / ramp_n)
    np.testing.assert_allclose(ds[0].voltages, held + 2.0 / ramp_n, atol=1e-9)
    np.testing.assert_allclose(ds[-1].voltages, target, atol=1e-9)
    assert not ds[-1].flags & Flag.RAMP


def test_slew_rate_limits_a_step():
    sup = _supervisor()
    sup.begin(0.0, CHAIN.bias_voltages, suppressed=False)
    sup.ramp_s = 0.0
    d = _run(sup, 1, v=np.full(9, REG.v_max[0]))[0]
    assert d.flags & Flag.SLEW
    np.testing.assert_allclose(d.voltages - CHAIN.bias_voltages, REG.slew_rate * PERIOD)


@pytest.mark.parametrize("status", [Status.LATCHED, Status.WATCHDOG, Status.SENSOR_FAULT])
def test_bridge_faults_vent_at_once(status):
    sup = _supervisor()
    sup.begin(0.0, CHAIN.bias_voltages, suppressed=False)
    d = sup.cycle(PERIOD, CHAIN.bias_voltages, Q_OK, True, (), int(status))
    assert d.mode == Mode.VENT and d.flags & Flag.BRIDGE_FAULT


def test_nonfinite_policy_output_holds_then_vents_but_only_counts_in_a_dry_run():
    sup = _supervisor()
    sup.begin(0.0, CHAIN.bias_voltages, suppressed=True)
    d = sup.cycle(PERIOD, np.full(9, np.nan), Q_OK, True)
    assert d.mode == Mode.HOLD and d.flags & Flag.NONFINITE and not sup.safe
    sup.begin(1.0, CHAIN.bias_voltages, suppressed=False)
    d = sup.cycle(1.0 + PERIOD, np.full(9, np.inf), Q_OK, True)
    assert sup.safe and d.mode == Mode.HOLD and np.all(np.isfinite(d.voltages))


def test_cycle_before_begin_is_refused():
    with pytest.raises(RuntimeError, match="pre-flight"):
        _supervisor().cycle(0.0, CHAIN.bias_voltages, Q_OK, True)
