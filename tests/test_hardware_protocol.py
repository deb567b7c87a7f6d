"""The wire protocol: round trips, rejection of malformed packets (fuzzed), stream framing,
sequence filtering, and the UDP/TCP transports over loopback (authenticated framing:
tests/test_hardware_auth.py)."""

from __future__ import annotations

import struct
import time
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from octarm_gym.hardware.protocol import (
    COMMAND_SIZE,
    STATE_SIZE,
    Command,
    Mode,
    ProtocolError,
    SequenceFilter,
    State,
    StreamDecoder,
    decode_command,
    decode_state,
)
from octarm_gym.hardware.transport import (
    TcpServer,
    TcpTransport,
    UdpServer,
    UdpTransport,
    open_transport,
    parse_bind,
    parse_uri,
)

U32 = st.integers(0, 2 ** 32 - 1)
F32 = st.floats(-1e6, 1e6, allow_nan=False, width=32)
modes = st.sampled_from(list(Mode))


def _cmd(seq=7, mode=Mode.RUN, volts=None, ts=123456789, flags=0) -> Command:
    return Command(seq, ts, mode, np.arange(9.0) if volts is None else volts, flags)


def _state(seq=3, echo=7) -> State:
    return State(seq, echo, 42_000_000, Mode.RUN, 0, np.arange(9) * 1000 - 4000,
                 np.linspace(0, 10, 9))


@settings(deadline=None)
@given(U32, st.integers(0, 2 ** 64 - 1), modes, st.lists(F32, min_size=9, max_size=9),
       st.integers(0, 0xFFFF))
def test_command_round_trip(seq, ts, mode, volts, flags):
    cmd = Command(seq, ts, mode, np.array(volts), flags)
    data = cmd.encode()
    assert len(data) == COMMAND_SIZE
    back = decode_command(data)
    assert (back.seq, back.timestamp_ns, back.mode, back.flags) == (seq, ts, mode, flags)
    np.testing.assert_array_equal(back.voltages, np.array(volts, dtype=np.float32))


@settings(deadline=None)
@given(U32, U32, st.integers(0, 2 ** 64 - 1), modes, st.integers(0, 0xFFFF),
       st.lists(st.integers(-2 ** 31, 2 ** 31 - 1), min_size=9, max_size=9),
       st.lists(F32, min_size=9, max_size=9))
def test_state_round_trip(seq, echo, ts, mode, status, counts, applied):
    s = State(seq, echo, ts, mode, status, np.array(counts), np.array(applied))
    data = s.encode()
    assert len(data) == STATE_SIZE
    back = decode_state(data)
    assert (back.seq, back.echo_seq, back.timestamp_ns, back.mode, back.status) == \
        (seq, echo, ts, mode, status)
    np.testing.assert_array_equal(back.counts, counts)
    np.testing.assert_array_equal(back.applied, np.array(applied, dtype=np.float32))


@pytest.mark.parametrize("packet,decode", [(_cmd().encode(), decode_command),
                                           (_state().encode(), decode_state)])
def test_every_single_bit_flip_is_rejected(packet, decode):
    for i in range(len(packet) * 8):
        bad = bytearray(packet)
        bad[i // 8] ^= 1 << (i % 8)
        with pytest.raises(ProtocolError):
            decode(bytes(bad))


def _reframe(body: bytes) -> bytes:
    return body + struct.pack("!I", zlib.crc32(body))


@pytest.mark.parametrize("mutate,reason", [
    (lambda p: p[:-1], "length"),
    (lambda p: p + b"\0", "length"),
    (lambda p: b"XXXX" + p[4:], "magic"),
    (lambda p: _reframe(p[:4] + b"\x02" + p[5:-4]), "version"),
    (lambda p: _reframe(p[:5] + b"\x09" + p[6:-4]), "mode"),
    (lambda p: p[:-4] + b"\0\0\0\0", "crc"),
])
def test_malformed_commands_name_their_reason(mutate, reason):
    with pytest.raises(ProtocolError) as err:
        decode_command(mutate(_cmd().encode()))
    assert err.value.reason == reason


def test_nonfinite_voltages_are_rejected_even_with_a_valid_crc():
    data = _cmd(volts=np.array([0, 1, np.nan, 3, 4, 5, 6, 7, 8.0])).encode()
    with pytest.raises(ProtocolError) as err:
        decode_command(data)
    assert err.value.reason == "nonfinite"


@settings(max_examples=300, deadline=None)
@given(st.binary(min_size=0, max_size=2 * STATE_SIZE))
def test_parsers_never_raise_anything_but_protocol_error(data):
    for decode in (decode_command, decode_state):
        try:
            out = decode(data)
        except ProtocolError:
            continue
        assert np.all(np.isfinite(getattr(out, "voltages", getattr(out, "applied", None))))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.binary(max_size=30), st.booleans()), max_size=8),
       st.lists(st.integers(1, 40), min_size=1, max_size=20))
def test_stream_decoder_recovers_every_packet_between_garbage(chunks, cuts):
    packets = [_state(seq=i + 1) for i in range(len(chunks))]
    stream = b""
    for (garbage, corrupt), p in zip(chunks, packets):
        stream += garbage.replace(b"OAST", b"oast")
        data = p.encode()
        if corrupt:  # a corrupt packet is skipped, the next one still found
            stream += data[:-1] + bytes([data[-1] ^ 1])
        stream += data
    dec, got, i, k = StreamDecoder("state"), [], 0, 0
    while i < len(stream):
        n = cuts[k % len(cuts)]
        got += dec.feed(stream[i:i + n])
        i, k = i + n, k + 1
    assert [s.seq for s in got] == [p.seq for p in packets]


def test_sequence_filter_rejects_stale_duplicate_and_handles_wraparound():
    f = SequenceFilter()
    assert f.accept(2 ** 32 - 2) and f.accept(2 ** 32 - 1) and f.accept(0) and f.accept(5)
    assert not f.accept(5) and not f.accept(4) and not f.accept(2 ** 32 - 1)
    assert f.accept(6)


@pytest.mark.parametrize("uri,ok", [("udp://127.0.0.1:5005", True), ("tcp://localhost:1", True),
                                    ("quanser://", True), ("udp://127.0.0.1", False),
                                    ("udp://127.0.0.1:0", False), ("http://x:1", False),
                                    ("127.0.0.1:5005", False), ("udp://:5005", False)])
def test_uri_parsing(uri, ok):
    if ok:
        parse_uri(uri)
    else:
        with pytest.raises(ValueError):
            parse_uri(uri)


def test_bind_parsing():
    assert parse_bind("127.0.0.1:0") == ("127.0.0.1", 0)
    for bad in ("127.0.0.1", ":5", "h:x", "h:70000"):
        with pytest.raises(ValueError, match="--bind"):
            parse_bind(bad)


KEY = bytes(range(32))


def _connect(server, client) -> None:
    """The handshake with both ends in this thread (hang guard only)."""
    deadline = time.monotonic() + 5.0
    while not client.session.established and time.monotonic() < deadline:
        client.hello()
        server.poll(0.05)
        client.poll(0.05)
    assert client.session.established


def _exchange(server, client, n: int = 5) -> list[State]:
    got = []
    _connect(server, client)
    deadline = time.monotonic() + 5.0
    for i in range(n):
        client.send(_cmd(seq=i + 1))
        cmds = []
        while not cmds and time.monotonic() < deadline:
            cmds, _ = server.poll(0.05)
        assert [c.seq for c in cmds] == [i + 1]
        server.send(_state(seq=i + 1, echo=cmds[0].seq).encode())
        server.send(b"garbage that is no packet")
        states = []
        while not states and time.monotonic() < deadline:
            states, _ = client.poll(0.05)
        got += states
    return got


def test_udp_loopback_round_trip_and_rejection():
    server = UdpServer("127.0.0.1", 0, KEY)
    client = open_transport(f"udp://127.0.0.1:{server.address[1]}", key=KEY)
    try:
        assert isinstance(client, UdpTransport)
        got = _exchange(server, client)
        assert [s.echo_seq for s in got] == [1, 2, 3, 4, 5]
        time.sleep(0.05)
        client.poll(0.05)
        assert client.rejected["length"] >= 4  # the garbage datagrams, counted
        assert server.rejected == {}
    finally:
        client.close()
        server.close()


def test_tcp_loopback_round_trip_with_framing():
    server = TcpServer("127.0.0.1", 0, KEY)
    client = TcpTransport("127.0.0.1", server.address[1], KEY)
    try:
        got = _exchange(server, client)
        assert [s.echo_seq for s in got] == [1, 2, 3, 4, 5]
    finally:
        client.close()
        server.close()


def test_the_test_vectors_of_protocol_md():
    """The hex dumps in hardware/PROTOCOL.md decode to the values the document states."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "hardware" / "PROTOCOL.md").read_text()
    blocks = [bytes.fromhex("".join(b.split())) for b in re.findall(r"```\n([0-9a-f \n]+)```", text)]
    cmd, state = decode_command(blocks[0]), decode_state(blocks[1])
    volts = [5, 5, 5, 5.5, 4.5, 4.5, 6, 4, 4]
    assert (cmd.seq, cmd.timestamp_ns, cmd.mode) == (1, 2_000_000, Mode.RUN)
    np.testing.assert_array_equal(cmd.voltages, volts)
    assert (state.seq, state.echo_seq, state.timestamp_ns, state.status) == (1, 1, 3_000_000, 0)
    np.testing.assert_array_equal(state.counts, [9000] * 3 + [7000] * 3 + [9000] * 3)
    np.testing.assert_array_equal(state.applied, volts)
