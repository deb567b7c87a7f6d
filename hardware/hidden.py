"""The emulated rig's hidden calibration: how its plant differs from the nominal model.

A real arm's masses, stiffnesses, damping, regulator gains and pressure lag are not the
model's numbers. The ``hidden:`` block of ``configs/hardware/emulator.yaml`` gives the
emulator such a plant; the controllers' side (``OctArmEnv``, its allocation, the
baselines' ``nominal_model``) never sees it. Per entry:

* ``mass``, ``ke``, ``kb``: factors on the nominal per-section values;
* ``damping_s`` [N*s/m], ``damping_k`` [N*m^2*s]: viscous damping added to the nominal
  (which is zero, as in the thesis);
* ``regulator_gain``: factor on the calibration's pressure per volt, per section (its three
  regulators alike);
* ``time_constant`` [s]: the pressure lag (one number; the nominal is the task's).

A value is a number (every section), a list of one number per section (not for
``time_constant``), or a pair ``[low, high]`` drawn uniformly per section from ``seed``.
With a ``seed``, entries the block leaves out are drawn from ``hidden_ranges``; without
one, they are nominal.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from octarm_gym.model.params import PlanarParams
from octarm_gym.schema import Schema, validate

FACTORS = ("mass", "ke", "kb")
ADDED = ("damping_s", "damping_k")


class HiddenRanges(Schema):
    """The entries of a hidden plant (``hidden_ranges:``, and ``hidden:`` with its seed): each
    a number, one number per section (not ``time_constant``) or a pair ``[low, high]``."""

    mass: Any = None
    """factor on the nominal per-section mass"""
    ke: Any = None
    """factor on the nominal extensional stiffness"""
    kb: Any = None
    """factor on the nominal bending stiffness"""
    damping_s: Any = None
    """viscous damping added to the nominal (zero) [N*s/m]"""
    damping_k: Any = None
    """viscous damping added to the nominal (zero) [N*m^2*s]"""
    regulator_gain: Any = None
    """factor on the calibration's pressure per volt, per section"""
    time_constant: Any = None
    """the pressure lag [s]"""


class HiddenBlock(HiddenRanges):
    """The ``hidden:`` block: the entries, and the ``seed`` their ranges are drawn from."""

    seed: int | None = None
    """with a seed, entries left out are drawn from ``hidden_ranges``"""


HIDDEN_KEYS = ("seed", *HiddenRanges.model_fields)  # the order of the draws


@dataclass(frozen=True)
class HiddenPlant:
    """A drawn hidden plant: factors and added damping per section ``(n,)``, the regulator
    gain factor per section ``(n,)``, the lag ``time_constant`` [s] (None: nominal)."""

    factors: dict[str, np.ndarray]
    damping: dict[str, np.ndarray]
    regulator_gain: np.ndarray
    time_constant: float | None

    def params(self, nominal: PlanarParams) -> PlanarParams:
        """The plant's parameters from the nominal ones."""
        p = nominal.scaled(**self.factors)
        return p.replace(**{k: getattr(p, k) + v for k, v in self.damping.items()})

    def calibration(self, cal: Any) -> Any:
        """The rig's calibration as the plant has it: regulator gains scaled, the lag set."""
        pneumatic = dict(cal.pneumatic or {})
        if self.time_constant is not None:
            pneumatic["time_constant"] = self.time_constant
        return dataclasses.replace(scale_regulator_gains(cal, self.regulator_gain),
                                   pneumatic=pneumatic or None)

    def describe(self) -> dict[str, Any]:
        """The drawn values, JSON-ready."""
        out: dict[str, Any] = {k: v.tolist() for k, v in {**self.factors, **self.damping}.items()}
        out["regulator_gain"] = self.regulator_gain.tolist()
        out["time_constant"] = self.time_constant
        return out


def scale_regulator_gains(cal: Any, factors: Any) -> Any:
    """``cal`` with each section's three regulators' pressure per volt times ``factors``
    (a number or one per section)."""
    reg = cal.regulators
    n = reg.gain.shape[0] // 3
    gain = reg.gain * np.repeat(np.broadcast_to(np.asarray(factors, float), (n,)), 3)
    gain.setflags(write=False)
    return dataclasses.replace(cal, regulators=dataclasses.replace(reg, gain=gain))


def _value(name: str, value: Any, n: int, rng: np.random.Generator | None,
           positive: bool) -> np.ndarray:
    arr = np.asarray(value, dtype=float) if not isinstance(value, bool) else np.zeros(0)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    elif arr.shape == (2,) and n != 2:
        if rng is None:
            raise ValueError(f"hidden.{name}: a range {list(value)} needs a seed")
        if not arr[0] <= arr[1]:
            raise ValueError(f"hidden.{name}: range needs low <= high, got {list(value)}")
        arr = rng.uniform(arr[0], arr[1], size=n)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"hidden.{name} must be a number, {n} numbers or a pair [low, high], "
                         f"got {value!r}")
    if np.any(arr <= 0 if positive else arr < 0):
        raise ValueError(f"hidden.{name} must be {'> 0' if positive else '>= 0'}, got {value!r}")
    return arr


def draw_hidden(block: Mapping[str, Any] | None, ranges: Mapping[str, Any] | None,
                n: int) -> HiddenPlant | None:
    """The hidden plant of a ``hidden:`` block (None: the nominal plant) for ``n`` sections.

    ``ranges`` (``hidden_ranges``) fills the entries a seeded block leaves out. Draws are in
    the order of :data:`HIDDEN_KEYS`, so a seed gives the same plant every time."""
    if block is None:
        return None
    seed = validate(HiddenBlock, block, "hidden").seed
    rng = None if seed is None else np.random.default_rng(seed)
    spec = dict(block)
    if seed is not None:
        validate(HiddenRanges, dict(ranges or {}), "hidden_ranges")
        spec = {**dict(ranges or {}), **spec}
    drawn: dict[str, np.ndarray] = {}
    for key in HIDDEN_KEYS[1:]:
        if spec.get(key) is None:
            continue
        m = 1 if key == "time_constant" else n
        drawn[key] = _value(key, spec[key], m, rng, positive=key not in ADDED)
    tc = drawn.get("time_constant")
    return HiddenPlant({k: drawn[k] for k in FACTORS if k in drawn},
                       {k: drawn[k] for k in ADDED if k in drawn},
                       drawn.get("regulator_gain", np.ones(n)),
                       None if tc is None else float(tc[0]))


__all__ = ["HIDDEN_KEYS", "HiddenRanges", "HiddenBlock", "HiddenPlant", "scale_regulator_gains",
           "draw_hidden"]
