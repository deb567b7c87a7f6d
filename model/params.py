"""Physical parameters of the planar PCC arm (docs/MODEL.md section 3), validated on construction.

Per-section arrays have shape ``(n,)``; per-DOF arrays follow the interleaved order
``q = [s1, k1, s2, k2, ...]`` of thesis (3.24) and have shape ``(2n,)``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from octarm_gym.config import check_keys, load_yaml

SECTION_FIELDS = (
    "mass", "s0", "ke", "kb", "damping_s", "damping_k", "radius",
    "s_min", "s_max", "k_max", "tau_s_max", "tau_k_max",
)
_POSITIVE = ("mass", "s0", "ke", "kb", "s_max", "k_max", "tau_s_max", "tau_k_max", "s_min")
_NON_NEGATIVE = ("damping_s", "damping_k", "radius")
DEFAULT_MODEL_CONFIG = "model/octarm.yaml"


def _as_array(name: str, value: Any, n: int | None) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        want = f"({n},)" if n is not None else "(n,)"
        raise ValueError(f"parameter {name!r} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"parameter {name!r} must be finite, got {arr.tolist()}")
    return arr


class ValueEquality:
    """Value equality and hash for frozen dataclasses over numbers and read-only arrays.

    The generated dataclass ``__eq__`` compares tuples of arrays (ValueError: "truth value of
    an array is ambiguous") and its ``__hash__`` hashes them (TypeError). Here two instances
    are equal when every field holds the same numbers, and equal instances hash alike.
    Subclasses are ``@dataclass(frozen=True, eq=False)`` and keep their arrays read-only.
    """

    def __eq__(self, other: object) -> bool:
        if other.__class__ is not self.__class__:
            return NotImplemented
        return all(np.array_equal(getattr(self, f.name), getattr(other, f.name))
                   for f in dataclasses.fields(self))  # type: ignore[arg-type]  # a dataclass mixin

    def __hash__(self) -> int:
        # + 0.0 maps -0.0 (equal to 0.0) to 0.0; float so that 3 and 3.0 hash alike
        return hash(tuple((np.asarray(getattr(self, f.name), dtype=float) + 0.0).tobytes()
                          for f in dataclasses.fields(self)))  # type: ignore[arg-type]


@dataclass(frozen=True, eq=False)
class PlanarParams(ValueEquality):
    """Parameters of an n-section planar PCC arm.

    Attributes (per section, shape ``(n,)``): ``mass`` [kg], ``s0`` rest length [m],
    ``ke`` extension stiffness [N/m], ``kb`` bending stiffness EI [N*m^2],
    ``damping_s`` [N*s/m] and ``damping_k`` [N*m^2*s] viscous damping on ``s`` and ``k``,
    ``radius`` cross-section radius for rotary inertia [m] (0 = off), bounds ``s_min``,
    ``s_max`` [m], ``k_max`` [1/m] (``|k| <= k_max``), generalized-force limits
    ``tau_s_max`` [N] and ``tau_k_max`` [N*m^2]. ``gravity``: the vector ``(gX, gZ)``
    [m/s^2] in the X-Z plane (default zero: the arm lies on a horizontal table).

    Immutable (frozen, read-only arrays) and compared by value: two instances are equal when
    every field holds the same numbers, and equal instances hash alike, so they can be dict
    keys or set members.
    """

    mass: np.ndarray
    s0: np.ndarray
    ke: np.ndarray
    kb: np.ndarray
    damping_s: np.ndarray
    damping_k: np.ndarray
    radius: np.ndarray
    s_min: np.ndarray
    s_max: np.ndarray
    k_max: np.ndarray
    tau_s_max: np.ndarray
    tau_k_max: np.ndarray
    gravity: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        n = np.asarray(self.mass).reshape(-1).shape[0]
        if n < 1:
            raise ValueError("an arm needs at least one section (parameter 'mass' is empty)")
        for name in SECTION_FIELDS:
            arr = _as_array(name, getattr(self, name), n)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        g = _as_array("gravity", self.gravity, 2)
        g.setflags(write=False)
        object.__setattr__(self, "gravity", g)
        for name in _POSITIVE:
            arr = getattr(self, name)
            if np.any(arr <= 0):
                i = int(np.argmax(arr <= 0))
                raise ValueError(f"sections[{i}].{name} must be > 0, got {arr[i]}")
        for name in _NON_NEGATIVE:
            arr = getattr(self, name)
            if np.any(arr < 0):
                i = int(np.argmax(arr < 0))
                raise ValueError(f"sections[{i}].{name} must be >= 0, got {arr[i]}")
        bad = np.flatnonzero(~((self.s_min < self.s0) & (self.s0 < self.s_max)))
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"sections[{i}]: need s_min < s0 < s_max, got "
                f"{self.s_min[i]} < {self.s0[i]} < {self.s_max[i]}"
            )

    # ------------------------------------------------------------------ derived views
    @property
    def n_sections(self) -> int:
        return int(self.mass.shape[0])

    @property
    def n_dof(self) -> int:
        return 2 * self.n_sections

    def _interleave(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.stack([a, b], axis=-1).reshape(-1)

    @property
    def damping(self) -> np.ndarray:
        """Per-DOF viscous damping, shape ``(2n,)``, order ``[s1, k1, ...]``."""
        return self._interleave(self.damping_s, self.damping_k)

    @property
    def tau_max(self) -> np.ndarray:
        """Per-DOF generalized-force limits, shape ``(2n,)``."""
        return self._interleave(self.tau_s_max, self.tau_k_max)

    @property
    def q_min(self) -> np.ndarray:
        """Lower configuration bounds ``[s_min, -k_max, ...]``, shape ``(2n,)``."""
        return self._interleave(self.s_min, -self.k_max)

    @property
    def q_max(self) -> np.ndarray:
        """Upper configuration bounds ``[s_max, k_max, ...]``, shape ``(2n,)``."""
        return self._interleave(self.s_max, self.k_max)

    @property
    def q_rest(self) -> np.ndarray:
        """The straight arm at rest lengths, ``[s0, 0, ...]``, shape ``(2n,)``."""
        return self._interleave(self.s0, np.zeros_like(self.s0))

    # ------------------------------------------------------------------ construction
    def replace(self, **changes: Any) -> PlanarParams:
        """A copy with some fields replaced (validated again)."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            allowed = sorted(f.name for f in dataclasses.fields(self))
            raise ValueError(f"unknown parameter(s) {sorted(unknown)}; allowed: {allowed}")
        return dataclasses.replace(self, **changes)

    def scaled(self, **factors: float | np.ndarray) -> PlanarParams:
        """A copy with fields multiplied by factors, e.g. ``scaled(mass=1.2, ke=1.2)``."""
        return self.replace(**{k: np.asarray(getattr(self, k)) * v for k, v in factors.items()})

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "model config") -> PlanarParams:
        """Build from the YAML layout ``{gravity: [gX, gZ], sections: [{mass: ..}, ..]}``."""
        check_keys(data, {"gravity", "sections"}, where)
        sections = data.get("sections")
        if not isinstance(sections, list) or not sections:
            raise ValueError(f"{where}: 'sections' must be a non-empty list of mappings")
        columns: dict[str, list[float]] = {name: [] for name in SECTION_FIELDS}
        for i, sec in enumerate(sections):
            if not isinstance(sec, dict):
                raise ValueError(f"{where}: sections[{i}] must be a mapping")
            check_keys(sec, SECTION_FIELDS, f"{where}: sections[{i}]")
            missing = [k for k in SECTION_FIELDS if k not in sec]
            if missing:
                raise ValueError(f"{where}: sections[{i}] is missing {missing}")
            for name in SECTION_FIELDS:
                columns[name].append(sec[name])
        return cls(**columns, gravity=data.get("gravity", [0.0, 0.0]))  # type: ignore[arg-type]

    @classmethod
    def from_yaml(cls, path: str | Path = DEFAULT_MODEL_CONFIG) -> PlanarParams:
        """Load from a YAML file path or a packaged config name."""
        return cls.from_dict(load_yaml(path), where=str(path))


def default_params() -> PlanarParams:
    """The OctArm-like default arm of ``configs/model/octarm.yaml``."""
    return PlanarParams.from_yaml(DEFAULT_MODEL_CONFIG)
