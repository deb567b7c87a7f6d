"""Plots of a run log (``octarm hardware replay LOG``): configuration and its reference,
regulator voltages before and after the supervisor, safety flags and events, loop timing."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from octarm_gym.files import atomic_write
from octarm_gym.hardware.runlog import read_log
from octarm_gym.hardware.supervisor import Flag


def _column(cycles: list[dict[str, Any]], key: str, width: int | None = None) -> np.ndarray:
    rows = []
    for c in cycles:
        v = c.get(key)
        if v is None:
            v = [np.nan] * (width or 1)
        rows.append([np.nan if x is None else x for x in np.atleast_1d(v)])
    return np.asarray(rows, dtype=float)


def summarize_log(log: dict[str, Any]) -> dict[str, Any]:
    """Cycles, duration, modes, flag counts and the end reason of a read log."""
    cycles = log["cycles"]
    flags = np.array([c.get("flags", 0) for c in cycles], dtype=np.int64)
    modes: dict[str, int] = {}
    for c in cycles:
        modes[c.get("mode", "?")] = modes.get(c.get("mode", "?"), 0) + 1
    return {"cycles": len(cycles),
            "seconds": float(cycles[-1]["t"] - cycles[0]["t"]) if len(cycles) > 1 else 0.0,
            "modes": modes,
            "flags": {f.name.lower(): int(np.count_nonzero(flags & f)) for f in Flag if f},
            "events": len(log["events"]),
            "end": None if log["footer"] is None else log["footer"].get("reason"),
            "complete": log["footer"] is not None}


def plot_log(path: str | Path, out: str | Path | None = None) -> Path:
    """Write a PNG of the run log at ``path`` (default ``<log>.png``); its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = read_log(path)
    cycles = log["cycles"]
    if not cycles:
        raise ValueError(f"{path}: the run log has no control cycles to plot")
    out = Path(out) if out is not None else Path(path).with_suffix(".png")
    header = log["header"]
    t = _column(cycles, "t")[:, 0]
    q = _column(cycles, "q", 6)
    obs = _column(cycles, "obs")
    names = header.get("q_names") or [f"q{i}" for i in range(q.shape[1])]
    sl = header.get("obs_slices", {}).get("q_d")
    v_sent = _column(cycles, "v_sent", 9)
    v_pol = _column(cycles, "v_policy", 9)
    flags = np.array([c.get("flags", 0) for c in cycles], dtype=np.int64)

    fig, axes = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    ax = axes[0]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, name in enumerate(names):
        c = colors[i % len(colors)]
        scale = 1.0 if name.startswith("k") else 10.0
        label = name if scale == 1 else f"{name} x10"
        ax.plot(t, q[:, i] * scale, color=c, lw=1, label=label)
        if sl is not None and obs.shape[1] >= sl[1]:
            ax.plot(t, obs[:, sl[0] + i] * scale, color=c, lw=0.8, ls="--")
    ax.set_ylabel("q (solid), q_d (dashed)\n[1/m; m x10]")
    ax.legend(ncol=6, fontsize=7, loc="upper right")
    ax = axes[1]
    for ch in range(v_sent.shape[1]):
        c = colors[ch % len(colors)]
        ax.plot(t, v_sent[:, ch], color=c, lw=1)
        ax.plot(t, v_pol[:, ch], color=c, lw=0.6, ls=":", alpha=0.7)
    ax.set_ylabel("voltage [V]\nsent (solid), policy (dotted)")
    ax = axes[2]
    shown = [f for f in Flag if f and np.any(flags & f)]
    for row, f in enumerate(shown):
        on = (flags & f) != 0
        ax.fill_between(t, row + 0.1, row + 0.9, where=on, step="post", alpha=0.6)
    ax.set_yticks([r + 0.5 for r in range(len(shown))], [f.name.lower() for f in shown],
                  fontsize=7)
    for ev in log["events"]:
        ax.axvline(ev["t"], color="k", lw=0.6, alpha=0.5)
    ax.set_ylabel("safety flags\n(lines: events)")
    ax = axes[3]
    if t.size > 1:
        ax.plot(t[1:], np.diff(t) * 1e3, lw=0.8)
        nominal = 1e3 / float(header.get("control_hz", 1.0 / np.median(np.diff(t))))
        ax.axhline(nominal, color="k", lw=0.6, ls="--")
    ax.set_ylabel("period [ms]")
    ax.set_xlabel("time [s]")
    end = log["footer"]["reason"] if log["footer"] else "no footer: the run did not end cleanly"
    fig.suptitle(f"{header.get('task')} on {header.get('target')}, "
                 f"{header.get('policy', '')} - {end}", fontsize=9)
    fig.tight_layout()
    atomic_write(out, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
    return out


__all__ = ["summarize_log", "plot_log"]
