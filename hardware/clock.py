"""Clocks for the control loop: the machine's monotonic clock, or a virtual one (lockstep).

A virtual clock only moves when told to, so runs against the lockstep emulator do not depend
on the machine's speed or load: the time of tick ``k`` is exactly ``k * period``.
"""

from __future__ import annotations

import time


class RealClock:
    """``time.perf_counter`` with a sleep that busy-waits the last ``spin`` seconds."""

    virtual = False

    def now(self) -> float:
        return time.perf_counter()

    def sleep_until(self, t: float, spin: float = 0.0) -> None:
        while True:
            left = t - time.perf_counter()
            if left <= 0:
                return
            if left > spin:
                time.sleep(left - spin)
            # else busy-wait: time.sleep's wake-up is ~50-100 us late on a loaded machine


class VirtualClock:
    """A clock that advances only through :meth:`set`; :meth:`sleep_until` jumps to ``t``."""

    virtual = True

    def __init__(self, start: float = 0.0) -> None:
        self.t = float(start)

    def now(self) -> float:
        return self.t

    def set(self, t: float) -> None:
        self.t = float(t)

    def sleep_until(self, t: float, spin: float = 0.0) -> None:
        self.t = max(self.t, float(t))


def request_realtime(priority: int = 20) -> bool:
    """Ask the OS to run this process under the ``SCHED_FIFO`` real-time policy at
    ``priority`` (Linux; needs root or an ``rtprio`` limit). True if granted. The loop sleeps
    most of each period, so it preempts other work only while it computes."""
    import logging
    import os

    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, OSError, PermissionError) as exc:
        logging.getLogger(__name__).warning("real-time scheduling not granted (%s); "
                                            "running at normal priority", exc)
        return False
    return True


__all__ = ["RealClock", "VirtualClock", "request_realtime"]
