"""Speed of the planar 3-section PCC model (numbers, not pass/fail).

Prints microseconds per ``forward_dynamics`` call for one state, per state in batches of
1, 64 and 1024, and the real-time factor of a 10 s simulation at 1 kHz with RK4.
Run: ``python benchmarks/bench_dynamics.py`` (single-threaded numba kernels).
"""

from __future__ import annotations

import time

import numpy as np

from octarm_gym.model.dynamics import PlanarPCC


def best_time(fn, repeat: int = 5, number: int = 200) -> float:
    """Best mean seconds per call over ``repeat`` rounds of ``number`` calls."""
    fn()
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def main() -> None:
    arm = PlanarPCC()
    rng = np.random.default_rng(0)
    q1 = np.array([0.35, 1.0, 0.35, 2.0, 0.4, 3.0])
    qd1 = rng.normal(size=6)
    tau1 = np.zeros(6)
    print(f"model: {arm!r}")
    t = best_time(lambda: arm.forward_dynamics(q1, qd1, tau1), number=2000)
    print(f"forward_dynamics, one state (shape (6,)):     {t * 1e6:8.2f} us/call")
    for B in (1, 64, 1024):
        Q = q1 + 0.01 * rng.normal(size=(B, 6))
        QD = rng.normal(size=(B, 6))
        TAU = np.zeros((B, 6))
        number = max(20, 20000 // B)
        t = best_time(lambda Q=Q, QD=QD, TAU=TAU: arm.forward_dynamics(Q, QD, TAU), number=number)
        print(f"forward_dynamics, batch {B:5d}:               {t / B * 1e6:8.3f} us/state")
    t = best_time(lambda: arm.mass_matrix(q1), number=2000)
    print(f"mass_matrix, one state:                       {t * 1e6:8.2f} us/call")
    # 10 s at 1 kHz with RK4, one fused call and step-by-step from Python
    for label, chunk in (("fused (one call)", 10_000), ("env-like, 10 steps/call", 10)):
        q, qd = q1.copy(), np.zeros(6)
        t0 = time.perf_counter()
        for _ in range(10_000 // chunk):
            q, qd, _ = arm.step(q, qd, tau1, dt=1e-3, n_steps=chunk)
        wall = time.perf_counter() - t0
        print(f"10 s at 1 kHz, RK4, {label:24s} {wall * 1e3:8.1f} ms wall = {10.0 / wall:7.0f}x real time")
    B = 256
    Q = q1 + 0.01 * rng.normal(size=(B, 6))
    t0 = time.perf_counter()
    arm.step(Q, np.zeros((B, 6)), np.zeros((B, 6)), dt=1e-3, n_steps=1000)
    wall = time.perf_counter() - t0
    print(f"1 s at 1 kHz, RK4, batch {B}:                 {wall * 1e3:8.1f} ms wall = "
          f"{B * 1.0 / wall:7.0f} arm-seconds per second")


if __name__ == "__main__":
    main()
