"""The leaderboard config file's schema (``configs/leaderboard.yaml``, commented there).

The structure and the values of one entry are checked here; the names that refer to each
other (a task's scenarios, a comparison's task, policies of the registry, ``trained``
paths) and the seed lists are checked by :func:`octarm_gym.apps.leaderboard.config.parse_config`.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import ConfigDict, Field, PositiveInt

from octarm_gym.evaluation.metrics import METRICS
from octarm_gym.schema import Schema, one_of

__all__ = ["TaskEntry", "RigBlock", "ScenarioEntry", "PolicyEntry", "BootstrapEntry", "Profile",
           "ComparisonEntry", "LeaderboardFile"]


class TaskEntry(Schema):
    """A task: ``gymnasium.make(env_id, **kwargs)`` ranked by ``rank_by``."""

    env_id: str = Field(min_length=1)
    """a Gymnasium env id"""
    kwargs: dict[str, Any] | None = None
    """the env's constructor kwargs"""
    rank_by: Annotated[str, one_of(METRICS, "metric")] = "return"
    """the metric the ranking of this task sorts by"""
    scenarios: list[str] | None = None
    """the scenarios that apply (null: all)"""


class RigBlock(Schema):
    """A scenario's ``rig`` block: run on the emulated rig."""

    episodes: PositiveInt | None = None
    """at most this many episodes per rig cell (null: all)"""
    hidden: Any = None
    """the emulator's hidden plant (``seed``: drawn per episode seed)"""
    calibration: Any = None
    emulator: Any = None
    """overrides of the emulator config"""


class ScenarioEntry(Schema):
    """A scenario: env kwargs merged over the task's (the env checks them), and with a
    ``rig`` block, a run on the emulated rig."""

    model_config = ConfigDict(extra="allow")
    rig: RigBlock | None = None


class PolicyEntry(Schema):
    overrides: dict[str, Any] | None = None
    """passed to the policy's factory"""


class BootstrapEntry(Schema):
    """The bootstrap confidence intervals."""

    confidence: float = Field(0.95, gt=0, lt=1)
    resamples: PositiveInt = 1000
    seed: int = 0
    min_episodes: PositiveInt = 5


class Profile(Schema):
    """The ``quick`` profile: overrides for ``--quick`` (checked by ``select``)."""

    episodes: Any = None
    seeds: Any = None
    episode_seconds: Any = None
    tasks: Any = None
    scenarios: Any = None
    policies: Any = None


class ComparisonEntry(Schema):
    """An extra table of leaderboard.md: ``policies`` x ``scenarios`` of one ``task``."""

    title: str | None = None
    task: str
    policies: list[str]
    scenarios: list[str]


class LeaderboardFile(Schema):
    """The leaderboard config: see ``configs/leaderboard.yaml`` for each entry."""

    tasks: dict[str, TaskEntry] = Field(min_length=1)
    scenarios: dict[str, ScenarioEntry | None] = Field(min_length=1)
    policies: dict[str, PolicyEntry | None] = Field(min_length=1)
    seeds: Any
    """the fixed seed list (checked with the CLI's --seeds)"""
    validation_seeds: Any = None
    """the seeds of the evaluation during training, disjoint from ``seeds``"""
    episodes: Any = None
    """episodes per cell (default: one per seed)"""
    episode_seconds: Any = None
    bootstrap: BootstrapEntry | None = None
    curve_points: PositiveInt = 200
    """samples kept per episode for the error-curve plots"""
    quick: Profile | None = None
    comparisons: dict[str, ComparisonEntry] | None = None
    trained: list[str] | None = None
    """shipped agents' names or run paths (relative to the config file)"""
