"""Authenticated framing of the wire protocol (``PROTOCOL.md``, "Authentication").

Every packet on a ``udp://`` or ``tcp://`` link travels inside a frame that carries the
session, a per-direction sequence number and an HMAC-SHA256 tag (16 bytes) under a session
key. The session key is derived from the rig's pre-shared key and two fresh nonces, one
from each side, agreed in a handshake (HELLO from the host, WELCOME from the bridge):

    K_s = HMAC-SHA256(K, "octarm session" || nonce_host || nonce_bridge)

so frames of another session, replayed frames (a sequence number not above the last one
accepted) and frames of anyone without ``K`` are rejected with a :class:`ProtocolError`
whose ``reason`` is ``session``, ``replay`` or ``auth``.

:class:`HostSession` and :class:`BridgeSession` are the two ends, without sockets; the
transports (:mod:`octarm_gym.hardware.transport`) move their bytes. :class:`AuthConfig` is
the ``auth`` block of a calibration (where the key is, never the key itself);
:func:`load_key` reads it, :func:`write_key` makes a key file.
"""

from __future__ import annotations

import hmac
import os
import secrets
import struct
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from octarm_gym.hardware.protocol import COMMAND_SIZE, STATE_SIZE, ProtocolError, check_header

AUTH_VERSION = 2
KEY_BYTES = 32          # generated keys
MIN_KEY_BYTES = 16      # shortest key accepted
NONCE_SIZE = 16
TAG_SIZE = 16
HELLO_MAGIC = b"OAHL"   # host -> bridge: start a session
WELCOME_MAGIC = b"OAWL"  # bridge -> host: the bridge's nonce
COMMAND_MAGIC = b"OASC"  # host -> bridge: an authenticated command
STATE_MAGIC = b"OASS"    # bridge -> host: an authenticated state
SESSION_LABEL = b"octarm session"

_HEAD = struct.Struct("!4sBBH")         # magic, version, reserved (0), reserved (0)
_DATA = struct.Struct("!4sBBH8sQ")      # ... session id, sequence number
HELLO_SIZE = _HEAD.size + NONCE_SIZE + TAG_SIZE                 # 40
WELCOME_SIZE = _HEAD.size + 2 * NONCE_SIZE + TAG_SIZE           # 56
COMMAND_FRAME_SIZE = _DATA.size + COMMAND_SIZE + TAG_SIZE       # 100
STATE_FRAME_SIZE = _DATA.size + STATE_SIZE + TAG_SIZE           # 140
# what each side receives: magic -> frame size (for the stream framing of TCP)
BRIDGE_FRAMES = {HELLO_MAGIC: HELLO_SIZE, COMMAND_MAGIC: COMMAND_FRAME_SIZE}
HOST_FRAMES = {WELCOME_MAGIC: WELCOME_SIZE, STATE_MAGIC: STATE_FRAME_SIZE}
# reasons of frames dropped by the authentication (not malformed packets)
AUTH_REASONS = ("auth", "replay", "session")


def tag(key: bytes, data: bytes) -> bytes:
    """The first 16 bytes of ``HMAC-SHA256(key, data)``."""
    return hmac.digest(key, data, "sha256")[:TAG_SIZE]


def session_key(key: bytes, nonce_host: bytes, nonce_bridge: bytes) -> bytes:
    """``K_s = HMAC-SHA256(K, "octarm session" || nonce_host || nonce_bridge)`` (32 bytes)."""
    return hmac.digest(key, SESSION_LABEL + nonce_host + nonce_bridge, "sha256")


def _check_head(frame: bytes, magic: bytes, size: int) -> None:
    check_header(frame, size, magic, AUTH_VERSION)


def _verify(key: bytes, frame: bytes) -> None:
    if not hmac.compare_digest(tag(key, frame[:-TAG_SIZE]), frame[-TAG_SIZE:]):
        raise ProtocolError("auth")


def _signed(key: bytes, body: bytes) -> bytes:
    return body + tag(key, body)


class Channel:
    """One session's framing: seals outgoing payloads, opens incoming frames.

    Sequence numbers are per direction, start at 1 and must strictly increase (no window:
    a reordered frame is stale for the protocol anyway). A u64 never wraps."""

    def __init__(self, key: bytes, nonce_host: bytes, nonce_bridge: bytes,
                 send_magic: bytes, recv_magic: bytes, recv_size: int) -> None:
        self.key = session_key(key, nonce_host, nonce_bridge)
        self.session_id = nonce_bridge[:8]
        self.send_magic, self.recv_magic, self.recv_size = send_magic, recv_magic, recv_size
        self.sent = 0
        self.last_received = 0

    def seal(self, payload: bytes) -> bytes:
        self.sent += 1
        return _signed(self.key, _DATA.pack(self.send_magic, AUTH_VERSION, 0, 0,
                                            self.session_id, self.sent) + payload)

    def check(self, frame: bytes) -> tuple[int, bytes]:
        """``(seq, payload)`` of an authentic frame of this session (not yet accepted)."""
        _check_head(frame, self.recv_magic, self.recv_size)
        _, _, _, _, session, seq = _DATA.unpack_from(frame)
        if session != self.session_id:
            raise ProtocolError("session")
        _verify(self.key, frame)
        if seq <= self.last_received:
            raise ProtocolError("replay", f"seq {seq} <= {self.last_received}")
        return seq, frame[_DATA.size:-TAG_SIZE]

    def open(self, frame: bytes) -> bytes:
        """The payload of an authentic, new frame of this session, else ProtocolError."""
        seq, payload = self.check(frame)
        self.last_received = seq
        return payload


class HostSession:
    """The host's end: :meth:`hello` (resent until :meth:`welcome` accepts an answer), then
    :meth:`seal` commands and :meth:`open` states."""

    def __init__(self, key: bytes, nonce: bytes | None = None) -> None:
        self._key = key
        self.nonce = secrets.token_bytes(NONCE_SIZE) if nonce is None else nonce
        self.channel: Channel | None = None

    @property
    def established(self) -> bool:
        return self.channel is not None

    def hello(self) -> bytes:
        return _signed(self._key, _HEAD.pack(HELLO_MAGIC, AUTH_VERSION, 0, 0) + self.nonce)

    def welcome(self, frame: bytes) -> bool:
        """Take the bridge's WELCOME; False for a duplicate of the one already taken."""
        _check_head(frame, WELCOME_MAGIC, WELCOME_SIZE)
        _verify(self._key, frame)
        nonce_host = frame[_HEAD.size:_HEAD.size + NONCE_SIZE]
        nonce_bridge = frame[_HEAD.size + NONCE_SIZE:-TAG_SIZE]
        if not hmac.compare_digest(nonce_host, self.nonce):
            raise ProtocolError("session", "a WELCOME for another host nonce")
        if self.channel is not None:
            if self.channel.session_id != nonce_bridge[:8]:
                raise ProtocolError("session", "a second WELCOME with another bridge nonce")
            return False
        self.channel = Channel(self._key, self.nonce, nonce_bridge, COMMAND_MAGIC,
                               STATE_MAGIC, STATE_FRAME_SIZE)
        return True

    def seal(self, payload: bytes) -> bytes:
        if self.channel is None:
            raise RuntimeError("no session yet: the handshake has not completed")
        return self.channel.seal(payload)

    def open(self, frame: bytes) -> bytes:
        if self.channel is None:
            raise ProtocolError("session", "a state before the handshake")
        return self.channel.open(frame)


class BridgeSession:
    """The bridge's end. A HELLO makes a *pending* session (answered by :meth:`hello`'s
    WELCOME); it replaces the current one only when its first authentic command arrives, so
    a replayed or forged HELLO cannot disturb a running session. ``number`` counts the
    sessions started (0: none yet)."""

    MAX_PENDING = 4
    RECENT_NONCES = 64

    def __init__(self, key: bytes, nonce: Callable[[], bytes] | None = None) -> None:
        self._key = key
        self._nonce = nonce or (lambda: secrets.token_bytes(NONCE_SIZE))
        self.current: Channel | None = None
        self.number = 0
        self._pending: dict[bytes, tuple[Channel, bytes]] = {}
        self._used: deque[bytes] = deque(maxlen=self.RECENT_NONCES)

    def hello(self, frame: bytes) -> bytes:
        """The WELCOME answering an authentic HELLO (the same one for a repeated HELLO)."""
        _check_head(frame, HELLO_MAGIC, HELLO_SIZE)
        _verify(self._key, frame)
        nonce_host = frame[_HEAD.size:-TAG_SIZE]
        if nonce_host in self._pending:
            return self._pending[nonce_host][1]
        if nonce_host in self._used:
            raise ProtocolError("replay", "a HELLO of an earlier session")
        nonce_bridge = self._nonce()
        channel = Channel(self._key, nonce_host, nonce_bridge, STATE_MAGIC, COMMAND_MAGIC,
                          COMMAND_FRAME_SIZE)
        welcome = _signed(self._key, _HEAD.pack(WELCOME_MAGIC, AUTH_VERSION, 0, 0)
                          + nonce_host + nonce_bridge)
        if len(self._pending) >= self.MAX_PENDING:
            self._pending.pop(next(iter(self._pending)))
        self._pending[nonce_host] = (channel, welcome)
        return welcome

    def open(self, frame: bytes) -> tuple[bytes, bool]:
        """``(payload, new_session)`` of an authentic command frame, else ProtocolError."""
        if self.current is not None and frame[8:16] == self.current.session_id:
            return self.current.open(frame), False
        for nonce_host, (channel, _) in self._pending.items():
            if frame[8:16] == channel.session_id:
                payload = channel.open(frame)
                self.current, self.number = channel, self.number + 1
                del self._pending[nonce_host]
                self._used.append(nonce_host)
                return payload, True
        _check_head(frame, COMMAND_MAGIC, COMMAND_FRAME_SIZE)
        raise ProtocolError("session")

    def seal(self, payload: bytes) -> bytes | None:
        """A state frame of the current session (None before the first session)."""
        return None if self.current is None else self.current.seal(payload)


# ---------------------------------------------------------------------- the key
@dataclass(frozen=True)
class AuthConfig:
    """Where a rig's pre-shared key is: an environment variable (tried first) and/or a file.
    The key is hex text (``octarm hardware keygen``), at least 16 bytes."""

    key_env: str | None = None
    key_file: str | None = None


def auth_config(data: Any) -> AuthConfig:
    """The ``auth`` block of a calibration, validated."""
    if not isinstance(data, Mapping):
        raise ValueError(f"calibration.auth must be a mapping with key_env and/or key_file, "
                         f"got {data!r}")
    unknown = sorted(set(data) - {"key_env", "key_file"})
    if unknown:
        raise ValueError(f"auth: unknown key(s) {unknown}; allowed keys are "
                         f"['key_env', 'key_file']")
    env, path = data.get("key_env"), data.get("key_file")
    for name, value in (("key_env", env), ("key_file", path)):
        if value is not None and (not isinstance(value, str) or not value.strip()):
            raise ValueError(f"auth.{name} must be a name or null, got {value!r}")
    if env is None and path is None:
        raise ValueError("calibration.auth needs key_env or key_file (where the rig key is)")
    return AuthConfig(env, path)


def parse_key(text: str, where: str) -> bytes:
    """The key bytes of hex ``text``; a ValueError naming ``where`` otherwise."""
    try:
        key = bytes.fromhex("".join(text.split()))
    except ValueError:
        raise ValueError(f"the rig key in {where} is not hex text (make one with "
                         f"`octarm hardware keygen --out FILE`)") from None
    if len(key) < MIN_KEY_BYTES:
        raise ValueError(f"the rig key in {where} has {len(key)} bytes; at least "
                         f"{MIN_KEY_BYTES} needed")
    return key


def read_key_file(path: str | Path) -> bytes:
    """The key in a key file, which must not be readable by group or others."""
    p = Path(path).expanduser()
    if not p.is_file():
        raise ValueError(f"rig key file {str(p)!r} does not exist (make one with "
                         f"`octarm hardware keygen --out {p}`)")
    if os.name == "posix" and p.stat().st_mode & 0o077:
        raise ValueError(f"rig key file {str(p)!r} is readable by others (mode "
                         f"{p.stat().st_mode & 0o777:04o}); chmod 600 it")
    return parse_key(p.read_text(), str(p))


def load_key(auth: AuthConfig) -> bytes:
    """The rig key: ``$key_env`` if set, else ``key_file``; a one-line ValueError if neither
    holds a key."""
    if auth.key_env and os.environ.get(auth.key_env):
        return parse_key(os.environ[auth.key_env], f"${auth.key_env}")
    if auth.key_file:
        if auth.key_env and not Path(auth.key_file).expanduser().is_file():
            raise ValueError(f"no rig key: ${auth.key_env} is not set and {auth.key_file} "
                             f"does not exist (make one with `octarm hardware keygen --out "
                             f"{auth.key_file}`)")
        return read_key_file(auth.key_file)
    raise ValueError(f"no rig key: ${auth.key_env} is not set (make a key file with "
                     f"`octarm hardware keygen --out FILE`, then export {auth.key_env}="
                     f"$(cat FILE))")


def write_key(path: str | Path) -> Path:
    """A new random key (32 bytes, hex) in a new file of mode 0600; never overwrites."""
    p = Path(path).expanduser()
    if p.exists():
        raise ValueError(f"{str(p)!r} exists; a rig key file is never overwritten")
    p.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(secrets.token_hex(KEY_BYTES) + "\n")
    return p


__all__ = ["AUTH_VERSION", "KEY_BYTES", "MIN_KEY_BYTES", "NONCE_SIZE", "TAG_SIZE",
           "HELLO_MAGIC", "WELCOME_MAGIC", "COMMAND_MAGIC", "STATE_MAGIC", "HELLO_SIZE",
           "WELCOME_SIZE", "COMMAND_FRAME_SIZE", "STATE_FRAME_SIZE", "BRIDGE_FRAMES",
           "HOST_FRAMES", "AUTH_REASONS", "tag", "session_key", "Channel", "HostSession",
           "BridgeSession", "AuthConfig", "auth_config", "parse_key", "read_key_file",
           "load_key", "write_key"]
