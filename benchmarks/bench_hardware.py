"""Real-time loop rate and jitter of ``octarm_gym.hardware.OctArmEnv`` on this machine
(numbers, not pass/fail).

Starts the emulator as its own process for each run (``octarm hardware emulate``, real-time
mode, 1 kHz bridge, UDP on loopback, the arm held at q_d(0) of (3.25)), then runs the
hardware env on the wall clock at each rate with the zero policy (the loop's own cost),
``computed_torque_pd`` and the boundary-layer sliding mode (the calibration's rig default
c = 3 at 500 Hz, 6 at 1 kHz: the same layer width in seconds), writing the run log as
``deploy`` does, and prints achieved rate, |period - nominal| percentiles, missed deadlines
(a step entered after its tick) and overruns (a period > 1.5x nominal), plus the tracking
error. No pre-flight dry run: its host check would refuse a loaded machine, and the point
here is the numbers. ``--realtime`` runs both processes under ``SCHED_FIFO`` (Linux, root or
an ``rtprio`` limit); ``--no-quiet`` runs the loop without ``runner.quiet_interpreter``.

Run: ``python benchmarks/bench_hardware.py [--seconds S] [--rates 500 1000] [--realtime]
[--no-quiet] [--policies zero computed_torque_pd]``.
"""

from __future__ import annotations

import argparse
import logging
import os
import platform
import re
import secrets
import subprocess
import sys
import tempfile
import time

import numpy as np

import octarm_gym  # noqa: F401 - registers the ids
from octarm_gym.baselines import make_baseline
from octarm_gym.hardware.clock import request_realtime
from octarm_gym.hardware.env import OctArmEnv, PreflightError
from octarm_gym.hardware.runner import run_policy

TASK = "OctArm/ConfigTracking-v0"


def start_emulator(realtime: bool) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-m", "octarm_gym.apps.cli", "hardware", "emulate",
                             "--bind", "127.0.0.1:0", "--initial", "start"]
                            + (["--realtime"] if realtime else []),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        m = re.search(r"listening on (udp://\S+)", line)
        if m:
            return proc, m.group(1)
    proc.kill()
    raise RuntimeError("the emulator did not start")


def run(uri: str, rate: int, policy: str, seconds: float, factor: float, quiet: bool,
        log_dir: str) -> dict:
    env = OctArmEnv(TASK, transport=uri, control_hz=rate, trajectory="thesis_exp",
                    log=os.path.join(log_dir, f"{policy}-{rate}.jsonl"))  # as deploy does
    overrides = env.cal.policy_overrides(policy)
    if "boundary_layer_factor" in overrides:  # the same layer in seconds at any rate
        overrides["boundary_layer_factor"] = factor * rate / 500.0
    pol = make_baseline(policy, env, **overrides)

    def act(obs):
        return pol.predict(obs, deterministic=True)[0]
    try:
        res = run_policy(env, act, duration_s=seconds, preflight_s=0.0,  # no host check:
                         reset_policy=getattr(pol, "reset", None), quiet=quiet)  # measure
    except PreflightError as exc:
        return {"rate": rate, "policy": policy, "refused": str(exc)}
    t = res.timing
    e = np.array([i["config_error"] for i in res.infos]) if res.infos else np.zeros((1, 6))
    return {"rate": rate, "policy": policy, "steps": res.steps, "terminated": res.terminated,
            "reason": res.reason,
            "missed_state": res.counts.get("missed_state", 0),
            "rms_s": float(np.sqrt(np.mean(e[:, 0::2] ** 2))),
            "rms_k": float(np.sqrt(np.mean(e[:, 1::2] ** 2))), **t}


def main() -> None:
    # both sides need the same rig key (hardware/PROTOCOL.md); without one configured, the
    # benchmark's emulator and host share a throwaway key in the environment
    if not os.environ.get("OCTARM_RIG_KEY") and not os.path.exists(
            os.path.expanduser("~/.config/octarm/rig.key")):
        os.environ["OCTARM_RIG_KEY"] = secrets.token_hex(32)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--rates", type=int, nargs="+", default=[500, 1000])
    parser.add_argument("--factor", type=float, default=3.0,
                        help="boundary-layer factor c of the sliding modes at 500 Hz (scaled "
                             "with the rate, so that the layer is the same in seconds)")
    parser.add_argument("--realtime", action="store_true",
                        help="SCHED_FIFO for the loop and the emulator (root or rtprio)")
    parser.add_argument("--policies", nargs="+",
                        default=["zero", "computed_torque_pd", "sliding_mode_boundary_layer"])
    parser.add_argument("--no-quiet", action="store_true",
                        help="the loop without runner.quiet_interpreter (cyclic GC on, the "
                             "default 5 ms GIL switch interval): what it buys")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    if args.realtime and not request_realtime():
        sys.exit("real-time scheduling not granted")
    rows = []
    loads = [os.getloadavg()[0]]
    with tempfile.TemporaryDirectory() as log_dir:
        for rate in args.rates:
            for policy in args.policies:
                proc, uri = start_emulator(args.realtime)  # a fresh rig for each run
                try:
                    rows.append(run(uri, rate, policy, args.seconds, args.factor,
                                    not args.no_quiet, log_dir))
                finally:
                    proc.terminate()
                    proc.wait(timeout=10)
                loads.append(os.getloadavg()[0])
    print(f"\n{args.seconds:g} s per run, emulator in its own process, UDP loopback, run log "
          f"written, {'SCHED_FIFO' if args.realtime else 'normal priority'}"
          f"{' without quiet_interpreter' if args.no_quiet else ''}, {platform.machine()}, "
          f"load average {min(loads):.1f}-{max(loads):.1f} on {os.cpu_count()} cores\n")
    for r in [r for r in rows if "refused" in r]:
        print(f"{r['policy']} at {r['rate']} Hz refused: {r['refused']}")
    rows = [r for r in rows if "refused" not in r]
    print("| rate | policy | achieved | |jitter| p50 / p90 / p99 / p99.9 / max [ms] "
          "| missed deadlines | overruns | periods without a state | RMS s [m] / k [1/m] |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['rate']} Hz | {r['policy']} | {r.get('achieved_hz', float('nan')):.1f} Hz | "
              f"{r['jitter_ms_p50']:.3f} / {r['jitter_ms_p90']:.3f} / {r['jitter_ms_p99']:.3f} / "
              f"{r['jitter_ms_p99.9']:.3f} / {r['jitter_ms_max']:.2f} | "
              f"{r['missed_deadlines']} of {r['steps']} | {r['overruns']} | {r['missed_state']} | "
              f"{r['rms_s']:.4f} / {r['rms_k']:.3f}"
              + (f" (tripped: {r['reason']})" if r["terminated"] else "") + " |")


if __name__ == "__main__":
    main()
