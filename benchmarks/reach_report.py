"""``resolved_rate_reach`` on ``OctArm/Reach-v0``: failures, time to 1 cm, final tip error and
the smallest clearance, per scenario (planar and ``spatial=True``), 10 seeds, two obstacles,
5 s episodes from rest. Prints the Markdown table of ``envs/README.md`` (Reach, Baseline).
Run: ``python benchmarks/reach_report.py [--seeds N]``.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import octarm_gym  # noqa: F401 - registers the ids
from octarm_gym.baselines import make_baseline

SCENARIOS = {"nominal": {}, "mismatch ±20 %": {"mismatch": True}, "noise 40 dB": {"noise_snr_db": 40.0},
             "pneumatic": {"actuation": "pneumatic"}}


def episode(env: gym.Env, seed: int) -> tuple[bool, np.ndarray, float]:
    """``(terminated, tip errors (T,), min clearance)`` of one episode of the baseline."""
    obs, _ = env.reset(seed=seed)
    policy = make_baseline("resolved_rate_reach", env.unwrapped)
    errors, clearance = [], np.inf
    while True:
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        errors.append(info["tip_error"])
        clearance = min(clearance, info["clearance"])
        if terminated or truncated:
            return terminated, np.asarray(errors), clearance


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    args = parser.parse_args()
    print("| scenario | failures | time to < 1 cm (median / max) | final tip error (median / max) "
          "| min clearance |\n|---|---|---|---|---|")
    for spatial in (False, True):
        for name, kwargs in SCENARIOS.items():
            env = gym.make("OctArm/Reach-v0", episode_seconds=5.0, n_obstacles=2,
                           spatial=spatial, **kwargs)
            fails, reach_t, final, clear = 0, [], [], []
            for seed in range(args.seeds):
                terminated, e, c = episode(env, seed)
                if terminated:
                    fails += 1
                    continue
                reach_t.append((np.argmax(e < 0.01) + 1) * env.unwrapped.control_dt
                               if (e < 0.01).any() else np.nan)
                final.append(e[-1])
                clear.append(c)
            label = ("3-D " if spatial else "") + name
            if not final:
                print(f"| {label} | {fails}/{args.seeds} | - | - | - |")
                continue
            print(f"| {label} | {fails}/{args.seeds} | {np.nanmedian(reach_t):.2f} / "
                  f"{np.nanmax(reach_t):.2f} s | {np.median(final):.1e} / {np.max(final):.1e} m "
                  f"| {np.min(clear):.3f} m |")


if __name__ == "__main__":
    main()
