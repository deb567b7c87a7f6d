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
"""

from __future__ import annotations

import select
import socket
from collections import Counter
from typing import Any
from urllib.parse import urlsplit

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


class Transport:
    """Host side of a link: sends commands, receives states."""

    uri = ""

    def __init__(self) -> None:
        self.rejected: Counter[str] = Counter()
        self.sent = 0
        self.received = 0

    def send(self, cmd: Command) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def poll(self, timeout: float) -> tuple[list[State], int]:  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def _decode(self, packets: list[bytes]) -> tuple[list[State], int]:
        out, bad = [], 0
        for data in packets:
            try:
                out.append(decode_state(data))
            except ProtocolError as exc:
                self.rejected[exc.reason] += 1
                bad += 1
        self.received += len(out)
        return out, bad


def _wait(sock: socket.socket, timeout: float) -> bool:
    r, _, _ = select.select([sock], [], [], max(0.0, timeout))
    return bool(r)


class UdpTransport(Transport):
    """``udp://host:port``: datagrams to the bridge, states back to our ephemeral port."""

    def __init__(self, host: str, port: int) -> None:
        super().__init__()
        self.uri = f"udp://{host}:{port}"
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.sock.connect((host, port))

    def send(self, cmd: Command) -> None:
        try:
            self.sock.send(cmd.encode())
            self.sent += 1
        except (ConnectionRefusedError, BlockingIOError):  # nobody listening yet / buffer full
            self.rejected["send_failed"] += 1

    def poll(self, timeout: float) -> tuple[list[State], int]:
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
        return self._decode(packets)

    def close(self) -> None:
        self.sock.close()


class TcpTransport(Transport):
    """``tcp://host:port``: one connection, packets framed by magic and size."""

    def __init__(self, host: str, port: int, connect_timeout: float = 2.0) -> None:
        super().__init__()
        self.uri = f"tcp://{host}:{port}"
        try:
            self.sock = socket.create_connection((host, port), timeout=connect_timeout)
        except OSError as exc:
            raise ConnectionError(f"cannot connect to {self.uri}: {exc}") from None
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock.setblocking(False)
        self._decoder = StreamDecoder("state")

    def send(self, cmd: Command) -> None:
        data = cmd.encode()
        try:
            self.sock.settimeout(0.05)
            self.sock.sendall(data)
            self.sent += 1
        except OSError:
            self.rejected["send_failed"] += 1
        finally:
            self.sock.setblocking(False)

    def poll(self, timeout: float) -> tuple[list[State], int]:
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
        before = self._decoder.rejected
        states = self._decoder.feed(b"".join(chunks))
        bad = self._decoder.rejected - before
        if bad:
            self.rejected["crc"] += bad
        self.received += len(states)
        return states, bad

    def close(self) -> None:
        self.sock.close()


def open_transport(uri: str, calibration: Any = None, connect_timeout: float = 2.0) -> Transport:
    """The host-side transport for ``uri`` (see the module docstring)."""
    scheme, host, port = parse_uri(uri)
    if scheme == "udp":
        return UdpTransport(host, port)
    if scheme == "tcp":
        return TcpTransport(host, port, connect_timeout)
    from octarm_gym.hardware.quanser import QuanserTransport

    return QuanserTransport(calibration)


# ---------------------------------------------------------------------- rig side
class Server:
    """Rig side of a link: receives commands, sends states to the last valid sender."""

    def __init__(self) -> None:
        self.rejected: Counter[str] = Counter()
        self.address: tuple[str, int] = ("", 0)

    def poll(self, timeout: float) -> tuple[list[Command], int]:  # pragma: no cover
        raise NotImplementedError

    def send(self, data: bytes) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:  # pragma: no cover - interface
        raise NotImplementedError


class UdpServer(Server):
    def __init__(self, host: str, port: int) -> None:
        super().__init__()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        self.address = self.sock.getsockname()
        self.peer: tuple[str, int] | None = None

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
                cmds.append(decode_command(data))
                self.peer = addr
            except ProtocolError as exc:
                self.rejected[exc.reason] += 1
                bad += 1
        return cmds, bad

    def send(self, data: bytes) -> None:
        if self.peer is None:
            return
        try:
            self.sock.sendto(data, self.peer)
        except OSError:
            self.rejected["send_failed"] += 1

    def close(self) -> None:
        self.sock.close()


class TcpServer(Server):
    """Accepts one host at a time (a new connection replaces the old one)."""

    def __init__(self, host: str, port: int) -> None:
        super().__init__()
        self.listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.listener.bind((host, port))
        self.listener.listen(1)
        self.listener.setblocking(False)
        self.address = self.listener.getsockname()
        self.conn: socket.socket | None = None
        self._decoder = StreamDecoder("command")

    def poll(self, timeout: float) -> tuple[list[Command], int]:
        socks = [self.listener] + ([self.conn] if self.conn is not None else [])
        r, _, _ = select.select(socks, [], [], max(0.0, timeout))
        if self.listener in r:
            conn, _ = self.listener.accept()
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            conn.setblocking(False)
            if self.conn is not None:
                self.conn.close()
            self.conn, self._decoder = conn, StreamDecoder("command")
        if self.conn is None or (self.conn not in r and self.listener not in r):
            return [], 0
        chunks = []
        while True:
            try:
                data = self.conn.recv(_RECV)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                data = b""
            if not data:
                self.conn.close()
                self.conn = None
                break
            chunks.append(data)
        before = self._decoder.rejected
        cmds = self._decoder.feed(b"".join(chunks))
        bad = self._decoder.rejected - before
        if bad:
            self.rejected["crc"] += bad
        return cmds, bad

    def send(self, data: bytes) -> None:
        if self.conn is None:
            return
        try:
            self.conn.sendall(data)
        except OSError:
            self.rejected["send_failed"] += 1

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()
        self.listener.close()


def open_server(scheme: str, bind: str) -> Server:
    """The rig-side server for ``scheme`` (``udp`` or ``tcp``) bound to ``HOST:PORT``."""
    host, port = parse_bind(bind)
    if scheme == "udp":
        return UdpServer(host, port)
    if scheme == "tcp":
        return TcpServer(host, port)
    raise ValueError(f"the emulator speaks udp or tcp, got {scheme!r}")


__all__ = ["SCHEMES", "COMMAND_SIZE", "STATE_SIZE", "parse_uri", "parse_bind", "Transport",
           "UdpTransport", "TcpTransport", "open_transport", "Server", "UdpServer",
           "TcpServer", "open_server"]
