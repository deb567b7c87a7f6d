"""Speed of the OctArm Gym envs against the raw batched physics (numbers, not pass/fail).

For every task (and the pneumatic / noisy variants) prints env steps per second for one env
(``gymnasium.make``, with Gymnasium's default wrappers, and ``.unwrapped``) and for vector envs
of 16 and 256 sub-envs (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``),
next to the raw physics: :meth:`PlanarPCC.step` on the same batch with the same substeps.
``overhead = env time / physics time - 1`` (target: < 30 % for the torque-actuated tasks).
Timings are the best of ``--repeat`` interleaved rounds (the machine may be shared).
Also measures ``render()`` frames per second at 320x320 (target >= 30).

Run: ``python benchmarks/bench_envs.py [--quick]``.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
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


def _time(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def _single_env_stepper(env):
    """Reset ``env`` (seed 0) and return a zero-action step that resets at episode ends."""
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)

    def step():
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset()
    return step


def bench_case(env_id: str, kwargs: dict, batch: int, n_steps: int, repeat: int
               ) -> tuple[float, float | None]:
    """``(seconds per env step, seconds per raw physics call or None)`` for one batch size."""
    if batch == 1:
        env = gym.make(env_id, **kwargs)
        step = _single_env_stepper(env)
    else:
        env = gym.make_vec(env_id, num_envs=batch, vectorization_mode="vector_entry_point",
                           **kwargs)
        env.reset(seed=0)
        action = np.zeros(env.action_space.shape, dtype=np.float32)

        def step():
            env.step(action)
    core = env.unwrapped._core
    model = core.nominal_model
    phys = None
    if model is not None:
        q, qd = core.q.copy(), core.qd.copy()
        tau = np.zeros_like(q)
        n_sub = core.n_substeps

        def phys():
            model.step(q, qd, tau, core.physics_dt, n_sub)
    step()
    if phys is not None:
        phys()
    t_env, t_phys = np.inf, np.inf
    for _ in range(repeat):
        t_env = min(t_env, _time(step, n_steps))
        if phys is not None:
            t_phys = min(t_phys, _time(phys, n_steps))
    env.close()
    return t_env, (t_phys if phys is not None else None)


def bench_unwrapped(env_id: str, kwargs: dict, n_steps: int, repeat: int) -> float:
    step = _single_env_stepper(gym.make(env_id, **kwargs).unwrapped)
    step()
    return min(_time(step, n_steps) for _ in range(repeat))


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


def print_case(env_id: str, kwargs: dict, n1: int, repeat: int) -> None:
    """One table row per batch size 1, 16, 256 (and the unwrapped single env for ``{}``)."""
    label = env_id.split("/")[1] + (" " + ",".join(f"{k}={v}" for k, v in kwargs.items())
                                    if kwargs else "")
    for batch in (1, 16, 256):
        n = n1 if batch == 1 else max(3, n1 * 4 // batch)
        t_env, t_phys = bench_case(env_id, kwargs, batch, n, repeat)
        sps = batch / t_env
        if t_phys is None:
            print(f"{label:58s} {batch:4d} {sps:12.0f} {'-':>10s} {'-':>9s}")
        else:
            print(f"{label:58s} {batch:4d} {sps:12.0f} {batch / t_phys:10.0f} "
                  f"{100 * (t_env / t_phys - 1):8.0f}%")
    if not kwargs:
        t_u = bench_unwrapped(env_id, kwargs, n1, repeat)
        print(f"{label + ' (unwrapped)':58s} {1:4d} {1 / t_u:12.0f}   ({1e6 * t_u:.0f} us per step)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    repeat = 2 if args.quick else args.repeat
    n1 = 100 if args.quick else 300
    print("env steps/s at 100 Hz control (10 RK4 substeps of 1 ms per step); "
          "physics = PlanarPCC.step on the same batch")
    print(f"{'case':58s} {'B':>4s} {'env steps/s':>12s} {'physics/s':>10s} {'overhead':>9s}")
    for env_id, kwargs in CASES:
        print_case(env_id, kwargs, n1, repeat)
    print()
    print("render_mode='rgb_array', 320x320, frames/s (step + render):")
    for env_id, kwargs in (("OctArm/ConfigTracking-v0", {}), ("OctArm/SelfMotion-v0", {}),
                           ("OctArm/SelfMotion-v0", {"level": "dynamic"}),
                           ("OctArm/Teleop-v0", {})):
        label = env_id.split("/")[1] + (" " + ",".join(f"{k}={v}" for k, v in kwargs.items())
                                        if kwargs else "")
        print(f"{label:58s} {bench_render(env_id, kwargs, 30 if args.quick else 100):8.1f}")


if __name__ == "__main__":
    main()
