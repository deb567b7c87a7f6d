"""The policy registry: policy name -> factory(env, **overrides) -> policy.

The default registry holds the baselines of ``octarm_gym.baselines.registry`` (the thesis
controllers and the floor policies ``zero`` and ``random``), each applicable to the tasks
``baseline_tasks(name)`` names. More policies join with :meth:`PolicyRegistry.register`,
e.g. a trained run, through a module-level loader ``load(path, env, **overrides) -> policy``
(such as the agents layer's run loader, ``octarm_gym.agents``)::

    registry = default_registry()
    registry.register(PolicyEntry("ppo_run7", functools.partial(load, "runs/ppo_run7"),
                                  tasks=("tracking",), kind="trained"))

A factory must be picklable (a module-level function, or a ``functools.partial`` of one):
the runner ships it to its worker processes with each episode. A policy has
``predict(observation, state=None, episode_start=None, deterministic=True) -> (action,
state)`` and optionally ``reset(seed=None)`` or ``reset()`` (called after each
``env.reset``; see :func:`octarm_gym.evaluation.rollout.reset_policy`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from octarm_gym.envs.interfaces import Policy, TaskEnv

PolicyFactory = Callable[..., Policy]


@dataclass(frozen=True)
class PolicyEntry:
    """One policy: ``factory(env, **overrides) -> policy``, applicable to ``tasks``.

    ``tasks``: the task families (``"tracking"``, ``"self_motion"``, ``"teleop"``) the
    policy applies to; None = all. ``task_names``: if not None, only these leaderboard tasks
    (e.g. a trained agent: those whose env has its observation layout and control rate).
    ``kind``: "baseline", "floor", "trained", "user", ... (shown in the report's metadata).
    ``group``: the seed group of a trained run (``octarm train --seeds``): the report adds
    the spread across the group's seeds (:mod:`~octarm_gym.evaluation.seed_spread`).
    """

    name: str
    factory: PolicyFactory
    tasks: tuple[str, ...] | None = None
    kind: str = "baseline"
    description: str = ""
    task_names: tuple[str, ...] | None = None
    group: str | None = None

    def applies_to(self, task: str, task_name: str | None = None) -> bool:
        """Whether the policy runs on the family ``task`` (and the leaderboard task
        ``task_name``, when given)."""
        if self.task_names is not None and task_name is not None \
                and task_name not in self.task_names:
            return False
        return self.tasks is None or task in self.tasks

    def make(self, env: TaskEnv, **overrides: Any) -> Policy:
        return self.factory(env, **overrides)


class PolicyRegistry:
    """An ordered mapping name -> :class:`PolicyEntry`."""

    def __init__(self, entries: Iterable[PolicyEntry] = ()) -> None:
        self._entries: dict[str, PolicyEntry] = {}
        for entry in entries:
            self.register(entry)

    def register(self, entry: PolicyEntry, replace: bool = False) -> None:
        if entry.name in self._entries and not replace:
            raise ValueError(f"policy {entry.name!r} is already registered")
        if not callable(entry.factory):
            raise ValueError(f"policy {entry.name!r}: factory must be callable")
        self._entries[entry.name] = entry

    def names(self) -> list[str]:
        return list(self._entries)

    def get(self, name: str) -> PolicyEntry:
        try:
            return self._entries[name]
        except KeyError:
            raise ValueError(f"unknown policy {name!r}; valid policies are "
                             f"{self.names()}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[PolicyEntry]:
        return iter(self._entries.values())

    def __len__(self) -> int:
        return len(self._entries)


FLOOR_POLICIES = ("zero", "random")


def _make_baseline(name: str, env: TaskEnv, **overrides: Any) -> Policy:
    from octarm_gym.baselines.registry import make_baseline

    return make_baseline(name, env, **overrides)


def baseline_entries() -> list[PolicyEntry]:
    """One entry per name of ``octarm_gym.baselines.registry.BASELINES``."""
    from octarm_gym.baselines.registry import BASELINES, baseline_tasks

    entries = []
    for name in BASELINES:
        tasks = baseline_tasks(name)
        entries.append(PolicyEntry(
            name=name,
            factory=functools.partial(_make_baseline, name),
            tasks=None if tasks is None else tuple(tasks),
            kind="floor" if name in FLOOR_POLICIES else "baseline",
        ))
    return entries


def default_registry(extra: Iterable[PolicyEntry] = ()) -> PolicyRegistry:
    """The baselines, then ``extra`` entries (e.g. trained runs)."""
    registry = PolicyRegistry(baseline_entries())
    for entry in extra:
        registry.register(entry)
    return registry
