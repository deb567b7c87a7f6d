"""Transports behind one interface, chosen by a URI.

* ``udp://host:port`` - one packet per datagram (the natural choice for a 1 kHz loop: a lost
  packet is just lost, nothing queues behind it);
* ``tcp://host:port`` - a byte stream cut into packets by :class:`~.protocol.StreamDecoder`;
* ``quanser://`` - Quanser's own HIL Python API, no bridge program
  (:mod:`octarm_gym.hardware.quanser`, optional).

The host side is a :class:`Transport`: ``send(Command)`` and ``poll(timeout) -> (states,
n_rejected)``, which waits up to ``timeout`` for the first packet and then takes whatever
else is already there. The rig side (the emulator, or a bridge written in Python) is a
:class:`Server` with the mirror-image ``poll`` for commands and ``send(State)`` to the peer
that sent the last valid command. Rejected packets are counted by reason in ``rejected``.

Over ``udp`` and ``tcp`` every packet travels in an authenticated frame
(:mod:`~octarm_gym.hardware.auth`): :func:`open_transport` runs the handshake with the rig
key of the calibration (``auth``) before it returns, a :class:`Server` answers handshakes
and drops frames of anyone without the key, replays and frames of an earlier session
(counted as ``auth``, ``replay``, ``session``) before they reach the rig.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import select
import socket
import time
from collections import Counter
from collections.abc import Callable
from typing import Any
from urllib.parse import urlsplit

from octarm_gym.hardware.auth import (
    AUTH_REASONS,
    BRIDGE_FRAMES,
    HELLO_MAGIC,
    HOST_FRAMES,
    WELCOME_MAGIC,
    BridgeSession,
    HostSession,
    load_key,
)
from octarm_gym.hardware.calibration import load_calibration
from octarm_gym.hardware.link import Transport
from octarm_gym.hardware.protocol import (
    COMMAND_SIZE,
    STATE_SIZE,
    Command,
    ProtocolError,
    State,
    StreamDecoder,
    decode_command,
    decode_state,
)

logger = logging.getLogger(__name__)
SCHEMES = ("udp", "tcp", "quanser")
_RECV = 4096


def parse_uri(uri: str) -> tuple[str, str, int]:
    """``(scheme, host, port)`` of ``udp://host:port`` / ``tcp://host:port``;
    ``("quanser", "", 0)`` for ``quanser://``. A ValueError names what is wrong."""
    if not isinstance(uri, str) or "://" not in uri:
        raise ValueError(f"target must be a URI like udp://127.0.0.1:5005, tcp://HOST:PORT or "
                         f"quanser://, got {uri!r}")
    parts = urlsplit(uri)
    scheme = parts.scheme.lower()
    if scheme not in SCHEMES:
        raise ValueError(f"unknown transport {scheme!r} in {uri!r}; valid ones: "
                         f"{', '.join(s + '://' for s in SCHEMES)}")
    if scheme == "quanser":
        return scheme, "", 0
    try:
        port = parts.port
    except ValueError:
        port = None
    if not parts.hostname or port is None or not 0 < port < 65536:
        raise ValueError(f"{uri!r} needs a host and a port 1-65535, e.g. {scheme}://127.0.0.1:5005")
    return scheme, parts.hostname, port


def parse_bind(bind: str) -> tuple[str, int]:
    """``(host, port)`` of ``HOST:PORT`` (port 0 picks a free one)."""
    host, sep, port = str(bind).rpartition(":")
    try:
        p = int(port)
    except ValueError:
        p = -1
    if not sep or not host or not 0 <= p < 65536:
        raise ValueError(f"--bind must be HOST:PORT, e.g. 127.0.0.1:5005, got {bind!r}")
    return host, p


def _wait(sock: socket.socket, timeout: float) -> bool:
    r, _, _ = select.select([sock], [], [], max(0.0, timeout))
    return bool(r)


class _AuthenticatedTransport(Transport):
    """A host transport whose packets travel in authenticated frames of one session.

    The HELLO goes out at once and again every ``HELLO_RETRY_S`` from ``send``/``poll``
    until the bridge's WELCOME arrives; commands sent before that are not sent (counted in
    ``unsent``), so a bridge that never answers looks like one that sends no state."""

    HELLO_RETRY_S = 0.1
    WARN_AFTER = 10  # HELLOs without an answer before a warning

    def __init__(self, key: bytes) -> None:
        super().__init__()
        self.session = HostSession(key)
        self.hellos = 0
        self.unsent = 0
        self._hello_at = -math.inf

    def _send_frame(self, data: bytes) -> bool:  # pragma: no cover - interface
        raise NotImplementedError

    def _frame(self, frame: bytes) -> State | None:
        """A state from one received frame (None for a WELCOME), else ProtocolError."""
        if frame[:4] == WELCOME_MAGIC:
            self.session.welcome(frame)
            return None
        return decode_state(self.session.open(frame))

    def hello(self) -> None:
        """Send the HELLO (again) unless the session is agreed or one just went out."""
        now = time.monotonic()
        if self.session.established or now - self._hello_at < self.HELLO_RETRY_S:
            return
        self._hello_at = now
        self._send_frame(self.session.hello())
        self.hellos += 1
        if self.hellos == self.WARN_AFTER:
            logger.warning("%s: no answer to %d handshakes: is the bridge running, and does "
                           "it hold the same rig key?", self.uri, self.hellos)

    def handshake(self, timeout: float) -> bool:
        """Wait up to ``timeout`` seconds for the session; whether it is agreed."""
        deadline = time.monotonic() + timeout
        while not self.session.established and time.monotonic() < deadline:
            self.hello()
            self.poll(min(self.HELLO_RETRY_S, max(0.0, deadline - time.monotonic())))
        return self.session.established

    def send(self, cmd: Command) -> None:
        if not self.session.established:
            self.hello()
            self.unsent += 1
            return
        if self._send_frame(self.session.seal(cmd.encode())):
            self.sent += 1


class UdpTransport(_AuthenticatedTransport):
    """``udp://host:port``: datagrams to the bridge, states back to our ephemeral port."""

    def __init__(self, host: str, port: int, key: bytes) -> None:
        super().__init__(key)
        self.uri = f"udp://{host}:{port}"
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.sock.connect((host, port))

    def _send_frame(self, data: bytes) -> bool:
        try:
            self.sock.send(data)
            return True
        except (ConnectionRefusedError, BlockingIOError):  # nobody listening yet / buffer full
            self.rejected["send_failed"] += 1
            return False

    def poll(self, timeout: float) -> tuple[list[State], int]:
        self.hello()
        packets: list[bytes] = []
        if not _wait(self.sock, timeout):
            return [], 0
        while True:
            try:
                packets.append(self.sock.recv(_RECV))
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:  # ICMP port unreachable from an earlier send
                continue
        return self._decode(packets, self._frame)

    def close(self) -> None:
        self.sock.close()


class TcpTransport(_AuthenticatedTransport):
    """``tcp://host:port``: one connection, frames found by magic and size."""

    def __init__(self, host: str, port: int, key: bytes, connect_timeout: float = 2.0) -> None:
        super().__init__(key)
        self.uri = f"tcp://{host}:{port}"
        try:
            self.sock = socket.create_connection((host, port), timeout=connect_timeout)
        except OSError as exc:
            raise ConnectionError(f"cannot connect to {self.uri}: {exc}") from None
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock.setblocking(False)
        self._decoder = StreamDecoder(HOST_FRAMES, self._frame)

    def _send_frame(self, data: bytes) -> bool:
        try:
            self.sock.settimeout(0.05)
            self.sock.sendall(data)
            return True
        except OSError:
            self.rejected["send_failed"] += 1
            return False
        finally:
            self.sock.setblocking(False)

    def poll(self, timeout: float) -> tuple[list[State], int]:
        self.hello()
        if not _wait(self.sock, timeout):
            return [], 0
        chunks = []
        while True:
            try:
                data = self.sock.recv(_RECV)
            except (BlockingIOError, InterruptedError):
                break
            if not data:
                self.rejected["closed"] += 1
                break
            chunks.append(data)
        before = self._decoder.reasons.copy()
        states = self._decoder.feed(b"".join(chunks))
        bad = self._decoder.reasons - before
        self.rejected.update(bad)
        self.received += len(states)
        return states, sum(bad.values())

    def close(self) -> None:
        self.sock.close()


def open_transport(uri: str, calibration: Any = None, connect_timeout: float = 2.0,
                   key: bytes | None = None) -> Transport:
    """The host-side transport for ``uri`` (see the module docstring), its session agreed
    with the bridge if it answers within ``connect_timeout`` (if not, the transport keeps
    trying and the pre-flight reports the silence). ``key``: the rig key (default: the
    calibration's ``auth``)."""
    scheme, host, port = parse_uri(uri)
    if scheme == "quanser":
        from octarm_gym.hardware.quanser import QuanserTransport

        return QuanserTransport(calibration)
    if key is None:
        key = load_key(load_calibration(calibration).auth)
    link = UdpTransport(host, port, key) if scheme == "udp" else \
        TcpTransport(host, port, key, connect_timeout)
    link.handshake(connect_timeout)
    return link


# ---------------------------------------------------------------------- rig side
class Server:
    """Rig side of a link: receives commands, sends states to the last valid sender.

    ``poll`` returns the commands of authentic frames (each with the number of its session
    in ``Command.session``) and the number of malformed packets among them; frames dropped
    by the authentication (``AUTH_REASONS``) are only counted in ``rejected``: a sender
    without the key must not change anything the bridge does or reports. ``key`` None: a
    link without frames (in-process, no network), whose ``send`` takes plain packets."""

    def __init__(self, key: bytes | None = None) -> None:
        self.rejected: Counter[str] = Counter()
        self.address: tuple[str, int] = ("", 0)
        self.session = BridgeSession(key) if key is not None else None

    def _frame(self, frame: bytes, reply: Callable[[bytes], None]) -> tuple[Command | None, bool]:
        """``(command or None for a HELLO, new session)`` of one frame, else ProtocolError."""
        if frame[:4] == HELLO_MAGIC:
            reply(self.session.hello(frame))
            return None, False
        assert self.session is not None
        payload, new = self.session.open(frame)
        return dataclasses.replace(decode_command(payload), session=self.session.number), new

    def _count(self, exc: ProtocolError) -> int:
        """Count a dropped frame; 1 if it is a malformed packet (BAD_COMMAND), 0 if the
        authentication dropped it."""
        self.rejected[exc.reason] += 1
        return int(exc.reason not in AUTH_REASONS)

    def _seal(self, data: bytes) -> bytes | None:
        return data if self.session is None else self.session.seal(data)

    def poll(self, timeout: float) -> tuple[list[Command], int]:  # pragma: no cover
        raise NotImplementedError

    def send(self, data: bytes) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:  # pragma: no cover - interface
        raise NotImplementedError


class UdpServer(Server):
    def __init__(self, host: str, port: int, key: bytes) -> None:
        super().__init__(key)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        self.address = self.sock.getsockname()
        self.peer: tuple[str, int] | None = None

    def _sendto(self, addr: tuple[str, int]) -> Callable[[bytes], None]:
        def reply(data: bytes) -> None:
            try:
                self.sock.sendto(data, addr)
            except OSError:
                self.rejected["send_failed"] += 1
        return reply

    def poll(self, timeout: float) -> tuple[list[Command], int]:
        if not _wait(self.sock, timeout):
            return [], 0
        cmds, bad = [], 0
        while True:
            try:
                data, addr = self.sock.recvfrom(_RECV)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionResetError:
                continue
            try:
                cmd, _ = self._frame(data, self._sendto(addr))
            except ProtocolError as exc:
                bad += self._count(exc)
                continue
            if cmd is not None:
                cmds.append(cmd)
                self.peer = addr
        return cmds, bad

    def send(self, data: bytes) -> None:
        frame = self._seal(data)
        if self.peer is None or frame is None:
            return
        self._sendto(self.peer)(frame)

    def close(self) -> None:
        self.sock.close()


class TcpServer(Server):
    """Accepts several connections; states go to the one of the current session. A new
    connection replaces the old one only once it has started a session of its own, so a
    connection without the key cannot cut the host off."""

    MAX_CONNECTIONS = 4

    def __init__(self, host: str, port: int, key: bytes) -> None:
        super().__init__(key)
        self.listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.listener.bind((host, port))
        self.listener.listen(self.MAX_CONNECTIONS)
        self.listener.setblocking(False)
        self.address = self.listener.getsockname()
        self.conn: socket.socket | None = None
        self._conns: dict[socket.socket, StreamDecoder] = {}

    def _accept(self) -> None:
        conn, _ = self.listener.accept()
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        conn.setblocking(False)
        idle = [c for c in self._conns if c is not self.conn]
        if len(self._conns) >= self.MAX_CONNECTIONS and idle:
            self._drop(idle[0])
        reply = self._reply(conn)
        self._conns[conn] = StreamDecoder(BRIDGE_FRAMES, lambda f: self._frame(f, reply))

    def _reply(self, conn: socket.socket) -> Callable[[bytes], None]:
        def reply(data: bytes) -> None:
            try:
                conn.sendall(data)
            except OSError:
                self.rejected["send_failed"] += 1
        return reply

    def _drop(self, conn: socket.socket) -> None:
        self._conns.pop(conn, None)
        conn.close()
        if conn is self.conn:
            self.conn = None

    def _read(self, conn: socket.socket) -> bytes:
        chunks = []
        while True:
            try:
                data = conn.recv(_RECV)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                data = b""
            if not data:
                self._drop(conn)
                break
            chunks.append(data)
        return b"".join(chunks)

    def poll(self, timeout: float) -> tuple[list[Command], int]:
        r, _, _ = select.select([self.listener, *self._conns], [], [], max(0.0, timeout))
        if self.listener in r:
            self._accept()
        cmds, bad = [], 0
        for conn in [c for c in r if c in self._conns]:
            decoder = self._conns[conn]
            before = decoder.reasons.copy()
            for cmd, new in decoder.feed(self._read(conn)):
                if cmd is None:
                    continue
                if new and conn is not self.conn:  # the host of the new session
                    if self.conn is not None:
                        self._drop(self.conn)
                    self.conn = conn
                cmds.append(cmd)
            for reason, n in (decoder.reasons - before).items():
                self.rejected[reason] += n
                bad += n if reason not in AUTH_REASONS else 0
        return cmds, bad

    def send(self, data: bytes) -> None:
        frame = self._seal(data)
        if self.conn is None or frame is None:
            return
        self._reply(self.conn)(frame)

    def close(self) -> None:
        for conn in list(self._conns):
            self._drop(conn)
        self.listener.close()


def open_server(scheme: str, bind: str, key: bytes) -> Server:
    """The rig-side server for ``scheme`` (``udp`` or ``tcp``) bound to ``HOST:PORT``,
    authenticating with the rig key ``key``."""
    host, port = parse_bind(bind)
    if scheme == "udp":
        return UdpServer(host, port, key)
    if scheme == "tcp":
        return TcpServer(host, port, key)
    raise ValueError(f"the emulator speaks udp or tcp, got {scheme!r}")


__all__ = ["SCHEMES", "COMMAND_SIZE", "STATE_SIZE", "parse_uri", "parse_bind", "Transport",
           "UdpTransport", "TcpTransport", "open_transport", "Server", "UdpServer",
           "TcpServer", "open_server"]
