"""Run the leaderboard's episodes: every (task, scenario, policy, seed), in parallel.

Each episode is a pure function of its :class:`EpisodeSpec` (:func:`run_episode`): the env
is made from the spec's id and kwargs, the policy from the spec's registry entry, and the
env is reset with the spec's seed. So the results do not depend on the number of worker
processes, on the backend (:mod:`octarm_gym.apps.backends`: worker processes or Ray tasks) or
on the order in which they finish; :func:`run_episodes` returns them sorted by spec. A
policy or env that raises inside an episode (or a job whose worker died) gives an episode of
status ``error`` carrying the exception text: not an arm failure, and not a crash of the run.
Ctrl-C stops the run and keeps the finished episodes.
"""

from __future__ import annotations

import contextlib
import copy
import importlib
import logging
import math
import os
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from octarm_gym.apps.backends import Backend, ProcessBackend
from octarm_gym.apps.leaderboard.config import RIG_KEY, LeaderboardConfig
from octarm_gym.apps.leaderboard.policies import PolicyEntry, PolicyRegistry
from octarm_gym.apps.progress import progress_bar
from octarm_gym.envs.interfaces import TaskEnv
from octarm_gym.evaluation.metrics import (
    TASKS,
    episode_metrics,
    error_signal,
    metric_names,
    solve_time_metrics,
)
from octarm_gym.evaluation.rollout import Rollout, rollout, seed_globals

log = logging.getLogger(__name__)
EnvFactory = Callable[..., Any]  # (env_id, seed, env_kwargs) -> env


@dataclass(frozen=True, eq=False)
class EpisodeSpec:
    """Everything one episode depends on (picklable, shipped to a worker process)."""

    order: tuple[int, int, int, int]  # (task, scenario, policy, seed) indices: the sort key
    task: str  # the leaderboard's task name, e.g. "tracking_sines"
    family: str  # the env's task family: "tracking" | "self_motion" | "teleop"
    scenario: str
    policy: str
    seed_index: int
    seed: int
    env_id: str
    env_kwargs: dict[str, Any]
    entry: PolicyEntry
    overrides: dict[str, Any] = field(default_factory=dict)
    episode_seconds: float = 10.0
    curve_points: int = 200
    # ``(env_id, seed, env_kwargs) -> env`` (picklable), e.g. the emulated rig; None: gym.make
    env_factory: EnvFactory | None = None

    @property
    def key(self) -> tuple[str, str, str, int]:
        return (self.task, self.scenario, self.policy, self.seed_index)


@dataclass
class EpisodeResult:
    """One episode's identity, metrics (:func:`~metrics.episode_metrics`) and error curve."""

    order: tuple[int, int, int, int]
    task: str
    family: str
    scenario: str
    policy: str
    seed_index: int
    seed: int
    metrics: dict[str, Any]
    curve: dict[str, list[float]] | None = None
    traceback: str | None = None

    @property
    def failed(self) -> bool:
        """An arm failure (diverged, left the limits); an exception is :attr:`errored`."""
        return bool(self.metrics.get("failed"))

    @property
    def errored(self) -> bool:
        """The policy or the env raised (the text in ``metrics["error"]``)."""
        return self.metrics.get("status") == "error"

    def row(self) -> dict[str, Any]:
        """Identity and metrics as one flat dict (a CSV row)."""
        return {"task": self.task, "family": self.family, "scenario": self.scenario,
                "policy": self.policy, "seed_index": self.seed_index, "seed": self.seed,
                **self.metrics}


@dataclass
class Plan:
    """The episodes to run, and the (task, policy) pairs skipped as not applicable."""

    config: LeaderboardConfig
    specs: list[EpisodeSpec]
    families: dict[str, str]  # task name -> task family
    skipped: list[tuple[str, str]]  # (task, policy): the policy does not apply to the task
    skipped_scenarios: list[tuple[str, str]] = field(default_factory=list)  # (task, scenario)


def ensure_envs_registered() -> None:
    """Import the package so that its env ids are registered with Gymnasium."""
    importlib.import_module("octarm_gym")
    try:
        importlib.import_module("octarm_gym.envs")
    except ModuleNotFoundError as exc:  # pragma: no cover - a build without envs
        if exc.name != "octarm_gym.envs":
            raise


def env_kwargs(cfg: LeaderboardConfig, task: str, scenario: str) -> dict[str, Any]:
    """The task's kwargs, then the scenario's (its ``rig`` block aside), then
    ``episode_seconds``."""
    scen = {k: v for k, v in cfg.scenarios[scenario].items() if k != RIG_KEY}
    return {**cfg.tasks[task].kwargs, **scen, "episode_seconds": cfg.episode_seconds}


def env_factory(cfg: LeaderboardConfig, scenario: str) -> EnvFactory | None:
    """The env factory of a rig scenario (the hardware layer's emulated rig with the
    scenario's ``rig`` options); None for a simulated scenario (``gymnasium.make``)."""
    rig = cfg.rig_options(scenario)
    if rig is None:
        return None
    from octarm_gym.hardware.rig_env import RigEnvFactory

    return RigEnvFactory(**{k: v for k, v in rig.items() if k != "episodes"})


def make_env(env_id: str, seed: int | None, kwargs: dict[str, Any],
             factory: EnvFactory | None = None) -> Any:
    """``factory(env_id, seed, kwargs)``, or ``gymnasium.make(env_id, **kwargs)`` without one
    (kwargs copied: nothing an env mutates leaks into the next)."""
    import gymnasium as gym

    kwargs = copy.deepcopy(kwargs)
    return gym.make(env_id, **kwargs) if factory is None else factory(env_id, seed, kwargs)


def _check_policy(entry: PolicyEntry, env: TaskEnv, overrides: dict[str, Any], task: str) -> None:
    """Construct the policy once on ``env``: a bad override is a config error, not a failure."""
    try:
        entry.make(env, **copy.deepcopy(overrides))
    except Exception as exc:  # any reason the policy cannot be made is a config error
        text = str(exc) if isinstance(exc, ValueError) else f"{type(exc).__name__}: {exc}"
        raise ValueError(f"policy {entry.name!r} on task {task!r} (overrides {overrides}): "
                         f"{text}") from None


def _probe(env_id: str, kwargs: dict[str, Any], where: str,
           check: Callable[[str, Any], None] | None = None,
           factory: EnvFactory | None = None) -> str:
    """Make the env once and return its task family; ``check(family, env)`` runs on it."""
    try:
        env = make_env(env_id, None, kwargs, factory)
    except Exception as exc:  # any reason the env cannot be made is a config error
        raise ValueError(f"{where}: cannot make {env_id!r} with {kwargs}: "
                         f"{type(exc).__name__}: {exc}") from None
    try:
        family = getattr(env.unwrapped, "task", None)
        if family not in TASKS:
            raise ValueError(f"{where}: env {env_id!r} has task {family!r}; the leaderboard "
                             f"knows {list(TASKS)}")
        if check is not None:
            check(family, env)
    finally:
        env.close()
    return family


def build_plan(cfg: LeaderboardConfig, registry: PolicyRegistry) -> Plan:
    """All episode specs of a (selected) config; checks everything can be made first.

    Raises ValueError (before any episode runs) when a (task, scenario) env cannot be made,
    a task's ``rank_by`` is not a metric of its family, or a policy cannot be made with its
    overrides (each applicable policy is constructed once per task).
    """
    ensure_envs_registered()
    families: dict[str, str] = {}
    skipped_scenarios = [(t, s) for t in cfg.tasks for s in cfg.scenarios
                         if not cfg.applies(t, s)]
    factories = {s: env_factory(cfg, s) for s in cfg.scenarios}
    for task, tc in cfg.tasks.items():
        probes = [(s, env_kwargs(cfg, task, s)) for s in cfg.scenarios if cfg.applies(task, s)]
        if not probes:  # no chosen scenario applies: the family still names the task
            probes = [("(none)", {**tc.kwargs, "episode_seconds": cfg.episode_seconds})]

        def check_policies(family: str, env: TaskEnv, task: str = task) -> None:
            for policy, overrides in cfg.policies.items():
                entry = registry.get(policy)
                if entry.applies_to(family, task):
                    _check_policy(entry, env, overrides, task)

        for i, (scenario, kwargs) in enumerate(probes):
            fam = _probe(tc.env_id, kwargs, f"task {task!r}, scenario {scenario!r}",
                         check_policies if i == 0 else None, factories.get(scenario))
            if families.setdefault(task, fam) != fam:
                raise ValueError(f"task {task!r}: scenario {scenario!r} changes the task "
                                 f"family from {families[task]!r} to {fam!r}")
        valid = (*metric_names(families[task]), "failure_rate")
        if tc.rank_by not in valid:
            raise ValueError(f"task {task!r}: rank_by {tc.rank_by!r} is not a metric of "
                             f"{families[task]!r} tasks; valid ones are {list(valid)}")
    specs: list[EpisodeSpec] = []
    skipped: list[tuple[str, str]] = []
    for ti, (task, tc) in enumerate(cfg.tasks.items()):
        for pi, (policy, overrides) in enumerate(cfg.policies.items()):
            entry = registry.get(policy)
            if not entry.applies_to(families[task], task):
                skipped.append((task, policy))
                continue
            for si, scenario in enumerate(cfg.scenarios):
                if not cfg.applies(task, scenario):
                    continue
                kwargs = env_kwargs(cfg, task, scenario)
                factory = factories[scenario]
                # the rig's own settings of a baseline (its calibration), under the config's
                cell_overrides = dict(overrides) if factory is None else \
                    factory.policy_overrides(policy, overrides)
                for k, seed in enumerate(cfg.scenario_seeds(scenario)):
                    specs.append(EpisodeSpec(
                        order=(ti, si, pi, k), task=task, family=families[task],
                        scenario=scenario, policy=policy, seed_index=k, seed=seed,
                        env_id=tc.env_id, env_kwargs=kwargs, entry=entry,
                        overrides=cell_overrides, episode_seconds=cfg.episode_seconds,
                        curve_points=cfg.curve_points, env_factory=factory))
    specs.sort(key=lambda s: s.order)
    if skipped:
        log.debug("not applicable, skipped: %s", skipped)
    return Plan(cfg, specs, families, skipped, skipped_scenarios)


def _curve(family: str, infos: list[dict[str, Any]], control_dt: float,
           points: int) -> dict[str, list[float]] | None:
    if not infos:
        return None
    err = error_signal(family, infos)
    t = np.array([float(info.get("time", (i + 1) * control_dt)) for i, info in enumerate(infos)])
    idx = np.unique(np.linspace(0, len(infos) - 1, min(points, len(infos))).round().astype(int))
    return {"t": t[idx].tolist(), "error": err[idx].tolist()}


def run_episode(spec: EpisodeSpec) -> EpisodeResult:
    """Run one episode (:func:`octarm_gym.evaluation.rollout.rollout`); an exception becomes an
    episode of status ``error`` with its text."""
    ensure_envs_registered()
    # policies that draw from the global generators see the same numbers in every process
    seed_globals(spec.seed)
    ro: Rollout | None = None
    error = tb = None
    env = None
    try:
        # copies: in-process, nothing an env or policy mutates leaks into the next episode
        env = make_env(spec.env_id, spec.seed, spec.env_kwargs, spec.env_factory)
        ro = Rollout.for_env(env)
        policy = spec.entry.make(env, **copy.deepcopy(spec.overrides))
        max_steps = int(math.ceil(spec.episode_seconds / ro.control_dt)) + 10  # safety cap
        rollout(env, policy, seed=spec.seed, max_steps=max_steps, record=ro)
    except Exception as exc:
        error = f"{type(exc).__name__}: {exc}"
        tb = traceback.format_exc(limit=20)
    finally:
        if env is not None:
            try:
                env.close()
            except Exception:  # pragma: no cover - closing must not hide the result
                pass
    if ro is None:  # the env could not be made
        return _crashed(spec, error, tb)
    try:
        low, high = env.action_space.low, env.action_space.high
        metrics = episode_metrics(spec.family, ro.infos, ro.reward_list,
                                  np.clip(ro.actions, low, high), ro.control_dt,
                                  ro.action_scale, ro.terminated, error)
        if "solve_times" in ro.extra:
            metrics.update(solve_time_metrics(ro.extra["solve_times"]))
        curve = _curve(spec.family, ro.infos, ro.control_dt, spec.curve_points)
    except Exception as exc:  # infos without the keys the metrics need, ...
        result = _crashed(spec, error or f"{type(exc).__name__}: {exc}",
                          tb or traceback.format_exc(limit=20), ro.terminated)
        result.metrics["steps"] = ro.steps
        return result
    return EpisodeResult(spec.order, spec.task, spec.family, spec.scenario, spec.policy,
                         spec.seed_index, spec.seed, metrics, curve, tb)


def _crashed(spec: EpisodeSpec, why: str, tb: str | None = None,
             terminated: bool = False) -> EpisodeResult:
    """An episode of status ``error`` without steps' metrics, its reason ``why``."""
    metrics = episode_metrics(spec.family, [], [], np.zeros((0, 1)), 1.0, None, terminated,
                              why)
    return EpisodeResult(spec.order, spec.task, spec.family, spec.scenario, spec.policy,
                         spec.seed_index, spec.seed, metrics, None, tb)


def default_workers() -> int:
    return max(1, min(2, os.cpu_count() or 1))


@dataclass
class RunOutcome:
    results: list[EpisodeResult]
    interrupted: bool = False


def run_episodes(specs: Sequence[EpisodeSpec], workers: int = 1, progress: bool = True,
                 console: Any = None,
                 on_result: Callable[[EpisodeResult], None] | None = None,
                 backend: Backend | None = None) -> RunOutcome:
    """Run the episodes on ``backend`` (default: :class:`~octarm_gym.apps.backends.ProcessBackend`
    with ``workers``: in-process for 1, else a pool of spawned processes; or Ray tasks).

    Returns the results sorted by spec, and whether Ctrl-C stopped the run early (then only
    the finished episodes are returned). An episode whose job raised or whose worker died
    is an episode of status ``error`` with the reason.
    """
    if backend is None:
        backend = ProcessBackend(workers)
    specs = sorted(specs, key=lambda s: s.order)
    results: list[EpisodeResult] = []
    interrupted = False
    bar = progress_bar(progress, console)

    def done(res: EpisodeResult) -> None:
        results.append(res)
        if res.failed or res.errored:
            log.debug("%s: %s %s", res.metrics.get("status"), res.policy,
                      res.metrics.get("failure_reason") or res.metrics.get("error"))
        if on_result is not None:
            on_result(res)
        bar.advance(bar_task)

    def started(i: int) -> None:
        bar.update(bar_task, description=f"{specs[i].task} {specs[i].policy}")

    with bar:
        bar_task = bar.add_task("episodes", total=len(specs))
        try:
            with contextlib.closing(backend.map(run_episode, specs, on_start=started)) as jobs:
                for i, res, why in jobs:
                    done(res if why is None else _crashed(specs[i], why))
        except KeyboardInterrupt:
            interrupted = True
    results.sort(key=lambda r: r.order)
    return RunOutcome(results, interrupted)
