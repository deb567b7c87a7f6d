"""The progress bar of long commands (``leaderboard``, ``reproduce``): one rich bar on stderr.

Log records printed while the bar runs appear above it: :func:`octarm_gym.apps.cli.main`
logs to whatever ``sys.stderr`` is at the time of each record, which the bar redirects.
"""

from __future__ import annotations

from typing import Any

__all__ = ["progress_bar"]


def progress_bar(enabled: bool = True, console: Any = None) -> Any:
    """A :class:`rich.progress.Progress`: description, bar, done/total, elapsed, eta.

    ``console``: where to draw (default: a console on stderr); ``enabled=False``: silent.
    """
    from rich import progress as rp
    from rich.console import Console

    return rp.Progress(rp.TextColumn("[bold]{task.description}"), rp.BarColumn(),
                       rp.MofNCompleteColumn(), rp.TimeElapsedColumn(), rp.TextColumn("eta"),
                       rp.TimeRemainingColumn(),
                       console=console if console is not None else Console(stderr=True),
                       disable=not enabled, transient=False)
