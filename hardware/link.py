"""The host side of a link to the rig, as an interface: :class:`Transport` (``send(Command)``,
``poll(timeout) -> (states, n_rejected)``, ``close()``, rejected packets counted by reason).

The transports implement it: ``udp://`` and ``tcp://`` in :mod:`.transport`, ``quanser://`` in
:mod:`.quanser`; :func:`~octarm_gym.hardware.transport.open_transport` picks one by URI. Its
own module, so an implementation does not import the module that chooses among them.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

from octarm_gym.hardware.protocol import Command, ProtocolError, State, decode_state

__all__ = ["Transport"]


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

    def _decode(self, packets: list[bytes],
                parse: Callable[[bytes], State | None] = decode_state) -> tuple[list[State], int]:
        """The states ``parse`` finds in ``packets`` (plain packets by default, e.g. of an
        in-process link) and the number rejected, counted by reason."""
        out, bad = [], 0
        for data in packets:
            try:
                state = parse(data)
            except ProtocolError as exc:
                self.rejected[exc.reason] += 1
                bad += 1
                continue
            if state is not None:
                out.append(state)
        self.received += len(out)
        return out, bad
