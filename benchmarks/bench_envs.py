"""Speed of the OctArm Gym envs against the raw batched physics (numbers, not pass/fail).

For every task (and the pneumatic / noisy variants) prints env steps per second for one env
(``gymnasium.make``, with Gymnasium's default wrappers, and ``.unwrapped``) and for vector envs
of 16 and 256 sub-envs (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``),
next to the raw physics: :meth:`PlanarPCC.step` on the same batch with the same substeps.
``overhead = env time / physics time - 1``. The planar dynamic envs integrate a control period
in one compiled call (``octarm_gym.model.control_period``); the ``python period`` rows time
the same env in the same process with that call replaced by the Python path it replaced
(``PlanarPCC.step`` from Python; pneumatic: allocation, lag and one ``PlanarPCC.step`` per
physics step), and ``new/old`` is the ratio of the two. The machine (``uname -m``, cores,
numba threads, load average before and after) is printed first and the targets of the speed
table are stated met or MISSED at the end.

Every number is the best of ``--repeat`` interleaved rounds (the machine may be shared), each
round long enough (``--min-seconds``, at least 3 steps) for the 3 significant digits printed.
Also measures ``render()`` frames per second at 320x320 (target >= 30).

Run: ``python benchmarks/bench_envs.py [--quick]``.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
from collections.abc import Callable

import gymnasium as gym
import numba
import numpy as np

import octarm_gym  # noqa: F401 - registers the ids

CASES = [
    ("OctArm/ConfigTracking-v0", {}),
    ("OctArm/SelfMotion-v0", {"level": "dynamic"}),
    ("OctArm/Teleop-v0", {}),
    ("OctArm/ConfigTracking-v0", {"noise_snr_db": 40.0, "obs_delay_steps": 2}),
    ("OctArm/ConfigTracking-v0", {"actuation": "pneumatic"}),
    ("OctArm/ConfigTracking-v0", {"mismatch": True}),
    ("OctArm/SelfMotion-v0", {"level": "kinematic"}),
]


PNEUMATIC = ("OctArm/ConfigTracking-v0", {"actuation": "pneumatic"})
TARGETS = [  # (label, case, batch, kind, bound): the speed table's rows of the env step
    ("pneumatic ConfigTracking, one env, steps/s", PNEUMATIC, 1, "sps", 8000.0),
    ("pneumatic ConfigTracking, 256 envs, sub-env steps/s", PNEUMATIC, 256, "sps", 100000.0),
    ("ConfigTracking one env step over PlanarPCC.step, %", ("OctArm/ConfigTracking-v0", {}), 1,
     "overhead", 20.0),
]


def _sig(x: float, digits: int = 3) -> str:
    """``x`` rounded to ``digits`` significant digits, without exponent."""
    if not math.isfinite(x) or x == 0:
        return f"{x:.0f}"
    keep = digits - 1 - math.floor(math.log10(abs(x)))
    return f"{round(x, keep):.{max(0, keep)}f}"


def _calibrate(fn: Callable[[], object], min_seconds: float) -> int:
    """Calls of ``fn`` that last about ``min_seconds`` (at least 3)."""
    t0 = time.perf_counter()
    fn()
    one = max(time.perf_counter() - t0, 1e-7)
    return max(3, math.ceil(min_seconds / one))


def _time(fn: Callable[[], object], n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def best_of(fns: dict[str, Callable[[], object] | None], repeat: int, min_seconds: float
            ) -> dict[str, float]:
    """Best seconds per call of each function, ``repeat`` interleaved rounds of ``min_seconds``."""
    live = {k: f for k, f in fns.items() if f is not None}
    counts = {k: _calibrate(f, min_seconds) for k, f in live.items()}
    best = {k: math.inf for k in live}
    for _ in range(repeat):
        for k, f in live.items():
            best[k] = min(best[k], _time(f, counts[k]))
    return best


def _single_env_stepper(env):
    """Reset ``env`` (seed 0) and return a zero-action step that resets at episode ends."""
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)

    def step():
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset()
    return step


def _env_stepper(env_id: str, kwargs: dict, batch: int, python_period: bool = False):
    """``(env, zero-action step)`` of one env (``batch == 1``, ``gymnasium.make``) or a vector
    env; ``python_period``: with the compiled control period replaced by the Python path."""
    if batch == 1:
        env = gym.make(env_id, **kwargs)
    else:
        env = gym.make_vec(env_id, num_envs=batch, vectorization_mode="vector_entry_point",
                           **kwargs)
    if python_period:
        env.unwrapped._core.control_period = None
    if batch == 1:
        return env, _single_env_stepper(env)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    return env, lambda: env.step(action)


def bench_case(env_id: str, kwargs: dict, batch: int, repeat: int, min_seconds: float
               ) -> dict[str, float]:
    """Seconds per step: ``env``, ``physics`` (raw :meth:`PlanarPCC.step`, if the env has a
    planar dynamic model) and ``python`` (the env with the Python control period, if the env
    has a compiled one), measured in interleaved rounds."""
    env, step = _env_stepper(env_id, kwargs, batch)
    core = env.unwrapped._core
    fns: dict[str, Callable[[], object] | None] = {"env": step, "physics": None, "python": None}
    if core.nominal_model is not None:
        q, qd = core.q.copy(), core.qd.copy()
        tau = np.zeros_like(q)
        model, n_sub, dt = core.nominal_model, core.n_substeps, core.physics_dt
        fns["physics"] = lambda: model.step(q, qd, tau, dt, n_sub)
    old = None
    if getattr(core, "control_period", None) is not None:
        old, fns["python"] = _env_stepper(env_id, kwargs, batch, python_period=True)
    out = best_of(fns, repeat, min_seconds)
    env.close()
    if old is not None:
        old.close()
    return out


def print_case(env_id: str, kwargs: dict, repeat: int, min_seconds: float,
               results: dict) -> None:
    """One table row per batch size 1, 16, 256 (and the unwrapped single env for ``{}``); the
    results are kept in ``results[(env_id, kwargs, batch)]`` for the targets."""
    label = env_id.split("/")[1] + (" " + ",".join(f"{k}={v}" for k, v in kwargs.items())
                                    if kwargs else "")
    for batch in (1, 16, 256):
        t = bench_case(env_id, kwargs, batch, repeat, min_seconds)
        results[(env_id, repr(kwargs), batch)] = t
        sps = _sig(batch / t["env"])
        if "physics" not in t:
            print(f"{label:58s} {batch:4d} {sps:>12s} {'-':>10s} {'-':>9s}")
        else:
            print(f"{label:58s} {batch:4d} {sps:>12s} {_sig(batch / t['physics']):>10s} "
                  f"{_sig(100 * (t['env'] / t['physics'] - 1)):>8s}%")
        if "python" in t:
            print(f"{'  python period (old)':58s} {batch:4d} {_sig(batch / t['python']):>12s} "
                  f"{'':10s} {'':9s} new/old {_sig(t['python'] / t['env'])}x")
    if not kwargs:
        t_u = bench_unwrapped(env_id, kwargs, repeat, min_seconds)
        print(f"{label + ' (unwrapped)':58s} {1:4d} {_sig(1 / t_u):>12s}   "
              f"({_sig(1e6 * t_u)} us per step)")


def bench_unwrapped(env_id: str, kwargs: dict, repeat: int, min_seconds: float) -> float:
    step = _single_env_stepper(gym.make(env_id, **kwargs).unwrapped)
    return best_of({"env": step}, repeat, min_seconds)["env"]


def bench_render(env_id: str, kwargs: dict, n_frames: int) -> float:
    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    frame = env.render()
    assert frame.shape == (320, 320, 3), frame.shape
    t0 = time.perf_counter()
    for _ in range(n_frames):
        env.step(action)
        env.render()
    fps = n_frames / (time.perf_counter() - t0)
    env.close()
    return fps


def machine() -> str:
    return (f"machine: {platform.machine()} ({platform.system()}), {os.cpu_count()} cores, "
            f"numba threads {numba.get_num_threads()}, python {platform.python_version()}, "
            f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


def print_targets(results: dict) -> None:
    print("targets (speed table):")
    for label, (env_id, kwargs), batch, kind, bound in TARGETS:
        t = results.get((env_id, repr(kwargs), batch))
        if t is None:
            continue
        if kind == "sps":
            value, met = batch / t["env"], batch / t["env"] >= bound
            text = f"{_sig(value)} (target >= {bound:.0f})"
        else:
            value = 100 * (t["env"] / t["physics"] - 1)
            met = value <= bound
            text = f"{_sig(value)} % (target <= {bound:.0f} %)"
        print(f"  {label:58s} {text:32s} {'met' if met else 'MISSED'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter rounds, fewer repeats")
    parser.add_argument("--repeat", type=int, default=None, help="rounds (default 5, quick 3)")
    parser.add_argument("--min-seconds", type=float, default=None,
                        help="least duration of one round [s] (default 0.5, quick 0.1)")
    parser.add_argument("--only", choices=("targets",), default=None,
                        help="targets: only the cases of the speed table's targets")
    args = parser.parse_args()
    repeat = args.repeat or (3 if args.quick else 5)
    min_seconds = args.min_seconds or (0.1 if args.quick else 0.5)
    print(machine())
    print("env steps/s at 100 Hz control (10 RK4 substeps of 1 ms per step); "
          "physics = PlanarPCC.step on the same batch")
    print(f"{'case':58s} {'B':>4s} {'env steps/s':>12s} {'physics/s':>10s} {'overhead':>9s}")
    results: dict = {}
    cases = CASES if args.only is None else [("OctArm/ConfigTracking-v0", {}), PNEUMATIC]
    for env_id, kwargs in cases:
        print_case(env_id, kwargs, repeat, min_seconds, results)
    print_targets(results)
    if args.only is None:
        print()
        print("render_mode='rgb_array', 320x320, frames/s (step + render):")
        for env_id, kwargs in (("OctArm/ConfigTracking-v0", {}), ("OctArm/SelfMotion-v0", {}),
                               ("OctArm/SelfMotion-v0", {"level": "dynamic"}),
                               ("OctArm/Teleop-v0", {})):
            label = env_id.split("/")[1] + (" " + ",".join(f"{k}={v}" for k, v in kwargs.items())
                                            if kwargs else "")
            fps = bench_render(env_id, kwargs, 30 if args.quick else 100)
            print(f"{label:58s} {_sig(fps):>8s}")
    print(machine().replace("machine:", "after:"))


if __name__ == "__main__":
    main()
