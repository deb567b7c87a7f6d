"""Speed of the planar 3-section PCC model, the README's speed table (numbers, not pass/fail).

Runs the same measurements, in one process, on the Gauss-Legendre quadrature kernel (the
reference kernel, ``PlanarPCC(n_nodes=8)``, the default before the closed-form kernel) and on
the closed-form kernel (the default, ``PlanarPCC()``), and prints them side by side:

- ``forward_dynamics`` for one state ``(6,)`` through the public API [us per call];
- ``forward_dynamics`` per state at batch 1024 on one core [us per state];
- 256 arms, RK4 at 1 kHz, all cores (numba threads) [physics steps per second];
- one ``ConfigTracking-v0`` env (100 Hz control, 10 RK4 substeps of 1 ms), zero actions,
  ``.unwrapped`` [real-time factor including the env], and its overhead over the raw physics
  (``PlanarPCC.step`` with the same substeps on one state).

Timings are the best of ``--repeat`` rounds. Run: ``python benchmarks/bench_dynamics.py``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable

import numba
import numpy as np

from octarm_gym.model.dynamics import PlanarPCC

Q1 = np.array([0.35, 1.0, 0.35, 2.0, 0.4, 3.0])


def best_time(fn: Callable[[], object], repeat: int, number: int) -> float:
    """Best mean seconds per call over ``repeat`` rounds of ``number`` calls (after a warm-up)."""
    fn()
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def one_state_us(arm: PlanarPCC, repeat: int) -> float:
    qd, tau = np.random.default_rng(0).normal(size=6), np.zeros(6)
    return best_time(lambda: arm.forward_dynamics(Q1, qd, tau), repeat, 3000) * 1e6


def batch_us_per_state(arm: PlanarPCC, repeat: int, batch: int = 1024) -> float:
    rng = np.random.default_rng(1)
    Q = Q1 + 0.01 * rng.normal(size=(batch, 6))
    QD, TAU = rng.normal(size=(batch, 6)), np.zeros((batch, 6))
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        t = best_time(lambda: arm.forward_dynamics(Q, QD, TAU), repeat, 20)
    finally:
        numba.set_num_threads(threads)
    return t / batch * 1e6


def arms_steps_per_s(arm: PlanarPCC, repeat: int, batch: int = 256, n_steps: int = 200) -> float:
    Q = Q1 + 0.01 * np.random.default_rng(2).normal(size=(batch, 6))
    Z = np.zeros((batch, 6))
    t = best_time(lambda: arm.step(Q, Z, Z, dt=1e-3, n_steps=n_steps), repeat, 1)
    return batch * n_steps / t


def env_real_time(arm: PlanarPCC, repeat: int, n: int = 500) -> tuple[float, float]:
    """(real-time factor of one ConfigTracking env, overhead over the raw physics)."""
    import gymnasium as gym

    import octarm_gym  # noqa: F401 - registers the ids

    env = gym.make("OctArm/ConfigTracking-v0").unwrapped  # its plant: PlanarPCC() (closed form)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    control_dt = 0.01

    def steps() -> None:
        for _ in range(n):
            _, _, term, trunc, _ = env.step(action)
            if term or trunc:
                env.reset()

    t_env = best_time(steps, repeat, 1) / n
    q, qd, tau = Q1.copy(), np.zeros(6), np.zeros(6)
    t_phys = best_time(lambda: arm.step(q, qd, tau, dt=1e-3, n_steps=10), repeat, n)
    return control_dt / t_env, t_env / t_phys - 1.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, numba threads "
          f"{numba.get_num_threads()}, python {platform.python_version()}")
    kernels = {"quadrature (8 nodes)": PlanarPCC(n_nodes=8), "closed form": PlanarPCC()}
    rows = [
        ("forward_dynamics, one state, public API [us]", one_state_us, "<= 3"),
        ("per state at batch 1024, one core [us]", batch_us_per_state, "<= 0.5"),
        ("256 arms, RK4 at 1 kHz, all cores [steps/s]", arms_steps_per_s, ">= 1,000,000"),
    ]
    print(f"{'measurement':48s} " + " ".join(f"{k:>22s}" for k in kernels) + f" {'target':>14s}")
    for label, fn, target in rows:
        vals = [fn(arm, args.repeat) for arm in kernels.values()]
        print(f"{label:48s} " + " ".join(f"{v:22,.3f}" if v < 100 else f"{v:22,.0f}"
                                         for v in vals) + f" {target:>14s}")
    print("one ConfigTracking-v0 env (closed-form kernel, the default):")
    rtf, overhead = env_real_time(kernels["closed form"], args.repeat)
    print(f"  real-time factor incl. the env: {rtf:8.0f}x   (target >= 100x)")
    print(f"  overhead over the raw physics:  {overhead * 100:8.0f} %  (target <= 20 %)")


if __name__ == "__main__":
    main()
