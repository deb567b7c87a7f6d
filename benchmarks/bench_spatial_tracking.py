"""Speed of ``OctArm/SpatialTracking-v0`` and of its model (numbers, not pass/fail).

Prints, for ``uname -m`` of this machine: ``SpatialPCC`` (9 DOF) next to ``PlanarPCC`` (6 DOF)
per call and per state in batches (:func:`bench_spatial.bench_model`), then env steps per
second of SpatialTracking (torque, pneumatic, mismatch) and of SelfMotion's ``dynamic_3d``
level for 1, 16 and 256 sub-envs against the
raw ``SpatialPCC.step`` on the same batch (:func:`bench_envs.print_case`), next to
ConfigTracking, and the ``rgb_array`` frame rate of its 3-D view.

Run: ``python benchmarks/bench_spatial_tracking.py [--quick]``.
"""

from __future__ import annotations

import argparse
import logging
import platform

import numpy as np
from bench_envs import bench_render, print_case
from bench_spatial import Q_PLANAR, X_SPATIAL, bench_model

from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.model.spatial_dynamics import SpatialPCC

CASES = [
    ("OctArm/ConfigTracking-v0", {}),
    ("OctArm/SpatialTracking-v0", {}),
    ("OctArm/SpatialTracking-v0", {"actuation": "pneumatic"}),
    ("OctArm/SpatialTracking-v0", {"mismatch": True}),
    ("OctArm/SelfMotion-v0", {"level": "dynamic_3d"}),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    repeat, n1 = (2, 100) if args.quick else (5, 300)
    print(f"machine: {platform.machine()} ({platform.system()})")
    rng = np.random.default_rng(0)
    bench_model("SpatialPCC (9 DOF, 8 nodes)", SpatialPCC(), X_SPATIAL, rng)
    bench_model("PlanarPCC (6 DOF, closed)", PlanarPCC(), Q_PLANAR, rng)
    print("env steps/s at 100 Hz control (10 RK4 substeps of 1 ms); physics = the model's "
          "step on the same batch")
    print(f"{'case':58s} {'B':>4s} {'env steps/s':>12s} {'physics/s':>10s} {'overhead':>9s}")
    for env_id, kwargs in CASES:
        print_case(env_id, kwargs, n1, repeat)
    fps = bench_render("OctArm/SpatialTracking-v0", {}, 30 if args.quick else 100)
    print(f"SpatialTracking render_mode='rgb_array' 320x320 (step + render): {fps:.1f} frames/s")


if __name__ == "__main__":
    main()
