"""``octarm_gym.hardware.OctArmEnv``: a simulated task's interface on the real (or emulated) rig.

Each :meth:`~OctArmEnv.step` turns the action into generalized forces exactly as the
simulated task does (``tau = clip(action, -1, 1) * action_scale``), maps them to regulator
voltages (:class:`~octarm_gym.hardware.actuation.ActuationChain`), passes them through the
:class:`~octarm_gym.hardware.supervisor.SafetySupervisor` (there is no other path to the
transport), sends one command, then waits out the control period collecting states, and
returns the task's observation built from the newest valid state
(:class:`~octarm_gym.hardware.sensing.ArmSensor`, :class:`~octarm_gym.hardware.task.TaskMirror`).

Clocks: ``clock="real"`` runs at the wall clock (deadline misses are counted and the
schedule re-anchored); ``clock="virtual"`` is for the lockstep emulator: tick ``k`` is at
``k * control_dt`` exactly and each step waits (up to ``lockstep_timeout`` seconds of wall
time) for the one reply.

:meth:`~OctArmEnv.reset` is the pre-flight check: connect, read a valid state within
``run.connect_timeout_s``, check the bridge is not latched and the state is inside the
calibration (encoder range, planar lengths) and the hard limits; then the supervisor starts
a phase - a dry run with outputs suppressed (``options={"dry_run": True}``) or a run with
its ramp-in. Any exception or Ctrl-C inside ``step``/``reset`` vents the arm and closes the
log before it propagates; :meth:`~OctArmEnv.close` vents too.
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from octarm_gym import __version__
from octarm_gym.envs.tasks import BY_FAMILY
from octarm_gym.hardware.actuation import ActuationChain
from octarm_gym.hardware.calibration import Calibration, load_calibration
from octarm_gym.hardware.clock import RealClock, VirtualClock
from octarm_gym.hardware.protocol import (
    FAULT_STATUS,
    NO_COMMAND,
    U32,
    Command,
    CommandFlag,
    Mode,
    SequenceFilter,
    State,
    Status,
)
from octarm_gym.hardware.runlog import RunLog
from octarm_gym.hardware.sensing import ArmSensor
from octarm_gym.hardware.supervisor import Decision, SafetySupervisor, flag_names
from octarm_gym.hardware.task import TaskMirror
from octarm_gym.hardware.transport import Transport, open_transport

logger = logging.getLogger(__name__)
POLICY_ATTRS = ("task", "obs_slices", "action_scale", "nominal_params", "nominal_model",
                "physics_dt", "q_names", "q_min", "q_max", "qd_max", "trajectory", "level",
                "mode", "master_gains")


class PreflightError(RuntimeError):
    """The pre-flight check failed; nothing but HOLD/VENT was sent."""


class OctArmEnv(gym.Env):
    """A simulated OctArm Gym task's spaces and semantics, on the rig behind ``transport``.

    Description:
        The rig (or the emulator) runs the task ``task`` (a dynamic planar one): the policy
        sees the observation the simulated task would compute for the measured state, and its
        action is applied through the actuation chain and the safety supervisor.

    Action Space / Observation Space / Rewards:
        Those of the simulated task (``gymnasium.make(task).observation_space`` etc., its
        class docstring); ``q`` comes from the encoders, ``qd`` from the velocity filter.

    Starting State:
        Whatever the rig is in: :meth:`reset` checks it (pre-flight) and starts the task's
        reference (trajectory, master arm) at ``t = 0``; the ramp-in starts there too.

    Episode End:
        ``terminated`` when the supervisor is in its latched safe state (vented; the reason in
        ``info["termination_reason"]``); ``truncated`` after ``episode_seconds``.

    Info:
        the simulated task's keys (``tau`` is what the sent voltages produce at the measured
        state once the pressures settle) plus ``mode``, ``voltages``, ``pressure`` (commanded),
        ``safety_flags``, ``fresh_state``, ``late`` (the step missed its tick), ``state_seq``,
        ``lengths``.

    Args:
        task: the simulated task id whose spaces, observation and reward are reproduced.
        transport: a URI (``udp://host:port``, ``tcp://host:port``, ``quanser://``) or a
            :class:`~octarm_gym.hardware.transport.Transport`.
        calibration: a packaged name, a YAML path or a
            :class:`~octarm_gym.hardware.calibration.Calibration`.
        control_hz: loop rate (default the calibration's ``run.control_hz``).
        episode_seconds: episode length (default the task's).
        clock: ``"real"`` or ``"virtual"`` (lockstep emulator only).
        lockstep_timeout: wall-clock seconds to wait for a reply with the virtual clock.
        log: path of the run log (None: no log).
        log_header: extra header entries (policy name, ...).
        arm: at the pre-flight, clear a latched vent of the bridge (estop, its watchdog).
        **task_kwargs: task kwargs (``trajectory``, ``config``, ``params``, ...).
    """

    metadata = {"render_modes": []}

    def __init__(self, task: str = BY_FAMILY["tracking"].id,
                 transport: str | Transport = "udp://127.0.0.1:5005",
                 calibration: str | Path | Calibration | None = None,
                 control_hz: int | None = None, episode_seconds: float | None = None,
                 clock: str = "real", lockstep_timeout: float = 0.5,
                 log: str | Path | None = None, log_header: dict[str, Any] | None = None,
                 arm: bool = False, **task_kwargs: Any) -> None:
        self.cal = load_calibration(calibration)
        rate = int(control_hz if control_hz is not None else self.cal.run.control_hz)
        if clock not in ("real", "virtual"):
            raise ValueError(f"clock must be 'real' or 'virtual', got {clock!r}")
        if episode_seconds is not None:
            task_kwargs["episode_seconds"] = episode_seconds
        self.mirror = TaskMirror(task, control_hz=rate, **task_kwargs)
        sim = self.mirror.env
        self.env_id = task
        self.observation_space = sim.observation_space
        self.action_space = sim.action_space
        for name in POLICY_ATTRS:
            if hasattr(sim, name):
                setattr(self, name, getattr(sim, name))
        self.control_hz = int(sim.control_hz)
        self.control_dt = float(sim.control_dt)
        self.episode_seconds = float(sim.episode_seconds)
        self.max_steps = int(sim.max_steps)
        self.chain = ActuationChain(self.cal, sim.nominal_params, self.mirror.config["pneumatic"])
        self.sensing = ArmSensor(self.cal, self.chain.radius, self.control_hz)
        self.supervisor = SafetySupervisor(self.cal, self.chain.bias_voltages, self.control_dt,
                                           on_event=self._on_event)
        self.clock = VirtualClock() if clock == "virtual" else RealClock()
        self.lockstep_timeout = float(lockstep_timeout)
        self.arm = bool(arm)
        self._transport_arg = transport
        self.transport: Transport | None = transport if isinstance(transport, Transport) else None
        self._log_path = None if log is None else Path(log)
        self._log_header = dict(log_header or {})
        self.runlog: RunLog | None = None
        self._seq = 0
        self._states = SequenceFilter()
        self._tick = 0
        self._t0 = 0.0
        self._episode_t0 = 0.0
        self._steps = 0
        self._q = np.asarray(sim.nominal_params.q_rest, float).copy()
        self._qd = np.zeros_like(self._q)
        self._last_state: State | None = None
        self._fresh = False
        self._problems: tuple[str, ...] = ()
        self._bad = 0
        self._late = False
        self._closed = False
        self.timing: dict[str, list[float]] = {"tick": [], "late": []}
        self.counts = self.supervisor.counts

    # ------------------------------------------------------------------ helpers
    @property
    def unwrapped(self) -> OctArmEnv:
        return self

    def _now(self) -> float:
        return self.clock.now()

    def _on_event(self, t: float, kind: str, detail: str) -> None:
        if self.runlog is not None:
            self.runlog.event(t - self._t0, kind, detail)

    def connect(self) -> Transport:
        """Open the transport (a ConnectionError if the target refuses); idempotent."""
        if self.transport is None:
            self.transport = open_transport(self._transport_arg, self.cal,
                                            self.cal.run.connect_timeout_s)
        return self.transport

    def log_to(self, path: str | Path) -> None:
        """Write the run log to ``path`` (before the first :meth:`reset`)."""
        if self.runlog is not None:
            raise RuntimeError("the run log is already open")
        self._log_path = Path(path)

    def _open(self) -> None:
        self.connect()
        if self._log_path is not None and self.runlog is None:
            header = {"task": self.env_id, "target": self.transport.uri,
                      "calibration": self.cal.name, "control_hz": self.control_hz,
                      "clock": "virtual" if self.clock.virtual else "real",
                      "octarm_gym": __version__, "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
                      "obs_slices": {k: [v.start, v.stop] for k, v in self.obs_slices.items()},
                      "q_names": list(self.q_names), **self._log_header}
            clock = self.clock.now if self.clock.virtual else time.monotonic
            self.runlog = RunLog(self._log_path, header, self.cal.run.log_flush_s,
                                 threaded=not self.clock.virtual, clock=clock)

    def _send(self, mode: Mode, voltages: np.ndarray, now: float, flags: int = 0) -> int:
        self._seq = (self._seq + 1) & U32
        cmd = Command(self._seq, int(round(now * 1e9)) & 0xFFFFFFFFFFFFFFFF, mode,
                      np.asarray(voltages, float), flags)
        self.transport.send(cmd)
        return self._seq

    def _collect(self, deadline: float | None) -> None:
        """Receive until ``deadline`` (real clock) or one reply (virtual clock); keep the
        newest valid state."""
        states: list[State] = []
        bad = 0
        if deadline is None:
            s, bad = self.transport.poll(self.lockstep_timeout)
            states += s
        else:
            spin = self.cal.run.spin_s
            while True:
                left = deadline - self.clock.now()
                if left <= spin:
                    break
                s, b = self.transport.poll(left - spin)
                states += s
                bad += b
            self.clock.sleep_until(deadline, spin)
            s, b = self.transport.poll(0.0)
            states += s
            bad += b
        newest = None
        for st in states:
            if self._states.accept(st.seq):
                newest = st
            else:
                bad += 1
                self.counts["stale_state"] += 1
        self._bad = bad
        self._fresh = False
        if newest is None:
            return
        reading = self.sensing.read(newest.counts)
        self._last_state = newest
        self._problems = reading.problems
        self._fresh = True
        if not reading.problems:
            self._q = reading.q
            self._qd = self.sensing.velocity(reading.q, newest.timestamp_ns * 1e-9)

    def _wait_tick(self) -> float:
        """Advance to the next tick; its time."""
        if self.clock.virtual:
            self._collect(None)
            self._tick += 1
            now = self._t0 + self._tick * self.control_dt
            self.clock.set(now)
            self._late = False
            return now
        deadline = self._t0 + (self._tick + 1) * self.control_dt
        self._late = self.clock.now() > deadline
        if self._late:  # the step came after its deadline: re-anchor on the current tick
            self.counts["missed_deadline"] += 1
            self._tick = int(math.floor((self.clock.now() - self._t0) / self.control_dt))
            deadline = self._t0 + (self._tick + 1) * self.control_dt
        self._collect(deadline)
        self._tick += 1
        return self.clock.now()

    def _echo_lag(self) -> int:
        st = self._last_state
        if st is None or st.echo_seq == NO_COMMAND:
            return 0
        return int((self._seq - st.echo_seq) & U32)

    def example_observation(self) -> np.ndarray:
        """The task's observation at the nominal rest shape (no contact with the rig): to warm
        up a policy (JIT compilation, caches) before the loop's deadlines start."""
        q = np.asarray(self.nominal_params.q_rest, float)
        return self.mirror.reset(q, np.zeros_like(q), seed=0)[0]

    # ------------------------------------------------------------------ pre-flight / reset
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Pre-flight check, then start an episode (see the module docstring).

        ``options``: ``dry_run`` (bool, outputs suppressed), plus the task's reset options
        for the random draws of the episode (its ``q``/``qd`` are the measured ones)."""
        super().reset(seed=seed)
        options = dict(options or {})
        dry_run = bool(options.pop("dry_run", False))
        if self._closed:
            raise RuntimeError("the hardware env is closed")
        try:
            self._open()
            self._preflight_state()
            now = self._now()
            self.supervisor.begin(now, self._last_state.applied, suppressed=dry_run)
            self._episode_t0 = now
            self._steps = 0
            obs, info = self.mirror.reset(self._q, self._qd, seed=seed, options=options or None)
        except BaseException as exc:
            self.vent(_describe(exc, "reset"))
            raise
        info.update(self._extra_info(None))
        return obs, info

    def _preflight_state(self) -> None:
        """Connect and wait for a valid, safe state; only HOLD commands are sent."""
        self._t0 = self.clock.now() - self._tick * self.control_dt
        self._states.reset()
        flags = int(CommandFlag.ARM) if self.arm else 0
        limit = self._now() + self.cal.run.connect_timeout_s
        held = self._last_state.applied if self._last_state is not None else \
            self.chain.bias_voltages
        self._fresh = False
        self._last_state = None
        first = (self._seq + 1) & U32  # this pre-flight's first command
        tries = 0
        while True:
            self._send(Mode.HOLD, self.cal.regulators.clamp(held), self._now(), flags)
            self._wait_tick()
            tries += 1
            st = self._last_state
            echo = NO_COMMAND if not self._fresh or st is None else st.echo_seq
            if echo != NO_COMMAND and 0 < (echo - self._seq) & U32 < 1 << 31:
                # the bridge last applied a newer command of another session: continue its
                # sequence, so that ours are newer than the last it accepted
                self._seq = echo
                first = (self._seq + 1) & U32
                continue
            ours = echo != NO_COMMAND and (echo - first) & U32 <= (self._seq - first) & U32
            if ours and not (st.status & (FAULT_STATUS | Status.VENTED)):
                break
            if ours and not self.arm and st.status & (Status.LATCHED | Status.VENTED):
                raise PreflightError(_vented_message(st.status))
            if self._now() >= limit or (self.clock.virtual and tries * self.lockstep_timeout
                                        > self.cal.run.connect_timeout_s + 1.0):
                if st is None:
                    raise PreflightError(f"pre-flight: no valid state from {self.transport.uri} "
                                         f"within {self.cal.run.connect_timeout_s:g} s")
                if st.status & (Status.LATCHED | Status.VENTED):
                    raise PreflightError(_vented_message(st.status) if not self.arm else
                                         "pre-flight: the bridge stays vented although armed "
                                         "(--arm): check its estop")
                if st.status & FAULT_STATUS:
                    raise PreflightError(f"pre-flight: the bridge reports status "
                                         f"{Status(st.status)!r}")
                raise PreflightError("pre-flight: the bridge does not apply commands")
        if self._problems:
            raise PreflightError("pre-flight: " + "; ".join(self._problems))
        reading = self.sensing.read(self._last_state.counts)
        scale = self.cal.limits.scale(reading.q)
        if scale.min() < 0:
            i = int(np.argmin(scale))
            raise PreflightError(f"pre-flight: {self.q_names[i]} = {reading.q[i]:.4g} is outside "
                                 f"the hard limits of the calibration")
        if scale.min() < 1:
            logger.warning("pre-flight: the arm starts in the soft-limit region (commands "
                           "scaled by %.2f)", scale.min())
        self._q, self._qd = reading.q, np.zeros_like(reading.q)
        self.sensing.reset()
        self.sensing.velocity(reading.q, self._last_state.timestamp_ns * 1e-9)

    # ------------------------------------------------------------------ step
    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._closed:
            raise RuntimeError(f"the hardware env is closed (vented: {self.supervisor.safe_reason})")
        if not self.supervisor.started:
            raise RuntimeError("call reset() (the pre-flight) before step()")
        try:
            return self._step(action)
        except BaseException as exc:
            self.vent(_describe(exc, "step"))
            raise

    def _step(self, action: np.ndarray):
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        tau_cmd = np.clip(a, -1.0, 1.0) * self.action_scale
        q_used = self._q.copy()
        if np.all(np.isfinite(tau_cmd)):
            v_policy = self.chain.voltages_for(q_used, tau_cmd)
        else:
            v_policy = np.full(self.chain.bias_voltages.shape, np.nan)
        now = self._now()
        st = self._last_state
        decision = self.supervisor.cycle(
            now, v_policy, q_used, self._fresh, self._problems,
            st.status if (st is not None and self._fresh) else 0, self._echo_lag(), self._bad)
        seq = self._send(decision.mode, decision.voltages, now)
        t_tick = self._wait_tick()
        self._steps += 1
        self.timing["tick"].append(t_tick - self._t0)
        self.timing["late"].append(float(self._late))
        t_ep = t_tick - self._episode_t0
        tau = self.chain.generalized_forces(q_used, decision.voltages) \
            if decision.mode == Mode.RUN else np.zeros_like(tau_cmd)
        reason = self.supervisor.safe_reason
        terminated = self.supervisor.safe
        obs, reward, info = self.mirror.observe(self._q, self._qd, t_ep, a, tau, tau_cmd,
                                                terminated, reason)
        truncated = self._steps >= self.max_steps and not terminated
        info.update(self._extra_info(decision))
        info["pressure"] = self.chain.pressures(decision.voltages)
        if self.runlog is not None:
            self.runlog.cycle({
                "t": now - self._t0, "t_episode": t_ep, "step": self._steps, "seq": seq,
                "mode": decision.mode.name, "flags": int(decision.flags),
                "ramp": decision.ramp, "soft": decision.soft, "action": a,
                "tau_command": tau_cmd, "v_policy": v_policy, "v_sent": decision.voltages,
                "fresh": self._fresh, "state_seq": None if st is None else st.seq,
                "echo_seq": None if st is None else st.echo_seq,
                "bridge_status": None if st is None else int(st.status),
                "lengths": None if st is None else self.cal.encoders.lengths(st.counts),
                "q": self._q, "qd": self._qd, "obs": obs, "reward": reward,
                "config_error": info.get("config_error"), "late": self._late,
                "bad_packets": self._bad})
        return obs, reward, terminated, truncated, info

    def _extra_info(self, decision: Decision | None) -> dict[str, Any]:
        st = self._last_state
        out = {"mode": None if decision is None else decision.mode.name,
               "voltages": None if decision is None else decision.voltages.copy(),
               "safety_flags": [] if decision is None else flag_names(decision.flags),
               "fresh_state": self._fresh, "late": self._late,
               "state_seq": None if st is None else st.seq,
               "lengths": None if st is None else
               self.cal.encoders.lengths(st.counts).reshape(-1)}
        return out

    # ------------------------------------------------------------------ shutdown
    def vent(self, reason: str, kind: str = "interrupt") -> None:
        """Vent repeatedly, close the log and the transport (never raises); the env is
        closed afterwards."""
        if self._closed:
            return
        self._closed = True
        try:
            if self.transport is not None:
                d = self.supervisor.emergency(self._now(), reason, kind)
                for _ in range(self.cal.run.vent_repeats):
                    self._send(d.mode, d.voltages, self._now())
                if self.runlog is not None:
                    self.runlog.event(self._now() - self._t0, "vent_sent",
                                      f"{self.cal.run.vent_repeats} vent commands: {reason}")
        except BaseException as exc:  # the transport itself may be broken
            logger.error("could not send the vent commands: %s", exc)
        self._close_log(reason)
        if self.transport is not None:
            try:
                self.transport.close()
            except OSError as exc:
                logger.error("closing the transport: %s", exc)

    def _close_log(self, reason: str) -> None:
        if self.runlog is not None:
            try:
                self.runlog.close({"reason": reason, "counts": dict(self.counts),
                                   "rejected": dict(self.transport.rejected)
                                   if self.transport is not None else {},
                                   "safe_reason": self.supervisor.safe_reason})
            except Exception as exc:
                logger.error("%s", exc)
            self.runlog = None

    def close(self, reason: str = "closed") -> None:
        """Vent the arm, close the run log and the transport (idempotent)."""
        self.vent(reason, "shutdown")


def _vented_message(status: int) -> str:
    why = "latched: estop or its watchdog" if status & Status.LATCHED else \
        "vented, e.g. by the end of a previous run"
    return (f"pre-flight: the bridge is {why}; re-run with --arm to re-arm it (it restores "
            f"its idle pressures; the arm must be back at its start pose)")


def _describe(exc: BaseException, where: str) -> str:
    text = str(exc)
    return f"{type(exc).__name__} during {where}" + (f": {text}" if text else "")


__all__ = ["OctArmEnv", "PreflightError"]
