"""``octarm reproduce {chapter3, chapter4, chapter5, all, experiment3} [--out ROOT] [--quick]
[--force] [--model pcc|appendix_d]``.

Re-runs the thesis's simulation studies (``octarm_gym.apps.reproduce.chapterN.run``) and
writes their PNG figures and ``summary.json`` (one key per chapter) into a new timestamped
run folder under ``--out`` (default ``results/reproduce/``); ``ROOT/latest`` points at the
newest complete run (one stopped by Ctrl-C keeps its finished chapters and does not move it;
:mod:`octarm_gym.apps.run_dirs`). ``--force --out DIR`` writes into ``DIR`` itself,
e.g. ``results/reproduce/latest``: the chapters re-run replace their figures and their keys of
``DIR/summary.json``, the other chapters' keys are kept. Without ``--force`` no existing
``summary.json`` is ever read, merged into or replaced. ``--model appendix_d`` (chapter 3
only) runs the plant and the controllers' nominal model on the thesis's printed Appendix D
model instead of the PCC model. ``experiment3`` (not in ``all``) runs the thesis's experiment
of Section 3.4 on the emulated rig (:mod:`octarm_gym.apps.reproduce.experiment3`).
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import sys
import time
from pathlib import Path
from typing import Any

from octarm_gym.apps.errors import UsageError, user_input
from octarm_gym.apps.run_dirs import add_output_arguments
from octarm_gym.envs.config import MODELS

NAME = "reproduce"
HELP = "re-run the thesis simulation studies and write their figures"
CHOICES = ("chapter3", "chapter4", "chapter5", "all", "experiment3")
DEFAULT_OUT = "results/reproduce"

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("chapter", choices=CHOICES,
                        help="which chapter's studies to re-run ('all': every chapter; "
                        "'experiment3': the thesis's Section 3.4 experiment on the emulated rig)")
    add_output_arguments(parser, DEFAULT_OUT, f"{DEFAULT_OUT}/latest; the chapters not re-run "
                         "keep their summary.json entries")
    parser.add_argument("--quick", action="store_true",
                        help="shorter simulations (a smoke test of the figures, not the numbers)")
    parser.add_argument("--model", choices=MODELS, default="pcc",
                        help="plant and nominal model of the chapter 3 runs: 'pcc' (default, "
                        "docs/MODEL.md 3) or 'appendix_d' (the thesis's printed Appendix D model)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _chapter_module(chapter: str) -> Any:
    name = f"octarm_gym.apps.reproduce.{chapter}"
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name != name:
            raise
        raise UsageError(f"the {chapter} reproduction is not available in this build "
                         f"(no module {name})") from None


def _existing_summary(path: Path) -> dict[str, Any]:
    """The summary of the run folder ``--force`` writes into (chapters not re-run are kept)."""
    if not path.exists():
        return {}
    try:
        summary = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UsageError(f"--force: {path} is not a readable summary ({exc}); move it away "
                         "or choose another folder") from None
    if not isinstance(summary, dict):
        raise UsageError(f"--force: {path} is not a summary (a JSON object of chapters); "
                         "move it away or choose another folder")
    return summary


def run(args: argparse.Namespace) -> int:
    from octarm_gym.apps.progress import progress_bar
    from octarm_gym.apps.reproduce import CHAPTERS
    from octarm_gym.apps.reproduce.common import write_json
    from octarm_gym.apps.run_dirs import LATEST, reserve_run_dir, update_latest

    chapters = list(CHAPTERS) if args.chapter == "all" else [args.chapter]
    model = getattr(args, "model", "pcc")
    if model != "pcc" and chapters != ["chapter3"]:
        raise UsageError(f"--model {model} applies to chapter3 only (the Appendix D model is "
                         "undefined near k = 0, where the chapter 4 and 5 studies go)")
    extra = {} if model == "pcc" else {"model": model}
    with user_input():  # everything checked before any simulation
        modules = {ch: _chapter_module(ch) for ch in chapters}
        total = sum(mod.count_episodes() for mod in modules.values())
        out = reserve_run_dir(args.out, force=args.force)
    summary_path = out / "summary.json"
    summary = _existing_summary(summary_path) if args.force else {}
    written: dict[str, list[str]] = {}
    try:
        with progress_bar(not args.no_progress) as bar:
            task = bar.add_task("reproduce", total=total)
            for ch, mod in modules.items():
                log.info("%s: running%s ...", ch, " (quick)" if args.quick else "")
                t0 = time.perf_counter()
                result = mod.run(out, quick=bool(args.quick), progress=lambda what, ch=ch: (
                    bar.update(task, advance=1, description=f"{ch} {what}")), **extra)
                log.info("%s: done in %.1f s", ch, time.perf_counter() - t0)
                summary[ch] = result
                write_json(summary_path, summary)  # after each chapter: partial results survive
                figs = result.get("figures") if isinstance(result, dict) else None
                written[ch] = list(figs) if figs else []
    except KeyboardInterrupt:  # `latest` stays at the newest complete run
        print(f"PARTIAL: {len(written)} of {len(modules)} chapter(s) done in {out}; "
              f"{LATEST} not moved", file=sys.stderr)
        raise
    if not args.force:
        update_latest(out)
    print(f"summary: {summary_path}")
    for ch, figs in written.items():
        if not figs:  # a chapter that does not list its figures: show what is there
            figs = sorted(p.name for p in out.glob(f"fig{ch.removeprefix('chapter')}_*.png"))
        print(f"{ch}: {len(figs)} figures in {out}/")
        for name in figs:
            print(f"  {name}")
    return 0
