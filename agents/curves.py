"""The training curve of a run: ``training_curve.png`` from its CSV logs.

One panel per evaluation metric of ``evaluations.csv`` (with the reference ``ref_<metric>``,
e.g. the strongest baseline's score, dashed when the evaluator logged one) and one of the
training episodes' mean return (``rollout/ep_rew_mean`` of ``metrics.csv``), over env steps.
"""

from __future__ import annotations

import csv
from pathlib import Path

from octarm_gym.files import atomic_write

__all__ = ["plot_training_curve"]

SKIP = ("step", "best", "seconds", "return_std", "episode_length")


def _read(path: Path) -> list[dict[str, str]]:
    if not path.is_file():
        return []
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _series(rows: list[dict[str, str]], key: str) -> tuple[list[float], list[float]]:
    xs, ys = [], []
    for r in rows:
        try:
            x, y = float(r["step"]), float(r[key])
        except (KeyError, TypeError, ValueError):
            continue
        xs.append(x)
        ys.append(y)
    return xs, ys


def plot_training_curve(run_dir: str | Path) -> Path | None:
    """Write ``<run>/training_curve.png``; None when there is nothing to plot yet."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    evals = _read(run_dir / "evaluations.csv")
    train_rows = _read(run_dir / "metrics.csv")
    keys = [k for k in (evals[0].keys() if evals else [])
            if k not in SKIP and not k.startswith(("ref_", "rank_"))]
    panels = [("eval", k) for k in keys]
    if any(r.get("rollout/ep_rew_mean") not in (None, "") for r in train_rows):
        panels.append(("train", "rollout/ep_rew_mean"))
    if not panels:
        return None
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.0), squeeze=False)
    for ax, (kind, key) in zip(axes[0], panels):
        rows = evals if kind == "eval" else train_rows
        xs, ys = _series(rows, key)
        ax.plot(xs, ys, "o-" if kind == "eval" else "-", ms=3, label="agent")
        rx, ry = _series(rows, f"ref_{key}")
        if ry:
            ax.plot(rx, ry, "--", color="0.4", label="strongest baseline")
            ax.legend(fontsize=7)
        ax.set_title(("eval " if kind == "eval" else "training ") + key.split("/")[-1],
                     fontsize=9)
        ax.set_xlabel("env steps", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle(run_dir.name, fontsize=9)
    fig.tight_layout()
    out = run_dir / "training_curve.png"
    atomic_write(out, lambda tmp: fig.savefig(tmp, dpi=90, format="png"))
    plt.close(fig)
    return out
