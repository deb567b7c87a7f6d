"""``octarm reproduce {chapter3, chapter4, chapter5, all} --out DIR [--quick]``.

Re-runs the thesis's simulation studies (``octarm_gym.apps.reproduce.chapterN.run``), writes their
PNG figures into ``DIR`` and merges their numbers into ``DIR/summary.json`` (one key per
chapter; chapters already in an existing summary and not re-run are kept).
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import time
from pathlib import Path
from typing import Any

NAME = "reproduce"
HELP = "re-run the thesis simulation studies and write their figures"
CHOICES = ("chapter3", "chapter4", "chapter5", "all")
DEFAULT_OUT = "reproduce_out"

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("chapter", choices=CHOICES,
                        help="which chapter's studies to re-run ('all': every chapter)")
    parser.add_argument("--out", type=Path, default=Path(DEFAULT_OUT), metavar="DIR",
                        help=f"output directory for the figures and summary.json "
                             f"(default: {DEFAULT_OUT}/)")
    parser.add_argument("--quick", action="store_true",
                        help="shorter simulations (a smoke test of the figures, not the numbers)")


def _chapter_module(chapter: str) -> Any:
    name = f"octarm_gym.apps.reproduce.{chapter}"
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name != name:
            raise
        raise ValueError(f"the {chapter} reproduction is not available in this build "
                         f"(no module {name})") from None


def run(args: argparse.Namespace) -> int:
    from octarm_gym.apps.reproduce import CHAPTERS
    from octarm_gym.apps.reproduce.common import write_json

    chapters = list(CHAPTERS) if args.chapter == "all" else [args.chapter]
    modules = {ch: _chapter_module(ch) for ch in chapters}  # fail before any work
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summary_path = out / "summary.json"
    summary: dict[str, Any] = {}
    if summary_path.is_file():
        try:
            summary = json.loads(summary_path.read_text())
        except (OSError, json.JSONDecodeError):
            log.warning("ignoring the unreadable %s", summary_path)
            summary = {}
        if not isinstance(summary, dict):
            summary = {}
    written: dict[str, list[str]] = {}
    for ch, mod in modules.items():
        log.info("%s: running%s ...", ch, " (quick)" if args.quick else "")
        t0 = time.perf_counter()
        result = mod.run(out, quick=bool(args.quick))
        log.info("%s: done in %.1f s", ch, time.perf_counter() - t0)
        summary[ch] = result
        write_json(summary_path, summary)  # after each chapter: partial results survive
        figs = result.get("figures") if isinstance(result, dict) else None
        written[ch] = list(figs) if figs else []
    print(f"summary: {summary_path}")
    for ch, figs in written.items():
        if not figs:  # a chapter that does not list its figures: show what is there
            figs = sorted(p.name for p in out.glob(f"fig{ch.removeprefix('chapter')}_*.png"))
        print(f"{ch}: {len(figs)} figures in {out}/")
        for name in figs:
            print(f"  {name}")
    return 0
