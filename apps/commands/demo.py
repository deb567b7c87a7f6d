"""``octarm demo``: release the default arm from straight under the constant generalized forces
that hold the shape of thesis (3.24) at t = 0 statically, and print the tip as it swings."""

from __future__ import annotations

import argparse
import math

import numpy as np

from octarm_gym.apps.errors import UsageError

NAME = "demo"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated time [s]")
    parser.add_argument("--every", type=float, default=0.1, help="print interval [s]")


def run(args: argparse.Namespace) -> int:
    from octarm_gym.model.dynamics import PlanarPCC
    from octarm_gym.model.planar_kinematics import planar_tip

    for option, value in (("--seconds", args.seconds), ("--every", args.every)):
        if not (math.isfinite(value) and value > 0):
            raise UsageError(f"{option} must be a finite number > 0, got {value}")
    # damped copy of the default arm, so that the release settles instead of swinging forever
    nominal = PlanarPCC().params
    arm = PlanarPCC(nominal.replace(damping_s=np.full(nominal.n_sections, 20.0),
                                    damping_k=np.full(nominal.n_sections, 0.01)))
    p = arm.params
    q, qd = p.q_rest.copy(), np.zeros(p.n_dof)
    q_hold = np.array([0.35, 1.0, 0.35, 2.0, 0.4, 3.0])  # thesis (3.24) at t = 0
    tau = arm.elastic_forces(q_hold) + arm.gravity(q_hold)  # static equilibrium there
    steps = max(1, round(args.every / 1e-3))
    print(f"{'t [s]':>7} {'X [m]':>9} {'Z [m]':>9}")
    t = 0.0
    while t < args.seconds - 1e-12:
        q, qd, status = arm.step(q, qd, tau, dt=1e-3, n_steps=steps)
        t += steps * 1e-3
        x = planar_tip(q)
        print(f"{t:7.3f} {x[0]:9.4f} {x[1]:9.4f}")
        if status != 0:
            print("simulation diverged")
            return 1
    return 0
