"""Helpers for the ``(..., n)`` batch convention: flatten to ``(B, n)``, restore the shape."""

from __future__ import annotations

import numpy as np


def _checked(x: np.ndarray | list, n: int, name: str) -> np.ndarray:
    arr = x if type(x) is np.ndarray and x.dtype == np.float64 else np.asarray(x, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise ValueError(f"{name} must have shape (..., {n}), got {arr.shape}")
    return arr


def broadcast_batch(*arrays: tuple[np.ndarray | list, int, str]
                    ) -> tuple[list[np.ndarray], tuple[int, ...]]:
    """Broadcast several ``(..., n_i)`` arrays to one leading shape; return ``(B, n_i)`` arrays.

    The returned arrays may share memory with the inputs: callers must not write to them."""
    raw = [_checked(a, n, name) for a, n, name in arrays]
    lead = raw[0].shape[:-1]
    if all(arr.shape[:-1] == lead for arr in raw):  # fast path: nothing to broadcast
        return [np.ascontiguousarray(arr.reshape(-1, arr.shape[-1])) for arr in raw], lead
    try:
        lead = np.broadcast_shapes(*(arr.shape[:-1] for arr in raw))
    except ValueError as exc:
        shapes = ", ".join(f"{name}{arr.shape}" for arr, (_, _, name) in zip(raw, arrays))
        raise ValueError(f"batch shapes do not broadcast: {shapes}") from exc
    out = [np.ascontiguousarray(np.broadcast_to(arr, lead + (arr.shape[-1],)).reshape(-1, arr.shape[-1]))
           for arr in raw]
    return out, lead
