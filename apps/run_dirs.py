"""Output folders of the commands that write results (``leaderboard``, ``reproduce``).

One rule: ``--out ROOT`` is a root folder; every run writes into a new timestamped folder
``ROOT/2026-12-14T101500/`` of it, and ``ROOT/latest`` points at the newest complete run (a
relative symlink, or a text file holding the folder's name where symlinks cannot be made); the
commands call :func:`update_latest` only when a run completes, so a run stopped by Ctrl-C
keeps its folder of partial results and ``latest`` its last complete run.
Two runs started in the same second get ``...T101500`` and ``...T101500-1`` (the folder is
reserved with an atomic ``mkdir``), so nothing is ever overwritten. ``--force`` instead
writes into ``--out`` itself, e.g. ``--force --out results/latest`` re-runs into the newest
run's folder (files of the same name are replaced); a root holding runs (one with a
``latest``) is refused, so ``--force`` never mixes one run's files among others' folders.

Every check runs when the folder is reserved, before any work: a path that is a file, a
parent that is not a folder, a place that cannot be written all raise a ``ValueError`` naming
the path.
"""

from __future__ import annotations

import logging
import os
import tempfile
from datetime import datetime
from pathlib import Path
from typing import Any

__all__ = ["STAMP_FORMAT", "LATEST", "add_output_arguments", "reserve_run_dir", "update_latest",
           "resolve_latest", "check_output_file"]

STAMP_FORMAT = "%Y-%m-%dT%H%M%S"
LATEST = "latest"
MAX_SAME_SECOND = 10_000

log = logging.getLogger(__name__)


def add_output_arguments(parser: Any, default: str, example: str) -> None:
    """``--out ROOT`` (default ``default``) and ``--force`` of a command writing run folders;
    ``example``: a run folder to name in ``--force``'s help, e.g. ``results/latest``."""
    parser.add_argument("--out", type=Path, default=Path(default), metavar="DIR",
                        help="root folder: each run writes into a new timestamped folder of "
                             f"it, DIR/latest points at the newest (default: {default}/)")
    parser.add_argument("--force", action="store_true",
                        help=f"write into --out itself (a run folder, e.g. {example}), "
                             "replacing the files this run writes")


def _check_writable(folder: Path, option: str) -> None:
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise ValueError(f"{option} {folder}: cannot write there ({exc.strerror or exc})") from None


def check_output_file(path: str | Path, option: str) -> Path:
    """Check, before any work, that the file ``path`` can be written (its folder may still
    be missing): not a folder, no parent that is a file, the nearest existing folder
    writable. ValueError naming ``option`` and the path."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{option} {path}: is a folder; give a file name")
    for parent in path.parents:
        if parent.exists() or parent.is_symlink():
            if not parent.is_dir():
                raise ValueError(f"{option} {path}: {parent} exists and is not a folder")
            _check_writable(parent, option)
            break
    return path


def _mkdir(path: Path, option: str, exist_ok: bool) -> bool:
    """``mkdir -p``; False if ``path`` existed (and ``exist_ok``). ValueError naming the path."""
    for parent in [path, *path.parents]:
        if parent.exists() or parent.is_symlink():
            if not parent.is_dir():
                raise ValueError(f"{option} {path}: {parent} exists and is not a folder")
            break
    try:
        path.mkdir(parents=True, exist_ok=exist_ok)
    except FileExistsError:
        if not exist_ok:
            return False
        raise ValueError(f"{option} {path}: exists and is not a folder") from None
    except OSError as exc:
        raise ValueError(f"{option} {path}: cannot create the folder "
                         f"({exc.strerror or exc})") from None
    return True


def reserve_run_dir(out: str | Path, force: bool = False, now: datetime | None = None,
                    option: str = "--out") -> Path:
    """The folder this run writes into, created and checked writable.

    ``force``: ``out`` itself (created if missing; refused if it is a root holding runs).
    Otherwise a new ``out/<timestamp>`` folder (``-1``, ``-2``, ... when taken).
    """
    out = Path(out)
    if force:
        _mkdir(out, option, exist_ok=True)
        if (out / LATEST).exists() or (out / LATEST).is_symlink():
            raise ValueError(f"--force {option} {out}: this folder holds timestamped runs (it "
                             f"has a '{LATEST}'); give one run's folder, e.g. "
                             f"{out / LATEST}")
        _check_writable(out, option)
        return out
    _mkdir(out, option, exist_ok=True)
    _check_writable(out, option)
    stamp = (now or datetime.now()).strftime(STAMP_FORMAT)
    for i in range(MAX_SAME_SECOND):
        candidate = out / (stamp if i == 0 else f"{stamp}-{i}")
        if _mkdir(candidate, option, exist_ok=False):
            return candidate
    raise ValueError(f"{option} {out}: {MAX_SAME_SECOND} runs in the second {stamp} "
                     "already; clean up the folder")


def update_latest(run_dir: str | Path) -> Path | None:
    """Point ``<parent>/latest`` at ``run_dir`` (symlink, else a text file); the path or None.

    Replaces an existing ``latest`` symlink or text file atomically; leaves a real folder
    named ``latest`` alone (with a warning).
    """
    run_dir = Path(run_dir)
    latest = run_dir.parent / LATEST
    if latest.is_dir() and not latest.is_symlink():
        log.warning("%s is a folder, not a pointer: not updated", latest)
        return None
    tmp = run_dir.parent / f".{LATEST}.{os.getpid()}.tmp"
    try:
        try:
            if tmp.is_symlink() or tmp.exists():
                tmp.unlink()
            os.symlink(run_dir.name, tmp, target_is_directory=True)
        except OSError:  # no symlinks here: a text file with the folder's name
            tmp.write_text(run_dir.name + "\n")
        os.replace(tmp, latest)
    except OSError as exc:
        log.warning("could not update %s: %s", latest, exc)
        try:
            tmp.unlink()
        except OSError:
            pass
        return None
    return latest


def resolve_latest(root: str | Path) -> Path | None:
    """The run folder ``root/latest`` points at (symlink or text file), or None."""
    latest = Path(root) / LATEST
    if latest.is_symlink():
        return latest.resolve()
    if latest.is_file():
        name = latest.read_text().strip()
        return Path(root) / name if name else None
    return None
