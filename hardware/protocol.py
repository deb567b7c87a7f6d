"""The framed wire protocol between the controller PC and the rig bridge (``PROTOCOL.md``).

Two fixed-size packets, big-endian (network order), each ending in a CRC-32 (zlib/IEEE 802.3,
the one of Ethernet, PNG and QUARC's ``Stream`` checksums) over every byte before it:

* :class:`Command` (host -> bridge, 60 bytes): magic ``b"OACM"``, version, mode (run, hold,
  vent, estop), flags, sequence number, timestamp [ns], 9 regulator voltages (float32).
* :class:`State` (bridge -> host, 100 bytes): magic ``b"OAST"``, version, the mode applied,
  status flags, state sequence number, the sequence number of the last command applied (the
  echo), timestamp [ns], 9 string-encoder counts (int32), the 9 voltages applied (float32).

:func:`decode_command` and :func:`decode_state` raise :class:`ProtocolError` (with a short
``reason``) for anything malformed: wrong length, magic, version, CRC, an unknown mode or
non-finite voltages. :class:`StreamDecoder` cuts packets out of a byte stream (TCP),
resynchronising on the magic after garbage. Sequence checks (stale, out of order) belong to
the session, not to the parser: see :class:`SequenceFilter`. On a network link every packet
travels inside an authenticated frame (:mod:`~octarm_gym.hardware.auth`).
"""

from __future__ import annotations

import enum
import math
import struct
import zlib
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

VERSION = 1
N_CHANNELS = 9
CMD_MAGIC = b"OACM"
STATE_MAGIC = b"OAST"
NO_COMMAND = 0xFFFFFFFF  # echo value before any command was applied

_CMD = struct.Struct("!4sBBHIQ9f")
_STATE = struct.Struct("!4sBBHIIQ9i9f")
_CRC = struct.Struct("!I")
COMMAND_SIZE = _CMD.size + _CRC.size   # 60
STATE_SIZE = _STATE.size + _CRC.size   # 100
U32 = 0xFFFFFFFF


class Mode(enum.IntEnum):
    """What the bridge does with a command: apply its voltages, keep the outputs it has,
    set every regulator to its vent voltage, or vent and latch until re-armed."""

    RUN = 0
    HOLD = 1
    VENT = 2
    ESTOP = 3


class CommandFlag(enum.IntFlag):
    """Bits of :attr:`Command.flags`."""

    NONE = 0
    ARM = 1  # clear the bridge's latched vent (estop, watchdog) - only with HOLD or VENT


class Status(enum.IntFlag):
    """Bits of :attr:`State.status` (set by the bridge)."""

    NONE = 0
    VENTED = 1          # outputs at the vent voltages
    LATCHED = 2         # a latched vent (estop or bridge watchdog): needs ARM
    WATCHDOG = 4        # the bridge's own watchdog expired (no valid command in time)
    SENSOR_FAULT = 8    # the bridge saw an encoder fault
    CLAMPED = 16        # the bridge clamped a commanded voltage to its own limits
    BAD_COMMAND = 32    # a malformed command arrived since the previous state
    IDLE = 64           # no command applied yet (outputs at the idle voltages)


# status bits the host treats as faults
FAULT_STATUS = Status.LATCHED | Status.WATCHDOG | Status.SENSOR_FAULT


class ProtocolError(ValueError):
    """A packet that must be rejected; ``reason`` is a short token for the counters."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


@dataclass(frozen=True)
class Command:
    """One command from the host: ``voltages (9,)`` in the channel order of ``PROTOCOL.md``."""

    seq: int
    timestamp_ns: int
    mode: Mode
    voltages: np.ndarray
    flags: int = 0
    # the bridge's number of the authenticated session it arrived in (not on the wire)
    session: int = field(default=0, compare=False)

    def encode(self) -> bytes:
        v = np.asarray(self.voltages, dtype=np.float64).reshape(-1)
        if v.shape != (N_CHANNELS,):
            raise ValueError(f"a command has {N_CHANNELS} voltages, got {v.shape}")
        body = _CMD.pack(CMD_MAGIC, VERSION, int(self.mode), int(self.flags) & 0xFFFF,
                         int(self.seq) & U32, int(self.timestamp_ns) & 0xFFFFFFFFFFFFFFFF,
                         *v.tolist())
        return body + _CRC.pack(zlib.crc32(body))


@dataclass(frozen=True)
class State:
    """One state from the bridge: encoder ``counts (9,)`` and the ``applied`` voltages."""

    seq: int
    echo_seq: int
    timestamp_ns: int
    mode: Mode
    status: int
    counts: np.ndarray
    applied: np.ndarray = field(default_factory=lambda: np.zeros(N_CHANNELS))

    def encode(self) -> bytes:
        c = np.asarray(self.counts).reshape(-1)
        a = np.asarray(self.applied, dtype=np.float64).reshape(-1)
        if c.shape != (N_CHANNELS,) or a.shape != (N_CHANNELS,):
            raise ValueError(f"a state has {N_CHANNELS} counts and voltages, got {c.shape}, "
                             f"{a.shape}")
        body = _STATE.pack(STATE_MAGIC, VERSION, int(self.mode), int(self.status) & 0xFFFF,
                           int(self.seq) & U32, int(self.echo_seq) & U32,
                           int(self.timestamp_ns) & 0xFFFFFFFFFFFFFFFF,
                           *[int(x) for x in c], *a.tolist())
        return body + _CRC.pack(zlib.crc32(body))


def check_header(data: bytes, size: int, magic: bytes, version: int = VERSION) -> None:
    """Length, magic (bytes 0-3) and version (byte 4) of a packet or frame, else
    :class:`ProtocolError`."""
    if len(data) != size:
        raise ProtocolError("length", f"{len(data)} bytes, expected {size}")
    if data[:4] != magic:
        raise ProtocolError("magic", repr(bytes(data[:4])))
    if data[4] != version:
        raise ProtocolError("version", f"{data[4]}, expected {version}")


def _check_frame(data: bytes, size: int, magic: bytes) -> bytes:
    check_header(data, size, magic)
    body, (crc,) = data[:-4], _CRC.unpack(data[-4:])
    if zlib.crc32(body) != crc:
        raise ProtocolError("crc")
    return body


def _mode(value: int) -> Mode:
    try:
        return Mode(value)
    except ValueError:
        raise ProtocolError("mode", str(value)) from None


def decode_command(data: bytes) -> Command:
    """A :class:`Command` from exactly one packet, else :class:`ProtocolError`."""
    body = _check_frame(bytes(data), COMMAND_SIZE, CMD_MAGIC)
    _, _, mode, flags, seq, ts, *volts = _CMD.unpack(body)
    if not all(math.isfinite(v) for v in volts):
        raise ProtocolError("nonfinite")
    return Command(seq, ts, _mode(mode), np.array(volts), flags)


def decode_state(data: bytes) -> State:
    """A :class:`State` from exactly one packet, else :class:`ProtocolError`."""
    body = _check_frame(bytes(data), STATE_SIZE, STATE_MAGIC)
    fields = _STATE.unpack(body)
    _, _, mode, status, seq, echo, ts = fields[:7]
    counts, applied = fields[7:16], fields[16:25]
    if not all(math.isfinite(v) for v in applied):
        raise ProtocolError("nonfinite")
    return State(seq, echo, ts, _mode(mode), status, np.array(counts, dtype=np.int64),
                 np.array(applied))


class StreamDecoder:
    """Cuts fixed-size packets out of a byte stream (TCP framing).

    ``kind`` is ``"command"`` or ``"state"`` (the plain packets), or a mapping
    ``magic -> size`` of several frame kinds with ``decode(frame)`` to check one (the
    authenticated frames of :mod:`~octarm_gym.hardware.auth`). ``feed(data)`` returns what
    ``decode`` made of the frames completed so far (``None`` results left out); a frame
    ``decode`` rejects with a :class:`ProtocolError` is counted by reason in ``reasons`` and
    skipped one byte at a time until the next magic, so one bad packet costs at most itself.
    """

    def __init__(self, kind: str | dict[bytes, int],
                 decode: Callable[[bytes], Any] | None = None) -> None:
        if kind == "command":
            self.sizes, self._decode = {CMD_MAGIC: COMMAND_SIZE}, decode_command
        elif kind == "state":
            self.sizes, self._decode = {STATE_MAGIC: STATE_SIZE}, decode_state
        elif isinstance(kind, dict) and decode is not None:
            self.sizes, self._decode = dict(kind), decode
        else:
            raise ValueError(f"kind must be 'command', 'state' or magic -> size with a "
                             f"decode, got {kind!r}")
        self._keep = max(len(m) for m in self.sizes) - 1
        self._buf = bytearray()
        self.rejected = 0
        self.reasons: Counter[str] = Counter()

    def _next_magic(self) -> tuple[int, int]:
        found = [(i, size) for m, size in self.sizes.items() if (i := self._buf.find(m)) >= 0]
        return min(found) if found else (-1, 0)

    def feed(self, data: bytes) -> list:
        self._buf += data
        out = []
        while True:
            i, size = self._next_magic()
            if i < 0:  # keep a possible partial magic at the end
                if len(self._buf) > self._keep:
                    del self._buf[:len(self._buf) - self._keep]
                return out
            if i:
                del self._buf[:i]
            if len(self._buf) < size:
                return out
            frame = bytes(self._buf[:size])
            try:
                item = self._decode(frame)
            except ProtocolError as exc:
                self.rejected += 1
                self.reasons[exc.reason] += 1
                del self._buf[:1]
                continue
            del self._buf[:size]
            if item is not None:
                out.append(item)


class SequenceFilter:
    """Accepts states with a strictly increasing sequence number (mod 2^32, RFC 1982 style);
    stale, duplicate or out-of-order ones are rejected. ``reset()`` forgets the last one."""

    def __init__(self) -> None:
        self.last: int | None = None

    def accept(self, seq: int) -> bool:
        if self.last is not None:
            ahead = (seq - self.last) & U32
            if ahead == 0 or ahead >= 1 << 31:
                return False
        self.last = seq
        return True

    def reset(self) -> None:
        self.last = None


__all__ = ["VERSION", "N_CHANNELS", "COMMAND_SIZE", "STATE_SIZE", "NO_COMMAND", "Mode",
           "CommandFlag", "Status", "FAULT_STATUS", "ProtocolError", "Command", "State",
           "check_header", "decode_command", "decode_state", "StreamDecoder", "SequenceFilter"]
