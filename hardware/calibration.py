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
from typing import Any

import numpy as np

from octarm_gym.config import check_exact_keys, check_keys, load_yaml
from octarm_gym.hardware.auth import AuthConfig, auth_config
from octarm_gym.hardware.protocol import N_CHANNELS

DEFAULT_CALIBRATION = "octarm"
_SECTIONS = N_CHANNELS // 3
_TOP = {"pneumatic", "regulators", "encoders", "sensing", "limits", "watchdog", "run",
        "quanser", "auth"}
_PNEUMATIC = {"radius", "area", "p_max", "p_bias", "time_constant"}


def _finite(where: str, value: Any, shape: tuple[int, ...] | None = None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{where} must be numbers, got {value!r}") from None
    if shape is not None:
        if arr.ndim == 0:
            arr = np.full(shape, float(arr))
        if arr.shape != shape:
            raise ValueError(f"{where} must be a number or have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{where} must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def _positive(where: str, value: Any, shape: tuple[int, ...] | None = None,
              allow_zero: bool = False) -> np.ndarray:
    arr = _finite(where, value, shape)
    if np.any(arr < 0) or (not allow_zero and np.any(arr == 0)):
        raise ValueError(f"{where} must be {'>= 0' if allow_zero else '> 0'}, got {arr.tolist()}")
    return arr


def _int(where: str, value: Any, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{where} must be an integer >= {minimum}, got {value!r}")
    return int(value)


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


@dataclass(frozen=True)
class WatchdogConfig:
    missed_periods: int
    bad_packets: int
    bad_window: int
    echo_lag_periods: int


@dataclass(frozen=True)
class RunConfig:
    control_hz: int
    connect_timeout_s: float
    preflight_s: float
    ramp_s: float
    vent_repeats: int
    log_flush_s: float
    spin_s: float


@dataclass(frozen=True)
class Sensing:
    velocity_cutoff_hz: float
    velocity_filter_order: int
    planar_tolerance: float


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


def _regulators(d: Mapping[str, Any]) -> Regulators:
    check_exact_keys(dict(d), {"gain", "offset", "v_min", "v_max", "v_vent", "slew_rate"},
                     "regulators")
    sh = (N_CHANNELS,)
    r = Regulators(
        gain=_finite("regulators.gain", d["gain"], sh),
        offset=_finite("regulators.offset", d["offset"], sh),
        v_min=_finite("regulators.v_min", d["v_min"], sh),
        v_max=_finite("regulators.v_max", d["v_max"], sh),
        v_vent=_finite("regulators.v_vent", d["v_vent"], sh),
        slew_rate=_positive("regulators.slew_rate", d["slew_rate"], sh),
    )
    if np.any(r.gain == 0):
        raise ValueError("regulators.gain must be non-zero on every channel")
    if np.any(r.v_min >= r.v_max):
        raise ValueError(f"regulators: v_min < v_max needed, got {r.v_min.tolist()}, "
                         f"{r.v_max.tolist()}")
    if np.any(r.v_vent < r.v_min) or np.any(r.v_vent > r.v_max):
        raise ValueError(f"regulators.v_vent must lie in [v_min, v_max], got {r.v_vent.tolist()}")
    return r


def _encoders(d: Mapping[str, Any]) -> Encoders:
    check_exact_keys(dict(d), {"metres_per_count", "zero_length", "length_range"}, "encoders")
    sh = (N_CHANNELS,)
    rng = _positive("encoders.length_range", d["length_range"])
    if rng.shape != (2,) or rng[0] >= rng[1]:
        raise ValueError(f"encoders.length_range must be [low, high] with low < high, got "
                         f"{d['length_range']!r}")
    mpc = _finite("encoders.metres_per_count", d["metres_per_count"], sh)
    if np.any(mpc == 0):
        raise ValueError("encoders.metres_per_count must be non-zero on every channel")
    return Encoders(mpc, _finite("encoders.zero_length", d["zero_length"], sh),
                    (float(rng[0]), float(rng[1])))


def _limits(d: Mapping[str, Any]) -> Limits:
    check_exact_keys(dict(d), {"s_soft", "s_hard", "k_soft", "k_hard", "safe_hold_s"}, "limits")
    s_soft = _positive("limits.s_soft", d["s_soft"], (_SECTIONS, 2))
    s_hard = _positive("limits.s_hard", d["s_hard"], (_SECTIONS, 2))
    k_soft = _positive("limits.k_soft", d["k_soft"], (_SECTIONS,))
    k_hard = _positive("limits.k_hard", d["k_hard"], (_SECTIONS,))
    if np.any(s_hard[:, 0] >= s_soft[:, 0]) or np.any(s_soft[:, 0] >= s_soft[:, 1]) \
            or np.any(s_soft[:, 1] >= s_hard[:, 1]):
        raise ValueError("limits: each section needs s_hard_low < s_soft_low < s_soft_high < "
                         f"s_hard_high, got s_soft={s_soft.tolist()}, s_hard={s_hard.tolist()}")
    if np.any(k_soft >= k_hard):
        raise ValueError(f"limits: k_soft < k_hard needed, got {k_soft.tolist()}, "
                         f"{k_hard.tolist()}")
    hold = float(_positive("limits.safe_hold_s", d["safe_hold_s"], allow_zero=True))
    return Limits(s_soft, s_hard, k_soft, k_hard, hold)


def _sensing(d: Mapping[str, Any]) -> Sensing:
    check_exact_keys(dict(d), {"velocity_cutoff_hz", "velocity_filter_order",
                               "planar_tolerance"}, "sensing")
    return Sensing(float(_positive("sensing.velocity_cutoff_hz", d["velocity_cutoff_hz"])),
                   _int("sensing.velocity_filter_order", d["velocity_filter_order"]),
                   float(_positive("sensing.planar_tolerance", d["planar_tolerance"])))


def _watchdog(d: Mapping[str, Any]) -> WatchdogConfig:
    keys = ("missed_periods", "bad_packets", "bad_window", "echo_lag_periods")
    check_exact_keys(dict(d), set(keys), "watchdog")
    return WatchdogConfig(*(_int(f"watchdog.{k}", d[k]) for k in keys))


def _run(d: Mapping[str, Any]) -> RunConfig:
    keys = ("control_hz", "connect_timeout_s", "preflight_s", "ramp_s", "vent_repeats",
            "log_flush_s", "spin_s")
    check_exact_keys(dict(d), set(keys), "run")
    return RunConfig(
        control_hz=_int("run.control_hz", d["control_hz"]),
        connect_timeout_s=float(_positive("run.connect_timeout_s", d["connect_timeout_s"])),
        preflight_s=float(_positive("run.preflight_s", d["preflight_s"], allow_zero=True)),
        ramp_s=float(_positive("run.ramp_s", d["ramp_s"], allow_zero=True)),
        vent_repeats=_int("run.vent_repeats", d["vent_repeats"]),
        log_flush_s=float(_positive("run.log_flush_s", d["log_flush_s"])),
        spin_s=float(_positive("run.spin_s", d["spin_s"], allow_zero=True)),
    )


def _pneumatic(d: Any) -> dict[str, Any] | None:
    if d is None:
        return None
    if not isinstance(d, Mapping):
        raise ValueError(f"pneumatic must be null or a mapping, got {d!r}")
    check_keys(dict(d), _PNEUMATIC, "pneumatic")
    return dict(d)


def _policy_defaults(d: Any) -> dict[str, dict[str, Any]]:
    if d is None:
        return {}
    if not isinstance(d, Mapping) or not all(isinstance(v, Mapping) for v in d.values()):
        raise ValueError(f"policy_defaults must map policy names to mappings of config "
                         f"overrides, got {d!r}")
    return {str(k): dict(v) for k, v in d.items()}


def calibration_from_dict(data: Mapping[str, Any], name: str = "custom") -> Calibration:
    """A validated :class:`Calibration` from a mapping of the YAML's layout."""
    if not isinstance(data, Mapping):
        raise ValueError(f"a calibration must be a mapping, got {type(data).__name__}")
    data = dict(data)
    policy_defaults = _policy_defaults(data.pop("policy_defaults", None))
    check_exact_keys(data, _TOP, "calibration")
    for key in _TOP - {"pneumatic"}:
        if not isinstance(data[key], Mapping):
            raise ValueError(f"calibration.{key} must be a mapping, got {data[key]!r}")
    quanser = dict(data["quanser"])
    check_keys(quanser, {"boards", "watchdog_s", "idle"}, "quanser")
    return Calibration(name, _pneumatic(data["pneumatic"]), _regulators(data["regulators"]),
                       _encoders(data["encoders"]), _sensing(data["sensing"]),
                       _limits(data["limits"]), _watchdog(data["watchdog"]), _run(data["run"]),
                       quanser, auth_config(data["auth"]), policy_defaults)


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
        return calibration_from_dict(_read(path), path.stem)
    try:
        data = load_yaml(f"hardware/{source}.yaml")
    except FileNotFoundError:
        raise ValueError(f"unknown calibration {str(source)!r}: neither a YAML file nor a "
                         f"packaged name (configs/hardware/<name>.yaml)") from None
    return calibration_from_dict(data, str(source))


def _read(path: Path) -> dict[str, Any]:
    import yaml

    try:
        return load_yaml(path)
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None


__all__ = ["DEFAULT_CALIBRATION", "Calibration", "Regulators", "Encoders", "Limits",
           "WatchdogConfig", "RunConfig", "Sensing", "calibration_from_dict",
           "load_calibration"]
