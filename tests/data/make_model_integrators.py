"""Writes ``model_integrators.npz``: outputs of every model's integrators and forward dynamics
on fixed random states, the reference that ``tests/test_model_properties.py`` holds the
integrators to (bitwise or 1e-14 relative). Made once with the code before the integrators were
merged into one; run again only on purpose: ``python tests/data/make_model_integrators.py``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from octarm_gym.model.appendix_d import AppendixDModel
from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.model.params import default_params
from octarm_gym.model.spatial_dynamics import SpatialPCC

OUT = Path(__file__).with_name("model_integrators.npz")
N_STEPS, DT = 25, 1e-3


def models() -> dict[str, object]:
    """The models of the fixture, by name (``tests/test_model_properties.py`` builds the same)."""
    p = default_params()
    rot = p.replace(radius=[0.05, 0.04, 0.03], gravity=[0.0, -9.81])
    return {"closed_form": PlanarPCC(rot), "quadrature": PlanarPCC(rot, n_nodes=8),
            "spatial": SpatialPCC(rot, gravity=np.array([1.0, -2.0, -9.81]), n_nodes=8),
            "appendix_d": AppendixDModel(p, g=9.81, require_pd=False)}


def inputs(model: object, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """12 random states and torques, then 3 failing rows: a NaN velocity, a negative length
    (degenerate), a huge torque (diverges)."""
    n = model.n_dof
    per = n // 3
    rest = np.tile(np.r_[0.36, [1.5] * (per - 1)], 3)
    Q = rest + rng.uniform(-0.05, 0.05, (15, n)) * np.tile(np.r_[1.0, [20.0] * (per - 1)], 3)
    QD = 0.3 * rng.normal(size=(15, n))
    TAU = 0.5 * rng.normal(size=(15, n))
    QD[12, 1] = np.nan
    Q[13, 0] = -0.05
    TAU[14] = 1e250
    return Q, QD, TAU


def main() -> None:
    rng = np.random.default_rng(20261220)
    out = {}
    for name, model in models().items():
        Q, QD, TAU = inputs(model, rng)
        out[f"{name}/Q"], out[f"{name}/QD"], out[f"{name}/TAU"] = Q, QD, TAU
        ok = slice(0, 12)
        out[f"{name}/qdd"] = model.forward_dynamics(Q[ok], QD[ok], TAU[ok])
        for method in ("rk4", "semi_implicit_euler"):
            q, qd, st = model.step(Q, QD, TAU, dt=DT, n_steps=N_STEPS, method=method)
            out[f"{name}/{method}/q"], out[f"{name}/{method}/qd"], out[f"{name}/{method}/status"] = q, qd, st
            if isinstance(model, PlanarPCC):
                loads = rng.normal(size=(15, 7, 3, 2))
                out[f"{name}/{method}/loads"] = loads
                q, qd, st, app = model.step_loaded(Q, QD, loads, dt=DT, method=method, tau=TAU)
                for key, val in zip(("q", "qd", "status", "applied"), (q, qd, st, app)):
                    out[f"{name}/{method}/loaded_{key}"] = val
    np.savez_compressed(OUT, **out)
    print(f"wrote {OUT} ({OUT.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
