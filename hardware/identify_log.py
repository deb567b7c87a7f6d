"""Run logs as identification data: :class:`~octarm_gym.model.identification.Segment` s and
the known part of the plant (:class:`~octarm_gym.model.identification.Plant`).

A segment is a stretch of consecutive ``RUN`` cycles of a run log (``octarm hardware
excite`` or ``octarm deploy``): the voltages sent in each period and the encoder-derived
``q`` measured at its end. A cycle that is not ``RUN``, not fresh, or not the step after the
previous one ends a segment. The first ``RUN`` cycle of a segment gives its start
(``q_start``, and ``v_hold``: the outputs held before the run, with settled pressures).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from octarm_gym.envs.tasks import BY_FAMILY
from octarm_gym.hardware.calibration import Calibration, load_calibration
from octarm_gym.hardware.hidden import scale_regulator_gains
from octarm_gym.hardware.protocol import N_CHANNELS
from octarm_gym.hardware.runlog import read_log
from octarm_gym.model.actuation import PneumaticParams
from octarm_gym.model.identification import Plant, Segment
from octarm_gym.model.model_file import load_model_file

MIN_SEGMENT_S = 2.0


def _array(cycle: dict[str, Any], key: str, size: int) -> np.ndarray | None:
    value = cycle.get(key)
    if value is None:
        return None
    arr = np.asarray(value, dtype=float).reshape(-1)
    return arr if arr.shape == (size,) and np.all(np.isfinite(arr)) else None


def log_segments(path: str | Path, min_seconds: float = MIN_SEGMENT_S
                 ) -> tuple[dict[str, Any], list[Segment]]:
    """The header of the run log ``path`` and its segments of at least ``min_seconds``.
    A ValueError (one line) names a log with no cycles, no voltages or no usable stretch."""
    log = read_log(path)
    header, cycles = log["header"], log["cycles"]
    if not cycles:
        raise ValueError(f"{path}: the run log has no control cycles")
    rate = header.get("control_hz")
    if not isinstance(rate, (int, float)) or rate <= 0:
        raise ValueError(f"{path}: the header has no control rate")
    h = 1.0 / float(rate)
    n_dof = len(header.get("q_names") or []) or 6
    if all(c.get("v_sent") is None for c in cycles):
        raise ValueError(f"{path}: the run log has no voltages (v_sent) to identify from")
    segments: list[Segment] = []
    run: list[tuple[np.ndarray, np.ndarray]] = []
    last_step = None

    def close() -> None:
        if len(run) * h >= min_seconds:
            v = np.array([r[0] for r in run])
            q = np.array([r[1] for r in run])
            segments.append(Segment(h, v[1:], v[0], q[1:], q[0]))
        run.clear()

    for c in cycles:
        v, q = _array(c, "v_sent", N_CHANNELS), _array(c, "q", n_dof)
        step = c.get("step")
        usable = (c.get("mode") == "RUN" and c.get("fresh", True) and v is not None
                  and q is not None)
        if not usable or (last_step is not None and step != last_step + 1):
            close()
        if usable:
            run.append((v, q))
        last_step = step
    close()
    if not segments:
        raise ValueError(f"{path}: no stretch of at least {min_seconds:g} s of consecutive "
                         f"RUN cycles with voltages and states")
    return header, segments


def known_plant(header: dict[str, Any], calibration: str | Path | Calibration | None = None,
                model: str | Path | None = None) -> tuple[Plant, np.ndarray]:
    """What the identification takes as known, for the task and calibration of a log's
    ``header`` (``calibration``, ``model`` override them): the nominal arm (``model``: a
    model YAML, whose ``pneumatic:`` block applies), the actuator geometry, the regulators.
    Also returns the regulator-gain factors already in ``model`` (ones without)."""
    task = header.get("task") or BY_FAMILY["tracking"].id
    cal = load_calibration(calibration if calibration is not None else header.get("calibration"))
    sim = gym.make(task).unwrapped
    params = sim.nominal_params
    block = cal.pneumatic_block(sim.config["pneumatic"])
    prior_gain = np.ones(params.n_sections)
    if model is not None:  # the file's pneumatic entries override the rig's and the task's
        params, extra = load_model_file(model)
        params = params.replace(gravity=sim.nominal_params.gravity)
        if extra.get("regulator_gain") is not None:
            prior_gain = np.broadcast_to(np.asarray(extra["regulator_gain"], float),
                                         prior_gain.shape).copy()
        block.update({k: v for k, v in extra.items() if k != "regulator_gain"})
    pneumatic = PneumaticParams.from_dict(block, params.n_sections)
    gain = cal.regulators.gain * np.repeat(prior_gain, 3)
    return Plant(params, pneumatic, gain, cal.regulators.offset, float(sim.physics_dt)), \
        prior_gain


def identified_calibration(cal: Calibration, model: str | Path | None) -> Calibration:
    """``cal`` with the regulator gains of an identified model file (its
    ``pneumatic.regulator_gain`` per section times the calibrated pressure per volt), so
    that the allocation's voltages give the pressures it asks for on that rig."""
    if model is None:
        return cal
    gain = load_model_file(model)[1].get("regulator_gain")
    return cal if gain is None else scale_regulator_gains(cal, gain)


def read_logs(paths: Sequence[str | Path], calibration: Any = None, model: Any = None
              ) -> tuple[Plant, np.ndarray, list[Segment]]:
    """The known plant (from the first log's header) and the segments of every log."""
    if not paths:
        raise ValueError("give at least one run log")
    segments: list[Segment] = []
    plant = prior = None
    for path in paths:
        header, segs = log_segments(path)
        if plant is None:
            plant, prior = known_plant(header, calibration, model)
        segments += segs
    rates = {s.h for s in segments}
    if len(rates) > 1:
        raise ValueError(f"the logs have different control rates {sorted(1 / h for h in rates)}")
    return plant, prior, segments


__all__ = ["MIN_SEGMENT_S", "log_segments", "known_plant", "identified_calibration",
           "read_logs"]
