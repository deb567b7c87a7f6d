"""``quanser://``: the rig's I/O boards driven directly through Quanser's HIL Python API.

The thesis rig (3.4, 5.6) used Quanser Q8 and Q2 boards under QUARC. Quanser's Python API
(``quanser.hardware``, installed with QUARC or the Quanser SDK - it is not on PyPI) gives
immediate I/O; with it the controller PC is its own bridge and no rig-side program is
needed. This module imports it only when a ``quanser://`` transport is opened; the tests
use a fake of the documented calls (``HIL(card_type, card_identifier)``,
``write_analog(channels, num_channels, buffer)``, ``read_encoder(channels, num_channels,
buffer)``, ``watchdog_set_analog_expiration_state``, ``watchdog_start``,
``watchdog_reload``, ``watchdog_clear``, ``watchdog_stop``, ``close``), not the real package.

It behaves like a bridge: commands in the protocol's modes (RUN writes the clamped voltages,
HOLD writes nothing, VENT/ESTOP write ``v_vent``; ESTOP and an expired board watchdog latch
until a HOLD/VENT with the ARM flag), and every ``poll`` reads the encoders into a
:class:`~octarm_gym.hardware.protocol.State`. The board watchdog (``quanser.watchdog_s`` of
the calibration) sets the analog outputs to ``v_vent`` in hardware if the loop stops
reloading it. At open the outputs are set to the bias voltages (the rest shape) when
``quanser.idle`` is ``bias`` (default), to ``v_vent`` when it is ``vent``.

There is no link here, so no authenticated framing (``PROTOCOL.md``, "Authentication"): the
boards are on this PC's USB/PCIe bus, and who may use them is the operating system's
business. ``octarm deploy --target quanser://`` therefore needs no rig key.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np

from octarm_gym.hardware.calibration import Calibration, load_calibration
from octarm_gym.hardware.link import Transport
from octarm_gym.hardware.protocol import (
    N_CHANNELS,
    NO_COMMAND,
    Command,
    CommandFlag,
    Mode,
    SequenceFilter,
    State,
    Status,
)

logger = logging.getLogger(__name__)
NOT_INSTALLED = ("the quanser:// transport needs Quanser's Python HIL API (quanser.hardware), "
                 "installed with QUARC or the Quanser SDK; it is not on PyPI")


def _hil_class() -> Any:
    try:
        from quanser.hardware import HIL
    except ImportError:
        raise ValueError(NOT_INSTALLED) from None
    return HIL


class _Board:
    def __init__(self, hil: Any, spec: dict[str, Any], first: int) -> None:
        self.card = hil(str(spec["type"]), str(spec["id"]))
        self.ao = np.asarray(spec["analog_out"], dtype=np.uint32)
        self.enc = np.asarray(spec["encoders"], dtype=np.uint32)
        if self.ao.shape != self.enc.shape:
            raise ValueError(f"quanser board {spec['type']}/{spec['id']}: as many analog "
                             f"outputs as encoders needed, got {self.ao.size} and {self.enc.size}")
        self.sl = slice(first, first + self.ao.size)
        self._counts = np.zeros(self.enc.size, dtype=np.int32)

    def write(self, volts: np.ndarray) -> None:
        self.card.write_analog(self.ao, self.ao.size, np.ascontiguousarray(volts[self.sl],
                                                                           dtype=np.float64))

    def read(self, out: np.ndarray) -> None:
        self.card.read_encoder(self.enc, self.enc.size, self._counts)
        out[self.sl] = self._counts


class QuanserTransport(Transport):
    """The rig's boards as a :class:`~octarm_gym.hardware.transport.Transport`."""

    uri = "quanser://"

    def __init__(self, calibration: Calibration | None = None, hil: Any = None) -> None:
        super().__init__()
        self.cal = load_calibration(calibration)
        self.reg = self.cal.regulators
        spec = self.cal.quanser
        hil = _hil_class() if hil is None else hil
        boards, first = [], 0
        for b in spec.get("boards", []):
            boards.append(_Board(hil, b, first))
            first += boards[-1].ao.size
        if first != N_CHANNELS:
            for b in boards:
                b.card.close()
            raise ValueError(f"calibration quanser.boards map {first} channels; the rig has "
                             f"{N_CHANNELS} regulators and encoders")
        self.boards = boards
        self.watchdog_s = float(spec.get("watchdog_s", 0.1))
        idle = spec.get("idle", "bias")
        if idle not in ("bias", "vent"):
            raise ValueError(f"quanser.idle must be 'bias' or 'vent', got {idle!r}")
        for b in boards:
            b.card.watchdog_set_analog_expiration_state(b.ao, b.ao.size,
                                                        self.reg.v_vent[b.sl].astype(np.float64))
        self.outputs = self.reg.v_vent.copy() if idle == "vent" else self.reg.clamp(
            self.reg.voltages(np.full(N_CHANNELS, self._bias_pressure())))
        self._write(self.outputs)
        for b in boards:
            b.card.watchdog_start(self.watchdog_s)
        logger.warning("quanser: boards open, outputs at the %s voltages, board watchdog %g s",
                       idle, self.watchdog_s)
        self.mode = Mode.HOLD
        self.latched = self.expired = False
        self.echo = NO_COMMAND
        self._seq_filter = SequenceFilter()
        self._state_seq = 0
        self._counts = np.zeros(N_CHANNELS, dtype=np.int64)

    def _bias_pressure(self) -> float:
        from octarm_gym.envs.config import load_task_config

        return float(self.cal.pneumatic_block(load_task_config("tracking")["pneumatic"])["p_bias"])

    def _write(self, volts: np.ndarray) -> None:
        for b in self.boards:
            b.write(volts)

    def _vent(self, latch: bool) -> None:
        self.outputs = self.reg.v_vent.copy()
        self._write(self.outputs)
        self.latched = self.latched or latch

    def send(self, cmd: Command) -> None:
        self.sent += 1
        if not self._seq_filter.accept(cmd.seq):
            self.rejected["stale_command"] += 1
            return
        self.echo = cmd.seq
        for b in self.boards:  # False: the board watchdog expired (outputs already vented)
            if not b.card.watchdog_reload():
                self.expired = self.latched = True
        if cmd.flags & CommandFlag.ARM and cmd.mode in (Mode.HOLD, Mode.VENT):
            if self.expired:
                for b in self.boards:
                    b.card.watchdog_clear()
                    b.card.watchdog_start(self.watchdog_s)
            self.latched = self.expired = False
        if self.latched:
            self.outputs = self.reg.v_vent.copy()
            return
        if cmd.mode == Mode.RUN:
            self.outputs = self.reg.clamp(np.asarray(cmd.voltages, float))
            self._write(self.outputs)
        elif cmd.mode in (Mode.VENT, Mode.ESTOP):
            self._vent(latch=cmd.mode == Mode.ESTOP)
        self.mode = cmd.mode

    def poll(self, timeout: float) -> tuple[list[State], int]:
        """Wait ``timeout`` seconds, then read the encoders: always one fresh state."""
        if timeout > 0:
            time.sleep(timeout)
        for b in self.boards:
            b.read(self._counts)
        status = Status.NONE
        if self.latched:
            status |= Status.LATCHED
        if self.expired:
            status |= Status.WATCHDOG
        if self.mode in (Mode.VENT, Mode.ESTOP) or self.latched:
            status |= Status.VENTED
        if self.echo == NO_COMMAND:
            status |= Status.IDLE
        self._state_seq += 1
        self.received += 1
        return [State(self._state_seq, self.echo, time.monotonic_ns(), self.mode, int(status),
                      self._counts.copy(), self.outputs.copy())], 0

    def close(self) -> None:
        """Vent, stop the board watchdog, close the boards."""
        for b in self.boards:
            try:
                b.write(self.reg.v_vent)
                b.card.watchdog_stop()
            finally:
                b.card.close()
        self.boards = []


__all__ = ["NOT_INSTALLED", "QuanserTransport"]
