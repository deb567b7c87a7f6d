"""The OctArm emulator: the rig side of the wire protocol, backed by the simulator.

:class:`RigSimulator` is the rig without sockets: the planar PCC plant of the task's model
(:class:`~octarm_gym.model.dynamics.PlanarPCC`), driven through the same pneumatic actuation
as the simulator's ``actuation="pneumatic"`` mode (regulator voltages -> pressures with the
first-order lag -> actuator forces -> generalized forces,
:meth:`~octarm_gym.model.actuation.PneumaticActuation.substeps`), string encoders quantized
to counts, mechanical end stops (a mass-weighted projection), and the bridge's logic: modes,
a latched vent (estop, its own watchdog) cleared only by a command with the ARM flag, stale
commands ignored.

:class:`Emulator` serves it over UDP or TCP in one of two modes:

* real time (default): a loop at ``rate_hz`` advances the plant with the wall clock, applies
  commands after ``latency_s`` plus uniform ``jitter_s``, and sends one state per sample, as
  a QUARC model with Stream blocks would;
* lockstep (``lockstep_hz``): every command advances the plant to the command's timestamp,
  applies it after the latency, advances exactly one control period more and answers with
  the state, so a run against it does not depend on the machine's speed.

Faults (:mod:`~octarm_gym.hardware.faults`) act on its traffic: loss, corruption and
reordering of packets, a stall (no packets in or out; the plant keeps moving and the
bridge's watchdog, modelled as the board's, still vents), an encoder stuck at a length.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any

import gymnasium as gym
import numpy as np
from pydantic import Field, field_validator

from octarm_gym.config import load_yaml
from octarm_gym.envs.tasks import BY_FAMILY
from octarm_gym.hardware.actuation import ActuationChain
from octarm_gym.hardware.auth import AUTH_REASONS, load_key
from octarm_gym.hardware.calibration import Calibration, load_calibration
from octarm_gym.hardware.faults import FaultConfig, FaultInjector
from octarm_gym.hardware.hidden import HiddenBlock, HiddenPlant, HiddenRanges, draw_hidden
from octarm_gym.hardware.identify_log import identified_calibration
from octarm_gym.hardware.protocol import (
    NO_COMMAND,
    Command,
    CommandFlag,
    Mode,
    SequenceFilter,
    State,
    Status,
)
from octarm_gym.hardware.transport import Server, open_server
from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.schema import Schema, Shaped, read_mapping, validate

logger = logging.getLogger(__name__)
DEFAULT_EMULATOR = "hardware/emulator.yaml"
_INT32 = (-(2 ** 31), 2 ** 31 - 1)


class EmulatorConfig(Schema):
    """The entries of ``configs/hardware/emulator.yaml`` (documented there)."""

    task: str = BY_FAMILY["tracking"].id
    """whose model (configs/model, configs/tasks) is the plant"""
    calibration: Any = "octarm"
    """the rig's "true" regulators and encoders (a calibration name, file or object)"""
    plant_scale: dict[str, float] | None = None
    """a plant unlike the nominal model, e.g. ``{mass: 1.2, ke: 1.2, kb: 1.2}``"""
    hidden: Annotated[dict[str, Any] | None, Shaped(HiddenBlock)] = None
    """the hidden calibration (:mod:`octarm_gym.hardware.hidden`); null: the nominal plant"""
    hidden_ranges: Annotated[dict[str, Any] | None, Shaped(HiddenRanges)] = None
    """the ranges a seeded ``hidden`` block draws the entries it leaves out from"""
    model: Any = None
    """a model YAML (e.g. of ``octarm identify``) for the task's model"""
    initial: Any = "rest"
    """``rest``, ``start`` or a list of 6 numbers"""
    trajectory: str | None = "thesis_exp"
    end_stops: bool = True
    """the plant's q limits are mechanical stops (inelastic)"""
    rearm_resets: bool = True
    """a re-arm also puts the limp arm back at ``initial``"""
    rate_hz: Annotated[float, Field(gt=0)] = 1000.0
    """real-time mode: bridge sample rate (one state per sample)"""
    latency_s: Annotated[float, Field(ge=0)] = 0.001
    """command latency (network + bridge), rounded to physics steps"""
    jitter_s: Annotated[float, Field(ge=0)] = 0.0005
    """extra latency, uniform in [0, jitter_s]"""
    bridge_watchdog_s: Annotated[float, Field(gt=0)] = 0.1
    """the bridge's own watchdog: no valid command for this long -> vent (latched)"""
    faults: FaultConfig = FaultConfig()

    @field_validator("hidden")
    @classmethod
    def _hidden_block(cls, v: dict[str, Any] | None) -> dict[str, Any] | None:
        draw_hidden(v, None, 3)  # a bad block stops here
        return v

    @field_validator("hidden_ranges")
    @classmethod
    def _ranges(cls, v: dict[str, Any] | None) -> dict[str, Any] | None:
        draw_hidden({"seed": 0}, v, 3)
        return v

    @classmethod
    def load(cls, source: str | Path | Mapping[str, Any] | None = None,
             **overrides: Any) -> EmulatorConfig:
        """From a YAML path or mapping (default the packaged file), then ``overrides``
        (``faults`` may be a mapping merged into the file's); errors name the file's line."""
        where, lines = "emulator config", None
        data = load_yaml(DEFAULT_EMULATOR)
        if isinstance(source, Mapping):
            data = {**data, **source}
        elif source is not None:
            path = Path(source)
            if not path.is_file():
                raise ValueError(f"emulator config {str(path)!r} is not a file")
            own, lines, _ = read_mapping(path)
            data, where = {**data, **own}, str(path)
        faults = dict(data.get("faults") or {})
        faults.update(overrides.pop("faults", None) or {})
        data.update({k: v for k, v in overrides.items() if v is not None})
        data["faults"] = faults
        return validate(cls, data, where, lines)


class RigSimulator:
    """The emulated rig: plant, regulators, encoders and bridge logic (no sockets, no clock).

    Time is the rig's own, in physics steps of the task's ``physics_dt``; :meth:`advance`
    moves it forward, :meth:`receive` queues a command for a later step, :meth:`sample`
    reads the encoders into a :class:`~.protocol.State`.
    """

    def __init__(self, cfg: EmulatorConfig, calibration: Calibration | None = None,
                 initial_q: np.ndarray | None = None) -> None:
        self.cfg = cfg
        self.cal = calibration if calibration is not None else load_calibration(cfg.calibration)
        kwargs: dict[str, Any] = {}
        if cfg.trajectory is not None and cfg.task.startswith("OctArm/ConfigTracking"):
            kwargs["trajectory"] = cfg.trajectory
        if cfg.model is not None:  # the nominal model the plant is (and the hidden scales scale)
            kwargs["params"] = cfg.model
        sim = gym.make(cfg.task, **kwargs).unwrapped
        if getattr(sim, "nominal_model", None) is None:
            raise ValueError(f"the emulator needs a dynamic planar task, {cfg.task} has no model")
        params = sim.nominal_params
        self.params = params.scaled(**cfg.plant_scale) if cfg.plant_scale else params
        # the hidden calibration: the plant's own parameters, regulator gains and lag
        self.hidden: HiddenPlant | None = draw_hidden(cfg.hidden, cfg.hidden_ranges,
                                                      params.n_sections)
        plant_cal = identified_calibration(self.cal, cfg.model)
        if self.hidden is not None:
            self.params = self.hidden.params(self.params)
            plant_cal = self.hidden.calibration(plant_cal)
        self.plant = PlanarPCC(self.params)
        self.dt = float(sim.physics_dt)
        self.chain = ActuationChain(plant_cal, self.params, sim.config["pneumatic"])
        self.reg = plant_cal.regulators
        self.faults = FaultInjector(cfg.faults)
        self._rng = np.random.default_rng(cfg.faults.seed + 1)
        self.q_min, self.q_max = self.params.q_min, self.params.q_max
        q0 = self._initial_q(cfg, sim, initial_q)
        self.q0 = q0.copy()
        self.q = q0[None, :].copy()
        self.qd = np.zeros_like(self.q)
        if cfg.initial == "rest" and initial_q is None:
            volts = self.chain.bias_voltages.copy()
        else:  # held in place by its static pressures
            tau = self.plant.elastic_forces(q0) + self.plant.gravity(q0)
            volts = self.reg.clamp(self.chain.voltages_for(q0, tau))
        self.outputs = volts
        self.idle_outputs = volts.copy()  # restored by a re-arm (HOLD with ARM) after a vent
        self.p = self.chain.pressures(volts).reshape(1, -1, 3)
        self.i = 0
        self.mode = Mode.HOLD
        self.armed = False
        self.latched = False
        self.watchdog_expired = False
        self.echo = NO_COMMAND
        self._seq_filter = SequenceFilter()
        self._session = 0  # the authenticated session of the last command applied
        self._last_cmd_i = 0
        self._wd_steps = max(1, int(np.ceil(cfg.bridge_watchdog_s / self.dt - 1e-9)))
        self._pending: list[tuple[int, Command]] = []
        self._sticky = Status.NONE
        self.state_seq = 0
        self.clamped_commands = 0  # RUN commands outside the bridge's voltage limits
        self.events: list[tuple[float, str]] = []
        # load the compiled kernels now, not at the first real-time sample
        self.plant.step(self.q, self.qd, np.zeros_like(self.q), self.dt, 1)
        self.plant.mass_matrix(q0)

    @staticmethod
    def _initial_q(cfg: EmulatorConfig, sim: Any, initial_q: np.ndarray | None) -> np.ndarray:
        if initial_q is not None:
            q = np.asarray(initial_q, float)
        elif cfg.initial == "rest":
            q = sim.nominal_params.q_rest.copy()
        elif cfg.initial == "start":
            obs, _ = sim.reset(seed=0)
            if "q_d" not in sim.obs_slices:
                raise ValueError(f"initial: start needs a task with a desired trajectory, "
                                 f"{cfg.task} has none")
            q = obs[sim.obs_slices["q_d"]].copy()
        else:
            try:
                q = np.asarray(cfg.initial, float)
            except (TypeError, ValueError):
                q = np.zeros(0)
        if q.shape != sim.nominal_params.q_rest.shape or not np.all(np.isfinite(q)):
            raise ValueError(f"emulator initial must be 'rest', 'start' or "
                             f"{sim.nominal_params.q_rest.shape[0]} numbers, got {cfg.initial!r}")
        return q

    # ------------------------------------------------------------------ time
    @property
    def t(self) -> float:
        return self.i * self.dt

    def _step_fn(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray):
        q1, qd1, status = self.plant.step(q, qd, tau, self.dt, 1)
        if self.cfg.end_stops and status[0] == 0:
            q1, qd1 = self._end_stops(q1[0], qd1[0])
        return q1, qd1, status

    def _end_stops(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mechanical stops at ``[q_min, q_max]``: the DOFs past a stop are put back on it,
        and their velocity into it removed (an inelastic contact), by the mass-weighted
        projection ``dx = -M^-1 J^T (J M^-1 J^T)^-1 J x``: the stop's reaction then acts on
        every DOF through the inertia coupling, as a contact force would."""
        lo, hi = q < self.q_min, q > self.q_max
        idx = np.flatnonzero(lo | hi)
        if idx.size == 0:
            return q[None, :], qd[None, :]
        m_inv = np.linalg.inv(self.plant.mass_matrix(q))
        cols = m_inv[:, idx]
        a = m_inv[np.ix_(idx, idx)]
        limit = np.where(lo, self.q_min, self.q_max)[idx]
        q = q - cols @ np.linalg.solve(a, q[idx] - limit)
        v = qd[idx]
        into = np.where(lo[idx], np.minimum(v, 0.0), np.maximum(v, 0.0))
        qd = qd - cols @ np.linalg.solve(a, into)
        return q[None, :], qd[None, :]

    def _physics(self, n: int) -> None:
        if n <= 0:
            return
        p_cmd = self.chain.pressures(self.outputs).reshape(1, -1, 3)
        act = self.chain.pneumatic
        q, qd, p, _, status = act.substeps(self._step_fn, self.q, self.qd, self.p, p_cmd,
                                           self.dt, n)
        if status[0] != 0:  # cannot happen inside the end stops; keep the emulator alive
            logger.warning("emulated plant diverged (status %d); state reset to rest", status[0])
            q, qd = self.params.q_rest[None, :].copy(), np.zeros_like(qd)
        self.q, self.qd, self.p = q, qd, p
        self.i += n

    def advance(self, t_to: float) -> None:
        """Run the rig up to time ``t_to`` [s], applying queued commands on the way."""
        target = int(np.floor(t_to / self.dt + 1e-9))
        while self.i < target:
            nxt = target
            if self._pending:
                nxt = min(nxt, max(self._pending[0][0], self.i))
            if self.armed and not self.latched:
                nxt = min(nxt, self._last_cmd_i + self._wd_steps)
            self._physics(nxt - self.i)
            while self._pending and self._pending[0][0] <= self.i:
                self._apply(self._pending.pop(0)[1])
            self._check_watchdog()
        while self._pending and self._pending[0][0] <= self.i:
            self._apply(self._pending.pop(0)[1])

    def _check_watchdog(self) -> None:
        if self.armed and not self.latched and self.i - self._last_cmd_i >= self._wd_steps:
            self.watchdog_expired = True
            self._vent(latch=True)
            self.events.append((self.t, "watchdog"))

    # ------------------------------------------------------------------ commands
    def receive(self, cmd: Command, t_arrival: float) -> None:
        """Queue ``cmd``, which arrived at ``t_arrival``, for after the latency and jitter."""
        delay = self.cfg.latency_s + (self._rng.uniform(0.0, self.cfg.jitter_s)
                                      if self.cfg.jitter_s else 0.0)
        i_apply = int(np.ceil((t_arrival + delay) / self.dt - 1e-9))
        self._pending.append((max(i_apply, self.i), cmd))
        self._pending.sort(key=lambda x: x[0])

    def bad_command(self) -> None:
        self._sticky |= Status.BAD_COMMAND

    def _vent(self, latch: bool) -> None:
        self.outputs = self.reg.v_vent.copy()
        self.mode = Mode.ESTOP if latch and self.mode == Mode.ESTOP else Mode.VENT
        if latch:
            self.latched = True

    def _restore_idle(self) -> None:
        """A re-arm (HOLD with ARM) of a vented bridge: its idle outputs again; with
        ``rearm_resets`` the operator has also put the limp arm back at its initial pose
        (a vented arm lies on its end stops, outside the hard limits, and the emulated
        swing back from there does not settle within seconds: a rig is reset by hand)."""
        self.outputs = self.idle_outputs.copy()
        self.mode = Mode.HOLD
        if self.cfg.rearm_resets:
            self.q = self.q0[None, :].copy()
            self.qd = np.zeros_like(self.q)
            self.p = self.chain.pressures(self.outputs).reshape(1, -1, 3)
        self.events.append((self.t, "idle_restored"))

    def _apply(self, cmd: Command) -> None:
        if cmd.session != self._session:  # a new host: its sequence numbers start afresh
            self._session = cmd.session
            self._seq_filter.reset()
        if not self._seq_filter.accept(cmd.seq):
            self._sticky |= Status.BAD_COMMAND
            return
        self.echo = cmd.seq
        self._last_cmd_i = self.i
        if not self.armed:
            self.events.append((self.t, "armed"))
        self.armed = True
        if cmd.flags & CommandFlag.ARM and cmd.mode in (Mode.HOLD, Mode.VENT):
            if self.latched:
                self.events.append((self.t, "rearmed"))
            self.latched = self.watchdog_expired = False
            if cmd.mode == Mode.HOLD and self.mode in (Mode.VENT, Mode.ESTOP):
                self._restore_idle()
        if self.latched:
            return
        if cmd.mode == Mode.RUN:
            v = self.reg.clamp(np.asarray(cmd.voltages, float))
            if np.any(v != cmd.voltages):
                self._sticky |= Status.CLAMPED
                self.clamped_commands += 1
            self.outputs = v
            self.mode = Mode.RUN
        elif cmd.mode == Mode.HOLD:
            if self.mode not in (Mode.VENT, Mode.ESTOP):  # a vented bridge stays vented
                self.mode = Mode.HOLD
        elif cmd.mode == Mode.VENT:
            if self.mode != Mode.VENT:
                self.events.append((self.t, "vent"))
            self._vent(latch=False)
        else:
            self.events.append((self.t, "estop"))
            self.mode = Mode.ESTOP
            self._vent(latch=True)

    # ------------------------------------------------------------------ sensing
    def lengths(self) -> np.ndarray:
        """True actuator lengths ``(9,)`` [m]."""
        return self.chain.pneumatic.actuator_lengths(self.q[0]).reshape(-1)

    def sample(self) -> State:
        lengths = self.faults.stick(self.lengths(), self.t)
        counts = np.clip(self.cal.encoders.counts(lengths), *_INT32)
        status = self._sticky
        if self.latched:
            status |= Status.LATCHED
        if self.watchdog_expired:
            status |= Status.WATCHDOG
        if self.mode in (Mode.VENT, Mode.ESTOP):
            status |= Status.VENTED
        if not self.armed:
            status |= Status.IDLE
        self._sticky = Status.NONE
        self.state_seq += 1
        return State(self.state_seq, self.echo, int(round(self.t * 1e9)), self.mode,
                     int(status), counts, self.outputs.copy())


class Emulator:
    """A :class:`RigSimulator` served over ``udp`` or ``tcp`` on ``bind`` (``HOST:PORT``).

    ``lockstep_hz`` switches to lockstep mode with that control rate. :meth:`start` runs it
    in a thread (:meth:`stop` ends it), :meth:`serve` in the calling thread. It authenticates
    as a bridge must (``PROTOCOL.md``) with ``key``, by default the rig key its calibration's
    ``auth`` names; :attr:`dropped` counts the frames it refused.
    """

    def __init__(self, cfg: EmulatorConfig | None = None, bind: str = "127.0.0.1:0",
                 scheme: str = "udp", lockstep_hz: float | None = None,
                 initial_q: np.ndarray | None = None,
                 calibration: Calibration | None = None, key: bytes | None = None) -> None:
        self.cfg = cfg if cfg is not None else EmulatorConfig.load()
        calibration = load_calibration(calibration if calibration is not None
                                       else self.cfg.calibration)
        if key is None:  # before the plant is built: a missing key stops at once
            key = load_key(calibration.auth)
        self.rig = RigSimulator(self.cfg, calibration, initial_q)
        if lockstep_hz is not None and not lockstep_hz > 0:
            raise ValueError(f"lockstep rate must be > 0 Hz, got {lockstep_hz!r}")
        self.period = None if lockstep_hz is None else 1.0 / float(lockstep_hz)
        self.server: Server = open_server(scheme, bind, key)
        self.scheme = scheme
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._held: bytes | None = None
        self._origin: float | None = None
        self.commands = 0
        self.states_sent = 0
        self.error: BaseException | None = None

    @property
    def address(self) -> tuple[str, int]:
        return self.server.address

    @property
    def dropped(self) -> dict[str, int]:
        """Frames dropped by the authentication: ``auth`` (no valid tag: not the rig key),
        ``replay`` (a sequence number already seen), ``session`` (another session's)."""
        return {r: self.server.rejected[r] for r in AUTH_REASONS}

    @property
    def uri(self) -> str:
        host, port = self.address[:2]
        return f"{self.scheme}://{host}:{port}"

    def _send(self, state: State) -> None:
        data = self.rig.faults.maybe_corrupt(state.encode())
        if self.rig.faults.lose():
            return
        if self._held is not None:  # a reordered state goes out after this one
            self.server.send(data)
            self.server.send(self._held)
            self._held = None
            self.states_sent += 2
            return
        if self.rig.faults.reorder():
            self._held = data
            return
        self.server.send(data)
        self.states_sent += 1

    # ------------------------------------------------------------------ loops
    def _lockstep_once(self, timeout: float) -> None:
        cmds, bad = self.server.poll(timeout)
        rig = self.rig
        if bad:
            rig.bad_command()
        for cmd in cmds:
            if rig.faults.lose():
                continue
            t_host = cmd.timestamp_ns * 1e-9
            if self._origin is None:
                self._origin = t_host - rig.t
            t_c = max(t_host - self._origin, rig.t)
            rig.advance(t_c)
            if rig.faults.stalled(t_c):
                rig.faults.counts["stalled"] += 1
                continue
            self.commands += 1
            rig.receive(cmd, t_c)
            rig.advance(t_c + self.period)
            self._send(rig.sample())

    def handle_commands(self) -> None:
        """Lockstep: handle the commands already received, without waiting (the
        in-process link, :mod:`~octarm_gym.hardware.link`, calls it on every send)."""
        self._lockstep_once(0.0)

    def _realtime_loop(self) -> None:
        rig = self.rig
        period = 1.0 / float(self.cfg.rate_hz)
        t0 = time.perf_counter() - rig.t
        next_tick = rig.t
        while not self._stop.is_set():
            now = time.perf_counter() - t0
            cmds, bad = self.server.poll(min(0.05, max(0.0, next_tick - now)))
            now = time.perf_counter() - t0
            stalled = rig.faults.stalled(now)
            if not stalled:
                if bad:
                    rig.bad_command()
                for cmd in cmds:
                    if not rig.faults.lose():
                        self.commands += 1
                        rig.receive(cmd, now)
            if now >= next_tick:
                rig.advance(now)
                if not stalled:
                    self._send(rig.sample())
                next_tick += period
                if next_tick < now:  # fell behind: skip the missed samples
                    next_tick = now + period

    def serve(self, duration: float | None = None) -> None:
        """Serve until :meth:`stop` (or for ``duration`` seconds of wall time)."""
        deadline = None if duration is None else time.perf_counter() + duration
        try:
            if self.period is None:
                if deadline is not None:
                    threading.Timer(duration, self._stop.set).start()
                self._realtime_loop()
            else:
                while not self._stop.is_set():
                    if deadline is not None and time.perf_counter() > deadline:
                        break
                    self._lockstep_once(0.02)
        except BaseException as exc:  # keep it for the caller of a thread
            self.error = exc
            raise

    def start(self) -> Emulator:
        self._stop.clear()
        self._thread = threading.Thread(target=self.serve, name="octarm-emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None

    def close(self) -> None:
        self.stop()
        self.server.close()

    def __enter__(self) -> Emulator:
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.close()


__all__ = ["DEFAULT_EMULATOR", "EmulatorConfig", "RigSimulator", "Emulator"]
