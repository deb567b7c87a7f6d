"""Render one frame per task (``render_mode="rgb_array"``, 320x320) into ``docs/img/``.

The arm holds its initial shape statically (generalized forces = the nominal model's elastic
forces, through the observation) for a short while so the frame shows the task's scene:
the arm, its target and, for tracking/self-motion, the dashed desired/goal shape.
Run: ``python benchmarks/render_frames.py [--out docs/img]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import matplotlib.image as mpimg
import numpy as np

import octarm_gym  # noqa: F401 - registers the ids

FRAMES = [
    ("config_tracking.png", "OctArm/ConfigTracking-v0", {"trajectory": "thesis_sim"}, 0.3),
    ("self_motion_kinematic.png", "OctArm/SelfMotion-v0", {"mode": "general", "init": "thesis"},
     0.0),
    ("self_motion_dynamic.png", "OctArm/SelfMotion-v0", {"level": "dynamic"}, 0.3),
    ("teleop.png", "OctArm/Teleop-v0", {}, 0.5),
    ("spatial_tracking.png", "OctArm/SpatialTracking-v0", {"trajectory": "whirl"}, 0.5),
    ("reach.png", "OctArm/Reach-v0", {"n_obstacles": 2}, 0.0),
    ("reach_3d.png", "OctArm/Reach-v0", {"n_obstacles": 2, "spatial": True}, 0.0),
]


def hold_action(env: gym.Env, obs: np.ndarray) -> np.ndarray:
    """Static holding forces of the measured shape, in action units (zero if kinematic)."""
    u = env.unwrapped
    if u.nominal_model is None:
        return np.zeros(env.action_space.shape, np.float32)
    q = obs[u.obs_slices["q"]]
    tau = u.nominal_model.elastic_forces(q) + u.nominal_model.gravity(q)
    return np.clip(tau / u.action_scale, -1, 1).astype(np.float32)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "docs/img")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name, env_id, kwargs, seconds in FRAMES:
        env = gym.make(env_id, render_mode="rgb_array", **kwargs)
        obs, _ = env.reset(seed=0)
        for _ in range(int(round(seconds / env.unwrapped.control_dt))):
            obs, *_ = env.step(hold_action(env, obs))
        frame = env.render()
        mpimg.imsave(args.out / name, frame)
        print(f"wrote {args.out / name} {frame.shape}")
        env.close()


if __name__ == "__main__":
    main()
