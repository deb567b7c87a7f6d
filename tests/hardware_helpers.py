"""Shared pieces of the hardware tests: a lockstep emulator with an env on loopback, the
thesis experiment's start, and the same controller in the simulated pneumatic env."""

from __future__ import annotations

from contextlib import contextmanager
from typing import Any

import gymnasium as gym
import numpy as np

import octarm_gym  # noqa: F401  (registers the envs)
from octarm_gym.baselines import make_baseline
from octarm_gym.hardware.actuation import ActuationChain
from octarm_gym.hardware.calibration import load_calibration
from octarm_gym.hardware.emulator import Emulator, EmulatorConfig
from octarm_gym.hardware.env import OctArmEnv
from octarm_gym.hardware.faults import LossyTransport
from octarm_gym.hardware.inprocess import InProcessLink

TASK = "OctArm/ConfigTracking-v0"
RATE = 500
# the boundary-layer sliding mode with a layer 3x the one-period ("auto", c = 1) width:
# the default c = 1 is a one-period deadbeat loop with no delay margin for the rig's latency
# and velocity filter (hardware/README.md, "Delay margin"); the same setting on both sides
SMC = "sliding_mode_boundary_layer"
SMC_OVERRIDES = {"boundary_layer_factor": 3.0}


def thesis_start(rate: int = RATE) -> np.ndarray:
    """``q_d(0)`` of trajectory (3.25)."""
    sim = gym.make(TASK, trajectory="thesis_exp", control_hz=rate)
    obs, _ = sim.reset(seed=0)
    return obs[sim.unwrapped.obs_slices["q_d"]].copy()


@contextmanager
def lockstep(faults: dict[str, Any] | None = None, initial_q: np.ndarray | None = None,
             host_loss: float = 0.0, log: Any = None, calibration: Any = None,
             rate: int = RATE, task: str = TASK, **cfg: Any):
    """A lockstep emulator on an in-process link (no sockets, threads or wall-clock
    timeouts: the run does not depend on the machine's load) and a virtual-clock env on it."""
    config = EmulatorConfig.load(faults=faults or {}, **cfg)
    cal = load_calibration(calibration)
    emu = Emulator(config, lockstep_hz=rate, initial_q=initial_q, calibration=cal)
    transport: Any = InProcessLink(emu)
    if host_loss:
        transport = LossyTransport(transport, host_loss, seed=3)
    kwargs = {"trajectory": "thesis_exp"} if task == TASK else \
        {"level": "dynamic"} if "SelfMotion" in task else {}
    env = OctArmEnv(task, transport=transport, calibration=cal, control_hz=rate,
                    clock="virtual", log=log, **kwargs)
    try:
        yield emu, env
    finally:
        env.close()
        emu.close()


def smc_act(env: Any) -> tuple[Any, Any]:
    pol = make_baseline(SMC, env, **SMC_OVERRIDES)
    return (lambda obs: pol.predict(obs, deterministic=True)[0]), pol.reset


def rms(infos: list[dict[str, Any]]) -> tuple[float, float]:
    """RMS length [m] and curvature [1/m] errors of a run's ``config_error``."""
    e = np.array([i["config_error"] for i in infos])
    return float(np.sqrt(np.mean(e[:, 0::2] ** 2))), float(np.sqrt(np.mean(e[:, 1::2] ** 2)))


def simulated_rms(seconds: float, rate: int = RATE) -> tuple[float, float]:
    """The same controller in the simulated env with ``actuation="pneumatic"``, from the
    same start as the emulator: ``q_d(0)`` at rest, held by its static pressures."""
    env = gym.make(TASK, trajectory="thesis_exp", actuation="pneumatic", control_hz=rate,
                   episode_seconds=seconds)
    u = env.unwrapped
    q0 = thesis_start(rate)
    obs, _ = env.reset(seed=0, options={"q": q0, "qd": np.zeros(6)})
    chain = ActuationChain(load_calibration(), u.nominal_params, u.config["pneumatic"])
    # the env resets its pressures to the bias; start them where the emulator's are (the
    # static pressures at q0) - test fixture only, there is no public option for it
    u._core.pressure[0] = chain.pressures_for(q0, u.nominal_model.elastic_forces(q0)
                                              ).reshape(3, 3)
    pol = make_baseline(SMC, env, **SMC_OVERRIDES)
    infos = []
    while True:
        obs, _, term, trunc, info = env.step(pol.predict(obs)[0])
        infos.append(info)
        if term or trunc:
            break
    assert not term, info["termination_reason"]
    return rms(infos)
