"""From string-encoder counts to the configuration ``(s, k, phi)`` and its rate.

Constant-curvature relations of one section with three actuators at radius ``d`` and angles
``psi_j`` (equally spaced, ``psi = 0, 120, 240 deg`` in this package, actuator 0 in the
bending plane on the +X side, as :mod:`octarm_gym.model.actuation`)::

    l_j = s (1 - k d cos(phi - psi_j))                                         (forward)
    s   = (l1 + l2 + l3) / 3
    k   = 2 sqrt(l1^2 + l2^2 + l3^2 - l1 l2 - l1 l3 - l2 l3) / (d (l1 + l2 + l3))
    phi = atan2(-S, -C),  C = sum_j l_j cos psi_j,  S = sum_j l_j sin psi_j    (inverse)

(the conversions of the thesis's ref. [30]). The inverse is exact for any equally spaced
layout: ``C = -3/2 s k d cos phi`` and ``S = -3/2 s k d sin phi``, so the code computes
``k = 2/3 sqrt(C^2 + S^2) / (s d)``, which equals the square-root expression above but,
with ``C, S`` taken over the deviations ``l_j - s``, keeps its digits near ``k = 0`` (the
square root of a cancelling quadratic form loses half of them: ~4e-7 1/m at a straight
section). With actuator 1 at ``theta_1 = 90 deg`` (the layout of the usual statement of
these formulas) ``atan2(-S, -C)`` is ``atan2(sqrt(3) (l2 + l3 - 2 l1), 3 (l2 - l3))``;
``tests/test_hardware_sensing.py`` checks both. Equal lengths give ``k`` of the order of
the rounding error (a straight section has no bending plane: ``phi`` is 0 where ``k`` is
exactly 0 and meaningless below ~1e-12 1/m).

The planar task needs the signed in-plane curvature ``k cos phi = -2/3 C / (s d)``; the
out-of-plane part ``k sin phi = -2/3 S / (s d)`` must stay near 0 (the two actuators at
+-120 deg have equal lengths in the plane), which :class:`ArmSensor` checks: a stuck or
slipping encoder breaks it.

Velocities: :class:`VelocityFilter`, a causal Butterworth low-pass of the backward
difference of ``q`` over the bridge's timestamps (a lost state just makes one difference
span two periods). Its lag is the filter's group delay at low frequency plus half a sample
(:meth:`VelocityFilter.lag`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy import signal

from octarm_gym.hardware.calibration import Calibration

logger = logging.getLogger(__name__)
# the actuator angles of octarm_gym.model.actuation (its COS_PSI is cos(PSI))
PSI = 2.0 * np.pi / 3.0 * np.arange(3)


def _harmonics(l: np.ndarray, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return (l * np.cos(psi)).sum(axis=-1), (l * np.sin(psi)).sum(axis=-1)


def section_lengths(s: np.ndarray, k: np.ndarray, phi: np.ndarray, radius: np.ndarray,
                    psi: np.ndarray = PSI) -> np.ndarray:
    """Actuator lengths ``l_j = s (1 - k d cos(phi - psi_j))``: ``s, k, phi (..., n)``,
    ``radius (n,)`` -> ``(..., n, 3)``."""
    s, k, phi = (np.asarray(x, float)[..., None] for x in (s, k, phi))
    d = np.asarray(radius, float)[:, None]
    return s * (1.0 - k * d * np.cos(phi - psi))


def section_config(l: np.ndarray, radius: np.ndarray, psi: np.ndarray = PSI
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(s, k, phi)`` each ``(..., n)`` from lengths ``(..., n, 3)``; ``k >= 0``,
    ``phi`` in ``(-pi, pi]`` (0 where ``k == 0``)."""
    l = np.asarray(l, float)
    s = l.sum(axis=-1) / 3.0
    c, s_h = _harmonics(l - s[..., None], psi)
    k = 2.0 / 3.0 * np.hypot(c, s_h) / (np.asarray(radius, float) * s)
    phi = np.where(k > 0, np.arctan2(-s_h, -c), 0.0)
    return s, k, phi


def planar_config(l: np.ndarray, radius: np.ndarray, psi: np.ndarray = PSI
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Planar ``q = [s1, k1, ...] (..., 2n)`` with the signed in-plane curvature
    ``k cos phi``, and the out-of-plane curvature ``k sin phi (..., n)``."""
    l = np.asarray(l, float)
    s = l.sum(axis=-1) / 3.0
    c, s_h = _harmonics(l - s[..., None], psi)
    sd = s * np.asarray(radius, float)
    q = np.empty(l.shape[:-2] + (2 * l.shape[-2],))
    q[..., 0::2] = s
    q[..., 1::2] = -2.0 / 3.0 * c / sd
    return q, -2.0 / 3.0 * s_h / sd


class VelocityFilter:
    """Causal rate estimate of ``n`` signals: backward difference, then a Butterworth
    low-pass of ``order`` at ``cutoff_hz`` designed for samples at ``rate_hz``."""

    def __init__(self, n: int, rate_hz: float, cutoff_hz: float, order: int = 2) -> None:
        if not 0 < cutoff_hz < 0.5 * rate_hz:
            raise ValueError(f"velocity cut-off must be in (0, {0.5 * rate_hz:g}) Hz (below "
                             f"Nyquist at {rate_hz:g} Hz), got {cutoff_hz:g}")
        self.n, self.rate_hz, self.cutoff_hz, self.order = n, rate_hz, cutoff_hz, order
        self.sos = signal.butter(order, cutoff_hz, fs=rate_hz, output="sos")
        self.reset()

    def reset(self) -> None:
        self._zi = np.zeros((self.sos.shape[0], 2, self.n))
        self._prev: tuple[np.ndarray, float] | None = None
        self.value = np.zeros(self.n)

    def update(self, q: np.ndarray, t: float) -> np.ndarray:
        """The filtered rate after a new sample ``q (n,)`` taken at ``t`` [s]."""
        q = np.asarray(q, float)
        if self._prev is not None:
            q0, t0 = self._prev
            dt = t - t0
            if dt > 0:
                raw = (q - q0) / dt
                y, self._zi = signal.sosfilt(self.sos, raw[None, :], axis=0, zi=self._zi)
                self.value = y[0]
        self._prev = (q.copy(), float(t))
        return self.value.copy()

    def lag(self) -> float:
        """Delay [s] of the estimate for slow signals: the low-pass's group delay at 0 Hz
        (``sqrt(2) / (2 pi f_c)`` for order 2) plus half a sample of the difference."""
        b, a = signal.sos2tf(self.sos)
        _, gd = signal.group_delay((b, a), w=[1e-6 * self.rate_hz], fs=self.rate_hz)
        return float(gd[0] + 0.5) / self.rate_hz


@dataclass(frozen=True)
class Reading:
    """One decoded state: lengths ``(n, 3)`` [m], ``q`` (planar ``(2n,)``), out-of-plane
    curvature ``(n,)``, and the problems found (empty when the reading is valid)."""

    lengths: np.ndarray
    q: np.ndarray
    k_perp: np.ndarray
    problems: tuple[str, ...]


class ArmSensor:
    """Encoder counts -> lengths -> planar ``q`` (checked) -> filtered ``qd``."""

    def __init__(self, calibration: Calibration, radius: np.ndarray, rate_hz: float) -> None:
        self.cal = calibration
        self.radius = np.asarray(radius, float)
        self.n = self.radius.shape[0]
        if 3 * self.n != calibration.encoders.zero_length.shape[0]:
            raise ValueError(f"{self.n} sections need {3 * self.n} encoders")
        s = calibration.sensing
        cutoff = min(s.velocity_cutoff_hz, 0.45 * rate_hz)
        if cutoff < s.velocity_cutoff_hz:
            logger.warning("velocity cut-off %g Hz capped at %g Hz for a %g Hz loop",
                           s.velocity_cutoff_hz, cutoff, rate_hz)
        self.filter = VelocityFilter(2 * self.n, rate_hz, cutoff, s.velocity_filter_order)

    def read(self, counts: np.ndarray) -> Reading:
        lengths = self.cal.encoders.lengths(counts).reshape(self.n, 3)
        problems = []
        lo, hi = self.cal.encoders.length_range
        bad = np.flatnonzero(~((lengths >= lo) & (lengths <= hi)).reshape(-1))
        if bad.size:
            problems.append(f"encoder {int(bad[0])} reads {lengths.reshape(-1)[bad[0]]:.4g} m, "
                            f"outside [{lo:g}, {hi:g}] m")
            lengths = np.clip(lengths, lo, hi)
        q, k_perp = planar_config(lengths, self.radius)
        tol = self.cal.sensing.planar_tolerance
        off = np.flatnonzero(np.abs(k_perp) > tol)
        if off.size:
            i = int(off[0])
            problems.append(f"section {i + 1} lengths are not planar (out-of-plane curvature "
                            f"{k_perp[i]:.3g} 1/m > {tol:g})")
        return Reading(lengths, q, k_perp, tuple(problems))

    def velocity(self, q: np.ndarray, t: float) -> np.ndarray:
        return self.filter.update(q, t)

    def reset(self) -> None:
        self.filter.reset()


__all__ = ["PSI", "section_lengths", "section_config", "planar_config", "VelocityFilter",
           "Reading", "ArmSensor"]
