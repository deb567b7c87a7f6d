"""Fault injection for the emulated link and rig, seeded and reproducible.

:class:`FaultConfig` (the ``faults:`` block of ``configs/hardware/emulator.yaml``, or the
``octarm hardware emulate`` flags) declares packet loss, corruption and reordering
probabilities, a stall of the bridge (no packets in or out for ``stall_s`` seconds from
``stall_at_s``) and a string encoder stuck at a length. The emulator applies them to its own
traffic. :class:`LossyTransport` applies loss on the host's side of a link instead: with the
lockstep emulator it knows when a reply cannot come (it dropped the command), so a lossy
lockstep run needs no timeouts and stays deterministic.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any

import numpy as np
from pydantic import Field

from octarm_gym.hardware.protocol import Command, State
from octarm_gym.hardware.transport import Transport
from octarm_gym.schema import Schema, validate

Probability = Annotated[float, Field(ge=0, le=1)]


class FaultConfig(Schema):
    """Probabilities per packet (``loss``, ``corrupt``: each direction; ``reorder``: a state
    held back and sent after the next one), a bridge stall, a stuck encoder channel."""

    loss: Probability = 0.0
    """probability a packet (either direction) is lost"""
    corrupt: Probability = 0.0
    """probability a state packet has one bit flipped"""
    reorder: Probability = 0.0
    """probability a state is held back and sent after the next"""
    stall_at_s: Annotated[float, Field(ge=0)] | None = None
    """bridge stall: no packets in or out from this rig time [s] ..."""
    stall_s: Annotated[float, Field(ge=0)] = 0.0
    """... for this long"""
    stuck_channel: Annotated[int, Field(ge=0, le=8)] | None = None
    """an encoder channel (0-8) stuck at ..."""
    stuck_value_m: float = 0.3
    """... this length [m] ..."""
    stuck_at_s: float = 0.0
    """... from this rig time [s]"""
    seed: int = 0

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> FaultConfig:
        return validate(cls, dict(data or {}), "faults")

    @property
    def any(self) -> bool:
        return bool(self.loss or self.corrupt or self.reorder or self.stall_at_s is not None
                    or self.stuck_channel is not None)


class FaultInjector:
    """The random decisions of a :class:`FaultConfig`, from one seeded generator."""

    def __init__(self, cfg: FaultConfig) -> None:
        self.cfg = cfg
        self.rng = np.random.default_rng(cfg.seed)
        self.counts = {"lost": 0, "corrupted": 0, "reordered": 0, "stalled": 0}

    def lose(self) -> bool:
        if self.cfg.loss and self.rng.random() < self.cfg.loss:
            self.counts["lost"] += 1
            return True
        return False

    def maybe_corrupt(self, data: bytes) -> bytes:
        if self.cfg.corrupt and self.rng.random() < self.cfg.corrupt:
            self.counts["corrupted"] += 1
            b = bytearray(data)
            i = int(self.rng.integers(len(b)))
            b[i] ^= 1 << int(self.rng.integers(8))
            return bytes(b)
        return data

    def reorder(self) -> bool:
        if self.cfg.reorder and self.rng.random() < self.cfg.reorder:
            self.counts["reordered"] += 1
            return True
        return False

    def stalled(self, t: float) -> bool:
        c = self.cfg
        return c.stall_at_s is not None and c.stall_at_s <= t < c.stall_at_s + c.stall_s

    def stick(self, lengths: np.ndarray, t: float) -> np.ndarray:
        c = self.cfg
        if c.stuck_channel is None or t < c.stuck_at_s:
            return lengths
        out = np.array(lengths, float)
        out[c.stuck_channel] = c.stuck_value_m
        return out


class LossyTransport(Transport):
    """Host-side packet loss around another transport (for lockstep runs): a dropped command
    is never sent and the next ``poll`` returns at once with nothing; a state is dropped
    after it arrived."""

    def __init__(self, inner: Transport, loss: float, seed: int = 0) -> None:
        super().__init__()
        self.inner = inner
        self.uri = inner.uri
        self.injector = FaultInjector(FaultConfig(loss=loss, seed=seed))
        self._nothing_coming = False

    def send(self, cmd: Command) -> None:
        if self.injector.lose():
            self._nothing_coming = True
            return
        self._nothing_coming = False
        self.inner.send(cmd)
        self.sent += 1

    def poll(self, timeout: float) -> tuple[list[State], int]:
        if self._nothing_coming:
            self._nothing_coming = False
            return [], 0
        states, bad = self.inner.poll(timeout)
        kept = [s for s in states if not self.injector.lose()]
        self.received += len(kept)
        return kept, bad

    @property
    def rejected(self):  # the inner transport's counters
        return self.inner.rejected

    @rejected.setter
    def rejected(self, value) -> None:
        pass

    def close(self) -> None:
        self.inner.close()


__all__ = ["FaultConfig", "FaultInjector", "LossyTransport"]
