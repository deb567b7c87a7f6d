"""Helpers shared by the chapter reproductions: figures, atomic writes (and, re-exported, the
one rollout of the applications, :mod:`octarm_gym.evaluation.rollout`).

Figures are drawn on :class:`matplotlib.figure.Figure` with the Agg canvas (no pyplot, no
global backend switch, no display needed). Every file is written atomically: to a temporary
file in the target directory, then :func:`os.replace`, so an interrupted run never leaves a
half-written PNG or JSON behind.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from octarm_gym.evaluation.rollout import Rollout, rollout
from octarm_gym.files import atomic_write, to_jsonable, write_json

__all__ = [
    "Rollout", "rollout", "new_figure", "save_figure", "write_json", "atomic_write",
    "to_jsonable", "plot_dof_grid", "PLANAR_DOF_LABELS", "PLANAR_ERROR_UNITS",
    "PLANAR_FORCE_UNITS",
]

PLANAR_DOF_LABELS = ("s1", "k1", "s2", "k2", "s3", "k3")
PLANAR_ERROR_UNITS = ("m", "1/m", "m", "1/m", "m", "1/m")
PLANAR_FORCE_UNITS = ("N", "N m^2", "N", "N m^2", "N", "N m^2")


# ---------------------------------------------------------------------------- files
# atomic writes and strict JSON live in octarm_gym.files (shared with the leaderboard)


# ---------------------------------------------------------------------------- figures
def new_figure(nrows: int = 1, ncols: int = 1, figsize: tuple[float, float] = (10.0, 7.0),
               sharex: bool = True) -> tuple[Any, np.ndarray]:
    """A Figure on the Agg canvas and its axes array ``(nrows, ncols)``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=False)
    return fig, axes


def save_figure(fig: Any, path: str | Path, dpi: int = 110) -> Path:
    """Save ``fig`` as PNG at ``path``, atomically."""
    return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))


def plot_dof_grid(path: str | Path, t: np.ndarray, series: Mapping[str, np.ndarray],
                  title: str, ylabel: str, units: Sequence[str] = PLANAR_ERROR_UNITS,
                  labels: Sequence[str] = PLANAR_DOF_LABELS, ylims: Sequence[Any] | None = None,
                  ncols: int = 2, yscale: str = "linear") -> Path:
    """One subplot per DOF (rows of ``ncols``), each curve of ``series`` in it.

    ``series`` maps a legend label to ``y`` ``(T, n)`` sampled at ``t``, or to a pair
    ``(t_own, y)`` (curves of different lengths, e.g. an episode that terminated early).
    ``ylabel`` is prefixed to each DOF's label, e.g. ``"e"`` -> ``"e s1 [m]"``.
    """
    n = len(labels)
    nrows = int(math.ceil(n / ncols))
    fig, axes = new_figure(nrows, ncols, figsize=(11.0, 2.3 * nrows + 0.8))
    for j in range(n):
        ax = axes[j // ncols, j % ncols]
        for name, y in series.items():
            tt, yy = y if isinstance(y, tuple) else (t, y)
            ax.plot(tt, np.asarray(yy)[:, j], lw=0.9, label=name)
        ax.set_ylabel(f"{ylabel} {labels[j]} [{units[j]}]")
        ax.set_yscale(yscale)
        ax.grid(True, alpha=0.3)
        if ylims is not None and ylims[j] is not None:
            ax.set_ylim(*ylims[j])
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    if len(series) > 1:
        axes[0, 0].legend(fontsize=8, loc="best")
    fig.suptitle(title, fontsize=11)
    return save_figure(fig, path)
