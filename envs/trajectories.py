"""Desired trajectories of the tasks, with analytic first and second derivatives.

This module is the one place where the desired trajectories are defined; the envs, the
baselines and the reproduction scripts import them from here.

* Configuration space (``OctArm/ConfigTracking-v0``, order ``[s1, k1, s2, k2, s3, k3]``):
  :func:`thesis_sim` (thesis (3.24)), :func:`thesis_exp` (thesis (3.25)),
  :func:`random_sines` (smooth sums of sines inside the arm's limits) and
  :func:`smooth_steps` (steps with quintic, minimum-jerk transitions).
* Spatial configuration space (``OctArm/SpatialTracking-v0``, order
  ``[s1, kx1, ky1, ...]``): :func:`whirl` (3-D, built on (3.24)), the planar ones in the X-Z
  plane (:func:`planar_in_spatial`), and the random ones per component.
* Task space (``OctArm/Teleop-v0``, ``(X, Z)``): :func:`operator_thesis` (thesis (5.36)) and
  :func:`random_operator` (smooth sums of sines around a centre).

Every trajectory is callable, ``traj(t) -> Reference(q, qd, qdd)``, and batched: parameters
carry a leading batch shape ``(...)`` and ``t`` broadcasts against it, so ``q`` has shape
``broadcast(t.shape, batch) + (n,)``. For an unbatched trajectory (no leading shape) and a
vector of times ``t (T,)``, ``q`` is ``(T, n)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

CONFIG_TRAJECTORIES = ("thesis_sim", "thesis_exp", "sines", "steps")
OPERATOR_TRAJECTORIES = ("thesis", "random")


class Reference(NamedTuple):
    """A desired signal and its analytic time derivatives, each ``(..., n)``."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclass
class SineSum:
    """``q(t) = offset + sum_j amp_j sin(omega_j t + phase_j)`` per component.

    Shapes: ``offset (..., n)``; ``amp``, ``omega`` [rad/s], ``phase`` [rad] ``(..., n, K)``.
    """

    offset: np.ndarray
    amp: np.ndarray
    omega: np.ndarray
    phase: np.ndarray

    def __post_init__(self) -> None:
        self.offset = np.asarray(self.offset, dtype=float)
        self.amp, self.omega, self.phase = (np.array(a, dtype=float) for a in
                                            np.broadcast_arrays(self.amp, self.omega, self.phase))
        if self.amp.shape[:-1] != self.offset.shape:
            raise ValueError(f"SineSum: amp/omega/phase must have shape offset.shape + (K,) = "
                             f"{self.offset.shape} + (K,), got {self.amp.shape}")
        self._cache()

    def _cache(self) -> None:
        self._aw = self.amp * self.omega
        self._naww = -self._aw * self.omega

    @property
    def n(self) -> int:
        return self.offset.shape[-1]

    def __call__(self, t: np.ndarray | float) -> Reference:
        arg = self.omega * np.asarray(t, dtype=float)[..., None, None] + self.phase
        s = np.sin(arg)
        q = self.offset + (self.amp * s).sum(axis=-1)
        qd = (self._aw * np.cos(arg)).sum(axis=-1)
        qdd = (self._naww * s).sum(axis=-1)
        return Reference(q, qd, qdd)

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Guaranteed ``(q_low, q_high, |qd| max, |qdd| max)``, each ``(..., n)``."""
        a = np.abs(self.amp)
        A = a.sum(-1)
        return (self.offset - A, self.offset + A, (a * np.abs(self.omega)).sum(-1),
                (a * self.omega ** 2).sum(-1))

    def set_rows(self, rows: np.ndarray, other: SineSum) -> None:
        """Copy ``other`` (batch ``(len(rows),)`` or broadcastable) into batch rows ``rows``."""
        for name in ("offset", "amp", "omega", "phase"):
            getattr(self, name)[rows] = getattr(other, name)
        self._cache()

    def batched(self, batch: int) -> SineSum:
        """A ``(batch, ...)`` copy of an unbatched trajectory."""
        return SineSum(*(np.repeat(getattr(self, k)[None], batch, axis=0).copy()
                         for k in ("offset", "amp", "omega", "phase")))


def _quintic(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-jerk ``h(u) = 10u^3 - 15u^4 + 6u^5`` on ``[0, 1]`` and ``h'``, ``h''``."""
    u2 = u * u
    return (u2 * u * (10.0 - 15.0 * u + 6.0 * u2), 30.0 * u2 * (1.0 - 2.0 * u + u2),
            60.0 * u * (1.0 - 3.0 * u + 2.0 * u2))


@dataclass
class SmoothSteps:
    """``q(t) = start + sum_j delta_j h((t - t_j) / T)``, ``h`` the quintic smoothstep.

    Between transitions the level is held; each transition lasts ``T`` and starts and ends
    with zero velocity and acceleration (C2). Shapes: ``start (..., n)``,
    ``delta (..., n, J)``, ``t_switch (..., 1, J)`` [s] (all DOFs switch together),
    ``duration`` scalar ``T`` [s].
    """

    start: np.ndarray
    delta: np.ndarray
    t_switch: np.ndarray
    duration: float

    def __post_init__(self) -> None:
        self.start = np.asarray(self.start, dtype=float)
        self.delta = np.asarray(self.delta, dtype=float)
        self.t_switch = np.asarray(self.t_switch, dtype=float)
        self.duration = float(self.duration)
        if not self.duration > 0:
            raise ValueError(f"SmoothSteps: duration must be > 0, got {self.duration}")

    @property
    def n(self) -> int:
        return self.start.shape[-1]

    def __call__(self, t: np.ndarray | float) -> Reference:
        t = np.asarray(t, dtype=float)[..., None, None]
        T = self.duration
        u = np.clip((t - self.t_switch) / T, 0.0, 1.0)
        h, h1, h2 = _quintic(u)
        q = self.start + np.sum(self.delta * h, axis=-1)
        qd = np.sum(self.delta * h1, axis=-1) / T
        qdd = np.sum(self.delta * h2, axis=-1) / T ** 2
        return Reference(q, qd, qdd)

    def set_rows(self, rows: np.ndarray, other: SmoothSteps) -> None:
        for name in ("start", "delta", "t_switch"):
            getattr(self, name)[rows] = getattr(other, name)

    def batched(self, batch: int) -> SmoothSteps:
        return SmoothSteps(*(np.repeat(getattr(self, k)[None], batch, axis=0).copy()
                             for k in ("start", "delta", "t_switch")), self.duration)


# ---------------------------------------------------------------- configuration space
def thesis_sim() -> SineSum:
    """Thesis (3.24), the simulation trajectory: 1 Hz sinusoids,
    ``[0.35 + 0.01 sin 2pi t, 1 + 0.2 sin 2pi t, 0.35, 2 + 0.2 sin 2pi t, 0.4 + 0.01 sin 2pi t, 3]``."""
    w = 2.0 * np.pi
    return SineSum(offset=[0.35, 1.0, 0.35, 2.0, 0.4, 3.0],
                   amp=np.array([0.01, 0.2, 0.0, 0.2, 0.01, 0.0])[:, None],
                   omega=np.full((6, 1), w), phase=np.zeros((6, 1)))


def thesis_exp() -> SineSum:
    """Thesis (3.25), the experiment trajectory at ``pi/4`` rad/s:
    ``[0.38 + 0.05 sin, 1.5 + 0.2 sin, 0.34 + 0.02 cos, 1.5 + 0.2 sin, 0.38, 3.5 + 0.2 sin]``
    (``cos x`` written as ``sin(x + pi/2)``)."""
    return SineSum(offset=[0.38, 1.5, 0.34, 1.5, 0.38, 3.5],
                   amp=np.array([0.05, 0.2, 0.02, 0.2, 0.0, 0.2])[:, None],
                   omega=np.full((6, 1), np.pi / 4),
                   phase=np.array([0.0, 0.0, np.pi / 2, 0.0, 0.0, 0.0])[:, None])


def _central_box(q_min: np.ndarray, q_max: np.ndarray, fraction: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    mid, half = 0.5 * (q_min + q_max), 0.5 * (q_max - q_min) * fraction
    return mid - half, mid + half


def random_sines(rng: np.random.Generator, q_min: np.ndarray, q_max: np.ndarray,
                 range_fraction: np.ndarray, n_components: int = 3,
                 frequency_hz: tuple[float, float] = (0.05, 0.5),
                 qd_max: np.ndarray | None = None, qdd_max: np.ndarray | None = None) -> SineSum:
    """Random smooth sum of sines inside the central ``range_fraction`` of ``[q_min, q_max]``.

    Per DOF: total amplitude ``A ~ U(0.3, 1) * half-width``, offset uniform such that
    ``offset +- A`` stays in the box, ``A`` split by Dirichlet(1) weights over the components,
    log-uniform frequencies, uniform phases; then the amplitudes are scaled down (never up)
    so that ``|qd| <= qd_max`` and ``|qdd| <= qdd_max`` are guaranteed.
    """
    q_min, q_max = np.asarray(q_min, float), np.asarray(q_max, float)
    n, K = q_min.shape[0], int(n_components)
    lo, hi = _central_box(q_min, q_max, np.asarray(range_fraction, float))
    half = 0.5 * (hi - lo)
    A = rng.uniform(0.3, 1.0, size=n) * half
    offset = rng.uniform(lo + A, hi - A)
    weights = rng.dirichlet(np.ones(K), size=n)
    f_lo, f_hi = frequency_hz
    omega = 2 * np.pi * np.exp(rng.uniform(np.log(f_lo), np.log(f_hi), size=(n, K)))
    phase = rng.uniform(0.0, 2 * np.pi, size=(n, K))
    amp = A[:, None] * weights
    scale = np.ones(n)
    if qd_max is not None:
        scale = np.minimum(scale, np.asarray(qd_max) / np.maximum((amp * omega).sum(-1), 1e-300))
    if qdd_max is not None:
        scale = np.minimum(scale, np.asarray(qdd_max) / np.maximum((amp * omega ** 2).sum(-1), 1e-300))
    return SineSum(offset, amp * scale[:, None], omega, phase)


def smooth_steps(rng: np.random.Generator, q_min: np.ndarray, q_max: np.ndarray,
                 range_fraction: np.ndarray, episode_seconds: float,
                 hold_seconds: tuple[float, float] = (1.0, 2.0),
                 transition_seconds: float = 0.5) -> SmoothSteps:
    """Random smoothed steps: levels uniform in the central ``range_fraction`` of the limits,
    held ``U(hold_seconds)`` each, quintic transitions of ``transition_seconds``."""
    q_min, q_max = np.asarray(q_min, float), np.asarray(q_max, float)
    lo, hi = _central_box(q_min, q_max, np.asarray(range_fraction, float))
    h_lo, h_hi = hold_seconds
    # enough switches to cover the episode even with the shortest holds
    J = max(1, int(np.ceil(episode_seconds / (h_lo + transition_seconds))))
    gaps = rng.uniform(h_lo, h_hi, size=J) + transition_seconds
    t_switch = np.cumsum(gaps) - transition_seconds
    levels = rng.uniform(lo, hi, size=(J + 1, lo.shape[0]))
    delta = np.diff(levels, axis=0).T
    return SmoothSteps(levels[0], delta, t_switch[None, :], transition_seconds)


def make_config_trajectory(name: str, rng: np.random.Generator, q_min: np.ndarray,
                           q_max: np.ndarray, episode_seconds: float, cfg: dict,
                           qd_max: np.ndarray | None = None,
                           qdd_max: np.ndarray | None = None) -> SineSum | SmoothSteps:
    """The desired configuration trajectory ``name`` (one of :data:`CONFIG_TRAJECTORIES`).

    ``cfg`` is the ``trajectories`` block of ``configs/tasks/tracking.yaml`` (its
    ``range_fraction`` already expanded per DOF); the thesis trajectories draw nothing
    from ``rng``.
    """
    if name == "thesis_sim":
        return thesis_sim()
    if name == "thesis_exp":
        return thesis_exp()
    if name == "sines":
        c = cfg["sines"]
        return random_sines(rng, q_min, q_max, c["range_fraction"], c["n_components"],
                            tuple(c["frequency_hz"]), qd_max, qdd_max)
    if name == "steps":
        c = cfg["steps"]
        return smooth_steps(rng, q_min, q_max, c["range_fraction"], episode_seconds,
                            tuple(c["hold_seconds"]), c["transition_seconds"])
    raise ValueError(f"trajectory must be one of {list(CONFIG_TRAJECTORIES)}, got {name!r}")


# ---------------------------------------------------------------- spatial configuration space
def planar_in_spatial(traj: SineSum) -> SineSum:
    """A planar trajectory ``[s1, k1, ...]`` as the spatial ``[s1, kx1, ky1, ...]`` with
    ``ky = 0``: the same motion in the X-Z plane (``kx = k``, docs/MODEL.md section 3)."""
    def widen(a: np.ndarray) -> np.ndarray:  # per-DOF axis 0: (2n, ...) -> (3n, ...)
        out = np.zeros((a.shape[0] // 2 * 3,) + a.shape[1:])
        out[0::3], out[1::3] = a[0::2], a[1::2]
        return out

    return SineSum(widen(traj.offset), widen(traj.amp), widen(traj.omega), widen(traj.phase))


def whirl(rate_hz: float = 0.125) -> SineSum:
    """A 3-D trajectory built on thesis (3.24): the lengths of (3.24)
    (``s1 = 0.35 + 0.01 sin 2pi t``, ``s2 = 0.35``, ``s3 = 0.4 + 0.01 sin 2pi t``) and its mean
    curvature magnitudes ``|k| = 1, 2, 3`` 1/m, each section's bending plane turning about its
    base tangent at ``rate_hz``, the sections 120 deg apart:
    ``(kx_i, ky_i) = |k_i| (cos(w t + 2pi (i-1)/3), sin(w t + 2pi (i-1)/3))``, ``w = 2pi rate_hz``.
    Order ``[s1, kx1, ky1, s2, kx2, ky2, s3, kx3, ky3]``."""
    w, w_s = 2.0 * np.pi * float(rate_hz), 2.0 * np.pi
    k = np.array([1.0, 2.0, 3.0])
    lag = 2.0 * np.pi * np.arange(3) / 3.0
    offset = np.zeros(9)
    offset[0::3] = [0.35, 0.35, 0.4]
    amp, omega, phase = np.zeros(9), np.zeros(9), np.zeros(9)
    amp[0::3], omega[0::3] = [0.01, 0.0, 0.01], w_s
    amp[1::3], omega[1::3], phase[1::3] = k, w, lag + np.pi / 2  # cos x = sin(x + pi/2)
    amp[2::3], omega[2::3], phase[2::3] = k, w, lag
    return SineSum(offset, amp[:, None], omega[:, None], phase[:, None])


SPATIAL_TRAJECTORIES = ("whirl", "thesis_sim", "thesis_exp", "sines", "steps")


def make_spatial_trajectory(name: str, rng: np.random.Generator, q_min: np.ndarray,
                            q_max: np.ndarray, episode_seconds: float, cfg: dict,
                            qd_max: np.ndarray | None = None,
                            qdd_max: np.ndarray | None = None) -> SineSum | SmoothSteps:
    """The desired trajectory ``name`` (one of :data:`SPATIAL_TRAJECTORIES`) of the spatial
    arm in curvature-vector coordinates: :func:`whirl`, the thesis's planar (3.24)/(3.25) in
    the X-Z plane (:func:`planar_in_spatial`), or the random ones of
    :func:`make_config_trajectory` per component (``cfg`` as there)."""
    if name == "whirl":
        return whirl(float(cfg.get("whirl", {}).get("rate_hz", 0.125)))
    if name in ("thesis_sim", "thesis_exp"):
        return planar_in_spatial(thesis_sim() if name == "thesis_sim" else thesis_exp())
    if name in ("sines", "steps"):
        return make_config_trajectory(name, rng, q_min, q_max, episode_seconds, cfg, qd_max,
                                      qdd_max)
    raise ValueError(f"trajectory must be one of {list(SPATIAL_TRAJECTORIES)}, got {name!r}")


# ---------------------------------------------------------------- task space (teleoperation)
def operator_thesis() -> SineSum:
    """Thesis (5.36): ``x_d = [0.01 sin t, 1 + 0.01 cos t]`` (X, Z) [m]."""
    return SineSum(offset=[0.0, 1.0], amp=np.array([[0.01], [0.01]]), omega=np.ones((2, 1)),
                   phase=np.array([[0.0], [np.pi / 2]]))


def random_operator(rng: np.random.Generator, center: np.ndarray, amplitude: np.ndarray,
                    n_components: int = 3, frequency_hz: tuple[float, float] = (0.03, 0.3)
                    ) -> SineSum:
    """Random smooth operator motion: ``center`` plus, per axis, a sum of sines of total
    amplitude ``U(0.5, 1) * amplitude``, Dirichlet-split, log-uniform frequencies."""
    center, amplitude = np.asarray(center, float), np.asarray(amplitude, float)
    K = int(n_components)
    A = rng.uniform(0.5, 1.0, size=2) * amplitude
    weights = rng.dirichlet(np.ones(K), size=2)
    f_lo, f_hi = frequency_hz
    omega = 2 * np.pi * np.exp(rng.uniform(np.log(f_lo), np.log(f_hi), size=(2, K)))
    phase = rng.uniform(0.0, 2 * np.pi, size=(2, K))
    return SineSum(center.copy(), A[:, None] * weights, omega, phase)


def make_operator_trajectory(name: str, rng: np.random.Generator, cfg: dict) -> SineSum:
    """The operator's desired master-tip trajectory ``name`` (:data:`OPERATOR_TRAJECTORIES`).

    ``cfg`` is the ``trajectories`` block of ``configs/tasks/teleop.yaml``."""
    if name == "thesis":
        return operator_thesis()
    if name == "random":
        c = cfg["random"]
        return random_operator(rng, c["center"], c["amplitude"], c["n_components"],
                               tuple(c["frequency_hz"]))
    raise ValueError(f"trajectory must be one of {list(OPERATOR_TRAJECTORIES)}, got {name!r}")


__all__ = [
    "CONFIG_TRAJECTORIES", "OPERATOR_TRAJECTORIES", "Reference", "SineSum", "SmoothSteps",
    "thesis_sim", "thesis_exp", "random_sines", "smooth_steps", "make_config_trajectory",
    "operator_thesis", "random_operator", "make_operator_trajectory",
    "SPATIAL_TRAJECTORIES", "planar_in_spatial", "whirl", "make_spatial_trajectory",
]
