"""A safe identification run: multi-sine regulator voltages around a held configuration.

Per section two shapes of the three regulator voltages, each a multi-sine:

* axial: ``dv = a_s (1, 1, 1)`` (all three actuators alike: the section extends);
* bending: ``dv = a_k (1, -1/2, -1/2)`` (actuator 0 against the pair at +-120 deg, which
  act identically in the plane).

The six signals take interleaved lines of one frequency grid in ``band`` (so they are
uncorrelated), random phases from ``seed``, a raised-cosine fade in and out; each peaks at 1.
The amplitudes ``a_s, a_k`` are set from the nominal model so that the static excursion is
the same fraction of the room from the rest shape to the soft limits for every signal
(``ke ds = 3 area g a_s``, ``kb s0 dk = 1.5 s0 d area g a_k``), then scaled together so
that the nominal model, simulated on the whole signal, comes at most ``amplitude`` of that
room from the rest shape, with the voltage and slew limits held with a quarter to spare.

The signal reaches the rig as a policy of the task (:class:`ExcitationPolicy`): its action
is the generalized force the voltages produce at the measured ``q``
(:meth:`~.actuation.ActuationChain.generalized_forces`), which the allocation maps back to
those voltages exactly (two-force planar allocation, inside the force limits). So the run is
a deploy in every respect: :func:`~.runner.run_policy`, the safety supervisor, the transport,
the run log.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from octarm_gym.hardware.runner import DeployResult, run_policy
from octarm_gym.model.identification import Plant, Segment, simulate_windows

SHAPES = np.array([[1.0, 1.0, 1.0], [1.0, -0.5, -0.5]])  # axial, bending: (2, 3)


@dataclass(frozen=True)
class Excitation:
    """The excitation's settings (see the module docstring)."""

    duration_s: float = 60.0
    band_hz: tuple[float, float] = (0.2, 6.0)
    amplitude: float = 0.5
    period_s: float = 20.0
    fade_s: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        lo, hi = self.band_hz
        if not 0 < lo < hi:
            raise ValueError(f"the band must be 0 < low < high Hz, got {self.band_hz}")
        if not 0 < self.amplitude <= 1:
            raise ValueError(f"the amplitude must be in (0, 1], got {self.amplitude}")
        if not self.duration_s > 2 * self.fade_s:
            raise ValueError(f"the duration must exceed twice the fade ({2 * self.fade_s} s), "
                             f"got {self.duration_s}")


def multisine(ex: Excitation, t: np.ndarray, n_signals: int) -> np.ndarray:
    """``u (len(t), n_signals)``: interleaved multi-sines of peak 1, faded in and out."""
    lines = np.arange(int(np.ceil(ex.band_hz[0] * ex.period_s)),
                      int(np.floor(ex.band_hz[1] * ex.period_s)) + 1)
    if lines.size < n_signals:
        raise ValueError(f"the band {ex.band_hz} Hz holds {lines.size} lines of a "
                         f"{ex.period_s:g} s period, fewer than the {n_signals} signals")
    rng = np.random.default_rng(ex.seed)
    grid = np.arange(0.0, ex.period_s, 1e-3)
    out = np.empty((t.size, n_signals))
    for c in range(n_signals):
        f = lines[c::n_signals] / ex.period_s
        ph = rng.uniform(0.0, 2 * np.pi, f.size)
        peak = np.abs(np.sin(2 * np.pi * grid[:, None] * f + ph).sum(axis=1)).max()
        out[:, c] = np.sin(2 * np.pi * t[:, None] * f + ph).sum(axis=1) / peak
    return out * _fade(t, ex.fade_s, ex.duration_s)[:, None]


def _fade(t: np.ndarray, fade: float, duration: float) -> np.ndarray:
    up = np.clip(t / fade, 0.0, 1.0)
    down = np.clip((duration - t) / fade, 0.0, 1.0)
    return 0.25 * (1 - np.cos(np.pi * up)) * (1 - np.cos(np.pi * down))


def static_amplitudes(plant: Plant, cal: Any, amplitude: float) -> np.ndarray:
    """Voltage amplitudes ``(n, 2)`` (axial, bending) whose static excursion is
    ``amplitude`` times the room from the rest shape to the soft limits (nominal model)."""
    p, pn, lim = plant.params, plant.pneumatic, cal.limits
    g = plant.gain.reshape(p.n_sections, 3)[:, 0]
    ds = amplitude * np.minimum(p.s0 - lim.s_soft[:, 0], lim.s_soft[:, 1] - p.s0)
    dk = amplitude * lim.k_soft
    a_s = p.ke * ds / (3.0 * pn.area * g)
    a_k = p.kb * dk / (1.5 * pn.radius * pn.area * g)
    return np.stack([a_s, a_k], axis=-1)


def voltage_offsets(amps: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``dv (N, 9)`` of the signals ``u (N, 2n)`` (axial, bending per section)."""
    n = amps.shape[0]
    coef = u.reshape(-1, n, 2) * amps
    return np.einsum("tnc,cj->tnj", coef, SHAPES).reshape(-1, 3 * n)


def design(ex: Excitation, plant: Plant, cal: Any, hold: np.ndarray, rate_hz: int
           ) -> tuple[np.ndarray, dict[str, Any]]:
    """The voltages ``(N, 9)`` at ``rate_hz`` for ``ex.duration_s`` around ``hold (9,)``
    (the rest shape's), limited as the module docstring says; and a report."""
    h = 1.0 / rate_hz
    t = np.arange(int(round(ex.duration_s * rate_hz))) * h
    dv = voltage_offsets(static_amplitudes(plant, cal, 1.0), multisine(ex, t, 2 * plant.n))
    reg = cal.regulators
    room = np.minimum(hold - reg.v_min, reg.v_max - hold)
    slew = np.abs(np.diff(dv, axis=0)).max(axis=0) / h
    limit = min(float(np.min(0.75 * room / np.maximum(np.abs(dv).max(0), 1e-12))),
                float(np.min(0.75 * reg.slew_rate / np.maximum(slew, 1e-12))))
    probe = 0.01 * limit  # small enough to be linear: scale from its excursion, then check
    scale = min(limit, 0.8 * probe * ex.amplitude
                / max(_predicted_excursion(plant, cal, hold + probe * dv, hold, h), 1e-12))
    for _ in range(6):
        peak = _predicted_excursion(plant, cal, hold + scale * dv, hold, h)
        if peak <= ex.amplitude:
            break
        scale *= max(0.1, 0.9 * ex.amplitude / peak)
    report = {"settings": asdict(ex), "rate_hz": rate_hz,
              "amplitudes_V": static_amplitudes(plant, cal, scale).tolist(),
              "predicted_excursion": peak}
    return hold + scale * dv, report


def _predicted_excursion(plant: Plant, cal: Any, v: np.ndarray, hold: np.ndarray,
                         h: float) -> float:
    """The largest excursion of the nominal model on ``v`` as a fraction of the room from
    the rest shape to the soft box (1: at the soft limit)."""
    p = plant.params
    q0 = p.q_rest
    seg = Segment(h, v, hold, np.zeros((v.shape[0], p.n_dof)), q0)
    q = simulate_windows(plant, plant.theta(), seg, np.array([0]), v.shape[0], 0,
                         np.zeros((1, p.n_dof)))[0]
    if not np.all(np.isfinite(q)):
        return np.inf
    lim = cal.limits
    s, k = q[:, 0::2], np.abs(q[:, 1::2])
    room_s = np.minimum(p.s0 - lim.s_soft[:, 0], lim.s_soft[:, 1] - p.s0)
    return float(max((np.abs(s - p.s0) / room_s).max(), (k / lim.k_soft).max()))


class ExcitationPolicy:
    """A policy of the task whose actions make the allocation send ``voltages[i]`` at step
    ``i`` (held at the last row afterwards); :meth:`reset` restarts it."""

    def __init__(self, env: Any, voltages: np.ndarray) -> None:
        self.chain = env.chain
        self.scale = np.asarray(env.action_scale, float)
        self.q_slice = env.obs_slices["q"]
        self.voltages = np.asarray(voltages, float)
        self.i = 0

    def reset(self) -> None:
        self.i = 0

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        v = self.voltages[min(self.i, len(self.voltages) - 1)]
        self.i += 1
        tau = self.chain.generalized_forces(np.asarray(obs)[self.q_slice], v)
        return tau / self.scale, None


def run_excitation(env: Any, voltages: np.ndarray, dry_run: bool = False,
                   preflight_s: float | None = None,
                   progress: Callable[[int, int], None] | None = None) -> DeployResult:
    """Run ``voltages`` on ``env`` (an :class:`~.env.OctArmEnv`) as a deploy would."""
    policy = ExcitationPolicy(env, voltages)
    return run_policy(env, lambda obs: policy.predict(obs)[0],
                      duration_s=len(voltages) / env.control_hz, dry_run=dry_run,
                      preflight_s=preflight_s, reset_policy=policy.reset, progress=progress)


__all__ = ["SHAPES", "Excitation", "multisine", "static_amplitudes", "voltage_offsets",
           "design", "ExcitationPolicy", "run_excitation"]
