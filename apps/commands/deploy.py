"""``octarm deploy --policy NAME_OR_RUN_OR_ONNX --task ID --target URI [--duration S]
[--dry-run] [--rate HZ] [--task-set KEY=VALUE]``: run a policy on the OctArm rig (or the emulator), safely.

Pre-flight (link, bridge, state inside the calibration and the limits, a dry run of the
policy with its outputs suppressed), ramp-in, run, vent; then the task's tracking metrics
(the leaderboard's), the loop timing (period jitter percentiles, missed deadlines) and the
safety counters. Everything goes to a new folder under ``--out`` (default
``runs/hardware``): ``run.jsonl`` (the run log, flushed at least twice a second),
``summary.json`` and ``run.png`` (``octarm hardware replay``). See ``hardware/README.md``.
"""

from __future__ import annotations

import argparse
import logging
import math
import signal
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from octarm_gym.apps.errors import UsageError, user_input
from octarm_gym.envs.interfaces import Policy, TaskEnv
from octarm_gym.envs.tasks import RIG_IDS

NAME = "deploy"
HELP = "run a policy on the OctArm rig or its emulator (pre-flight, safety supervisor, log)"
TASK_IDS = RIG_IDS  # the tasks the hardware layer runs (the task table's rig column)

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--policy", required=True, metavar="NAME_OR_RUN_OR_ONNX",
                        help="a baseline name, a run directory, an .onnx file or module:callable")
    parser.add_argument("--task", required=True, metavar="ID",
                        help=f"the task whose spaces the policy expects ({', '.join(TASK_IDS)})")
    parser.add_argument("--target", required=True, metavar="URI",
                        help="udp://HOST:PORT, tcp://HOST:PORT or quanser://")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="seconds to run (default: the task's episode length)")
    parser.add_argument("--dry-run", action="store_true",
                        help="run the whole loop with the outputs suppressed (hold)")
    parser.add_argument("--rate", type=int, metavar="HZ",
                        help="control rate (default: a trained policy's, else the calibration's)")
    parser.add_argument("--calibration", default="octarm", metavar="YAML",
                        help="the rig's calibration (a YAML file or a packaged name; default "
                             "configs/hardware/octarm.yaml)")
    parser.add_argument("--model", metavar="YAML",
                        help="the nominal model the policy and the allocation use (e.g. "
                             "from octarm identify; its regulator_gain corrects the "
                             "calibration)")
    parser.add_argument("--trajectory", metavar="NAME",
                        help="the task's desired trajectory (tracking: thesis_exp, ...)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a baseline config override, e.g. boundary_layer_factor=3 "
                             "(repeatable; values in YAML syntax)")
    parser.add_argument("--task-set", action="append", default=[], metavar="KEY=VALUE",
                        help="a task keyword, e.g. level=dynamic for the self-motion task "
                             "(repeatable; values in YAML syntax)")
    parser.add_argument("--preflight", type=float, metavar="S",
                        help="seconds of the pre-flight dry run (default: the calibration's)")
    parser.add_argument("--arm", action="store_true",
                        help="clear a latched vent of the bridge (estop, its watchdog) at the "
                             "pre-flight")
    parser.add_argument("--lockstep", action="store_true",
                        help="virtual clock, for an emulator started with --lockstep")
    parser.add_argument("--realtime", action="store_true",
                        help="run the loop under SCHED_FIFO (Linux; root or an rtprio limit)")
    parser.add_argument("--out", default="runs/hardware", metavar="DIR",
                        help="root folder of the run folders (default: runs/hardware)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


# task keywords deploy sets from its own options
_OWN_TASK_KEYS = {"control_hz": "--rate", "episode_seconds": "--duration",
                  "trajectory": "--trajectory", "params": "--model", "model": "--model"}


def _overrides(items: list[str], option: str = "--set") -> dict[str, Any]:
    import yaml

    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"{option} {item!r}: expected KEY=VALUE")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise UsageError(f"{option} {item!r}: {value!r} is not a YAML value") from None
    return out


def _task_kwargs(items: list[str]) -> dict[str, Any]:
    """``--task-set`` as task keywords; the ones deploy has its own option for are refused."""
    kwargs = _overrides(items, "--task-set")
    for key, option in _OWN_TASK_KEYS.items():
        if key in kwargs:
            raise UsageError(f"--task-set {key}=...: use {option}")
    return kwargs


def _make_env(task: str, task_kwargs: dict[str, Any], **kwargs: Any) -> Any:
    """The rig env of ``task``; a task keyword it refuses is the user's (one line)."""
    from octarm_gym.hardware.env import OctArmEnv

    try:
        return OctArmEnv(task=task, **task_kwargs, **kwargs)
    except (ValueError, TypeError) as exc:
        given = " ".join(f"{k}={v}" for k, v in task_kwargs.items())
        where = f" with --task-set {given}" if given else ""
        hint = "" if given else "; task keywords go in --task-set KEY=VALUE"
        raise UsageError(f"--task {task}{where}: {exc}{hint}") from None


def _positive(option: str, value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise UsageError(f"{option} must be a finite number > 0, got {value}")


def _make_policy(entry: Any, env: TaskEnv, overrides: dict[str, Any]) -> Policy:
    """The policy on ``env``; any reason it cannot be made with ``--set`` is the user's."""
    if entry.kind in ("baseline", "floor"):
        _check_types(entry.name, overrides)
    try:
        return entry.make(env, **overrides)
    except Exception as exc:  # a wrong type in an override surfaces as any exception
        text = str(exc) if isinstance(exc, ValueError) else f"{type(exc).__name__}: {exc}"
        where = f" with --set {overrides}" if overrides else ""
        raise UsageError(f"policy {entry.name!r}{where}: {text}") from None


def _check_types(name: str, overrides: dict[str, Any]) -> None:
    """A number where the baseline's default is a number (and so on): a one-line error."""
    from numbers import Real

    from octarm_gym.baselines.registry import baseline_config

    defaults = baseline_config(name)
    for key, value in overrides.items():
        default = defaults.get(key)
        if isinstance(default, bool) or default is None:
            continue
        if isinstance(default, Real) and not (isinstance(value, Real)
                                              and not isinstance(value, bool)):
            raise UsageError(f"--set {key}={value!r}: {name} expects a number "
                             f"(default {default!r})")


def _check_answer(transport: Any, auth: Any, timeout: float) -> None:
    """An authenticated link agrees its session within ``timeout`` s, else one line that
    names where the rig key comes from (a bridge that is down looks the same)."""
    handshake = getattr(transport, "handshake", None)  # quanser:// has no session
    if handshake is None or handshake(timeout):
        return
    where = " or ".join(x for x in (f"${auth.key_env}" if auth.key_env else "",
                                    auth.key_file or "") if x)
    raise UsageError(f"no authenticated answer from {transport.uri} within {timeout:g} s: the "
                     f"bridge is not running or holds another rig key (this host's key: "
                     f"{where}, the calibration's auth block)")


def _policy_rate(entry: Any, spec: str) -> int | None:
    """The control rate a trained policy was trained at (None for other kinds)."""
    if entry.kind != "trained":
        return None
    from octarm_gym.apps.leaderboard.user_policies import interface_and_meta, resolve_run

    interface = interface_and_meta(resolve_run(spec))[0]
    return int(round(1.0 / float(interface["control_dt"])))


@contextmanager
def _sigterm_as_interrupt():
    """SIGTERM (a stop from a process manager) vents like Ctrl-C."""
    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run(args: argparse.Namespace) -> int:
    from octarm_gym.apps.commands.identify import model_file_option
    from octarm_gym.apps.leaderboard.policies import default_registry
    from octarm_gym.apps.leaderboard.user_policies import policy_entry
    from octarm_gym.apps.run_dirs import reserve_run_dir, update_latest
    from octarm_gym.evaluation.metrics import episode_metrics
    from octarm_gym.files import write_json
    from octarm_gym.hardware.auth import load_key
    from octarm_gym.hardware.calibration import load_calibration
    from octarm_gym.hardware.env import PreflightError
    from octarm_gym.hardware.identify_log import identified_calibration
    from octarm_gym.hardware.replay import plot_log
    from octarm_gym.hardware.runner import run_policy
    from octarm_gym.hardware.transport import parse_uri

    with user_input():
        if args.task not in TASK_IDS:
            raise UsageError(f"--task: unknown task {args.task!r}; valid ids are {list(TASK_IDS)}")
        scheme = parse_uri(args.target)[0]
        _positive("--duration", args.duration)
        _positive("--preflight", args.preflight if args.preflight else None)
        if args.rate is not None and not 0 < args.rate <= 1000:
            raise UsageError(f"--rate must be in 1..1000 Hz (the physics step is 1 ms), "
                             f"got {args.rate}")
        if args.preflight is not None and args.preflight < 0:
            raise UsageError(f"--preflight must be >= 0, got {args.preflight}")
        model = model_file_option(args.model)
        cal = identified_calibration(load_calibration(args.calibration), model)
        if scheme != "quanser":  # the link is authenticated: the rig key must be there
            load_key(cal.auth)
        overrides = _overrides(args.set)
        task_kwargs = _task_kwargs(args.task_set)
        registry = default_registry()
        entry = policy_entry(args.policy, registry)
        if overrides and entry.kind == "trained":
            raise UsageError("--set applies to baselines and module:callable policies, not to "
                             "trained runs")
        rate = args.rate or _policy_rate(entry, args.policy) or cal.run.control_hz
        if entry.kind != "trained" and entry.name in cal.policy_defaults:
            log.info("%s: the calibration's rig defaults %s (--set overrides them)",
                     entry.name, cal.policy_defaults[entry.name])
            overrides = cal.policy_overrides(entry.name, overrides)
        kwargs: dict[str, Any] = {}
        if args.trajectory is not None:
            kwargs["trajectory"] = args.trajectory
        if model is not None:
            kwargs["params"] = model
        env = _make_env(args.task, task_kwargs, transport=args.target,
                        calibration=cal, control_hz=rate, episode_seconds=args.duration,
                        clock="virtual" if args.lockstep else "real", arm=args.arm,
                        log_header={"policy": args.policy, "policy_kind": entry.kind,
                                    "overrides": overrides, "task_kwargs": task_kwargs,
                                    "dry_run": args.dry_run},
                        **kwargs)
        policy = _make_policy(entry, env, overrides)
        try:  # a refused connection or a wrong key is the user's, before any folder exists
            _check_answer(env.connect(), cal.auth, cal.run.connect_timeout_s)
        except BaseException:
            env.close()
            raise
        out_dir = Path(reserve_run_dir(args.out))
        env.log_to(out_dir / "run.jsonl")
    log.info("deploying %s on %s (%s) at %d Hz, run folder %s", args.policy, args.target,
             args.task, env.control_hz, out_dir)
    if args.realtime:
        from octarm_gym.hardware.clock import request_realtime

        request_realtime()
    reset = getattr(policy, "reset", None)
    progress = _progress(not args.no_progress)
    try:
        with _sigterm_as_interrupt(), progress as bar:
            task_id = bar.add_task("deploy", total=None)

            def tick(done: int, total: int) -> None:
                bar.update(task_id, completed=done, total=total)

            result = run_policy(env, lambda obs: policy.predict(obs, deterministic=True)[0],
                                duration_s=args.duration, dry_run=args.dry_run,
                                preflight_s=args.preflight, reset_policy=reset, progress=tick)
    except PreflightError as exc:
        raise UsageError(str(exc)) from None
    finally:
        env.close()
    family = env.task
    metrics = episode_metrics(family, result.infos, result.rewards, result.actions,
                              env.control_dt, env.action_scale, result.terminated) \
        if result.infos else {}
    summary = {"policy": args.policy, "task": args.task, "target": args.target,
               "rate_hz": env.control_hz, "dry_run": args.dry_run, "steps": result.steps,
               "preflight_steps": result.preflight_steps, "terminated": result.terminated,
               "reason": result.reason, "interrupted": result.interrupted,
               "metrics": metrics, "timing": result.timing, "safety": result.counts,
               "velocity_lag_ms": env.sensing.filter.lag() * 1e3}
    write_json(out_dir / "summary.json", summary)
    try:
        plot_log(out_dir / "run.jsonl", out_dir / "run.png")
    except ValueError as exc:
        log.warning("no plot: %s", exc)
    update_latest(out_dir)
    _report(summary)
    if result.interrupted:
        return 130
    return 1 if result.terminated else 0


def _progress(enabled: bool) -> Any:
    from octarm_gym.apps.progress import progress_bar

    return progress_bar(enabled)


def _report(summary: dict[str, Any]) -> None:
    t = summary["timing"]
    m = summary["metrics"]
    lines = [f"{summary['policy']} on {summary['target']}: {summary['steps']} steps at "
             f"{summary['rate_hz']} Hz" + (" (dry run)" if summary["dry_run"] else "")]
    if summary["terminated"]:
        lines.append(f"  stopped by the safety supervisor: {summary['reason']}")
    if summary["interrupted"]:
        lines.append("  interrupted (vented)")
    for key in ("rms_config_error", "rms_length_error", "rms_curvature_error", "rms_e2",
                "rms_tip_drift"):
        if key in m and m[key] is not None:
            lines.append(f"  {key}: {m[key]:.4g}")
    if t.get("ticks", 0) > 1:
        lines.append(f"  loop: {t['achieved_hz']:.1f} Hz achieved, |jitter| p50 "
                     f"{t['jitter_ms_p50']:.3f} / p99 {t['jitter_ms_p99']:.3f} / max "
                     f"{t['jitter_ms_max']:.3f} ms, {t['missed_deadlines']} missed deadlines")
    events = {k: v for k, v in summary["safety"].items() if v}
    if events:
        lines.append("  safety: " + ", ".join(f"{k} {v}" for k, v in sorted(events.items())))
    print("\n".join(lines))
