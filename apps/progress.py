"""The progress bar of long commands (``leaderboard``, ``reproduce``): one rich bar on stderr;
with the bar off or stderr not a terminal, one plain line every few seconds instead.

Log records printed while the bar runs appear above it: :func:`octarm_gym.apps.cli.main`
logs to whatever ``sys.stderr`` is at the time of each record, which the bar redirects.
"""

from __future__ import annotations

import sys
import threading
from typing import Any

__all__ = ["progress_bar"]


def progress_bar(enabled: bool = True, console: Any = None, every: float = 5.0) -> Any:
    """A :class:`rich.progress.Progress`: description, bar, done/total, elapsed, eta.

    ``console``: where to draw (default: a console on stderr). ``enabled=False``, or a console
    that is not a terminal (output piped or to a file, where a live bar cannot draw): no bar,
    but a line ``<description>: <done>/<total>, <elapsed> s`` on stderr every ``every`` s
    (and, with the bar on, a last one at the end, as a bar leaves its final state).
    """
    from rich import progress as rp
    from rich.console import Console

    console = console if console is not None else Console(stderr=True)
    if not enabled or not console.is_terminal:
        return _line_progress(rp.Progress, every, final=enabled)
    return rp.Progress(rp.TextColumn("[bold]{task.description}"), rp.BarColumn(),
                       rp.MofNCompleteColumn(), rp.TimeElapsedColumn(), rp.TextColumn("eta"),
                       rp.TimeRemainingColumn(), console=console, transient=False)


def _line_progress(base: type, every: float, final: bool) -> Any:
    """A disabled ``base`` (a rich Progress, which still counts) that prints its unfinished
    tasks to ``sys.stderr`` every ``every`` seconds while it runs (and every task at the end
    if ``final``)."""

    class LineProgress(base):  # type: ignore[misc, valid-type]
        _beat: threading.Thread | None = None

        def start(self) -> None:
            super().start()
            self._halt = threading.Event()
            self._beat = threading.Thread(target=self._lines, daemon=True)
            self._beat.start()

        def stop(self) -> None:
            if self._beat is not None:
                self._halt.set()
                self._beat.join()
                self._beat = None
                if final:
                    self._print(self.tasks)
            super().stop()

        def _lines(self) -> None:
            while not self._halt.wait(every):
                self._print([t for t in self.tasks if not t.finished])

        @staticmethod
        def _print(tasks: Any) -> None:
            for t in tasks:
                total = "?" if t.total is None else f"{t.total:g}"
                print(f"{t.description}: {t.completed:g}/{total}, {t.elapsed or 0.0:.0f} s",
                      file=sys.stderr, flush=True)

    return LineProgress(disable=True)
