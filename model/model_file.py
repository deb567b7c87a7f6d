"""Model files: the layout of ``configs/model/octarm.yaml``, optionally with a ``pneumatic:``
block of actuator constants (what ``octarm identify`` writes).

The block may hold the task's actuator entries (``radius``, ``area``, ``p_max``,
``p_bias``, ``time_constant``: they replace the task's ``pneumatic`` values in an env built
with ``params=FILE``) and ``regulator_gain`` per section (the rig's regulators' pressure per
volt relative to their calibration: it applies to the hardware chain, not the simulator).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from octarm_gym.config import check_keys, load_yaml
from octarm_gym.model.params import PlanarParams

PNEUMATIC_KEYS = ("radius", "area", "p_max", "p_bias", "time_constant", "regulator_gain")


def load_model_file(path: str | Path) -> tuple[PlanarParams, dict[str, Any]]:
    """A model YAML (the layout of ``configs/model/octarm.yaml``, optionally with a
    ``pneumatic:`` block of :data:`PNEUMATIC_KEYS`): its parameters and that block."""
    data = load_yaml(path)
    pneumatic = data.pop("pneumatic", None) or {}
    if not isinstance(pneumatic, dict):
        raise ValueError(f"{path}: 'pneumatic' must be a mapping")
    check_keys(pneumatic, PNEUMATIC_KEYS, f"{path}: pneumatic")
    params = PlanarParams.from_dict(data, where=str(path))
    gain = pneumatic.get("regulator_gain")
    if gain is not None:
        g = np.broadcast_to(np.asarray(gain, float), (params.n_sections,))
        if not np.all(np.isfinite(g) & (g > 0)):
            raise ValueError(f"{path}: pneumatic.regulator_gain must be > 0, got {gain!r}")
    return params, pneumatic


__all__ = ["PNEUMATIC_KEYS", "load_model_file"]
