"""The quanser:// transport against a fake of Quanser's documented HIL Python API (the real
``quanser.hardware`` ships with QUARC / the Quanser SDK, not PyPI, and is not installed)."""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest

from octarm_gym.hardware.calibration import load_calibration
from octarm_gym.hardware.protocol import Command, CommandFlag, Mode, Status

CAL = load_calibration()


class FakeHIL:
    """The calls of ``quanser.hardware.HIL`` the transport uses, recorded."""

    cards: list[FakeHIL] = []

    def __init__(self, card_type: str, card_identifier: str) -> None:
        self.type, self.id = card_type, card_identifier
        self.analog = {}
        self.encoders = {}
        self.calls = []
        self.expired = False
        self.closed = False
        FakeHIL.cards.append(self)

    def write_analog(self, channels, num_channels, buffer):
        assert channels.dtype == np.uint32 and len(channels) == num_channels == len(buffer)
        self.calls.append("write_analog")
        for c, v in zip(channels, buffer):
            self.analog[int(c)] = float(v)

    def read_encoder(self, channels, num_channels, buffer):
        assert buffer.dtype == np.int32 and len(buffer) == num_channels
        for i, c in enumerate(channels):
            buffer[i] = self.encoders.get(int(c), 1000 + int(c))

    def watchdog_set_analog_expiration_state(self, channels, num_channels, voltages):
        self.calls.append("watchdog_set_analog_expiration_state")
        self.expiration = dict(zip(map(int, channels), map(float, voltages)))

    def watchdog_start(self, timeout):
        self.calls.append(("watchdog_start", timeout))

    def watchdog_reload(self):
        return not self.expired

    def watchdog_clear(self):
        self.calls.append("watchdog_clear")
        self.expired = False

    def watchdog_stop(self):
        self.calls.append("watchdog_stop")

    def close(self):
        self.closed = True


@pytest.fixture
def fake_quanser(monkeypatch):
    FakeHIL.cards = []
    pkg = types.ModuleType("quanser")
    hw = types.ModuleType("quanser.hardware")
    hw.HIL = FakeHIL
    pkg.hardware = hw
    monkeypatch.setitem(sys.modules, "quanser", pkg)
    monkeypatch.setitem(sys.modules, "quanser.hardware", hw)
    return FakeHIL


def _cmd(seq, mode=Mode.RUN, volts=None, flags=0):
    return Command(seq, 0, mode, np.linspace(1, 9, 9) if volts is None else volts, flags)


def test_missing_api_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "quanser", None)
    from octarm_gym.hardware.transport import open_transport

    with pytest.raises(ValueError, match="not on PyPI"):
        open_transport("quanser://", CAL)


def test_boards_channels_watchdog_and_modes(fake_quanser):
    from octarm_gym.hardware.transport import open_transport

    t = open_transport("quanser://", CAL)
    q8, q2 = fake_quanser.cards
    assert (q8.type, q2.type) == ("q8_usb", "q2_usb")
    # the board watchdog vents in hardware: expiration states = v_vent, started at open
    assert set(q8.expiration.values()) == {float(CAL.regulators.v_vent[0])}
    assert ("watchdog_start", CAL.quanser["watchdog_s"]) in q8.calls
    bias = q8.analog[0]
    assert bias == pytest.approx(5.0)  # idle: bias pressure 3 bar at 60 kPa/V
    t.send(_cmd(1, volts=np.array([1, 2, 3, 4, 5, 6, 7, 8, 50.0])))
    assert [q8.analog[c] for c in range(8)] == [1, 2, 3, 4, 5, 6, 7, 8]
    assert q2.analog[0] == CAL.regulators.v_max[8]  # clamped to the regulator's limit
    (state,), bad = t.poll(0.0)
    assert bad == 0 and state.echo_seq == 1 and state.mode == Mode.RUN
    np.testing.assert_array_equal(state.counts, [1000, 1001, 1002, 1003, 1004, 1005, 1006,
                                                 1007, 1000])
    t.send(_cmd(2, Mode.HOLD, volts=np.zeros(9)))  # hold writes nothing
    assert q8.analog[0] == 1
    t.send(_cmd(3, Mode.VENT))
    assert all(v == CAL.regulators.v_vent[0] for v in q8.analog.values())
    assert t.poll(0.0)[0][0].status & Status.VENTED
    t.close()
    assert q8.closed and q2.closed and "watchdog_stop" in q8.calls


def test_an_expired_board_watchdog_latches_until_armed(fake_quanser):
    from octarm_gym.hardware.quanser import QuanserTransport

    t = QuanserTransport(CAL)
    q8 = fake_quanser.cards[0]
    q8.expired = True
    t.send(_cmd(1))
    st = t.poll(0.0)[0][0]
    assert st.status & Status.WATCHDOG and st.status & Status.LATCHED
    t.send(_cmd(2, Mode.HOLD, flags=CommandFlag.ARM))
    assert "watchdog_clear" in q8.calls
    t.send(_cmd(3, volts=np.full(9, 4.0)))
    assert q8.analog[0] == 4.0 and not t.poll(0.0)[0][0].status & Status.LATCHED
    t.close()


def test_a_board_map_that_does_not_cover_nine_channels_is_refused(fake_quanser):
    from octarm_gym.config import load_yaml
    from octarm_gym.hardware.calibration import calibration_from_dict
    from octarm_gym.hardware.quanser import QuanserTransport

    data = load_yaml("hardware/octarm.yaml")
    data["quanser"]["boards"] = data["quanser"]["boards"][:1]
    with pytest.raises(ValueError, match="8 channels"):
        QuanserTransport(calibration_from_dict(data))
    assert all(c.closed for c in fake_quanser.cards)
