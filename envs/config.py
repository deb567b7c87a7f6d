"""Task configuration: YAML defaults under ``configs/tasks/`` merged with constructor kwargs.

Every env reads ``configs/tasks/common.yaml`` and its task file (the ``yaml`` of its row in
:mod:`octarm_gym.envs.tasks`); the ``config=`` kwarg (a mapping or a YAML path) and
the named kwargs override them, in that order. Everything is validated here, at
construction, with a ``ValueError`` that names the field and the allowed values.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from octarm_gym.config import check_positive, load_yaml
from octarm_gym.envs.tasks import FAMILIES, TASK_SPECS
from octarm_gym.model.model_file import load_model_file
from octarm_gym.model.params import SECTION_FIELDS, PlanarParams, default_params

TASK_FILES = {s.family: s.yaml for s in TASK_SPECS}  # family -> its defaults (the task table)
TASKS: tuple[str, ...] = FAMILIES  # the task families (env.unwrapped.task)
COMMON_FILE = "tasks/common.yaml"
ACTUATIONS = ("torque", "pneumatic")
# the planar dynamic model of the plant and of nominal_model: "pcc" (PlanarPCC, docs/MODEL.md 3) or
# "appendix_d" (the thesis's printed Appendix D model, docs/MODEL.md 4; undefined near k = 0)
MODELS = ("pcc", "appendix_d")
RENDER_MODES = (None, "rgb_array", "human")
# PlanarParams fields a mismatch range or a plant scale may multiply
SCALABLE_FIELDS = ("mass", "s0", "ke", "kb", "damping_s", "damping_k", "radius")
# actuator factors a mismatch range may draw (actuation="pneumatic" only): the pressure lag's
# time constant and the regulators' force gain (commanded pressure per requested pressure)
ACTUATOR_FIELDS = ("force_gain", "time_constant")
# kwargs every task accepts (INTERFACES.md); the tasks add their own
COMMON_KWARGS = ("episode_seconds", "control_hz", "trajectory", "mismatch", "plant_scale",
                 "noise_snr_db", "obs_delay_steps", "actuation", "gravity", "render_mode",
                 "params", "config", "model")


def deep_merge(base: dict[str, Any], override: Mapping[str, Any], where: str,
               free_keys: tuple[str, ...] = ()) -> dict[str, Any]:
    """``base`` updated recursively by ``override``; unknown keys raise a ValueError.

    Keys listed in ``free_keys`` hold free-form mappings and are replaced, not merged.
    """
    out = copy.deepcopy(base)
    for key, value in override.items():
        if key not in out:
            raise ValueError(f"{where}: unknown key {key!r}; allowed keys are {sorted(out)}")
        if isinstance(out[key], dict) and isinstance(value, Mapping) and key not in free_keys:
            out[key] = deep_merge(out[key], value, f"{where}.{key}")
        else:
            out[key] = copy.deepcopy(value)
    return out


def load_task_config(task: str, config: Mapping[str, Any] | str | Path | None = None,
                     params: Any = None) -> dict[str, Any]:
    """Merged defaults of ``task`` (common + task file), then the ``pneumatic:`` block of a
    model file ``params`` (an identified model: its actuator constants; its
    ``regulator_gain`` is the rig's, see ``hardware/README.md``), overridden by ``config``."""
    if task not in TASK_FILES:
        raise ValueError(f"task must be one of {sorted(TASK_FILES)}, got {task!r}")
    cfg = load_yaml(COMMON_FILE)
    cfg.update(load_yaml(TASK_FILES[task]))
    if isinstance(params, (str, Path)) and "pneumatic" in cfg:
        block = load_model_file(params)[1]
        cfg["pneumatic"].update({k: v for k, v in block.items() if k != "regulator_gain"})
    if config is not None:
        if isinstance(config, (str, Path)):
            config = load_yaml(config)
        if not isinstance(config, Mapping):
            raise ValueError(f"config must be a mapping or a YAML path, got {type(config).__name__}")
        cfg = deep_merge(cfg, config, "config", free_keys=("mismatch_default",))
    return cfg


def check_termination_penalty(value: Any, max_steps: int) -> float:
    """``"auto"`` -> ``max_steps`` (the largest return an episode of bounded per-step reward in
    (0, 1] can earn), else a finite number >= 0."""
    if value == "auto":
        return float(max_steps)
    try:
        out = float(value)
    except (TypeError, ValueError):
        out = float("nan")
    if isinstance(value, bool) or not (math.isfinite(out) and out >= 0):
        raise ValueError(f"termination_penalty must be 'auto' or a number >= 0, got {value!r}")
    return out


def check_unknown_kwargs(unknown: Mapping[str, Any], allowed: tuple[str, ...], env_id: str) -> None:
    if unknown:
        raise ValueError(f"{env_id}: unknown keyword argument(s) {sorted(unknown)}; "
                         f"allowed: {sorted(allowed)}")


def check_choice(name: str, value: Any, allowed: tuple[Any, ...] | list[Any]) -> Any:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {list(allowed)}, got {value!r}")
    return value


def check_control_hz(value: Any, physics_dt: float) -> tuple[int, int]:
    """``(control_hz, physics steps per control step)``; the rate must divide 1/physics_dt."""
    rate = round(1.0 / physics_dt)
    divisors = [d for d in range(rate, 0, -1) if rate % d == 0]
    try:
        hz = int(value)
    except (TypeError, ValueError):
        hz = -1
    if isinstance(value, bool) or hz != value or hz not in divisors:
        raise ValueError(f"control_hz must be a divisor of the physics rate {rate} Hz, e.g. "
                         f"{divisors[:12]}, got {value!r}")
    return hz, rate // hz


def check_int_nonneg(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
    return int(value)


def check_snr(value: Any) -> float | None:
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"noise_snr_db must be None or a finite number of dB, got {value!r}") from None
    if isinstance(value, bool) or not np.isfinite(v):
        raise ValueError(f"noise_snr_db must be None or a finite number of dB, got {value!r}")
    return v


def check_gravity(value: Any, magnitude: float) -> np.ndarray:
    """``False``/``None``: zero (on a table); ``True``: hanging, ``g`` along the base tangent +Z
    (the arm hangs from its base and points down); or an explicit ``(gX, gZ)``."""
    if value is None or value is False:
        return np.zeros(2)
    if value is True:
        return np.array([0.0, float(magnitude)])
    try:
        g = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        g = np.zeros(0)
    if g.shape != (2,) or not np.all(np.isfinite(g)):
        raise ValueError(f"gravity must be a bool or a pair (gX, gZ) in m/s^2, got {value!r}")
    return g


def check_nominal_params(value: Any) -> PlanarParams:
    if value is None:
        return default_params()
    if isinstance(value, PlanarParams):
        return value
    if isinstance(value, (str, Path)):
        return load_model_file(value)[0]
    raise ValueError(f"params must be None, a PlanarParams or a model YAML path, got "
                     f"{type(value).__name__}")


def _factor(name: str, value: Any, n: int) -> np.ndarray:
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number or {n} of them, got {value!r}") from None
    if not np.all(np.isfinite(arr) & (arr > 0)):
        raise ValueError(f"{name} must be positive, got {value!r}")
    return arr


def check_plant_scale(value: Any, n: int) -> dict[str, np.ndarray]:
    """``{field: factor}`` with a scalar or per-section factor for each scalable field."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ValueError(f"plant_scale must be None or a mapping field -> factor, got {value!r}")
    out = {}
    for key, factor in value.items():
        check_choice("plant_scale field", key, SCALABLE_FIELDS)
        out[key] = _factor(f"plant_scale[{key!r}]", factor, n)
    return out


def check_mismatch(value: Any, default: Mapping[str, Any], n: int, actuation: str = "torque"
                   ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{field: (low, high)}`` scale ranges (each ``(n,)``), sampled per episode and section;
    the :data:`ACTUATOR_FIELDS` only with ``actuation="pneumatic"``."""
    if value is None or value is False:
        return {}
    if value is True:
        value = default
    if not isinstance(value, Mapping):
        raise ValueError(f"mismatch must be None, a bool or a mapping field -> [low, high], "
                         f"got {value!r}")
    out = {}
    for key in sorted(value):
        check_choice("mismatch field", key, SCALABLE_FIELDS + ACTUATOR_FIELDS)
        if key in ACTUATOR_FIELDS and actuation != "pneumatic":
            raise ValueError(f"mismatch[{key!r}] scales the pneumatic actuator; it needs "
                             f"actuation='pneumatic', got {actuation!r}")
        rng = value[key]
        if not (isinstance(rng, (list, tuple, np.ndarray)) and len(rng) == 2):
            raise ValueError(f"mismatch[{key!r}] must be a pair [low, high], got {rng!r}")
        low = _factor(f"mismatch[{key!r}] low", rng[0], n)
        high = _factor(f"mismatch[{key!r}] high", rng[1], n)
        if np.any(low > high):
            raise ValueError(f"mismatch[{key!r}] needs low <= high, got {rng!r}")
        out[key] = (low, high)
    return out


def per_dof(spec: Mapping[str, float], names: tuple[str, ...], where: str) -> np.ndarray:
    """Expand ``{s: .., k: .., phi: ..}`` to one value per DOF named ``s1, k1, ...`` (the
    spatial ``kx1, ky1`` take the ``k`` entry unless the spec has their own)."""
    out = []
    for name in names:
        kind = name.rstrip("0123456789")
        if kind not in spec and kind in ("kx", "ky"):  # spatial curvature-vector components
            kind = "k"
        if kind not in spec:
            raise ValueError(f"{where}: missing entry {kind!r} (have {sorted(spec)})")
        out.append(float(spec[kind]))
    return np.array(out)


__all__ = [
    "ACTUATIONS", "ACTUATOR_FIELDS", "COMMON_KWARGS", "RENDER_MODES", "SCALABLE_FIELDS", "SECTION_FIELDS",
    "deep_merge", "load_task_config", "check_unknown_kwargs", "check_choice", "check_positive",
    "check_control_hz", "check_int_nonneg", "check_snr", "check_gravity",
    "check_nominal_params", "check_plant_scale", "check_mismatch", "per_dof",
]
