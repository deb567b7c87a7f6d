"""Speed of the spatial 3-section PCC model next to the planar one (numbers, not pass/fail).

Prints microseconds per call (one state) and per state (batches of 64 and 1024) of
``forward_dynamics``, ``mass_matrix``, ``terms`` (``M`` and ``h``) and ``coriolis_matrix``,
and the wall time of 10 s at 1 kHz with RK4, for ``SpatialPCC`` (9 DOF, Gauss-Legendre
quadrature, 8 nodes) and ``PlanarPCC`` (6 DOF; closed-form default and the 8-node quadrature
reference), and the energy drift of the spatial model over 1 s.
Run: ``python benchmarks/bench_spatial.py`` (single-threaded numba kernels unless stated).
"""

from __future__ import annotations

import logging
import time

import numpy as np
from bench_dynamics import best_time

from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.model.spatial_dynamics import SpatialPCC

log = logging.getLogger("bench_spatial")

Q_PLANAR = np.array([0.35, 1.0, 0.35, 2.0, 0.4, 3.0])
X_SPATIAL = np.array([0.35, 1.0, 0.4, 0.35, -1.5, 1.2, 0.4, 2.0, -2.2])


def bench_model(label: str, arm, q1: np.ndarray, rng: np.random.Generator) -> dict[str, float]:
    """Costs of one model, in microseconds (per call or per state) and milliseconds (10 s)."""
    n = q1.size
    qd1, tau1 = rng.normal(size=n), np.zeros(n)
    out = {"fd_1": best_time(lambda: arm.forward_dynamics(q1, qd1, tau1), repeat=5, number=2000) * 1e6,
           "M_1": best_time(lambda: arm.mass_matrix(q1), repeat=5, number=2000) * 1e6,
           "terms_1": best_time(lambda: arm.terms(q1, qd1), repeat=5, number=2000) * 1e6,
           "C_1": best_time(lambda: arm.coriolis_matrix(q1, qd1), repeat=5, number=1000) * 1e6}
    for B in (64, 1024):
        Q = q1 + 0.01 * rng.normal(size=(B, n))
        QD, TAU = rng.normal(size=(B, n)), np.zeros((B, n))
        number = max(10, 20000 // B)
        out[f"fd_{B}"] = best_time(lambda Q=Q, QD=QD, TAU=TAU: arm.forward_dynamics(Q, QD, TAU),
                                   repeat=5, number=number) / B * 1e6
    q, qd = q1.copy(), np.zeros(n)
    t0 = time.perf_counter()
    arm.step(q, qd, tau1, dt=1e-3, n_steps=10_000)
    out["sim10s_ms"] = (time.perf_counter() - t0) * 1e3
    log.info("%-28s fd %7.2f us | M %7.2f us | terms %7.2f us | C %7.2f us | fd/state B=64 "
             "%6.2f us, B=1024 %6.2f us | 10 s @ 1 kHz RK4 %7.1f ms (%5.0fx real time)",
             label, out["fd_1"], out["M_1"], out["terms_1"], out["C_1"], out["fd_64"],
             out["fd_1024"], out["sim10s_ms"], 1e4 / out["sim10s_ms"])
    return out


def energy_drift(arm: SpatialPCC, dt: float) -> float:
    """Relative energy change of the unforced, undamped arm over 1 s with RK4."""
    xd0 = np.array([0.05, 0.5, -0.3, -0.05, 1.0, 0.6, 0.05, -1.0, 0.8])
    e0 = arm.energy(X_SPATIAL, xd0)
    x, xd, _ = arm.step(X_SPATIAL, xd0, np.zeros(9), dt=dt, n_steps=round(1.0 / dt))
    return float(abs(arm.energy(x, xd) - e0) / abs(e0))


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    rng = np.random.default_rng(0)
    bench_model("SpatialPCC (9 DOF, 8 nodes)", SpatialPCC(), X_SPATIAL, rng)
    bench_model("PlanarPCC (6 DOF, closed)", PlanarPCC(), Q_PLANAR, rng)
    bench_model("PlanarPCC (6 DOF, 8 nodes)", PlanarPCC(n_nodes=8), Q_PLANAR, rng)
    spatial = SpatialPCC()
    for dt in (1e-3, 1e-4):
        log.info("SpatialPCC energy drift over 1 s, RK4, dt = %g s: %.2e (relative)", dt,
                 energy_drift(spatial, dt))


if __name__ == "__main__":
    main()
