"""Helpers for the ``(..., n)`` batch convention: flatten to ``(B, n)``, restore the shape."""

from __future__ import annotations

import numpy as np


def as_batch(x: np.ndarray | list, n: int, name: str) -> tuple[np.ndarray, tuple[int, ...]]:
    """Return ``x`` as a C-contiguous float64 ``(B, n)`` array and its leading shape."""
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise ValueError(f"{name} must have shape (..., {n}), got {arr.shape}")
    lead = arr.shape[:-1]
    return np.ascontiguousarray(arr.reshape(-1, n)), lead


def broadcast_batch(*arrays: tuple[np.ndarray | list, int, str]
                    ) -> tuple[list[np.ndarray], tuple[int, ...]]:
    """Broadcast several ``(..., n_i)`` arrays to one leading shape; return ``(B, n_i)`` views."""
    raw = [np.asarray(a, dtype=np.float64) for a, _, _ in arrays]
    for arr, (_, n, name) in zip(raw, arrays):
        if arr.ndim == 0 or arr.shape[-1] != n:
            raise ValueError(f"{name} must have shape (..., {n}), got {arr.shape}")
    try:
        lead = np.broadcast_shapes(*(arr.shape[:-1] for arr in raw))
    except ValueError as exc:
        shapes = ", ".join(f"{name}{arr.shape}" for arr, (_, _, name) in zip(raw, arrays))
        raise ValueError(f"batch shapes do not broadcast: {shapes}") from exc
    out = [np.ascontiguousarray(np.broadcast_to(arr, lead + (arr.shape[-1],)).reshape(-1, arr.shape[-1]))
           for arr in raw]
    return out, lead
