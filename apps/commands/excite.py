"""``octarm hardware excite --target URI [--duration S] [--out DIR]``: a safe identification
run (``octarm_gym.hardware.excite``): multi-sine regulator voltages around the rest shape's,
inside the supervisor's voltage and slew limits, sized on the nominal model to stay inside
the soft limits, through the deploy stack (pre-flight, supervisor, transport, run log).
The run log feeds ``octarm identify``. Registered under ``octarm hardware``.
"""

from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path

from octarm_gym.apps.errors import UsageError, user_input
from octarm_gym.envs.tasks import BY_FAMILY

TASK = BY_FAMILY["tracking"].id
log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--target", required=True, metavar="URI",
                        help="udp://HOST:PORT, tcp://HOST:PORT or quanser://")
    parser.add_argument("--duration", type=float, default=60.0, metavar="S",
                        help="seconds of excitation (default 60)")
    parser.add_argument("--out", default="runs/excite", metavar="DIR",
                        help="root folder of the run folders (default: runs/excite)")
    parser.add_argument("--rate", type=int, metavar="HZ",
                        help="control rate (default: the calibration's)")
    parser.add_argument("--calibration", default="octarm", metavar="YAML",
                        help="the rig's calibration (a YAML file or a packaged name)")
    parser.add_argument("--amplitude", type=float, default=0.5, metavar="F",
                        help="largest excursion on the nominal model, as a fraction of the "
                             "room from the rest shape to the soft limits (default 0.5)")
    parser.add_argument("--band", type=float, nargs=2, default=(0.2, 6.0),
                        metavar=("LOW", "HIGH"), help="frequency band [Hz] (default 0.2 6)")
    parser.add_argument("--seed", type=int, default=0, metavar="N",
                        help="seed of the multi-sine phases")
    parser.add_argument("--preflight", type=float, metavar="S",
                        help="seconds of the pre-flight dry run (default: the calibration's)")
    parser.add_argument("--arm", action="store_true",
                        help="clear a latched vent of the bridge at the pre-flight")
    parser.add_argument("--lockstep", action="store_true",
                        help="virtual clock, for an emulator started with --lockstep")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from octarm_gym.apps.commands.deploy import _sigterm_as_interrupt
    from octarm_gym.apps.progress import progress_bar
    from octarm_gym.apps.run_dirs import reserve_run_dir, update_latest
    from octarm_gym.files import write_json
    from octarm_gym.hardware.auth import load_key
    from octarm_gym.hardware.calibration import load_calibration
    from octarm_gym.hardware.env import OctArmEnv, PreflightError
    from octarm_gym.hardware.excite import Excitation, design, run_excitation
    from octarm_gym.hardware.transport import parse_uri
    from octarm_gym.model.identification import Plant

    with user_input():
        scheme = parse_uri(args.target)[0]
        if not (math.isfinite(args.duration) and args.duration > 0):
            raise UsageError(f"--duration must be a finite number > 0, got {args.duration}")
        if args.rate is not None and not 0 < args.rate <= 1000:
            raise UsageError(f"--rate must be in 1..1000 Hz, got {args.rate}")
        cal = load_calibration(args.calibration)
        if scheme != "quanser":  # the link is authenticated: the rig key must be there
            load_key(cal.auth)
        ex = Excitation(duration_s=args.duration, band_hz=tuple(args.band),
                        amplitude=args.amplitude, seed=args.seed)
        rate = args.rate or cal.run.control_hz
        env = OctArmEnv(task=TASK, transport=args.target, calibration=cal, control_hz=rate,
                        episode_seconds=args.duration,
                        clock="virtual" if args.lockstep else "real", arm=args.arm,
                        log_header={"policy": "excitation"})
        env.connect()  # a refused connection is the user's target, before any folder exists
        out_dir = Path(reserve_run_dir(args.out))
        env.log_to(out_dir / "run.jsonl")
    plant = Plant(env.nominal_params, env.chain.pneumatic.params, cal.regulators.gain,
                  cal.regulators.offset, env.physics_dt)
    voltages, report = design(ex, plant, cal, env.chain.bias_voltages.copy(), env.control_hz)
    log.info("excitation: amplitudes %s V, predicted excursion %.2f of the soft-limit room",
             report["amplitudes_V"], report["predicted_excursion"])
    progress = progress_bar(not args.no_progress)
    try:
        with _sigterm_as_interrupt(), progress as bar:
            task_id = bar.add_task("excite", total=None)
            result = run_excitation(env, voltages, preflight_s=args.preflight,
                                    progress=lambda d, t: bar.update(task_id, completed=d,
                                                                     total=t))
    except PreflightError as exc:
        raise UsageError(str(exc)) from None
    finally:
        env.close()
    summary = {"target": args.target, "rate_hz": env.control_hz, "steps": result.steps,
               "terminated": result.terminated, "reason": result.reason,
               "interrupted": result.interrupted, "excitation": report,
               "timing": result.timing, "safety": result.counts}
    write_json(out_dir / "summary.json", summary)
    update_latest(out_dir)
    print(f"excitation on {args.target}: {result.steps} steps at {env.control_hz} Hz; "
          f"run log {out_dir / 'run.jsonl'}")
    if result.terminated:
        print(f"  stopped by the safety supervisor: {result.reason}")
    if result.interrupted:
        return 130
    return 1 if result.terminated else 0
