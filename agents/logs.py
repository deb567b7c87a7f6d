"""Training logs: the metrics CSV (appended across resumes) and the SB3 logger of a run.

SB3's own CSV writer truncates its file when a run starts; :class:`AppendingCSV` instead keeps
the rows of earlier sessions (dropping those past the step a resumed run continues from),
adds columns as new keys appear, and flushes every row, so a killed run keeps its log.
"""

from __future__ import annotations

import csv
import io
import logging
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from stable_baselines3.common.logger import KVWriter, Logger

from octarm_gym.files import atomic_write_text

__all__ = ["AppendingCSV", "make_logger"]

log = logging.getLogger(__name__)


def _scalar(value: Any) -> Any:
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, (int, str)):
        return value
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else ""


class AppendingCSV(KVWriter):
    """A CSV of one row per logger dump: ``step`` then the keys in order of appearance.

    ``until``: rows of an existing file with ``step > until`` are dropped (a resumed run
    continues from the checkpoint at ``until``; later rows came from the lost interval).
    """

    def __init__(self, path: str | Path, until: int | None = None, step_key: str = "step"
                 ) -> None:
        self.path = Path(path)
        self.step_key = step_key
        self.columns: list[str] = [step_key]
        self.rows: list[dict[str, Any]] = []
        if self.path.is_file() and until is not None:
            with self.path.open(newline="") as fh:
                reader = csv.DictReader(fh)
                self.columns = list(reader.fieldnames or [step_key])
                for row in reader:
                    try:
                        if int(float(row.get(step_key) or 0)) <= until:
                            self.rows.append(row)
                    except ValueError:
                        continue
        self._rewrite()

    def _rewrite(self) -> None:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=self.columns, extrasaction="ignore")
        w.writeheader()
        w.writerows(self.rows)
        atomic_write_text(self.path, buf.getvalue())

    def append(self, values: Mapping[str, Any], step: int) -> None:
        row = {self.step_key: int(step)}
        for k, v in values.items():
            s = _scalar(v)
            if s is not None:
                row[k] = s
        self.rows.append(row)
        new = [k for k in row if k not in self.columns]
        if new:
            self.columns.extend(new)
            self._rewrite()
            return
        with self.path.open("a", newline="") as fh:
            csv.DictWriter(fh, fieldnames=self.columns, extrasaction="ignore").writerow(row)
            fh.flush()

    # SB3 KVWriter interface
    def write(self, key_values: dict[str, Any], key_excluded: dict[str, tuple[str, ...]],
              step: int = 0) -> None:
        values = {k: v for k, v in key_values.items()
                  if not (key_excluded.get(k) and "csv" in key_excluded[k])}
        self.append(values, step)

    def close(self) -> None:
        pass


def make_logger(metrics_csv: Path, tensorboard_dir: Path | None, until: int | None) -> Logger:
    """An SB3 logger writing ``metrics_csv`` and, if available, TensorBoard event files."""
    formats: list[KVWriter] = [AppendingCSV(metrics_csv, until)]
    if tensorboard_dir is not None:
        try:
            from stable_baselines3.common.logger import TensorBoardOutputFormat

            formats.append(TensorBoardOutputFormat(str(tensorboard_dir)))
        except (ImportError, AssertionError):  # SB3 asserts that tensorboard is installed
            log.warning("TensorBoard logs skipped: install tensorboard (pip install "
                        "'octarm-gym[train]')")
    return Logger(folder=None, output_formats=formats)
