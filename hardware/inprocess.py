"""An in-process link to a lockstep :class:`~octarm_gym.hardware.emulator.Emulator`: no
sockets, no threads, no wall clock.

:meth:`InProcessLink.send` hands the command to the emulator, which answers at once (one
control period later in rig time); :meth:`InProcessLink.poll` returns that answer, or nothing
at once when a fault (loss, a stall) swallowed it. A run over it is a pure function of its
inputs and seeds, whatever the machine's load: the tests use it, with the same emulator,
supervisor and env as a deploy over UDP.
"""

from __future__ import annotations

from octarm_gym.hardware.emulator import Emulator
from octarm_gym.hardware.link import Transport
from octarm_gym.hardware.protocol import Command, State
from octarm_gym.hardware.transport import Server


class _QueueServer(Server):
    """The emulator's side of the link: commands in, encoded states out, in memory."""

    def __init__(self) -> None:
        super().__init__()
        self.commands: list[Command] = []
        self.states: list[bytes] = []

    def poll(self, timeout: float) -> tuple[list[Command], int]:
        cmds, self.commands = self.commands, []
        return cmds, 0

    def send(self, data: bytes) -> None:
        self.states.append(data)

    def close(self) -> None:
        self.commands.clear()


class InProcessLink(Transport):
    """The host side of ``emulator`` (lockstep mode), called synchronously."""

    def __init__(self, emulator: Emulator) -> None:
        super().__init__()
        if emulator.period is None:
            raise ValueError("an in-process link needs a lockstep emulator (lockstep_hz)")
        emulator.server.close()  # the socket it opened is not used
        self.server = _QueueServer()
        emulator.server = self.server
        self.emulator = emulator
        self.uri = "inprocess://lockstep"

    def send(self, cmd: Command) -> None:
        self.server.commands.append(cmd)
        self.sent += 1
        self.emulator.handle_commands()

    def poll(self, timeout: float) -> tuple[list[State], int]:
        packets, self.server.states = self.server.states, []
        return self._decode(packets)

    def close(self) -> None:
        self.server.close()


__all__ = ["InProcessLink"]
