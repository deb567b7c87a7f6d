"""The shipped reference agents: small run directories trained from ``configs/agents/*.yml``.

Each folder ``zoo/<name>/`` is a finished run of ``octarm train <name>`` reduced to what its
policy and its record need (``RunDir.ship``): ``model.zip``, ``vecnormalize.pkl``, the resolved
``config.yml``, ``run.json`` (steps, wall time, machine), the evaluation and metrics CSVs and
``training_curve.png``. The leaderboard config lists the ones it ranks (``trained:``);
``benchmarks/train_agents.py --ship agents/zoo`` trains and refreshes them.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["ZOO_DIR", "shipped_names", "shipped_run"]

ZOO_DIR = Path(__file__).resolve().parent


def shipped_names() -> list[str]:
    """The names of the shipped agents (folders holding a ``config.yml``), sorted."""
    return sorted(p.name for p in ZOO_DIR.iterdir() if (p / "config.yml").is_file())


def shipped_run(name: str) -> Path:
    """The run directory of the shipped agent ``name``; ValueError naming the valid ones."""
    path = ZOO_DIR / name
    if not name or "/" in name or not (path / "config.yml").is_file():
        raise ValueError(f"unknown shipped agent {name!r}; shipped agents are "
                         f"{shipped_names()}")
    return path
