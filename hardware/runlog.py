"""The run log: one JSON object per line, flushed to disk at least every ``flush_s`` seconds.

Lines, in order: a ``header`` (task, target, calibration, rate, policy, versions), one
``cycle`` per control period (time, command, state, safety flags, the policy's output before
and after the supervisor), ``event`` lines (every safety event), and a ``footer`` (why the
run ended, the safety counters, the loop timing). A crash loses at most the last
``flush_s`` seconds; :func:`read_log` ignores a torn last line.

Writing happens on a background thread (the control loop only queues a dict), or inline
with an injected clock (``threaded=False``) for deterministic tests and virtual-clock runs.
"""

from __future__ import annotations

import json
import math
import os
import queue
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

_STOP = object()


def _compact(obj: Any) -> Any:
    """JSON-ready: arrays as lists of 7-significant-digit floats, non-finite as None."""
    if isinstance(obj, Mapping):
        return {str(k): _compact(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "iub":
            return obj.tolist()
        return [_num(x) for x in obj.reshape(-1).tolist()] if obj.ndim <= 1 else \
            [_compact(row) for row in obj]
    if isinstance(obj, (list, tuple)):
        return [_compact(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return _num(float(obj))
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _num(x: float) -> float | None:
    return float(f"{x:.7g}") if math.isfinite(x) else None


class RunLog:
    """Append-only JSONL log of one run (see the module docstring)."""

    def __init__(self, path: str | Path, header: Mapping[str, Any], flush_s: float = 0.5,
                 threaded: bool = True, clock: Callable[[], float] = time.monotonic) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise ValueError(f"run log {str(self.path)!r} is a folder")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.flush_s = float(flush_s)
        self.clock = clock
        self._fh = self.path.open("w", encoding="utf-8")
        self._last_flush = clock()
        self.cycles = 0
        self.closed = False
        self._threaded = threaded
        self._queue: queue.Queue = queue.Queue()
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None
        self._write({"type": "header", **header})
        self._flush()
        if threaded:
            self._thread = threading.Thread(target=self._worker, name="octarm-runlog",
                                            daemon=True)
            self._thread.start()

    # ------------------------------------------------------------------ writing
    def _write(self, record: Mapping[str, Any]) -> None:
        self._fh.write(json.dumps(_compact(record), separators=(",", ":"), allow_nan=False))
        self._fh.write("\n")

    def _flush(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._last_flush = self.clock()

    def _maybe_flush(self) -> None:
        if self.clock() - self._last_flush >= self.flush_s:
            self._flush()

    def _worker(self) -> None:
        dirty = False
        while True:
            try:
                item = self._queue.get(timeout=self.flush_s / 4)
            except queue.Empty:
                if dirty and self.clock() - self._last_flush >= self.flush_s:
                    self._flush()
                    dirty = False
                continue
            if item is _STOP:
                return
            try:
                self._write(item)
                dirty = True
                if self.clock() - self._last_flush >= self.flush_s:
                    self._flush()
                    dirty = False
            except BaseException as exc:  # disk full, ...: reported by close()
                self._error = exc
                return

    def _put(self, record: dict[str, Any]) -> None:
        if self.closed:
            return
        if self._threaded:
            self._queue.put(record)
        else:
            self._write(record)
            self._maybe_flush()

    def cycle(self, record: Mapping[str, Any]) -> None:
        """Record one control period."""
        self.cycles += 1
        self._put({"type": "cycle", **record})

    def event(self, t: float, kind: str, detail: str = "") -> None:
        """Record one safety (or other) event."""
        self._put({"type": "event", "t": t, "kind": kind, "detail": detail})

    def close(self, footer: Mapping[str, Any]) -> None:
        """Write the footer, flush, fsync and close (idempotent)."""
        if self.closed:
            return
        self.closed = True
        if self._thread is not None:
            self._queue.put(_STOP)
            self._thread.join(timeout=10.0)
        try:
            self._write({"type": "footer", "cycles": self.cycles, **footer})
            self._flush()
        finally:
            self._fh.close()
        if self._error is not None:
            raise RuntimeError(f"writing the run log {self.path} failed: {self._error}")


def read_log(path: str | Path) -> dict[str, Any]:
    """``{"header", "cycles", "events", "footer"}`` of a run log (``footer`` None if the run
    did not end cleanly; a torn last line is ignored). A ValueError names a missing or
    foreign file."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"run log {str(path)!r} {'is a folder' if path.is_dir() else 'does not exist'}")
    out: dict[str, Any] = {"header": None, "cycles": [], "events": [], "footer": None}
    with path.open(encoding="utf-8") as fh:
        lines = fh.readlines()
    for n, line in enumerate(lines):
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            if n == len(lines) - 1:  # torn by a crash
                break
            raise ValueError(f"{path}:{n + 1}: not a run log line") from None
        kind = rec.pop("type", None) if isinstance(rec, dict) else None
        if kind == "header":
            out["header"] = rec
        elif kind == "cycle":
            out["cycles"].append(rec)
        elif kind == "event":
            out["events"].append(rec)
        elif kind == "footer":
            out["footer"] = rec
        else:
            raise ValueError(f"{path}:{n + 1}: not a run log line")
    if out["header"] is None:
        raise ValueError(f"{path}: not an OctArm run log (no header line)")
    return out


__all__ = ["RunLog", "read_log"]
