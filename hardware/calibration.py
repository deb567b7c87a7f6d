"""A rig's calibration and safety limits (``configs/hardware/<name>.yaml``), validated on load.

:func:`load_calibration` takes a packaged name (``"octarm"``), a YAML path, a mapping, or a
:class:`Calibration`; every problem raises a ValueError naming the key. Per-channel values
are arrays ``(9,)`` in the protocol's channel order (``c = 3 * section + j``), per-section
limits arrays ``(3, ...)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import AfterValidator, Field, PositiveInt, create_model, model_validator

from octarm_gym.config import config_path
from octarm_gym.hardware.auth import AuthConfig, auth_config
from octarm_gym.hardware.protocol import N_CHANNELS
from octarm_gym.model.model_file import PNEUMATIC_KEYS
from octarm_gym.schema import Lines, Schema, Shaped, read_yaml, validate

DEFAULT_CALIBRATION = "octarm"
_SECTIONS = N_CHANNELS // 3


def _finite(value: Any, shape: tuple[int, ...] | None = None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"must be numbers, got {value!r}") from None
    if shape is not None:
        if arr.ndim == 0:
            arr = np.full(shape, float(arr))
        if arr.shape != shape:
            raise ValueError(f"must be a number or have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def _numbers(shape: tuple[int, ...] | None = None, positive: bool = False) -> Any:
    """A field type: finite numbers as a read-only array (a scalar broadcast to ``shape``),
    all > 0 with ``positive``."""

    def check(value: Any) -> np.ndarray:
        arr = _finite(value, shape)
        if positive and np.any(arr <= 0):
            raise ValueError(f"must be > 0, got {arr.tolist()}")
        return arr

    return Annotated[Any, AfterValidator(check)]


Finite = Annotated[float, Field(allow_inf_nan=False)]
Channels = _numbers((N_CHANNELS,))
PositiveChannels = _numbers((N_CHANNELS,), positive=True)
Sections = _numbers((_SECTIONS,), positive=True)
SectionRanges = _numbers((_SECTIONS, 2), positive=True)


@dataclass(frozen=True)
class Regulators:
    """Pressure ``p = offset + gain * v`` per channel; voltage limits, vent voltage, slew."""

    gain: np.ndarray
    offset: np.ndarray
    v_min: np.ndarray
    v_max: np.ndarray
    v_vent: np.ndarray
    slew_rate: np.ndarray

    def pressures(self, voltages: np.ndarray) -> np.ndarray:
        """``p = offset + gain * v`` [Pa], ``(..., 9)``."""
        return self.offset + self.gain * np.asarray(voltages, float)

    def voltages(self, pressures: np.ndarray) -> np.ndarray:
        """``v = (p - offset) / gain`` [V] (not clamped), ``(..., 9)``."""
        return (np.asarray(pressures, float) - self.offset) / self.gain

    def clamp(self, voltages: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(voltages, self.v_min), self.v_max)


@dataclass(frozen=True)
class Encoders:
    """``l = zero_length + metres_per_count * counts`` per channel; plausible length range."""

    metres_per_count: np.ndarray
    zero_length: np.ndarray
    length_range: tuple[float, float]

    def lengths(self, counts: np.ndarray) -> np.ndarray:
        """Actuator lengths [m] from encoder counts, ``(..., 9)``."""
        return self.zero_length + self.metres_per_count * np.asarray(counts, float)

    def counts(self, lengths: np.ndarray) -> np.ndarray:
        """Encoder counts (rounded to the nearest count) of lengths [m], ``(..., 9)``."""
        return np.rint((np.asarray(lengths, float) - self.zero_length)
                       / self.metres_per_count).astype(np.int64)


@dataclass(frozen=True)
class Limits:
    """Configuration limits per section: soft and hard boxes of ``s`` and ``|k|``."""

    s_soft: np.ndarray  # (3, 2)
    s_hard: np.ndarray  # (3, 2)
    k_soft: np.ndarray  # (3,)
    k_hard: np.ndarray  # (3,)
    safe_hold_s: float

    def scale(self, q: np.ndarray) -> np.ndarray:
        """Per DOF ``[s1, k1, ...]``: 1 inside the soft box, linearly down to 0 at the hard
        box, negative outside it (the supervisor treats < 0 as a hard-limit violation)."""
        q = np.asarray(q, float)
        s, k = q[..., 0::2], np.abs(q[..., 1::2])
        with np.errstate(over="ignore", invalid="ignore"):  # absurd readings: -inf or nan
            lo = (s - self.s_hard[:, 0]) / (self.s_soft[:, 0] - self.s_hard[:, 0])
            hi = (self.s_hard[:, 1] - s) / (self.s_hard[:, 1] - self.s_soft[:, 1])
            ks = (self.k_hard - k) / (self.k_hard - self.k_soft)
        out = np.empty(q.shape)
        out[..., 0::2] = np.minimum(np.minimum(lo, hi), 1.0)
        out[..., 1::2] = np.minimum(ks, 1.0)
        return out


class WatchdogConfig(Schema):
    """The supervisor's watchdog (``watchdog:``): see the calibration YAML for each count."""

    missed_periods: PositiveInt
    bad_packets: PositiveInt
    bad_window: PositiveInt
    echo_lag_periods: PositiveInt


class RunConfig(Schema):
    """The run's timing (``run:``): see the calibration YAML for each entry."""

    control_hz: PositiveInt
    connect_timeout_s: Annotated[Finite, Field(gt=0)]
    preflight_s: Annotated[Finite, Field(ge=0)]
    ramp_s: Annotated[Finite, Field(ge=0)]
    vent_repeats: PositiveInt
    log_flush_s: Annotated[Finite, Field(gt=0)]
    spin_s: Annotated[Finite, Field(ge=0)]


class Sensing(Schema):
    """The state estimate (``sensing:``): velocity filter and planarity tolerance."""

    velocity_cutoff_hz: Annotated[Finite, Field(gt=0)]
    velocity_filter_order: PositiveInt
    planar_tolerance: Annotated[Finite, Field(gt=0)]


@dataclass(frozen=True)
class Calibration:
    """Everything rig-specific: see ``configs/hardware/octarm.yaml`` for each entry."""

    name: str
    pneumatic: dict[str, Any] | None
    regulators: Regulators
    encoders: Encoders
    sensing: Sensing
    limits: Limits
    watchdog: WatchdogConfig
    run: RunConfig
    quanser: dict[str, Any]
    auth: AuthConfig  # where the rig key is (hardware/auth.py)
    # baseline config overrides for this rig, applied by ``octarm deploy`` under ``--set``
    policy_defaults: dict[str, dict[str, Any]] = field(default_factory=dict)

    def policy_overrides(self, name: str, overrides: Mapping[str, Any] | None = None
                         ) -> dict[str, Any]:
        """The config overrides of baseline ``name`` on this rig: ``policy_defaults`` for
        it, updated by ``overrides`` (the user's ``--set``)."""
        return {**self.policy_defaults.get(name, {}), **(overrides or {})}

    def pneumatic_block(self, task_block: Mapping[str, Any]) -> dict[str, Any]:
        """The actuator constants: the task's ``pneumatic`` block updated by this rig's."""
        out = dict(task_block)
        out.update(self.pneumatic or {})
        return out


class _RegulatorsBlock(Schema):
    gain: Channels
    offset: Channels
    v_min: Channels
    v_max: Channels
    v_vent: Channels
    slew_rate: PositiveChannels

    @model_validator(mode="after")
    def _consistent(self) -> _RegulatorsBlock:
        if np.any(self.gain == 0):
            raise ValueError("regulators.gain must be non-zero on every channel")
        if np.any(self.v_min >= self.v_max):
            raise ValueError(f"v_min < v_max needed, got {self.v_min.tolist()}, "
                             f"{self.v_max.tolist()}")
        if np.any(self.v_vent < self.v_min) or np.any(self.v_vent > self.v_max):
            raise ValueError(f"regulators.v_vent must lie in [v_min, v_max], got "
                             f"{self.v_vent.tolist()}")
        return self


class _EncodersBlock(Schema):
    metres_per_count: Channels
    zero_length: Channels
    length_range: _numbers((2,), positive=True)

    @model_validator(mode="after")
    def _consistent(self) -> _EncodersBlock:
        if self.length_range[0] >= self.length_range[1]:
            raise ValueError(f"encoders.length_range must be [low, high] with low < high, got "
                             f"{self.length_range.tolist()}")
        if np.any(self.metres_per_count == 0):
            raise ValueError("encoders.metres_per_count must be non-zero on every channel")
        return self


class _LimitsBlock(Schema):
    s_soft: SectionRanges
    s_hard: SectionRanges
    k_soft: Sections
    k_hard: Sections
    safe_hold_s: Annotated[Finite, Field(ge=0)]

    @model_validator(mode="after")
    def _nested(self) -> _LimitsBlock:
        s_soft, s_hard = self.s_soft, self.s_hard
        if np.any(s_hard[:, 0] >= s_soft[:, 0]) or np.any(s_soft[:, 0] >= s_soft[:, 1]) \
                or np.any(s_soft[:, 1] >= s_hard[:, 1]):
            raise ValueError("limits: each section needs s_hard_low < s_soft_low < s_soft_high "
                             f"< s_hard_high, got s_soft={s_soft.tolist()}, "
                             f"s_hard={s_hard.tolist()}")
        if np.any(self.k_soft >= self.k_hard):
            raise ValueError(f"limits: k_soft < k_hard needed, got {self.k_soft.tolist()}, "
                             f"{self.k_hard.tolist()}")
        return self


# the rig's actuator constants over the task's ``pneumatic`` block (each optional): a model
# file's keys but its regulator_gain (the calibration has its regulators' own gains)
ACTUATOR_KEYS = tuple(k for k in PNEUMATIC_KEYS if k != "regulator_gain")
_PneumaticBlock = create_model("_PneumaticBlock", __base__=Schema,
                               **{k: (Any, None) for k in ACTUATOR_KEYS})


class _QuanserBlock(Schema):
    boards: Any = None
    watchdog_s: Any = None
    idle: Any = None


class CalibrationFile(Schema):
    """A calibration file (``configs/hardware/<name>.yaml``; its comments say what each
    entry is)."""

    pneumatic: Annotated[dict[str, Any] | None, Shaped(_PneumaticBlock)]
    regulators: _RegulatorsBlock
    encoders: _EncodersBlock
    sensing: Sensing
    limits: _LimitsBlock
    watchdog: WatchdogConfig
    run: RunConfig
    quanser: _QuanserBlock
    auth: dict[str, Any]
    """where the rig key is (checked by :func:`octarm_gym.hardware.auth.auth_config`)"""
    policy_defaults: dict[str, dict[str, Any]] | None = None
    """baseline config overrides for this rig, applied by ``octarm deploy`` under ``--set``"""


def calibration_from_dict(data: Mapping[str, Any], name: str = "custom",
                          source: str = "calibration", lines: Lines | None = None
                          ) -> Calibration:
    """A validated :class:`Calibration` from a mapping of the YAML's layout (``source`` and
    ``lines``: the file and its keys' lines, for the errors)."""
    if not isinstance(data, Mapping):
        raise ValueError(f"a calibration must be a mapping, got {type(data).__name__}")
    cal = validate(CalibrationFile, dict(data), source, lines)
    reg, enc, lim = cal.regulators, cal.encoders, cal.limits
    return Calibration(
        name, None if data["pneumatic"] is None else dict(data["pneumatic"]),
        Regulators(reg.gain, reg.offset, reg.v_min, reg.v_max, reg.v_vent, reg.slew_rate),
        Encoders(enc.metres_per_count, enc.zero_length,
                 (float(enc.length_range[0]), float(enc.length_range[1]))),
        cal.sensing, Limits(lim.s_soft, lim.s_hard, lim.k_soft, lim.k_hard,
                            float(lim.safe_hold_s)),
        cal.watchdog, cal.run, dict(data["quanser"]), auth_config(data["auth"]),
        {str(k): dict(v) for k, v in (cal.policy_defaults or {}).items()})


def load_calibration(source: str | Path | Mapping[str, Any] | Calibration | None = None
                     ) -> Calibration:
    """A calibration from a packaged name (``"octarm"``, the default), a YAML path, a mapping
    or a :class:`Calibration` (returned as is)."""
    if isinstance(source, Calibration):
        return source
    if source is None:
        source = DEFAULT_CALIBRATION
    if isinstance(source, Mapping):
        return calibration_from_dict(source)
    path = Path(source)
    if path.suffix in (".yaml", ".yml") or path.exists():
        if path.is_dir():
            raise ValueError(f"calibration {str(path)!r} is a folder, not a YAML file")
        if not path.is_file():
            raise ValueError(f"calibration file {str(path)!r} does not exist")
        return _from_file(path, path.stem)
    try:
        path = config_path(f"hardware/{source}.yaml")
    except FileNotFoundError:
        raise ValueError(f"unknown calibration {str(source)!r}: neither a YAML file nor a "
                         f"packaged name (configs/hardware/<name>.yaml)") from None
    return _from_file(path, str(source))


def _from_file(path: Path, name: str) -> Calibration:
    import yaml

    try:
        data, lines = read_yaml(path)
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    return calibration_from_dict(data, name, str(path), lines)


__all__ = ["DEFAULT_CALIBRATION", "Calibration", "Regulators", "Encoders", "Limits",
           "WatchdogConfig", "RunConfig", "Sensing", "CalibrationFile", "calibration_from_dict",
           "load_calibration"]
