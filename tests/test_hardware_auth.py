"""Authenticated framing (hardware/PROTOCOL.md, "Authentication"): round trips, the fuzzed
frame parsers, the test vectors, the rig key, and the emulator as a bridge that drops and
counts forged, replayed and previous-session frames without any change of the arm."""

from __future__ import annotations

import re
import select
import socket
import stat
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from octarm_gym.apps.cli import main
from octarm_gym.hardware.auth import (
    COMMAND_FRAME_SIZE,
    HELLO_SIZE,
    STATE_FRAME_SIZE,
    WELCOME_SIZE,
    AuthConfig,
    BridgeSession,
    Channel,
    HostSession,
    auth_config,
    load_key,
    session_key,
    write_key,
)
from octarm_gym.hardware.emulator import Emulator, EmulatorConfig
from octarm_gym.hardware.env import OctArmEnv
from octarm_gym.hardware.protocol import (
    Command,
    Mode,
    ProtocolError,
    State,
    Status,
    StreamDecoder,
    decode_command,
    decode_state,
)
from octarm_gym.hardware.transport import open_transport

TASK = "OctArm/ConfigTracking-v0"
KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))
RATE = 500
U32 = st.integers(0, 2 ** 32 - 1)
F32 = st.floats(-1e6, 1e6, allow_nan=False, width=32)


def _cmd(seq: int = 1, mode: Mode = Mode.RUN, volts=None) -> bytes:
    return Command(seq, seq * 2_000_000, mode,
                   np.full(9, 7.0) if volts is None else np.asarray(volts, float)).encode()


def _state(seq: int = 1) -> bytes:
    return State(seq, seq, 3_000_000, Mode.RUN, 0, np.arange(9) * 100, np.full(9, 5.0)).encode()


def _pair(key: bytes = KEY) -> tuple[HostSession, BridgeSession]:
    host, bridge = HostSession(key), BridgeSession(key)
    assert host.welcome(bridge.hello(host.hello()))
    return host, bridge


# ---------------------------------------------------------------------- frames
@settings(deadline=None, max_examples=50)
@given(st.lists(st.tuples(U32, st.sampled_from(list(Mode)),
                          st.lists(F32, min_size=9, max_size=9)), min_size=1, max_size=6))
def test_frames_round_trip_in_both_directions(commands):
    host, bridge = _pair()
    for i, (seq, mode, volts) in enumerate(commands):
        frame = host.seal(Command(seq, 5, mode, np.array(volts)).encode())
        assert len(frame) == COMMAND_FRAME_SIZE
        payload, new = bridge.open(frame)
        assert new == (i == 0) and bridge.number == 1
        back = decode_command(payload)
        assert (back.seq, back.mode) == (seq, mode)
        np.testing.assert_array_equal(back.voltages, np.array(volts, dtype=np.float32))
        frame = bridge.seal(_state(i + 1))
        assert len(frame) == STATE_FRAME_SIZE
        assert decode_state(host.open(frame)).seq == i + 1


def test_a_replayed_or_reordered_frame_is_rejected_in_both_directions():
    host, bridge = _pair()
    c1, c2 = host.seal(_cmd(1)), host.seal(_cmd(2))
    bridge.open(c2)
    for frame in (c2, c1):  # a duplicate, and an older one arriving late
        with pytest.raises(ProtocolError) as err:
            bridge.open(frame)
        assert err.value.reason == "replay"
    s1 = bridge.seal(_state(1))
    host.open(s1)
    with pytest.raises(ProtocolError, match="replay"):
        host.open(s1)


def test_frames_of_a_previous_session_and_of_a_wrong_key_are_rejected():
    host, bridge = _pair()
    old = host.seal(_cmd(1))
    bridge.open(old)
    new_host = HostSession(KEY)  # a new deploy: a new session replaces the old one
    assert new_host.welcome(bridge.hello(new_host.hello()))
    assert bridge.open(new_host.seal(_cmd(1)))[1] and bridge.number == 2
    with pytest.raises(ProtocolError) as err:
        bridge.open(host.seal(_cmd(2)))  # the old host's next frame: a valid tag, old session
    assert err.value.reason == "session"
    with pytest.raises(ProtocolError, match="replay"):  # its HELLO again
        bridge.hello(host.hello())
    stranger = HostSession(OTHER_KEY)
    with pytest.raises(ProtocolError) as err:
        bridge.hello(stranger.hello())
    assert err.value.reason == "auth"
    forged = Channel(OTHER_KEY, new_host.nonce, b"\0" * 16, b"OASC", b"OASS", STATE_FRAME_SIZE)
    forged.session_id = bridge.current.session_id  # the session id is on the wire
    with pytest.raises(ProtocolError) as err:
        bridge.open(forged.seal(_cmd(9)))
    assert err.value.reason == "auth"
    assert bridge.number == 2 and bridge.current.last_received == 1


def test_a_forged_hello_does_not_disturb_the_running_session():
    host, bridge = _pair()
    bridge.open(host.seal(_cmd(1)))
    replay_hello = HostSession(KEY)
    bridge.hello(replay_hello.hello())  # a pending session nobody uses
    payload, new = bridge.open(host.seal(_cmd(2)))
    assert not new and decode_command(payload).seq == 2 and bridge.number == 1


@pytest.mark.parametrize("which", ["hello", "welcome", "command", "state"])
def test_every_single_bit_flip_of_a_frame_is_rejected(which):
    host, bridge = HostSession(KEY), BridgeSession(KEY)
    hello = host.hello()
    welcome = bridge.hello(hello)
    if which == "hello":
        frame, check = hello, BridgeSession(KEY).hello
    elif which == "welcome":
        frame, check = welcome, HostSession(KEY, host.nonce).welcome
    else:
        host.welcome(welcome)
        if which == "command":
            frame, check = host.seal(_cmd()), lambda f: bridge.open(f)
        else:
            bridge.open(host.seal(_cmd()))
            frame, check = bridge.seal(_state()), host.open
    for i in range(len(frame) * 8):
        bad = bytearray(frame)
        bad[i // 8] ^= 1 << (i % 8)
        with pytest.raises(ProtocolError):
            check(bytes(bad))
    check(frame)  # the frame itself is fine (and nothing was accepted before it)


_PREFIX = st.sampled_from([b"", b"OAHL\x02\0\0\0", b"OAWL\x02\0\0\0", b"OASC\x02\0\0\0",
                           b"OASS\x02\0\0\0"])


@settings(max_examples=400, deadline=None)
@given(_PREFIX, st.binary(max_size=2 * STATE_FRAME_SIZE), st.booleans())
def test_authenticated_parsers_never_raise_anything_but_protocol_error(prefix, rest, same_id):
    """Random bytes, also behind a valid magic and version and with the session's own id:
    only ProtocolError, and nothing is accepted (no frame without the key can pass)."""
    host, bridge = _pair()
    bridge.open(host.seal(_cmd(1)))
    data = prefix + rest
    if same_id and len(data) >= 16:
        data = data[:8] + bridge.current.session_id + data[16:]
    for parse in (bridge.hello, bridge.open, host.welcome, host.open):
        with pytest.raises(ProtocolError):
            parse(data)
    assert bridge.number == 1 and bridge.current.last_received == 1
    assert host.channel.last_received == 0


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.binary(max_size=30), st.booleans()), max_size=6),
       st.lists(st.integers(1, 60), min_size=1, max_size=20))
def test_stream_framing_recovers_every_authentic_frame_between_garbage(chunks, cuts):
    host, bridge = _pair()
    bridge.open(host.seal(_cmd(1)))  # the session starts with the host's first command
    frames = [bridge.seal(_state(i + 1)) for i in range(len(chunks))]
    stream = b""
    for (garbage, corrupt), frame in zip(chunks, frames):
        stream += garbage.replace(b"OASS", b"oass").replace(b"OAWL", b"oawl")
        if corrupt:  # a frame with a bad tag is skipped, the next one still found
            stream += frame[:-1] + bytes([frame[-1] ^ 1])
        stream += frame
    dec = StreamDecoder({b"OASS": STATE_FRAME_SIZE, b"OAWL": WELCOME_SIZE},
                        lambda f: decode_state(host.open(f)))
    got, i, k = [], 0, 0
    while i < len(stream):
        got += dec.feed(stream[i:i + cuts[k % len(cuts)]])
        i, k = i + cuts[k % len(cuts)], k + 1
    assert [s.seq for s in got] == list(range(1, len(frames) + 1))
    assert dec.reasons["auth"] >= sum(c for _, c in chunks)


def test_the_authentication_test_vectors_of_protocol_md():
    text = (Path(__file__).resolve().parents[1] / "hardware" / "PROTOCOL.md").read_text()
    blocks = [bytes.fromhex("".join(b.split()))
              for b in re.findall(r"```\n([0-9a-f \n]+)```", text)]
    command, state, hello, welcome, ks, cmd_frame, state_frame = blocks[:7]
    nonce_host, nonce_bridge = bytes(range(0x40, 0x50)), bytes(range(0x80, 0x90))
    host = HostSession(KEY, nonce_host)
    bridge = BridgeSession(KEY, lambda: nonce_bridge)
    assert host.hello() == hello and len(hello) == HELLO_SIZE
    assert bridge.hello(hello) == welcome and len(welcome) == WELCOME_SIZE
    assert session_key(KEY, nonce_host, nonce_bridge) == ks
    host.welcome(welcome)
    assert host.seal(command) == cmd_frame
    assert bridge.open(cmd_frame) == (command, True)
    assert bridge.seal(state) == state_frame
    assert host.open(state_frame) == state


# ---------------------------------------------------------------------- the key
def test_the_key_comes_from_the_named_variable_first_then_the_file(tmp_path, monkeypatch):
    path = write_key(tmp_path / "keys" / "rig.key")
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    from_file = load_key(AuthConfig(key_env="OCTARM_TEST_KEY", key_file=str(path)))
    assert len(from_file) == 32 and from_file.hex() == path.read_text().strip()
    monkeypatch.setenv("OCTARM_TEST_KEY", OTHER_KEY.hex())
    assert load_key(AuthConfig(key_env="OCTARM_TEST_KEY", key_file=str(path))) == OTHER_KEY
    with pytest.raises(ValueError, match="never overwritten"):
        write_key(path)
    path.chmod(0o644)
    with pytest.raises(ValueError, match="readable by others"):
        load_key(AuthConfig(key_file=str(path)))
    monkeypatch.setenv("OCTARM_TEST_KEY", "abcd")
    with pytest.raises(ValueError, match="at least 16"):
        load_key(AuthConfig(key_env="OCTARM_TEST_KEY"))
    monkeypatch.setenv("OCTARM_TEST_KEY", "not hex at all, not hex at all, not hex")
    with pytest.raises(ValueError, match="not hex"):
        load_key(AuthConfig(key_env="OCTARM_TEST_KEY"))
    monkeypatch.delenv("OCTARM_TEST_KEY")
    with pytest.raises(ValueError, match=r"\$OCTARM_TEST_KEY is not set"):
        load_key(AuthConfig(key_env="OCTARM_TEST_KEY", key_file=str(tmp_path / "none")))
    for bad in ({}, {"key_env": None, "key_file": None}, {"key": "00" * 32}, "OCTARM"):
        with pytest.raises(ValueError, match="auth"):
            auth_config(bad)


def _no_key(monkeypatch, tmp_path) -> None:
    monkeypatch.delenv("OCTARM_RIG_KEY", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))  # no ~/.config/octarm/rig.key either


@pytest.mark.parametrize("argv", [
    ["deploy", "--policy", "zero", "--task", TASK, "--target", "udp://127.0.0.1:9"],
    ["hardware", "emulate", "--bind", "127.0.0.1:0", "--duration", "0.1"],
])
def test_a_missing_rig_key_is_one_line_before_any_work(argv, monkeypatch, tmp_path, capsys):
    _no_key(monkeypatch, tmp_path)
    out = tmp_path / "runs"
    assert main(argv + (["--out", str(out)] if argv[0] == "deploy" else [])) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("octarm: error: no rig key: $OCTARM_RIG_KEY")
    assert "keygen" in err[0] and not out.exists()


def test_keygen_writes_a_private_key_the_emulator_takes(monkeypatch, tmp_path, capsys):
    path = tmp_path / "rig.key"
    assert main(["hardware", "keygen", "--out", str(path)]) == 0
    assert stat.S_IMODE(path.stat().st_mode) == 0o600 and len(path.read_text().strip()) == 64
    assert main(["hardware", "keygen", "--out", str(path)]) == 2  # never overwritten
    _no_key(monkeypatch, tmp_path)
    assert main(["hardware", "emulate", "--bind", "127.0.0.1:0", "--duration", "0.1",
                 "--key-file", str(path)]) == 0
    out = capsys.readouterr().out
    assert "authentication: 0 session(s); dropped 0 unauthenticated, 0 replayed, 0 of " \
           "another session" in out


# ---------------------------------------------------------------------- the emulator
def _until(cond, what: str) -> None:
    deadline = time.monotonic() + 20.0  # a hang guard only
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.002)


def _rig_state(emu: Emulator) -> tuple:
    rig = emu.rig
    return (rig.i, rig.q.tobytes(), rig.qd.tobytes(), rig.p.tobytes(), rig.outputs.tobytes(),
            rig.mode, rig.echo, rig.latched, rig.armed, rig.state_seq, len(rig._pending),
            int(rig._sticky), emu.commands, emu.states_sent, getattr(emu.server, "peer", None))


class _Recorder:
    """Keeps a copy of every frame the host sends."""

    def __init__(self, transport) -> None:
        self.frames: list[bytes] = []
        self._send = transport._send_frame
        transport._send_frame = self

    def __call__(self, data: bytes) -> bool:
        self.frames.append(data)
        return self._send(data)


def _env(emu: Emulator, **kw) -> tuple[OctArmEnv, _Recorder]:
    transport = open_transport(emu.uri, key=KEY)
    rec = _Recorder(transport)
    env = OctArmEnv(TASK, transport=transport, control_hz=RATE, clock="virtual",
                    trajectory="thesis_exp", lockstep_timeout=2.0, **kw)
    env.reset(options={"dry_run": True})
    for _ in range(5):
        env.step(np.zeros(env.action_space.shape))
    return env, rec


def _attack(emu: Emulator, frames: list[bytes], reason: str, sock: socket.socket) -> None:
    """Send ``frames`` from another socket; they are all dropped as ``reason`` and the
    emulated arm, the bridge and its counters of commands and states stay as they were."""
    _until(lambda: emu.states_sent == emu.commands, "the bridge idle")  # its last reply out
    before, dropped = _rig_state(emu), emu.dropped
    for f in frames:
        sock.send(f)
    _until(lambda: emu.dropped[reason] == dropped[reason] + len(frames), f"{reason} drops")
    assert _rig_state(emu) == before
    assert {k: v for k, v in emu.dropped.items() if k != reason} == \
        {k: v for k, v in dropped.items() if k != reason}
    assert not select.select([sock], [], [], 0)[0]  # no answer to the stranger


def _run_command_frame(channel_key: bytes, session_id: bytes, fseq: int) -> bytes:
    ch = Channel(channel_key, b"\0" * 16, b"\0" * 16, b"OASC", b"OASS", STATE_FRAME_SIZE)
    ch.session_id, ch.sent = session_id, fseq - 1
    return ch.seal(_cmd(10 ** 6, Mode.RUN, np.full(9, 9.0)))


@pytest.fixture
def lockstep_udp():
    emu = Emulator(EmulatorConfig.load(), lockstep_hz=RATE, key=KEY).start()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.connect(emu.address)
    try:
        yield emu, sock
    finally:
        sock.close()
        emu.close()


def test_the_emulator_drops_forged_replayed_and_previous_session_frames(lockstep_udp):
    emu, sock = lockstep_udp
    env, rec = _env(emu)
    session = emu.server.session.current.session_id
    # a second socket with the wrong key: its HELLO and forged RUN frames
    stranger = HostSession(OTHER_KEY)
    _attack(emu, [stranger.hello(), _run_command_frame(OTHER_KEY, session, 10 ** 6)], "auth",
            sock)
    # valid command frames of this session (the dry run's HOLDs), replayed
    valid = [f for f in rec.frames if f[:4] == b"OASC"]
    assert {decode_command(f[24:84]).mode for f in valid} == {Mode.HOLD}
    _attack(emu, valid[-2:], "replay", sock)
    # the host goes on undisturbed: fresh states, no BAD_COMMAND reported
    _, _, term, _, info = env.step(np.zeros(env.action_space.shape))
    assert not term and info["fresh_state"]
    assert not env._last_state.status & Status.BAD_COMMAND
    old_frames = list(rec.frames)
    env.close()
    # a new deploy: a new session; the previous session's frames are rejected
    env2, rec2 = _env(emu, arm=True)
    assert emu.server.session.number == 2
    olds = [f for f in old_frames if f[:4] == b"OASC"]
    _attack(emu, olds[-3:], "session", sock)
    _attack(emu, [f for f in old_frames if f[:4] == b"OAHL"][:1], "replay", sock)
    _, _, term, _, info = env2.step(np.zeros(env2.action_space.shape))
    assert not term and info["fresh_state"]
    env2.close()
    assert env2.transport.rejected == {} and emu.server.rejected["crc"] == 0


def test_a_second_tcp_connection_with_a_wrong_key_cannot_cut_the_host_off():
    with Emulator(EmulatorConfig.load(), scheme="tcp", lockstep_hz=RATE, key=KEY) as emu:
        env, _ = _env(emu)
        with socket.create_connection(emu.address, timeout=5.0) as sock:
            session = emu.server.session.current.session_id
            _attack(emu, [HostSession(OTHER_KEY).hello(),
                          _run_command_frame(OTHER_KEY, session, 10 ** 6)], "auth", sock)
            for _ in range(5):
                _, _, term, _, info = env.step(np.zeros(env.action_space.shape))
                assert not term and info["fresh_state"]
        env.close()
        assert emu.server.session.number == 1


def test_a_host_with_another_key_gets_no_state(lockstep_udp):
    emu, _ = lockstep_udp
    link = open_transport(emu.uri, key=OTHER_KEY, connect_timeout=0.3)
    try:
        assert not link.session.established  # a bounded wait; the bridge never answers
        _until(lambda: emu.dropped["auth"] >= 1, "the stranger's HELLO dropped")
        assert emu.server.session.number == 0 and emu.commands == 0
    finally:
        link.close()

