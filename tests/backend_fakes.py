"""Policies that break their job, for the backend tests (importable by Ray's workers).

``AbortPolicy`` raises a BaseException that the leaderboard's episode does not catch (the
job itself raises); ``SuicidePolicy`` SIGKILLs its own worker process (a dead worker). Both
only on the episodes with seed ``bad_seed`` (seen at reset), so the rest of the run is
deterministic.
"""

from __future__ import annotations

import functools
import os
import signal

from leaderboard_fakes import ZeroPolicy, fake_registry

from octarm_gym.apps.leaderboard.policies import PolicyEntry, PolicyRegistry


class JobAbort(BaseException):
    """Not an Exception: escapes the episode's own error handling."""


class AbortPolicy(ZeroPolicy):
    def __init__(self, env, bad_seed: int = 1) -> None:
        super().__init__(env)
        self.bad_seed, self.seed = bad_seed, None

    def reset(self, seed=None) -> None:
        self.seed = seed

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        if self.seed == self.bad_seed:
            raise JobAbort(f"aborted the job of seed {self.seed}")
        return super().predict(observation, state)


class SuicidePolicy(AbortPolicy):
    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        if self.seed == self.bad_seed:
            os.kill(os.getpid(), signal.SIGKILL)
        return ZeroPolicy.predict(self, observation, state)


def _make(cls, env, **overrides):
    return cls(env, **overrides)


def breaking_registry() -> PolicyRegistry:
    """The fakes' registry plus ``abort`` and ``suicide``."""
    reg = fake_registry(extra=True)
    reg.register(PolicyEntry("abort", functools.partial(_make, AbortPolicy)))
    reg.register(PolicyEntry("suicide", functools.partial(_make, SuicidePolicy)))
    return reg
