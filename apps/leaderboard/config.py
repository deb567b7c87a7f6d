"""Load and validate the leaderboard config (``configs/leaderboard.yaml``).

The config is plain data (see the YAML file for the commented schema):

- ``tasks``: name -> ``{env_id, kwargs, rank_by}``: a Gymnasium id with its constructor
  kwargs, and the metric the ranking of that task sorts by.
- ``scenarios``: name -> env kwargs merged over the task's kwargs (``nominal: {}``,
  ``mismatch: {mismatch: {mass: [0.8, 1.2]}}``, ``noise: {noise_snr_db: 40}``, ...). A
  scenario with a ``rig`` block (``{episodes, hidden, calibration, emulator}``) runs on the
  emulated rig (:func:`octarm_gym.hardware.rig_env.make_rig_env`), only on the task table's
  rig tasks, with at most ``episodes`` episodes per cell.
- ``policies``: name (of the policy registry) -> ``{overrides: {...}}`` passed to its factory.
- ``seeds``: the fixed seed list; episode ``i`` of every cell is ``env.reset(seed=seeds[i])``,
  so every policy sees the same episodes. ``episodes``: how many of them per cell.
- ``validation_seeds``: the seeds of the evaluation during training (checkpoint selection,
  ``--checkpoint best``), disjoint from ``seeds`` (checked on load).
- ``episode_seconds``, ``bootstrap`` (confidence, resamples, seed, min_episodes),
  ``curve_points`` (samples kept per episode for the error-curve plots).
- ``quick``: a profile of overrides (``episodes``, ``seeds``, ``episode_seconds``, and
  subsets ``tasks``, ``scenarios``, ``policies``) for ``--quick``.
- ``comparisons``: name -> ``{title, task, policies, scenarios}``: extra tables of
  ``leaderboard.md`` picking a few rows side by side (e.g. the thesis's sliding mode vs
  computed-torque PD, nominal and mismatched).
- ``trained``: learned agents ranked beside the policies (``kind: trained``, each on the
  tasks whose env fits its training env): a shipped agent's name
  (:mod:`octarm_gym.agents.zoo`) or a run directory / ``.onnx`` file, relative to the config
  file. ``octarm leaderboard --no-trained`` leaves them out.

Every unknown key or name raises a ValueError naming the valid ones, before any work starts.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from octarm_gym.apps.leaderboard.policies import PolicyRegistry
from octarm_gym.apps.leaderboard.schema import BootstrapEntry, LeaderboardFile
from octarm_gym.envs.tasks import BY_ID
from octarm_gym.schema import Lines, read_mapping, validate

DEFAULT_CONFIG = "leaderboard.yaml"  # packaged as octarm_gym.configs (configs/ in the repo)

RIG_KEY = "rig"  # a scenario with this block runs on the emulated rig


@dataclass(frozen=True)
class Comparison:
    """An extra table of leaderboard.md: ``policies`` x ``scenarios`` of one ``task``."""

    name: str
    title: str
    task: str
    policies: tuple[str, ...]
    scenarios: tuple[str, ...]


@dataclass(frozen=True)
class TaskConfig:
    """One task of the leaderboard: ``gymnasium.make(env_id, **kwargs)``."""

    name: str
    env_id: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    rank_by: str = "return"
    scenarios: tuple[str, ...] | None = None  # the scenarios that apply (None: all)

    def applies_to(self, scenario: str) -> bool:
        return self.scenarios is None or scenario in self.scenarios


@dataclass(frozen=True)
class BootstrapConfig:
    confidence: float = 0.95
    resamples: int = 1000
    seed: int = 0
    min_episodes: int = 5


@dataclass(frozen=True)
class LeaderboardConfig:
    """A validated leaderboard config; :meth:`select` applies the profile and CLI choices."""

    tasks: dict[str, TaskConfig]
    scenarios: dict[str, dict[str, Any]]
    policies: dict[str, dict[str, Any]]  # name -> overrides
    seeds: tuple[int, ...]
    episodes: int
    episode_seconds: float
    bootstrap: BootstrapConfig = BootstrapConfig()
    curve_points: int = 200
    quick: dict[str, Any] | None = None
    comparisons: tuple[Comparison, ...] = ()
    trained: tuple[str, ...] = ()  # paths of the learned agents' run directories / .onnx files
    source: str = ""
    # seeds of the evaluation during training (checkpoint selection, tuning), disjoint from seeds
    validation_seeds: tuple[int, ...] = ()

    @property
    def episode_seeds(self) -> tuple[int, ...]:
        """The seeds of the episodes of every cell: the first ``episodes`` seeds."""
        return self.seeds[: self.episodes]

    def rig_options(self, scenario: str) -> dict[str, Any] | None:
        """The ``rig`` block of a scenario run on the emulated rig; None: the simulator."""
        kwargs = self.scenarios[scenario]
        return dict(kwargs[RIG_KEY] or {}) if RIG_KEY in kwargs else None

    def scenario_seeds(self, scenario: str) -> tuple[int, ...]:
        """The seeds of a scenario's cells: :attr:`episode_seeds`, at most the rig block's
        ``episodes`` of them on the rig."""
        rig = self.rig_options(scenario)
        cap = None if rig is None else rig.get("episodes")
        return self.episode_seeds if cap is None else self.episode_seeds[:cap]

    def applies(self, task: str, scenario: str) -> bool:
        """Whether ``scenario`` runs on ``task``: the task's scenario list, and a rig
        scenario only on the tasks the hardware layer runs (the task table's ``rig``)."""
        tc = self.tasks[task]
        if not tc.applies_to(scenario):
            return False
        spec = BY_ID.get(tc.env_id)
        return self.rig_options(scenario) is None or (spec is not None and spec.rig)

    def select(
        self,
        registry: PolicyRegistry,
        quick: bool = False,
        tasks: Sequence[str] | None = None,
        scenarios: Sequence[str] | None = None,
        policies: Sequence[str] | None = None,
        episodes: int | None = None,
        seeds: Sequence[int] | None = None,
        episode_seconds: float | None = None,
    ) -> LeaderboardConfig:
        """The config restricted to the chosen tasks, scenarios and policies.

        Order of precedence: the config, then the ``quick`` profile (if ``quick``), then the
        explicit arguments. Names are checked against the config (tasks, scenarios) and the
        registry (policies; one not in the config runs without overrides).
        """
        choice: dict[str, Any] = {}
        if quick:
            if not self.quick:
                raise ValueError(f"{self.source}: no 'quick' profile in the config")
            choice.update(self.quick)
        explicit = dict(tasks=tasks, scenarios=scenarios, policies=policies,
                        episodes=episodes, seeds=seeds, episode_seconds=episode_seconds)
        if seeds is not None and episodes is None:
            choice.pop("episodes", None)  # explicit seeds: one episode per seed
        choice.update({k: v for k, v in explicit.items() if v is not None})
        return self._apply(registry, **choice)

    def _apply(self, registry: PolicyRegistry, tasks=None, scenarios=None, policies=None,
               episodes=None, seeds=None, episode_seconds=None) -> LeaderboardConfig:
        changes: dict[str, Any] = {}
        if tasks is not None:
            names = _names(tasks, self.tasks, "task")
            changes["tasks"] = {n: self.tasks[n] for n in names}
        if scenarios is not None:
            names = _names(scenarios, self.scenarios, "scenario")
            changes["scenarios"] = {n: self.scenarios[n] for n in names}
        if policies is not None:
            names = _names(policies, registry.names(), "policy", plural="policies")
            changes["policies"] = {n: copy.deepcopy(self.policies.get(n, {})) for n in names}
        if seeds is not None:
            changes["seeds"] = _seeds(seeds, "seeds")
            if episodes is None:
                changes["episodes"] = len(changes["seeds"])
        if episodes is not None:
            changes["episodes"] = _positive_int(episodes, "episodes")
        if episode_seconds is not None:
            changes["episode_seconds"] = _positive_float(episode_seconds, "episode_seconds")
        cfg = replace(self, **changes)
        cfg._check_episodes()
        return cfg

    def _check_episodes(self) -> None:
        if self.episodes > len(self.seeds):
            raise ValueError(f"{self.episodes} episodes need at least {self.episodes} seeds, "
                             f"got {len(self.seeds)}: {list(self.seeds)} (pass --seeds)")

    def to_dict(self) -> dict[str, Any]:
        """The config as plain data (for the report's metadata)."""
        return {
            "source": self.source,
            "tasks": {n: {"env_id": t.env_id, "kwargs": copy.deepcopy(t.kwargs),
                          "rank_by": t.rank_by,
                          "scenarios": None if t.scenarios is None else list(t.scenarios)}
                      for n, t in self.tasks.items()},
            "scenarios": copy.deepcopy(self.scenarios),
            "policies": {n: {"overrides": copy.deepcopy(o)} for n, o in self.policies.items()},
            "seeds": list(self.episode_seeds),
            "episodes": self.episodes,
            "episode_seconds": self.episode_seconds,
            "bootstrap": vars(self.bootstrap).copy(),
            "curve_points": self.curve_points,
            "comparisons": {c.name: {"title": c.title, "task": c.task,
                                     "policies": list(c.policies),
                                     "scenarios": list(c.scenarios)}
                            for c in self.comparisons},
            "trained": list(self.trained),
        }


def _names(chosen: Iterable[str], valid: Iterable[str], what: str,
           plural: str | None = None) -> list[str]:
    valid = list(valid)
    chosen = list(chosen)
    unknown = [n for n in chosen if n not in valid]
    if unknown:
        raise ValueError(f"unknown {what}{'s' if len(unknown) > 1 else ''} {unknown}; "
                         f"valid {plural or what + 's'} are {valid}")
    if not chosen:
        raise ValueError(f"no {plural or what + 's'} chosen; valid ones are {valid}")
    return list(dict.fromkeys(chosen))


def _positive_int(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{where} must be an integer >= 1, got {value!r}")
    return value


def _positive_float(value: Any, where: str) -> float:
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not (math.isfinite(value) and value > 0)):
        raise ValueError(f"{where} must be a finite number > 0, got {value!r}")
    return float(value)


def _seeds(value: Any, where: str) -> tuple[int, ...]:
    if not isinstance(value, (list, tuple)) or not value:
        raise ValueError(f"{where} must be a non-empty list of integers, got {value!r}")
    for s in value:
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise ValueError(f"{where}: seeds must be integers >= 0, got {s!r}")
    if len(set(value)) != len(value):
        raise ValueError(f"{where}: seeds must be distinct, got {list(value)}")
    return tuple(value)


def _mapping(value: Any, where: str, allow_none: bool = True) -> dict[str, Any]:
    if value is None and allow_none:
        return {}
    if not isinstance(value, Mapping):
        raise ValueError(f"{where} must be a mapping, got {type(value).__name__}")
    return dict(value)


def _trained(value: Any, where: str, base_dir: Path | None) -> tuple[str, ...]:
    """The ``trained`` entries as paths: a shipped agent's name, or a path (relative to
    ``base_dir``, the config file's folder) that exists."""
    from octarm_gym.agents.zoo import shipped_names, shipped_run

    if value is None:
        return ()
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"{where} must be a list of shipped agent names or run paths, "
                         f"got {value!r}")
    out = []
    for item in value:
        if not isinstance(item, str) or not item:
            raise ValueError(f"{where}: entries must be names or paths, got {item!r}")
        if item in shipped_names():
            out.append(str(shipped_run(item)))
            continue
        path = Path(item)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        if not path.exists():
            raise ValueError(f"{where}: {item!r} is neither a shipped agent "
                             f"{shipped_names()} nor an existing run directory or .onnx "
                             f"file ({path})")
        out.append(str(path))
    return tuple(dict.fromkeys(out))


def parse_config(data: Mapping[str, Any], registry: PolicyRegistry,
                 source: str = "leaderboard config",
                 base_dir: Path | None = None, lines: Lines | None = None) -> LeaderboardConfig:
    """Validate a config mapping (the parsed YAML; ``lines``: of its keys in ``source``)
    against :class:`~octarm_gym.apps.leaderboard.schema.LeaderboardFile` and the policy
    registry; relative paths of ``trained`` are taken from ``base_dir``."""
    data = _mapping(data, source, allow_none=False)
    file = validate(LeaderboardFile, data, source, lines)

    tasks: dict[str, TaskConfig] = {}
    for name, entry in _mapping(data["tasks"], f"{source}: tasks", allow_none=False).items():
        where = f"{source}: tasks.{name}"
        tasks[str(name)] = TaskConfig(str(name), entry["env_id"],
                                      _mapping(entry.get("kwargs"), f"{where}.kwargs"),
                                      entry.get("rank_by", "return"), entry.get("scenarios"))

    scenarios = {str(n): _mapping(kw, f"{source}: scenarios.{n}")
                 for n, kw in _mapping(data["scenarios"], f"{source}: scenarios",
                                       allow_none=False).items()}
    for name, kw in scenarios.items():
        if RIG_KEY in kw:
            kw[RIG_KEY] = _mapping(kw[RIG_KEY], f"{source}: scenarios.{name}.{RIG_KEY}")
    for name, tc in tasks.items():
        if tc.scenarios is not None:
            chosen = _names(tc.scenarios, scenarios, "scenario")
            tasks[name] = replace(tc, scenarios=tuple(chosen))

    policies: dict[str, dict[str, Any]] = {}
    for name, entry in _mapping(data["policies"], f"{source}: policies",
                                allow_none=False).items():
        where = f"{source}: policies.{name}"
        if name not in registry:
            raise ValueError(f"{where}: unknown policy {name!r}; valid policies are "
                             f"{registry.names()}")
        entry = _mapping(entry, where)
        policies[str(name)] = _mapping(entry.get("overrides"), f"{where}.overrides")

    seeds = _seeds(data["seeds"], f"{source}: seeds")
    validation = (_seeds(data["validation_seeds"], f"{source}: validation_seeds")
                  if data.get("validation_seeds") is not None else ())
    if set(validation) & set(seeds):
        raise ValueError(f"{source}: validation_seeds must be disjoint from seeds (the test "
                         f"seeds), both have {sorted(set(validation) & set(seeds))}")
    episodes = _positive_int(data.get("episodes", len(seeds)), f"{source}: episodes")
    seconds = _positive_float(data.get("episode_seconds", 10.0), f"{source}: episode_seconds")
    boot = file.bootstrap or BootstrapEntry()
    bootstrap = BootstrapConfig(boot.confidence, boot.resamples, boot.seed, boot.min_episodes)
    curve_points = file.curve_points
    quick = None if data.get("quick") is None else dict(data["quick"])

    comparisons = []
    for name, entry in _mapping(data.get("comparisons"), f"{source}: comparisons").items():
        where = f"{source}: comparisons.{name}"
        task = _names([entry["task"]], tasks, "task")[0]
        comparisons.append(Comparison(
            name=str(name), title=str(entry.get("title", name)), task=task,
            policies=tuple(_names(entry["policies"], registry.names(), "policy",
                                  plural="policies")),
            scenarios=tuple(_names(entry["scenarios"], scenarios, "scenario"))))
    trained = _trained(data.get("trained"), f"{source}: trained", base_dir)
    cfg = LeaderboardConfig(tasks=tasks, scenarios=scenarios, policies=policies, seeds=seeds,
                            episodes=episodes, episode_seconds=seconds, bootstrap=bootstrap,
                            curve_points=curve_points, quick=quick,
                            comparisons=tuple(comparisons), trained=trained, source=source,
                            validation_seeds=validation)
    cfg._check_episodes()
    if quick:  # check the profile now, not when --quick is first used
        try:
            cfg.select(registry, quick=True)
        except ValueError as exc:
            raise ValueError(f"{source}: quick profile: {exc}") from None
    return cfg


def load_config(path: str | Path | None, registry: PolicyRegistry) -> LeaderboardConfig:
    """Read and validate a leaderboard config: a file path, or None for the packaged one."""
    name = DEFAULT_CONFIG if path is None else path
    if path is not None and Path(path).is_dir():
        raise ValueError(f"--config {path} is a folder, not a leaderboard config (a YAML file "
                         "such as configs/leaderboard.yaml)")
    try:
        data, lines, _ = read_mapping(name)
    except FileNotFoundError as exc:
        raise ValueError(f"leaderboard config not found: {name} ({exc})") from None
    base_dir = Path(path).resolve().parent if path is not None and Path(path).is_file() else None
    return parse_config(data, registry, source=str(name), base_dir=base_dir, lines=lines)
