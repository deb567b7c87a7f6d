"""Task configuration: YAML defaults under ``configs/tasks/`` merged with constructor kwargs.

Every env reads ``configs/tasks/common.yaml`` and its task file (the ``yaml`` of its row in
:mod:`octarm_gym.envs.tasks`); the ``config=`` kwarg (a mapping or a YAML path) and
the named kwargs override them, in that order. The defaults files are the shape of a task's
config (an override's key they lack is an error); :class:`TaskSettings` is the schema of the
settings every task shares, each checked by the rule below that the env applies to the named
kwargs too. A bad key or value of a file is one line naming the file, line and key
(``my_task.yaml:3: key 'control_hz': must be a divisor ...``), of a kwarg the
kwarg (``control_hz must be a divisor ...``).
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import AfterValidator, ConfigDict, Field, ValidationInfo, field_validator

from octarm_gym.config import check_positive
from octarm_gym.envs.tasks import FAMILIES, TASK_SPECS
from octarm_gym.model.model_file import load_model_file
from octarm_gym.model.params import SECTION_FIELDS, PlanarParams, default_params
from octarm_gym.schema import Lines, Origins, Schema, key_error, read_mapping, unknown_key, validate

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


def _record(origins: Origins, data: Mapping[str, Any], source: str, lines: Lines | None,
            path: tuple[str, ...] = ()) -> None:
    """``source`` (and the line there) as the origin of every key of ``data`` below ``path``."""
    for key, value in data.items():
        sub = (*path, str(key))
        for stale in [k for k in origins if k[:len(sub)] == sub]:
            del origins[stale]  # a replaced block's old keys
        origins[sub] = (source, lines.get(sub) if lines else None)
        if isinstance(value, Mapping):
            _record(origins, value, source, lines, sub)


def deep_merge(base: dict[str, Any], override: Mapping[str, Any], source: str,
               free_keys: tuple[str, ...] = (), lines: Lines | None = None,
               origins: Origins | None = None, path: tuple[str, ...] = ()) -> dict[str, Any]:
    """``base`` updated recursively by ``override`` (from ``source``, its keys' ``lines``);
    a key ``base`` lacks raises a one-line ValueError. ``origins`` records where each key
    came from. Keys listed in ``free_keys`` hold free-form mappings and are replaced, not
    merged."""
    out = copy.deepcopy(base)
    origins = {} if origins is None else origins
    for key, value in override.items():
        sub = (*path, str(key))
        if key not in out:
            raise ValueError(key_error(source, lines.get(sub) if lines else None, sub,
                                       unknown_key(str(key), list(out))))
        if isinstance(out[key], dict) and isinstance(value, Mapping) and key not in free_keys:
            out[key] = deep_merge(out[key], value, source, (), lines, origins, sub)
        else:
            out[key] = copy.deepcopy(value)
            _record(origins, {key: value}, source, lines, path)
    return out


def load_task_config(task: str, config: Mapping[str, Any] | str | Path | None = None,
                     params: Any = None) -> dict[str, Any]:
    """Merged defaults of ``task`` (common + task file), then the ``pneumatic:`` block of a
    model file ``params`` (an identified model: its actuator constants; its
    ``regulator_gain`` is the rig's, see ``hardware/README.md``), overridden by ``config``;
    validated as :class:`TaskSettings` (errors name the file, line and key)."""
    if task not in TASK_FILES:
        raise ValueError(f"task must be one of {sorted(TASK_FILES)}, got {task!r}")
    origins: Origins = {}
    cfg: dict[str, Any] = {}
    for name in (COMMON_FILE, TASK_FILES[task]):
        data, lines, task_file = read_mapping(name)
        _record(origins, data, str(task_file), lines)
        cfg.update(data)
    if isinstance(params, (str, Path)) and "pneumatic" in cfg:
        block = {k: v for k, v in load_model_file(params)[1].items() if k != "regulator_gain"}
        cfg["pneumatic"].update(block)
        _record(origins, block, str(params), None, ("pneumatic",))
    if config is not None:
        source, config_lines = "config", None
        if isinstance(config, (str, Path)):
            config, config_lines, path = read_mapping(config)
            source = str(path)
        if not isinstance(config, Mapping):
            raise ValueError(f"config must be a mapping or a YAML path, got {type(config).__name__}")
        cfg = deep_merge(cfg, config, source, ("mismatch_default",), config_lines, origins)
    validate(TaskSettings, cfg, str(task_file), origins=origins)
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


def _rule(name: str, check: Callable[[Any], Any]) -> AfterValidator:
    """A schema field checked by one of the rules above (the value stays as written); the
    message without the field's name, which the error line names as the key."""

    def run(value: Any) -> Any:
        try:
            check(value)
        except ValueError as exc:
            raise ValueError(str(exc).removeprefix(f"{name} ")) from None
        return value

    return AfterValidator(run)


def _positive(name: str) -> AfterValidator:
    return _rule(name, functools.partial(check_positive, name))


def _keys_of(what: str, allowed: tuple[str, ...]) -> Callable[[Mapping[str, Any]], None]:
    def check(value: Mapping[str, Any]) -> None:
        for key in value:
            check_choice(what, key, allowed)

    return check


PerDof = dict[str, Annotated[Any, _positive("value")]]


class TaskSettings(Schema):
    """The settings every task shares (``configs/tasks/common.yaml`` and each task file's
    ``episode_seconds``, ``trajectory``); a task's own keys are its module's to check (an
    override's unknown key is refused by the merge against the defaults files). The values
    stay as written: the env reads the merged mapping."""

    model_config = ConfigDict(extra="ignore")

    physics_dt: Annotated[Any, _positive("physics_dt")]
    """s, the plant's fixed integration step"""
    control_hz: Any
    """Hz, the agent's rate; divides 1 / physics_dt"""
    episode_seconds: Annotated[Any, _positive("episode_seconds")]
    termination_penalty: Annotated[Any, _rule("termination_penalty",
                                              lambda v: check_termination_penalty(v, 1))]
    """``"auto"`` (= max_steps) or a number >= 0"""
    noise_snr_db: Annotated[Any, _rule("noise_snr_db", check_snr)] = None
    obs_delay_steps: Annotated[Any, _rule("obs_delay_steps",
                                          functools.partial(check_int_nonneg, "obs_delay_steps"))]
    actuation: Annotated[Any, _rule("actuation",
                                    functools.partial(check_choice, "actuation", allowed=ACTUATIONS))]
    gravity: bool | list[float] | tuple[float, ...] | None
    """false, true (hanging) or the vector; its shape is the arm's to check"""
    gravity_magnitude: Annotated[Any, _positive("gravity_magnitude")]
    obs_margin: Annotated[float, Field(ge=0, allow_inf_nan=False)]
    qd_obs_max: PerDof
    qd_max: PerDof
    noise_signal_rms: PerDof
    mismatch_default: Annotated[dict[str, Any], _rule(
        "mismatch_default", _keys_of("mismatch field", SCALABLE_FIELDS + ACTUATOR_FIELDS))]
    pneumatic: dict[str, Any]
    trajectory: str | None = None
    """the task's list is its env's to check"""

    @field_validator("control_hz")
    @classmethod
    def _divides(cls, value: Any, info: ValidationInfo) -> Any:
        if "physics_dt" in info.data:  # else its own error is reported
            try:
                check_control_hz(value, float(info.data["physics_dt"]))
            except ValueError as exc:
                raise ValueError(str(exc).removeprefix("control_hz ")) from None
        return value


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
    "TaskSettings", "deep_merge", "load_task_config", "check_unknown_kwargs", "check_choice",
    "check_positive",
    "check_control_hz", "check_int_nonneg", "check_snr", "check_gravity",
    "check_nominal_params", "check_plant_scale", "check_mismatch", "per_dof",
]
