"""Tiny fakes obeying docs/INTERFACES.md, for the leaderboard tests (no physics, fast).

Importing this module registers ``LeaderboardFake/{Tracking,SelfMotion,Teleop}-v0``; the
leaderboard config refers to them as ``leaderboard_fakes:LeaderboardFake/...`` so that
Gymnasium imports this module in the runner's worker processes too.
"""

from __future__ import annotations

import functools
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from octarm_gym.apps.leaderboard.policies import PolicyEntry, PolicyRegistry

N = 6
LIMIT = 3.0  # |q| beyond this: "left limits"


class FakeArmEnv(gym.Env):
    """First-order fake arm ``qd = action * action_scale`` tracking ``q_d = A sin(w t)``."""

    task = "tracking"

    def __init__(self, episode_seconds: float = 1.0, control_hz: float = 100.0,
                 trajectory: str = "sines", mismatch: dict | None = None,
                 noise_snr_db: float | None = None, actuation: str = "torque",
                 render_mode: str | None = None) -> None:
        if trajectory not in ("sines", "thesis_sim"):
            raise ValueError(f"trajectory must be one of ['sines', 'thesis_sim'], "
                             f"got {trajectory!r}")
        if actuation not in ("torque", "pneumatic"):
            raise ValueError(f"actuation must be 'torque' or 'pneumatic', got {actuation!r}")
        self.episode_seconds = float(episode_seconds)
        self.control_dt = 1.0 / control_hz
        self.physics_dt = 1e-3
        self.trajectory = trajectory
        self.mismatch = mismatch
        self.noise_snr_db = noise_snr_db
        self.actuation = actuation
        self.action_scale = np.full(N, 2.0)
        self.nominal_params = None
        self.nominal_model = None
        self.action_space = spaces.Box(-1.0, 1.0, (N,), dtype=np.float32)
        self.obs_slices = self._slices()
        dim = max(s.stop for s in self.obs_slices.values())
        self.observation_space = spaces.Box(-np.inf, np.inf, (dim,), dtype=np.float64)

    def _slices(self) -> dict[str, slice]:
        names = ("q", "qd", "q_d", "qd_d", "qdd_d")
        return {n: slice(6 * i, 6 * i + 6) for i, n in enumerate(names)}

    # reference and plant ------------------------------------------------------------
    def _ref(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        w = 2.0 if self.trajectory == "sines" else 1.0
        return self._amp * np.sin(w * t + self._phase), self._amp * w * np.cos(w * t + self._phase)

    def _obs(self) -> np.ndarray:
        q_d, qd_d = self._ref(self._t)
        obs = np.concatenate([self._q, self._qd, q_d, qd_d, np.zeros(N)])
        if self.noise_snr_db is not None:
            obs = obs + self.np_random.normal(0, 10 ** (-self.noise_snr_db / 20), obs.shape)
        return obs

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._t = 0.0
        self._steps = 0
        self._amp = self.np_random.uniform(0.5, 1.0, N)
        self._phase = self.np_random.uniform(0, 1, N)
        self._gain = 1.0
        if self.mismatch:
            lo, hi = self.mismatch.get("mass", [1.0, 1.0])
            self._gain = float(self.np_random.uniform(lo, hi))
        self._q = self.np_random.uniform(-0.1, 0.1, N)
        self._qd = np.zeros(N)
        self._u = np.zeros(N)
        return self._obs(), {}

    def _info(self, tau: np.ndarray, cmd: np.ndarray, clipped: bool,
              reason: str | None) -> dict[str, Any]:
        q_d, _ = self._ref(self._t)
        return {"time": self._t, "tau": tau, "tau_command": cmd, "action_clipped": clipped,
                "termination_reason": reason, "config_error": q_d - self._q}

    def step(self, action):
        a = np.asarray(action, dtype=float)
        clipped = bool(np.any(np.abs(a) > 1))
        cmd = np.clip(a, -1, 1) * self.action_scale
        if self.actuation == "pneumatic":  # first-order lag
            self._u = self._u + 0.3 * (cmd - self._u)
        else:
            self._u = cmd
        self._qd = self._gain * self._u
        self._q = self._q + self.control_dt * self._qd
        self._t += self.control_dt
        self._steps += 1
        reason = None
        if np.any(np.abs(self._q) > LIMIT):
            reason = f"left limits: q{int(np.argmax(np.abs(self._q) > LIMIT))} beyond {LIMIT}"
        terminated = reason is not None
        truncated = self._steps >= round(self.episode_seconds / self.control_dt)
        info = self._info(self._u.copy(), cmd, clipped, reason)
        q_err = info.get("config_error", np.zeros(N))
        reward = -float(np.sum(np.square(q_err))) * self.control_dt
        return self._obs(), reward, terminated, truncated, info


class FakeSelfMotionEnv(FakeArmEnv):
    task = "self_motion"
    level = "dynamic"

    def _info(self, tau, cmd, clipped, reason):
        info = super()._info(tau, cmd, clipped, reason)
        e = info.pop("config_error")
        info["tip_drift"] = float(np.linalg.norm(e[:2]))
        info["shape_error"] = float(np.sqrt(np.mean(e**2)))
        return info


class FakeTeleopEnv(FakeArmEnv):
    task = "teleop"

    def _info(self, tau, cmd, clipped, reason):
        info = super()._info(tau, cmd, clipped, reason)
        e = info.pop("config_error")
        info["e1"] = 0.1 * e[:2]
        info["e2"] = e[2:4]
        info["beta"] = 1.0 - float(np.abs(e[4]))
        info["y_a"] = 0.0
        return info


for _name, _cls in (("Tracking", FakeArmEnv), ("SelfMotion", FakeSelfMotionEnv),
                    ("Teleop", FakeTeleopEnv)):
    _id = f"LeaderboardFake/{_name}-v0"
    if _id not in gym.registry:
        gym.register(_id, entry_point=f"{__name__}:{_cls.__name__}")


# policies --------------------------------------------------------------------------
class PPolicy:
    """``action = (qd_d + gain (q_d - q)) / action_scale``: a good tracker."""

    def __init__(self, env, gain: float = 5.0) -> None:
        u = env.unwrapped
        self.s, self.scale, self.gain = u.obs_slices, u.action_scale, float(gain)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        o = np.asarray(observation)
        cmd = o[self.s["qd_d"]] + self.gain * (o[self.s["q_d"]] - o[self.s["q"]])
        return np.clip(cmd / self.scale, -1, 1).astype(np.float32), state


class ZeroPolicy:
    def __init__(self, env) -> None:
        self.n = env.action_space.shape[0]

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros(self.n, dtype=np.float32), state


class RandomPolicy:
    """Uniform actions from its own generator, seeded by ``reset(seed=...)``."""

    def __init__(self, env) -> None:
        self.n = env.action_space.shape[0]
        self.rng = np.random.default_rng()

    def reset(self, seed=None) -> None:
        self.rng = np.random.default_rng(seed)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.rng.uniform(-1, 1, self.n).astype(np.float32), state


class FlakyPolicy(ZeroPolicy):
    """Raises at step ``at_step`` of the episodes with seed ``bad_seed`` (seen at reset)."""

    def __init__(self, env, bad_seed: int = 1, at_step: int = 3) -> None:
        super().__init__(env)
        self.bad_seed, self.at_step = bad_seed, at_step
        self.seed, self.steps = None, 0

    def reset(self, seed=None) -> None:
        self.seed, self.steps = seed, 0

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.steps += 1
        if self.seed == self.bad_seed and self.steps >= self.at_step:
            raise RuntimeError(f"flaky policy broke at step {self.steps}")
        return super().predict(observation, state)


class RunawayPolicy(ZeroPolicy):
    """Full positive action: leaves the fake's limits after LIMIT / 2 s."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.ones(self.n, dtype=np.float32), state


def _make(cls, env, **overrides):
    return cls(env, **overrides)


def fake_registry(extra: bool = False) -> PolicyRegistry:
    reg = PolicyRegistry([
        PolicyEntry("p_control", functools.partial(_make, PPolicy)),
        PolicyEntry("tracking_only", functools.partial(_make, PPolicy), tasks=("tracking",)),
        PolicyEntry("zero", functools.partial(_make, ZeroPolicy), kind="floor"),
        PolicyEntry("random", functools.partial(_make, RandomPolicy), kind="floor"),
    ])
    if extra:
        reg.register(PolicyEntry("flaky", functools.partial(_make, FlakyPolicy)))
        reg.register(PolicyEntry("runaway", functools.partial(_make, RunawayPolicy)))
    return reg


def fake_config(**changes) -> dict[str, Any]:
    """A leaderboard config (as parsed YAML) over the fakes; tiny episodes."""
    mod = __name__
    cfg = {
        "seeds": [0, 1, 2, 3, 4, 5],
        "episodes": 2,
        "episode_seconds": 0.3,
        "bootstrap": {"confidence": 0.95, "resamples": 200, "seed": 0, "min_episodes": 5},
        "curve_points": 50,
        "tasks": {
            "tracking_sines": {"env_id": f"{mod}:LeaderboardFake/Tracking-v0",
                               "kwargs": {"trajectory": "sines"}, "rank_by": "rms_config_error"},
            "self_motion": {"env_id": f"{mod}:LeaderboardFake/SelfMotion-v0",
                            "rank_by": "rms_tip_drift"},
            "teleop": {"env_id": f"{mod}:LeaderboardFake/Teleop-v0", "rank_by": "rms_e2"},
        },
        "scenarios": {
            "nominal": {},
            "mismatch": {"mismatch": {"mass": [0.8, 1.2]}},
            "noise": {"noise_snr_db": 40},
            "pneumatic": {"actuation": "pneumatic"},
        },
        "policies": {"p_control": {"overrides": {"gain": 5.0}}, "tracking_only": None,
                     "zero": {}, "random": {}},
        "quick": {"seeds": [0], "episode_seconds": 0.2, "scenarios": ["nominal", "noise"]},
        "comparisons": {"p_vs_zero": {"title": "P control vs zero", "task": "tracking_sines",
                                      "policies": ["zero", "p_control"],
                                      "scenarios": ["nominal", "noise"]}},
    }
    cfg.update(changes)
    return cfg
