"""Locating and reading the YAML files under ``configs/`` (shipped as ``octarm_gym.configs``)."""

from __future__ import annotations

import math
from collections.abc import Collection
from importlib.resources import files
from pathlib import Path
from typing import Any

import yaml


def config_path(name: str) -> Path:
    """Path of a packaged config file, e.g. ``config_path("model/octarm.yaml")``."""
    path = Path(str(files("octarm_gym.configs"))) / name
    if not path.is_file():
        raise FileNotFoundError(f"no packaged config {name!r} (looked in {path.parent})")
    return path


def load_yaml(path_or_name: str | Path) -> dict[str, Any]:
    """Read a YAML mapping from a file path, or from a packaged config name."""
    path = Path(path_or_name)
    if not path.is_file():
        path = config_path(str(path_or_name))
    with path.open() as fh:
        data = yaml.safe_load(fh)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a YAML mapping at the top level, got {type(data).__name__}")
    return data


def check_keys(data: dict[str, Any], allowed: Collection[str], where: str) -> None:
    """Raise a ValueError naming unknown keys of ``data`` and the allowed ones."""
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ValueError(
            f"{where}: unknown key(s) {unknown}; allowed keys are {sorted(allowed)}"
        )


def check_positive(name: str, value: Any) -> float:
    """``value`` as a finite float > 0, else a ValueError naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    return v
