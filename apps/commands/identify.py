"""``octarm identify LOG... --out model.yaml``: fit what the thesis model cannot know to run
logs (``octarm hardware excite`` or ``octarm deploy``): per-section masses, ke, kb, damping,
the regulators' gain and the pressure lag (``octarm_gym.model.identification``: equation
error, then simulation error over short windows; scipy least squares with bounds, 95 %
intervals from the Jacobian). Prints the fit and writes a model YAML with the layout of
``configs/model/octarm.yaml`` plus a ``pneumatic:`` block (``time_constant``,
``regulator_gain``), which every command takes as ``--model`` and every env as ``params=``.
"""

from __future__ import annotations

import argparse
import logging
import os
from pathlib import Path

import numpy as np

from octarm_gym.apps.errors import UsageError, user_input

NAME = "identify"
HELP = "fit the arm's masses, stiffnesses, damping, regulator gains and lag to run logs"

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("logs", nargs="+", metavar="LOG", help="run.jsonl files of the rig")
    parser.add_argument("--out", required=True, metavar="YAML", help="the model file to write")
    parser.add_argument("--calibration", metavar="YAML",
                        help="the rig's calibration (default: the one the log names)")
    parser.add_argument("--model", metavar="YAML",
                        help="the nominal model to start from (default: the task's)")
    parser.add_argument("--equation-only", action="store_true",
                        help="stop after the equation-error fit")
    parser.add_argument("--window", type=float, default=2.0, metavar="S",
                        help="simulation-error window length [s] (default 2)")
    parser.add_argument("--windows", type=int, metavar="N",
                        help="use at most N simulation-error windows (default: all)")


def model_file_option(value: str | None, option: str = "--model") -> str | None:
    """``--model FILE`` of any command: the absolute path of a valid model YAML (the layout
    of ``configs/model/octarm.yaml``, optionally with a ``pneumatic:`` block); None passes.
    A UsageError (one line) for a missing or invalid file."""
    if value is None:
        return None
    from octarm_gym.model.model_file import load_model_file

    path = Path(value)
    if not path.is_file():
        raise UsageError(f"{option} {value}: no such model file")
    try:
        load_model_file(path)
    except ValueError as exc:
        raise UsageError(f"{option} {value}: {exc}") from None
    return str(path.resolve())


def _table(names: tuple[str, ...], nominal: np.ndarray, fit: object) -> str:
    rows = [f"{'parameter':<16} {'nominal':>11} {'identified':>11} {'95 % interval':>25}"]
    for name, nom, val, ci in zip(names, nominal, fit.theta, fit.ci95):
        rows.append(f"{name:<16} {nom:>11.5g} {val:>11.5g} "
                    f"{f'[{val - ci:.5g}, {val + ci:.5g}]':>25}")
    unit = "N, N*m^2" if fit.method == "equation error" else "m, 1/m"
    rms = " ".join(f"{x:.3g}" for x in fit.rms)
    rows.append(f"residual RMS per DOF ({unit}; s1 k1 s2 k2 s3 k3): {rms}")
    rows.append(f"command dead time: {fit.delay_steps} physics steps")
    return "\n".join(rows)


def run(args: argparse.Namespace) -> int:
    import yaml

    from octarm_gym.hardware.identify_log import read_logs
    from octarm_gym.model.identification import (
        fit_equation_error,
        fit_simulation_error,
        model_document,
    )

    with user_input():
        out = Path(args.out)
        if out.is_dir():
            raise UsageError(f"--out {out} is a folder; give the model file to write")
        out.parent.mkdir(parents=True, exist_ok=True)
        if not os.access(out.parent, os.W_OK) or (out.exists() and not os.access(out, os.W_OK)):
            raise UsageError(f"--out {out}: cannot write there")
        if not args.window > 0:
            raise UsageError(f"--window must be > 0 s, got {args.window}")
        if args.windows is not None and args.windows < 1:
            raise UsageError(f"--windows must be >= 1, got {args.windows}")
        plant, prior_gain, segments = read_logs(args.logs, args.calibration, args.model)
    seconds = sum(s.q.shape[0] * s.h for s in segments)
    log.info("identifying from %d segment(s), %.1f s", len(segments), seconds)
    fit = fit_equation_error(plant, segments)
    nominal = plant.theta()
    print(f"equation error ({len(segments)} segment(s), {seconds:.1f} s):")
    print(_table(fit.names, nominal, fit))
    if not args.equation_only:
        fit = fit_simulation_error(plant, segments, fit.theta, fit.delay_steps,
                                   window_s=args.window, max_windows=args.windows)
        print(f"\nsimulation error ({args.window:g} s windows):")
        print(_table(fit.names, nominal, fit))
    theta = fit.theta.copy()
    n = plant.n
    theta[5 * n:6 * n] *= prior_gain  # the file's gains are relative to the calibration
    doc = model_document(plant, theta)
    header = "".join(f"# {line}\n" for line in [
        f"Identified by `octarm identify` ({fit.method}) from {', '.join(args.logs)}.",
        "pneumatic.regulator_gain: the regulators' pressure per volt relative to the",
        "calibration's; pneumatic.time_constant: the pressure lag [s]."])
    out.write_text(header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
    print(f"\nmodel: {out}")
    return 0
