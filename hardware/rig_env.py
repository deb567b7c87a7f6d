"""The emulated rig as a Gymnasium env: a simulated task run through the whole deploy stack.

:func:`make_rig_env` builds "the rig env of task T, seed i": a :class:`RigEnv` whose every
step goes through :class:`~octarm_gym.hardware.env.OctArmEnv` (encoder quantization and the
velocity filter, the allocation to regulator voltages, the safety supervisor) and an
in-process link (:mod:`~octarm_gym.hardware.inprocess`) to a lockstep
:class:`~octarm_gym.hardware.emulator.Emulator`. No sockets carry traffic, no thread runs
and no wall clock is read, so an episode is a pure function of its seed, whatever the
machine's load.

Each reset builds a new emulator for the reset's seed:

* its plant differs from the nominal model by a hidden calibration
  (:mod:`~octarm_gym.hardware.hidden`): with ``hidden="seed"`` (the default) masses,
  stiffnesses, damping, regulator gains and the pressure lag are drawn from that seed within
  the emulator config's ``hidden_ranges``; the policy sees only the nominal model
  (``env.unwrapped.nominal_model``), as on a real arm;
* its arm starts where the simulated task's episode of that seed starts (``q(0)``, at rest,
  held there by its static pressures), and the task's trajectory or goal is that episode's;
* its latency jitter (the emulator's fault generator) is seeded by it too.

A safety stop of the supervisor (a hard limit, its watchdog, a sensor or bridge fault, a
non-finite output) terminates the episode with ``info["termination_reason"]`` =
``"safety stop (<kind>): <detail>"``.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from octarm_gym.hardware.auth import KEY_BYTES
from octarm_gym.hardware.calibration import Calibration, load_calibration
from octarm_gym.hardware.emulator import Emulator, EmulatorConfig
from octarm_gym.hardware.env import POLICY_ATTRS, OctArmEnv
from octarm_gym.hardware.inprocess import InProcessLink
from octarm_gym.hardware.task import SIM_ONLY

PER_SEED = "seed"  # ``hidden``: a hidden plant drawn from each episode's seed
SAFETY_STOP = "safety stop"
_SEED_SPAN = 2 ** 31
_NO_LINK = "udp://127.0.0.1:9"  # the probe env's target: never connected


def _check_kwargs(env_kwargs: Mapping[str, Any]) -> None:
    bad = sorted(k for k in env_kwargs if k in SIM_ONLY and env_kwargs[k] is not None)
    if bad:
        raise ValueError(f"the rig env takes the task's kwargs; {bad} describe the simulator "
                         "(the emulated rig has its own plant, actuation and sensing)")


class RigEnv(gym.Env):
    """A simulated task's spaces and semantics on the emulated rig (see the module docstring).

    Args:
        task_id: the simulated task (a dynamic planar one of the task table's rig tasks).
        env_kwargs: its kwargs (``trajectory``, ``control_hz``, ``episode_seconds``, ...);
            ``control_hz`` is the loop rate (default: the task's own).
        seed: the seed of the first episode (a reset without a seed uses it).
        hidden: ``"seed"`` (a hidden plant drawn from each episode's seed), None (the
            nominal plant) or a fixed ``hidden:`` block.
        calibration: the rig's calibration (a packaged name, a YAML path or a
            :class:`~octarm_gym.hardware.calibration.Calibration`; default ``octarm``).
        emulator: entries of the emulator config over ``configs/hardware/emulator.yaml``
            (``hidden_ranges``, ``latency_s``, ``faults``, ...).
        quiet: silence the hardware layer's log while the env runs (its safety events are
            in ``info`` and the termination reason).
    """

    metadata = {"render_modes": []}

    def __init__(self, task_id: str, env_kwargs: Mapping[str, Any] | None = None,
                 seed: int | None = None, hidden: str | Mapping[str, Any] | None = PER_SEED,
                 calibration: str | Path | Calibration | None = None,
                 emulator: Mapping[str, Any] | None = None, quiet: bool = True) -> None:
        kwargs = dict(env_kwargs or {})
        _check_kwargs(kwargs)
        if not (hidden is None or hidden == PER_SEED or isinstance(hidden, Mapping)):
            raise ValueError(f"hidden must be {PER_SEED!r}, null or a hidden: block, got "
                             f"{hidden!r}")
        self.task_id = task_id
        self.quiet = bool(quiet)
        self._loggers = [logging.getLogger(n) for n in ("octarm_gym.hardware.env",
                                                        "octarm_gym.hardware.supervisor",
                                                        "octarm_gym.hardware.sensing",
                                                        "octarm_gym.hardware.emulator")]
        self._hidden = hidden
        self._emulator_cfg = dict(emulator or {})
        if "hidden" in self._emulator_cfg:
            raise ValueError("the rig env draws the emulator's hidden: block itself; pass "
                             "hidden= (and emulator={'hidden_ranges': ...} for its ranges)")
        # a bad entry or range stops here, not at the first reset
        EmulatorConfig.load({**self._emulator_cfg, "hidden": self.hidden_block(0)})
        self.cal = load_calibration(calibration)
        # the simulated task: the start of each seed's episode (never stepped)
        self._sim = gym.make(task_id, **kwargs).unwrapped
        self.rate = int(self._sim.control_hz)
        self._task_kwargs = {k: v for k, v in kwargs.items() if k != "control_hz"}
        self._next_seed = seed
        self._emu: Emulator | None = None
        self._env: OctArmEnv | None = None
        self._last_seed: int | None = None
        with self._quiet():
            probe = self._host(None)  # the policy's view: spaces and the nominal model
        self.observation_space = probe.observation_space
        self.action_space = probe.action_space
        for name in (*POLICY_ATTRS, "control_hz", "control_dt", "episode_seconds", "max_steps"):
            if hasattr(probe, name):
                setattr(self, name, getattr(probe, name))
        probe.close()

    # ------------------------------------------------------------------ helpers
    @contextmanager
    def _quiet(self) -> Iterator[None]:
        if not self.quiet:
            yield
            return
        before = [lg.disabled for lg in self._loggers]
        for lg in self._loggers:
            lg.disabled = True
        try:
            yield
        finally:
            for lg, was in zip(self._loggers, before):
                lg.disabled = was

    def _host(self, link: InProcessLink | None) -> OctArmEnv:
        """The host side on ``link`` (None: one that is never connected, for its spaces and
        policy attributes)."""
        return OctArmEnv(self.task_id, transport=link if link is not None else _NO_LINK,
                         calibration=self.cal, control_hz=self.rate, clock="virtual",
                         **self._task_kwargs)

    def hidden_block(self, seed: int) -> Mapping[str, Any] | None:
        """The emulator's ``hidden:`` block for the episode of ``seed``."""
        if self._hidden == PER_SEED:
            return {"seed": int(seed)}
        return self._hidden  # type: ignore[return-value]

    def start_state(self, seed: int) -> np.ndarray:
        """``q(0)`` of the simulated task's episode of ``seed``."""
        self._sim.reset(seed=seed)
        return np.asarray(self._sim.state["q"][0], float).copy()

    def _build(self, seed: int) -> None:
        self._close_rig()
        faults = {**dict(self._emulator_cfg.get("faults") or {}), "seed": int(seed)}
        cfg = EmulatorConfig.load({**self._emulator_cfg, "hidden": self.hidden_block(seed),
                                   "faults": faults})
        # the link is in-process (plain packets): the key of the socket the emulator opens
        # (and the link closes at once) carries nothing
        self._emu = Emulator(cfg, lockstep_hz=self.rate, initial_q=self.start_state(seed),
                             calibration=self.cal, key=bytes(KEY_BYTES))
        self._env = self._host(InProcessLink(self._emu))

    def _close_rig(self) -> None:
        if self._env is not None:
            self._env.close()
            self._env = None
        if self._emu is not None:
            self._emu.close()
            self._emu = None

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new emulated rig for the episode of ``seed`` (see the module docstring), its
        pre-flight check, and the task's first observation."""
        super().reset(seed=seed)
        if seed is None:
            seed = self._next_seed if self._next_seed is not None else \
                int(self.np_random.integers(_SEED_SPAN))
        self._next_seed = None
        self._last_seed = int(seed)
        with self._quiet():
            self._build(int(seed))
            return self._env.reset(seed=int(seed), options=options)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._env is None:
            raise RuntimeError("call reset() before step()")
        with self._quiet():
            obs, reward, terminated, truncated, info = self._env.step(action)
        reason = info.get("termination_reason")
        if terminated and reason:
            kind, _, detail = str(reason).partition(": ")
            info["termination_reason"] = f"{SAFETY_STOP} ({kind}): {detail}"
        return obs, reward, terminated, truncated, info

    def close(self) -> None:
        with self._quiet():
            self._close_rig()
        self._sim.close()


@dataclass(frozen=True)
class RigEnvFactory:
    """:func:`make_rig_env` with fixed options: ``factory(task_id, seed, env_kwargs)``
    (picklable, for worker processes), and the rig's settings of a baseline."""

    hidden: str | Mapping[str, Any] | None = PER_SEED
    calibration: str | Path | Calibration | None = None
    emulator: Mapping[str, Any] | None = None

    def __call__(self, task_id: str, seed: int | None,
                 env_kwargs: Mapping[str, Any] | None = None) -> RigEnv:
        return make_rig_env(task_id, seed, env_kwargs, hidden=self.hidden,
                            calibration=self.calibration, emulator=self.emulator)

    def policy_overrides(self, name: str, overrides: Mapping[str, Any] | None = None
                         ) -> dict[str, Any]:
        """Baseline ``name``'s config overrides on this rig: the calibration's
        ``policy_defaults`` (as ``octarm deploy`` applies them), updated by ``overrides``."""
        return load_calibration(self.calibration).policy_overrides(name, overrides)


def make_rig_env(task_id: str, seed: int | None = None,
                 env_kwargs: Mapping[str, Any] | None = None,
                 hidden: str | Mapping[str, Any] | None = PER_SEED,
                 calibration: str | Path | Calibration | None = None,
                 emulator: Mapping[str, Any] | None = None, quiet: bool = True) -> RigEnv:
    """The rig env of task ``task_id``, episode ``seed`` (:class:`RigEnv`, its arguments)."""
    return RigEnv(task_id, env_kwargs, seed=seed, hidden=hidden, calibration=calibration,
                  emulator=emulator, quiet=quiet)


__all__ = ["PER_SEED", "SAFETY_STOP", "RigEnv", "RigEnvFactory", "make_rig_env"]
