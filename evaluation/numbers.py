"""Numbers across runs and in tables: the spread of a metric across seeds, and the one number
formatter of every table (terminal, markdown) the package prints or writes."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

__all__ = ["format_number", "spread"]


def spread(values: Sequence[float]) -> dict[str, Any]:
    """``mean``, ``std`` (sample, ddof 1; None for one value), ``min``, ``max``, ``n`` of the
    finite values."""
    xs = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    n = len(xs)
    if n == 0:
        return {"mean": None, "std": None, "min": None, "max": None, "n": 0}
    mean = math.fsum(xs) / n
    std = math.sqrt(math.fsum((x - mean) ** 2 for x in xs) / (n - 1)) if n > 1 else None
    return {"mean": mean, "std": std, "min": min(xs), "max": max(xs), "n": n}


def format_number(x: Any) -> str:
    """A number for a table: 4 significant digits, ``-`` for None or a non-finite value."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.4g}"
