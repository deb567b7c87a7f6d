"""The on-disk cache of the compiled model kernels (numba ``cache=True``): is it warm, and a hook
called once when a kernel of this package compiles.

A fresh clone (or a new ``NUMBA_CACHE_DIR``) compiles the kernels on first use, for about a
minute; later processes load them from the cache in under a second. The applications use
:func:`on_first_compile` to say so, instead of sitting silent.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from numba.core import event

__all__ = ["kernels_cached", "on_first_compile", "announce_if_cold"]

# the kernels every planar simulation runs (module, function): their cache stands for all
_REPRESENTATIVE = (("_pcc_closed_form", "integrate_rows"), ("_pcc_closed_form", "forward_dynamics_one"))
_state: dict[str, Any] = {"callback": None, "done": False, "listener": None}


def kernels_cached() -> bool:
    """True when the on-disk cache holds a current compiled version of the model kernels
    (numba's index for the kernels exists and matches their source)."""
    for module, name in _REPRESENTATIVE:
        disp = getattr(importlib.import_module(f"{__package__}.{module}"), name)
        try:
            if not disp._cache._cache_file._load_index():
                return False
        except (AttributeError, OSError):  # another numba layout: do not claim it is cold
            continue
    return True


def _announce() -> None:
    if _state["callback"] is not None and not _state["done"]:
        _state["done"] = True
        _state["callback"]()


class _FirstCompile(event.Listener):
    """Calls the callback on the first compilation (a cache miss) of a kernel of this package."""

    def on_start(self, ev: event.Event) -> None:
        disp = (ev.data or {}).get("dispatcher")
        module = getattr(getattr(disp, "py_func", None), "__module__", "") or ""
        if module.startswith(f"{__package__}."):
            _announce()

    def on_end(self, ev: event.Event) -> None:
        pass


def on_first_compile(callback: Callable[[], None]) -> None:
    """Call ``callback()`` once in this process, when the first model kernel compiles (never
    when every kernel loads from the cache). A later call replaces the callback."""
    _state["callback"] = callback
    if _state["listener"] is None:
        _state["listener"] = _FirstCompile()
        event.register("numba:compile", _state["listener"])


def announce_if_cold() -> None:
    """Call the :func:`on_first_compile` callback now if the cache is cold: for work that
    compiles in other processes (a pool of workers), where this process's hook never fires."""
    if _state["callback"] is not None and not _state["done"] and not kernels_cached():
        _announce()
