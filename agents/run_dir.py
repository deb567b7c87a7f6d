"""The run directory of a training run, and its crash-safe checkpoints.

Layout::

    <run>/config.yml           the resolved agent config (rl-zoo3 format, loads unchanged)
    <run>/run.json             status (running | finished | interrupted), steps, wall time,
                               env steps/s, the training env's interface, versions
    <run>/checkpoints/step_000050000/   model.zip, vecnormalize.pkl, replay_buffer.pkl
    <run>/best/                model.zip, vecnormalize.pkl of the best evaluation
    <run>/model.zip, <run>/vecnormalize.pkl   copies of the final checkpoint
    <run>/metrics.csv          the SB3 logger's values (one row per dump)
    <run>/evaluations.csv      one row per periodic evaluation
    <run>/tb/                  TensorBoard logs
    <run>/training_curve.png   evaluation score and training return over env steps

A checkpoint is written into a hidden temporary folder, flushed to disk, then renamed to
``step_<N>`` in one ``os.rename``: a folder named ``step_*`` is always complete, so a run
killed at any moment (Ctrl-C, SIGKILL, power loss) resumes from its newest complete
checkpoint and loses at most one checkpoint interval.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from octarm_gym.files import atomic_write, write_json

__all__ = ["RunDir", "MODEL", "VECNORM", "REPLAY"]

MODEL = "model.zip"
VECNORM = "vecnormalize.pkl"
REPLAY = "replay_buffer.pkl"
_STEP = re.compile(r"^step_(\d+)$")
# what a shipped run keeps (RunDir.ship)
SHIPPED = ("config.yml", "run.json", MODEL, VECNORM, "evaluations.csv", "metrics.csv",
           "reference.json", "training_curve.png")


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def _fsync_tree(path: Path) -> None:
    for f in path.iterdir():
        if f.is_file():
            with open(f, "rb") as fh:
                os.fsync(fh.fileno())
    _fsync_dir(path)


class RunDir:
    """Paths and checkpoint bookkeeping of one run directory."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    # ---------------------------------------------------------------- paths
    @property
    def config(self) -> Path:
        return self.path / "config.yml"

    @property
    def info(self) -> Path:
        return self.path / "run.json"

    @property
    def checkpoints(self) -> Path:
        return self.path / "checkpoints"

    @property
    def best(self) -> Path:
        return self.path / "best"

    @property
    def metrics(self) -> Path:
        return self.path / "metrics.csv"

    @property
    def evaluations(self) -> Path:
        return self.path / "evaluations.csv"

    @property
    def tensorboard(self) -> Path:
        return self.path / "tb"

    @property
    def curve(self) -> Path:
        return self.path / "training_curve.png"

    def is_run(self) -> bool:
        """Whether the folder holds a run (a ``config.yml``)."""
        return self.config.is_file()

    # ---------------------------------------------------------------- run.json
    def read_info(self) -> dict[str, Any]:
        try:
            return json.loads(self.info.read_text())
        except FileNotFoundError:
            return {}
        except json.JSONDecodeError as exc:
            raise ValueError(f"{self.info}: not valid JSON ({exc})") from None

    def write_info(self, info: dict[str, Any]) -> None:
        write_json(self.info, info)

    # ---------------------------------------------------------------- checkpoints
    def checkpoint_dirs(self) -> list[tuple[int, Path]]:
        """Complete checkpoints ``(step, folder)``, oldest first."""
        if not self.checkpoints.is_dir():
            return []
        out = []
        for p in self.checkpoints.iterdir():
            m = _STEP.match(p.name)
            if m and p.is_dir() and (p / MODEL).is_file():
                out.append((int(m.group(1)), p))
        return sorted(out)

    def latest_checkpoint(self) -> tuple[int, Path] | None:
        dirs = self.checkpoint_dirs()
        return dirs[-1] if dirs else None

    def write_checkpoint(self, step: int, save: Callable[[Path], None], keep: int = 2,
                         drop_from_old: tuple[str, ...] = (REPLAY,)) -> Path:
        """``save(folder)`` into a temporary folder, then rename it to ``step_<step>``.

        Keeps the newest ``keep`` checkpoints; from the older kept ones, the files
        ``drop_from_old`` (the replay buffer: large, needed only to resume) are deleted.
        """
        self.checkpoints.mkdir(parents=True, exist_ok=True)
        final = self.checkpoints / f"step_{step:09d}"
        tmp = self.checkpoints / f".tmp-step_{step:09d}-{os.getpid()}"
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir()
        try:
            save(tmp)
            _fsync_tree(tmp)
            if final.exists():  # the same step again (e.g. interrupted right after one)
                shutil.rmtree(final)
            os.rename(tmp, final)
            _fsync_dir(self.checkpoints)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        dirs = self.checkpoint_dirs()
        for _, old in dirs[:-keep]:
            shutil.rmtree(old, ignore_errors=True)
        for _, old in dirs[-keep:-1]:
            for name in drop_from_old:
                (old / name).unlink(missing_ok=True)
        return final

    def write_best(self, save: Callable[[Path], None]) -> Path:
        """Replace ``best/`` with what ``save(folder)`` writes (temporary folder + rename)."""
        tmp = self.path / f".tmp-best-{os.getpid()}"
        old = self.path / f".old-best-{os.getpid()}"
        for p in (tmp, old):
            if p.exists():
                shutil.rmtree(p)
        tmp.mkdir(parents=True)
        try:
            save(tmp)
            _fsync_tree(tmp)
            if self.best.exists():
                os.rename(self.best, old)
            os.rename(tmp, self.best)
            _fsync_dir(self.path)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        shutil.rmtree(old, ignore_errors=True)
        return self.best

    def clean_temporaries(self) -> None:
        """Remove the temporary folders a killed run left behind."""
        for folder in (self.path, self.checkpoints):
            if folder.is_dir():
                for p in folder.glob(".tmp-*"):
                    shutil.rmtree(p, ignore_errors=True) if p.is_dir() else p.unlink()
        if not self.best.exists():  # killed between the two renames of write_best
            olds = sorted(self.path.glob(".old-best-*"))
            if olds:
                os.rename(olds[-1], self.best)
        for p in self.path.glob(".old-best-*"):
            shutil.rmtree(p, ignore_errors=True)

    def copy_final(self, checkpoint: Path) -> None:
        """Copy a checkpoint's model and normalization to the run's top level (atomically)."""
        for name in (VECNORM, MODEL):
            src = checkpoint / name
            if src.is_file():
                atomic_write(self.path / name, lambda tmp, s=src: shutil.copyfile(s, tmp))

    def ship(self, dest: str | Path, checkpoint: str = "latest") -> Path:
        """Copy what a policy and its record need (no checkpoints, replay buffer or
        TensorBoard logs: small files to keep in a repository) into ``dest``.

        ``checkpoint``: ``latest`` (the final model of a finished run), ``best`` (the best
        periodic evaluation, as rl-zoo3's ``best_model``; also of an interrupted run) or
        ``step_<N>``; the shipped ``run.json`` records it as ``shipped`` (checkpoint, step).
        """
        dest = Path(dest)
        info = self.read_info()
        if checkpoint == "latest" and info.get("status") != "finished":
            raise ValueError(f"{self.path}: only a finished run ships its latest model (status "
                             f"{info.get('status')!r}); ship checkpoint 'best' or 'step_<N>'")
        policy = self.policy_files(checkpoint)
        dest.mkdir(parents=True, exist_ok=True)
        for name in SHIPPED:
            if name == "run.json":
                continue  # written below, with what was shipped
            src = (policy if name in (MODEL, VECNORM) else self.path) / name
            if src.is_file():
                atomic_write(dest / name, lambda tmp, s=src: shutil.copyfile(s, tmp))
        if checkpoint == "best":
            step = self.best_step()
        else:
            match = _STEP.match(policy.name)
            step = int(match.group(1)) if match else info.get("steps")
        info["shipped"] = {"checkpoint": checkpoint, "step": step}
        write_json(dest / "run.json", info)
        return dest

    def best_step(self) -> int | None:
        """The step of the best evaluation (``evaluations.csv``'s row marked ``best``)."""
        import csv

        if not self.evaluations.is_file():
            return None
        with self.evaluations.open() as fh:
            rows = [r for r in csv.DictReader(fh) if r.get("best") == "1"]
        return int(float(rows[-1]["step"])) if rows else None

    def policy_files(self, checkpoint: str = "latest") -> Path:
        """The folder holding ``model.zip`` (+ ``vecnormalize.pkl``) of ``checkpoint``:
        ``latest`` (the newest checkpoint: the final model of a finished run; the top-level
        ``model.zip`` of a shipped run without checkpoints), ``best``, or ``step_<N>``."""
        if checkpoint == "latest":
            last = self.latest_checkpoint()
            if last is not None:
                return last[1]
            if (self.path / MODEL).is_file():  # a shipped run: the final model only
                return self.path
            raise ValueError(f"{self.path}: no checkpoint yet (a run writes its first "
                             f"one after checkpoint_freq steps)")
        if checkpoint == "best":
            if not (self.best / MODEL).is_file():
                raise ValueError(f"{self.path}: no best/ model (the run has no evaluation)")
            return self.best
        folder = self.checkpoints / checkpoint
        if _STEP.match(checkpoint) and (folder / MODEL).is_file():
            return folder
        have = [p.name for _, p in self.checkpoint_dirs()]
        raise ValueError(f"{self.path}: unknown checkpoint {checkpoint!r}; valid ones are "
                         f"['latest', 'best'] + {have}")
