"""``octarm hardware emulate --bind HOST:PORT``, ``octarm hardware replay LOG`` and
``octarm hardware keygen --out FILE``.

``emulate`` serves the rig side of ``hardware/PROTOCOL.md`` from the simulator (pneumatic
actuation, quantized encoders, latency, jitter, faults; ``configs/hardware/emulator.yaml``)
until Ctrl-C or ``--duration``, authenticating with the rig key its calibration's ``auth``
names (or ``--key-file``). ``replay`` plots a run log of ``octarm deploy`` and prints its
summary. ``keygen`` writes a new rig key file (mode 0600).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
from pathlib import Path
from typing import Any

from octarm_gym.apps.errors import UsageError, user_input

NAME = "hardware"
HELP = "the OctArm rig emulator, run-log replay and rig keys"

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    em = sub.add_parser("emulate", help="serve the rig side of the protocol from the simulator",
                        description="serve the rig side of the protocol from the simulator")
    em.add_argument("--bind", required=True, metavar="HOST:PORT",
                    help="address to listen on, e.g. 127.0.0.1:5005 (port 0: any free one)")
    em.add_argument("--protocol", choices=("udp", "tcp"), default="udp")
    em.add_argument("--config", metavar="YAML",
                    help="emulator config (default configs/hardware/emulator.yaml)")
    em.add_argument("--calibration", metavar="YAML", help="the emulated rig's calibration")
    em.add_argument("--key-file", metavar="FILE",
                    help="the rig key (default: the calibration's auth: key_env, key_file)")
    em.add_argument("--lockstep", type=int, metavar="HZ",
                    help="lockstep mode: one control period of HZ per command (deploy --lockstep)")
    em.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    em.add_argument("--initial", metavar="STATE", help="rest or start (q_d(0) of --trajectory)")
    em.add_argument("--trajectory", metavar="NAME", help="the trajectory of --initial start")
    em.add_argument("--latency", type=float, metavar="S", help="command latency [s]")
    em.add_argument("--jitter", type=float, metavar="S", help="extra latency, uniform [s]")
    em.add_argument("--loss", type=float, metavar="P", help="packet loss probability")
    em.add_argument("--corrupt", type=float, metavar="P", help="state corruption probability")
    em.add_argument("--reorder", type=float, metavar="P", help="state reordering probability")
    em.add_argument("--stall-at", type=float, metavar="S", help="stall the bridge at rig time S")
    em.add_argument("--stall-for", type=float, metavar="S", help="stall length [s]")
    em.add_argument("--stuck", metavar="CH:METRES[@S]",
                    help="encoder channel CH stuck at METRES (from rig time S)")
    em.add_argument("--seed", type=int, metavar="N", help="fault injection seed")
    em.add_argument("--hidden", metavar="FILE|SEED",
                    help="a hidden plant: a seed drawn from the config's hidden_ranges, or "
                         "a YAML file with a hidden: block (configs/hardware/emulator.yaml)")
    em.add_argument("--model", metavar="YAML",
                    help="the nominal model the plant is (e.g. from octarm identify)")
    em.add_argument("--realtime", action="store_true",
                    help="run under SCHED_FIFO (Linux; root or an rtprio limit)")
    from octarm_gym.apps.commands import excite

    ex = sub.add_parser("excite", help="a safe identification run (multi-sine voltages), logged",
                        description="a safe identification run: multi-sine regulator "
                                    "voltages through the deploy stack, logged for octarm "
                                    "identify")
    excite.add_arguments(ex)
    rp = sub.add_parser("replay", help="plot a run log and print its summary",
                        description="plot a run log and print its summary")
    rp.add_argument("log", metavar="LOG", help="a run.jsonl of octarm deploy")
    rp.add_argument("--out", metavar="PNG", help="the plot (default: LOG with .png)")
    kg = sub.add_parser("keygen", help="write a new rig key file (mode 0600)",
                        description="write a new random rig key (32 bytes, hex) to a new file of "
                                    "mode 0600, for the calibration's auth.key_file or "
                                    "auth.key_env")
    kg.add_argument("--out", required=True, metavar="FILE", help="the key file (must not exist)")


def _probability(option: str, value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and 0 <= value <= 1):
        raise UsageError(f"{option} must be a probability in [0, 1], got {value}")


def _nonneg(option: str, value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and value >= 0):
        raise UsageError(f"{option} must be a finite number >= 0, got {value}")


def _stuck(text: str) -> dict[str, Any]:
    head, _, at = text.partition("@")
    ch, sep, metres = head.partition(":")
    try:
        out = {"stuck_channel": int(ch), "stuck_value_m": float(metres),
               "stuck_at_s": float(at) if at else 0.0}
    except ValueError:
        raise UsageError(f"--stuck {text!r}: expected CH:METRES[@S], e.g. 4:0.3@1.5") from None
    if not sep:
        raise UsageError(f"--stuck {text!r}: expected CH:METRES[@S], e.g. 4:0.3@1.5")
    return out


def _hidden(value: str | None) -> dict[str, Any] | None:
    """``--hidden SEED`` or ``--hidden FILE`` (a ``hidden:`` block, or the block itself)."""
    if value is None:
        return None
    if value.lstrip("-").isdigit():
        return {"seed": int(value)}
    from octarm_gym.config import load_yaml

    if not Path(value).is_file():
        raise UsageError(f"--hidden {value}: neither a seed nor a YAML file")
    data = load_yaml(value)
    return data.get("hidden", data)


def _emulate(args: argparse.Namespace) -> int:
    from octarm_gym.apps.commands.identify import model_file_option
    from octarm_gym.hardware.auth import read_key_file
    from octarm_gym.hardware.emulator import Emulator, EmulatorConfig
    from octarm_gym.hardware.transport import parse_bind

    with user_input():
        parse_bind(args.bind)
        for opt, v in (("--loss", args.loss), ("--corrupt", args.corrupt),
                       ("--reorder", args.reorder)):
            _probability(opt, v)
        for opt, v in (("--latency", args.latency), ("--jitter", args.jitter),
                       ("--stall-at", args.stall_at), ("--stall-for", args.stall_for),
                       ("--duration", args.duration)):
            _nonneg(opt, v)
        if args.lockstep is not None and not 0 < args.lockstep <= 1000:
            raise UsageError(f"--lockstep must be a rate in 1..1000 Hz, got {args.lockstep}")
        faults: dict[str, Any] = {}
        for key, value in (("loss", args.loss), ("corrupt", args.corrupt),
                           ("reorder", args.reorder), ("stall_at_s", args.stall_at),
                           ("seed", args.seed)):
            if value is not None:
                faults[key] = value
        if args.stall_at is not None:
            faults["stall_s"] = args.stall_for if args.stall_for is not None else 1.0
        if args.stuck is not None:
            faults.update(_stuck(args.stuck))
        initial: Any = args.initial
        cfg = EmulatorConfig.load(args.config, calibration=args.calibration, initial=initial,
                                  hidden=_hidden(args.hidden),
                                  model=model_file_option(args.model),
                                  trajectory=args.trajectory, latency_s=args.latency,
                                  jitter_s=args.jitter, faults=faults)
        key = None if args.key_file is None else read_key_file(args.key_file)
        emu = Emulator(cfg, bind=args.bind, scheme=args.protocol, lockstep_hz=args.lockstep,
                       key=key)
    if args.realtime:
        from octarm_gym.hardware.clock import request_realtime

        request_realtime()
    mode = f"lockstep at {args.lockstep} Hz" if args.lockstep else f"real time, {cfg.rate_hz:g} Hz"
    print(f"octarm emulator listening on {emu.uri} ({mode}); Ctrl-C to stop", flush=True)
    if emu.rig.hidden is not None:
        print(f"hidden plant: {json.dumps(emu.rig.hidden.describe())}", flush=True)
    try:
        emu.serve(args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        emu.close()
    rig = emu.rig
    print(f"served {emu.commands} commands, sent {emu.states_sent} states; rig time "
          f"{rig.t:.3f} s; faults {rig.faults.counts}; rejected {dict(emu.server.rejected)}")
    dropped = emu.dropped
    print(f"authentication: {emu.server.session.number} session(s); dropped "
          f"{dropped['auth']} unauthenticated, {dropped['replay']} replayed, "
          f"{dropped['session']} of another session")
    return 0


def _keygen(args: argparse.Namespace) -> int:
    from octarm_gym.hardware.auth import write_key

    with user_input():
        path = write_key(args.out)
    print(f"wrote a new rig key to {path} (mode 0600); name it in the calibration "
          f"(auth.key_file: {path}) or export OCTARM_RIG_KEY=$(cat {path})")
    return 0


def _replay(args: argparse.Namespace) -> int:
    from octarm_gym.hardware.replay import plot_log, summarize_log
    from octarm_gym.hardware.runlog import read_log

    with user_input():
        log_data = read_log(args.log)
        summary = summarize_log(log_data)
        if summary["cycles"] == 0:
            raise UsageError(f"{args.log}: the run log has no control cycles")
    out = plot_log(args.log, args.out)
    print(json.dumps(summary, indent=2))
    print(f"plot: {out}")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.action == "emulate":
        return _emulate(args)
    if args.action == "excite":
        from octarm_gym.apps.commands import excite

        return excite.run(args)
    if args.action == "keygen":
        return _keygen(args)
    return _replay(args)
