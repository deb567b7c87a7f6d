"""The safety supervisor: the only path from a policy's output to the regulators.

Every control period :meth:`SafetySupervisor.cycle` takes the policy's voltages and what was
measured, and returns the one :class:`Decision` (mode and voltages) that may be sent. It
holds no clock: every call gets ``now`` (seconds on the caller's clock, real or virtual), so
the watchdog logic is tested deterministically with an injected clock.

In order, each cycle:

1. Watchdog (:class:`Watchdog`): no new valid state for ``missed_periods`` periods, too many
   invalid packets (corrupt, stale, out of order) within a window, or a bridge whose echo of
   the applied command lags too far -> vent, latched.
2. Bridge status (latched vent, bridge watchdog, sensor fault) and sensing problems (an
   encoder out of range, inconsistent lengths) -> vent, latched.
3. Configuration limits (:class:`~octarm_gym.hardware.calibration.Limits`): outside the hard
   box -> hold for ``safe_hold_s``, then vent, latched; between the soft and hard boxes the
   command's amplitude (its offset from the bias voltages) is scaled down linearly.
4. A non-finite policy output -> hold, then vent, latched.
5. Pre-flight (outputs suppressed): HOLD, the policy's output is only recorded.
6. Run: ramp-in from the outputs held at the start (amplitude ``min(1, t / ramp_s)``), the
   soft-limit scale, the voltage limits ``[v_min, v_max]``, the slew-rate limit
   ``|dv| <= slew_rate * period``, and the voltage limits once more.

Whatever happens, the voltages of a decision lie in ``[v_min, v_max]`` (HOLD repeats the last
run voltages, VENT carries ``v_vent``, which the calibration requires inside the limits).
Every safety event is logged (``logging``), counted (:attr:`SafetySupervisor.counts`) and
passed to ``on_event`` (the run log).
"""

from __future__ import annotations

import enum
import logging
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from octarm_gym.hardware.calibration import Calibration
from octarm_gym.hardware.protocol import FAULT_STATUS, Mode, Status

logger = logging.getLogger(__name__)
_EPS = 1e-9


class Flag(enum.IntFlag):
    """Per-cycle safety flags (logged with every cycle)."""

    NONE = 0
    RAMP = 1 << 0          # ramp-in scaling active
    SOFT_LIMIT = 1 << 1    # command scaled down in the soft region
    V_CLAMP = 1 << 2       # a voltage clamped to [v_min, v_max]
    SLEW = 1 << 3          # a voltage slew-rate limited
    NO_STATE = 1 << 4      # no new valid state this period
    BAD_PACKET = 1 << 5    # invalid packets this period
    HARD_LIMIT = 1 << 6
    WATCHDOG = 1 << 7
    BRIDGE_FAULT = 1 << 8
    SENSOR_FAULT = 1 << 9
    NONFINITE = 1 << 10    # the policy's output was not finite
    SUPPRESSED = 1 << 11   # outputs suppressed (pre-flight dry run)
    SAFE = 1 << 12         # in the safe sequence (hold, then vent), latched
    INTERRUPT = 1 << 13    # vented on Ctrl-C, an exception or close


def flag_names(flags: int) -> list[str]:
    return [f.name.lower() for f in Flag if f and flags & f]


@dataclass(frozen=True)
class Decision:
    """What is sent this period: ``mode``, ``voltages (9,)``, the cycle's ``flags``, and the
    scale factors applied (ramp, soft limit)."""

    mode: Mode
    voltages: np.ndarray
    flags: int
    ramp: float = 1.0
    soft: float = 1.0


class Watchdog:
    """Trips when no valid state came for ``missed_periods * period`` seconds, when
    ``bad_packets`` invalid packets arrive within ``bad_window * period`` seconds, or when the
    echo lags by more than ``echo_lag_periods`` commands. Times are the caller's ``now``."""

    def __init__(self, missed_periods: int, bad_packets: int, bad_window: int,
                 echo_lag_periods: int, period: float) -> None:
        self.timeout = missed_periods * period
        self.bad_limit = bad_packets
        self.window = bad_window * period
        self.echo_limit = echo_lag_periods
        self.period = period
        self.last_valid = 0.0
        self._bad: deque[float] = deque()

    def start(self, now: float) -> None:
        self.last_valid = now
        self._bad.clear()

    def valid_state(self, now: float) -> None:
        self.last_valid = now

    def bad_packets(self, now: float, n: int) -> None:
        self._bad.extend([now] * n)

    def check(self, now: float, echo_lag: int = 0) -> str | None:
        """The reason to trip, or None."""
        silent = now - self.last_valid
        if silent >= self.timeout - _EPS:
            return (f"no valid state for {silent * 1e3:.1f} ms "
                    f"(limit {self.timeout * 1e3:.1f} ms)")
        while self._bad and self._bad[0] <= now - self.window + _EPS:
            self._bad.popleft()
        if len(self._bad) >= self.bad_limit:
            return (f"{len(self._bad)} invalid packets within {self.window * 1e3:.0f} ms "
                    f"(limit {self.bad_limit})")
        if echo_lag > self.echo_limit:
            return f"the bridge applies commands {echo_lag} periods old (limit {self.echo_limit})"
        return None


class SafetySupervisor:
    """Limits every command (see the module docstring). ``period`` is the control period [s],
    ``bias`` the bias voltages ``(9,)`` (the rest shape) that soft scaling shrinks toward."""

    def __init__(self, calibration: Calibration, bias: np.ndarray, period: float,
                 on_event: Callable[[float, str, str], None] | None = None) -> None:
        self.cal = calibration
        self.reg = calibration.regulators
        self.limits = calibration.limits
        self.period = float(period)
        self.bias = self.reg.clamp(np.asarray(bias, float))
        w = calibration.watchdog
        self.watchdog = Watchdog(w.missed_periods, w.bad_packets, w.bad_window,
                                 w.echo_lag_periods, self.period)
        self.ramp_s = calibration.run.ramp_s
        self.on_event = on_event
        self.counts: Counter[str] = Counter()
        self.suppressed = True
        self.safe = False
        self.safe_reason: str | None = None
        self._safe_since = 0.0
        self._hold_allowed = False
        self._in_soft = False
        self._run_start = 0.0
        self._ramp_from = self.bias.copy()
        self.last_voltages = self.bias.copy()
        self.started = False

    # ------------------------------------------------------------------ events
    def event(self, now: float, kind: str, detail: str = "") -> None:
        """Count, log and report one safety event."""
        self.counts[kind] += 1
        logger.log(logging.WARNING if kind.startswith("trip") else logging.INFO,
                   "safety: %s%s", kind, f": {detail}" if detail else "")
        if self.on_event is not None:
            self.on_event(now, kind, detail)

    def trip(self, now: float, kind: str, reason: str, hold: bool = False) -> None:
        """Enter the latched safe sequence (hold for ``safe_hold_s`` if ``hold``, then vent)."""
        if self.safe:
            return
        self.safe, self.safe_reason = True, f"{kind}: {reason}"
        self._safe_since, self._hold_allowed = now, hold
        self.event(now, f"trip_{kind}", reason)

    # ------------------------------------------------------------------ phases
    def begin(self, now: float, held_voltages: np.ndarray, suppressed: bool) -> None:
        """Start a phase (pre-flight dry run if ``suppressed``, else the run with its ramp-in)
        from the outputs the bridge holds. Clears a latched safe state: call it only after a
        pre-flight check of the state passed."""
        held = self.reg.clamp(np.where(np.isfinite(held_voltages), held_voltages, self.bias))
        self.safe, self.safe_reason = False, None
        self.suppressed = suppressed
        self.started = True
        self._run_start = now
        self._ramp_from = held.copy()
        self.last_voltages = held.copy()
        self._in_soft = False
        self.watchdog.start(now)
        self.event(now, "preflight_start" if suppressed else "run_start")

    def emergency(self, now: float, reason: str, kind: str = "interrupt") -> Decision:
        """Vent at once: the decision to send, repeatedly. ``kind`` ``"interrupt"`` (Ctrl-C,
        an exception: a trip) or ``"shutdown"`` (the normal end of a run: an event)."""
        if kind == "interrupt":
            self.trip(now, "interrupt", reason)
        elif not self.safe:
            self.safe, self.safe_reason = True, f"{kind}: {reason}"
            self.event(now, kind, reason)
        self._hold_allowed = False
        return Decision(Mode.VENT, self.reg.v_vent.copy(), Flag.SAFE | Flag.INTERRUPT)

    # ------------------------------------------------------------------ the cycle
    def cycle(self, now: float, v_policy: np.ndarray, q: np.ndarray, fresh: bool,
              problems: tuple[str, ...] = (), bridge_status: int = 0, echo_lag: int = 0,
              bad_packets: int = 0) -> Decision:
        """The decision for this period.

        Args:
            now: the tick time [s].
            v_policy: the voltages the policy asks for ``(9,)`` (may be anything).
            q: the latest measured configuration ``(2n,)``.
            fresh: a new valid state arrived this period.
            problems: sensing problems of that state (empty when fine).
            bridge_status: the bridge's status bits of that state.
            echo_lag: commands sent since the one the bridge last applied.
            bad_packets: invalid packets received this period.
        """
        flags = Flag.NONE
        if not self.started:
            raise RuntimeError("SafetySupervisor.cycle before begin(): run the pre-flight first")
        if fresh:
            self.watchdog.valid_state(now)
        else:
            flags |= Flag.NO_STATE
            self.counts["missed_state"] += 1
        if bad_packets:
            flags |= Flag.BAD_PACKET
            self.counts["bad_packet"] += bad_packets
            self.watchdog.bad_packets(now, bad_packets)
        reason = self.watchdog.check(now, echo_lag)
        if reason is not None:
            flags |= Flag.WATCHDOG
            self.trip(now, "watchdog", reason)
        if bridge_status & FAULT_STATUS:
            flags |= Flag.BRIDGE_FAULT
            names = [s.name.lower() for s in Status if s and bridge_status & s & FAULT_STATUS]
            self.trip(now, "bridge", "bridge reports " + ", ".join(names))
        if fresh and problems:
            flags |= Flag.SENSOR_FAULT
            self.trip(now, "sensor", "; ".join(problems))
        scale = self.limits.scale(q)
        if not np.all(np.isfinite(scale)) or scale.min() < 0:
            flags |= Flag.HARD_LIMIT
            i = int(np.argmin(np.where(np.isfinite(scale), scale, -np.inf)))
            self.trip(now, "hard_limit", f"q[{i}] = {float(np.asarray(q)[i]):.4g} outside the "
                      f"hard limits", hold=True)
        v = np.asarray(v_policy, dtype=float).reshape(-1)
        finite = v.shape == self.bias.shape and bool(np.all(np.isfinite(v)))
        if not finite:
            flags |= Flag.NONFINITE
            self.counts["nonfinite_output"] += 1
            if not self.suppressed:
                self.trip(now, "policy", "the policy's output is not finite", hold=True)
        if self.safe:
            return self._safe_decision(now, flags)
        if self.suppressed:
            return Decision(Mode.HOLD, self.last_voltages.copy(), flags | Flag.SUPPRESSED)
        return self._run_decision(now, v, float(np.clip(scale.min(), 0.0, 1.0)), flags)

    def _safe_decision(self, now: float, flags: int) -> Decision:
        flags |= Flag.SAFE
        if self._hold_allowed and now - self._safe_since < self.limits.safe_hold_s - _EPS:
            return Decision(Mode.HOLD, self.last_voltages.copy(), flags, 0.0, 0.0)
        return Decision(Mode.VENT, self.reg.v_vent.copy(), flags, 0.0, 0.0)

    def _run_decision(self, now: float, v: np.ndarray, soft: float, flags: int) -> Decision:
        ramp = 1.0 if self.ramp_s <= 0 else min(1.0, max(0.0, (now - self._run_start) / self.ramp_s))
        if ramp < 1.0:
            flags |= Flag.RAMP
        out = self._ramp_from + ramp * (v - self._ramp_from)
        if soft < 1.0:
            flags |= Flag.SOFT_LIMIT
            if not self._in_soft:
                self.event(now, "soft_limit", f"command scaled by {soft:.3f}")
            out = self.bias + soft * (out - self.bias)
        self._in_soft = soft < 1.0
        clamped = self.reg.clamp(out)
        if np.any(clamped != out):
            flags |= Flag.V_CLAMP
            self.counts["voltage_clamped"] += 1
        step = self.reg.slew_rate * self.period
        slewed = np.clip(clamped, self.last_voltages - step, self.last_voltages + step)
        if np.any(slewed != clamped):
            flags |= Flag.SLEW
            self.counts["slew_limited"] += 1
        final = self.reg.clamp(slewed)
        self.last_voltages = final
        return Decision(Mode.RUN, final.copy(), flags, ramp, soft)


__all__ = ["Flag", "flag_names", "Decision", "Watchdog", "SafetySupervisor"]
