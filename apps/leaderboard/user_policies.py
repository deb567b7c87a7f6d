"""Policies besides the baselines: trained runs, exported ONNX files, a user's own factory.

- :func:`trained_entry` (``octarm leaderboard --runs DIR``): a run directory of
  ``octarm train`` (or an ``.onnx`` file of ``octarm export``), ``kind: trained``, on the
  leaderboard tasks whose env fits the agent (same task, observation layout and control
  period as its training env; the others are skipped, not failed).
- :func:`callable_entry` (``--policy module:callable``): ``callable(env, **overrides) ->
  policy``, ``kind: user``; a policy has ``predict(observation, state=None,
  episode_start=None, deterministic=True) -> (action, state)`` and optionally ``reset()``
  (docs/INTERFACES.md).
- :func:`policy_entry`: any of these, or a registered name (``octarm evaluate``).

Every factory is a ``functools.partial`` of a module-level function of plain arguments, so
it pickles to the leaderboard's worker processes.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import re
from pathlib import Path
from typing import Any

from octarm_gym.apps.leaderboard.policies import PolicyEntry, PolicyRegistry
from octarm_gym.envs.interfaces import Policy, TaskEnv

__all__ = ["trained_entry", "callable_entry", "policy_entry", "fitting_tasks",
           "resolve_run", "add_entries", "expand_runs", "make_trained",
           "make_from_callable"]

_CALLABLE = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_][\w.]*$")


# ------------------------------------------------------------------ factories (module level)
def make_trained(path: str, env: TaskEnv, checkpoint: str = "latest") -> Policy:
    """The policy of a run directory or ``.onnx`` file for ``env``."""
    from octarm_gym.agents.policy import load_policy

    if path.endswith(".onnx"):
        return load_policy(path, env)
    return load_policy(path, env, checkpoint=checkpoint)


def make_from_callable(target: str, env: TaskEnv, **overrides: Any) -> Policy:
    """``module:callable`` called as ``callable(env, **overrides)``."""
    return _import_callable(target)(env, **overrides)


def _import_callable(target: str) -> Any:
    if not _CALLABLE.match(target):
        raise ValueError(f"--policy {target!r}: expected module:callable (e.g. "
                         f"my_pkg.controllers:make_policy)")
    module, _, attr = target.partition(":")
    try:
        obj: Any = importlib.import_module(module)
    except ImportError as exc:
        raise ValueError(f"--policy {target}: cannot import {module!r} ({exc})") from None
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ValueError(f"--policy {target}: {module!r} has no {attr!r}") from None
    if not callable(obj):
        raise ValueError(f"--policy {target}: {attr!r} is not callable")
    return obj


# ------------------------------------------------------------------ entries
def resolve_run(path: str | Path) -> Path:
    """A run directory, an ``.onnx`` file, or a root whose ``latest`` points at a run."""
    from octarm_gym.apps.run_dirs import resolve_latest

    p = Path(path)
    if p.is_file() and p.suffix == ".onnx":
        return p
    if not p.exists():
        raise ValueError(f"--runs {path}: no such run directory or .onnx file")
    if p.is_dir() and not (p / "config.yml").is_file():
        latest = resolve_latest(p)
        if latest is not None and (latest / "config.yml").is_file():
            return latest
        raise ValueError(f"--runs {path}: not a run directory of octarm train (no "
                         f"config.yml) nor a folder of runs with a 'latest'")
    if not p.is_dir():
        raise ValueError(f"--runs {path}: not a run directory or an .onnx file")
    return p


def interface_and_meta(path: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    if path.suffix == ".onnx":
        from octarm_gym.agents.onnx_policy import onnx_metadata

        meta = onnx_metadata(path)
        return meta["interface"], {"algo": meta.get("algo"), "config": meta.get("config"),
                                   "steps": meta.get("steps"), "file": str(path)}
    from octarm_gym.agents.policy import run_interface
    from octarm_gym.agents.run_dir import RunDir

    info = RunDir(path).read_info()
    if info.get("status") not in ("finished", "interrupted"):
        if not RunDir(path).latest_checkpoint():
            raise ValueError(f"--runs {path}: the run has no checkpoint yet")
    return run_interface(path), {"algo": info.get("algo"), "config": info.get("config"),
                                 "steps": info.get("steps"), "status": info.get("status")}


def fitting_tasks(interface: dict[str, Any], cfg: Any) -> tuple[str, ...]:
    """The tasks of a leaderboard config whose (nominal) env fits ``interface``."""
    import gymnasium as gym

    from octarm_gym.agents.interface import interface_mismatch
    from octarm_gym.apps.leaderboard.runner import ensure_envs_registered

    ensure_envs_registered()
    out = []
    for name, tc in cfg.tasks.items():
        try:
            env = gym.make(tc.env_id, **{**tc.kwargs, "episode_seconds": cfg.episode_seconds})
        except Exception:  # the plan reports envs that cannot be made
            continue
        try:
            if interface_mismatch(interface, env) is None:
                out.append(name)
        finally:
            env.close()
    return tuple(out)


def _unique_name(base: str, registry: PolicyRegistry | None, taken: set[str]) -> str:
    name, i = base, 2
    while name in taken or (registry is not None and name in registry):
        name, i = f"{base}_{i}", i + 1
    taken.add(name)
    return name


def _label(path: Path) -> str:
    """A policy name for a run: its folder's name (the root's for a timestamped run
    folder, the run's for its ``policy.onnx``; ``<group>_seed<k>`` for a seed of a seed
    group), or the ``.onnx`` file's stem."""
    from octarm_gym.apps.seed_groups import group_of

    p = path.resolve()
    if p.suffix == ".onnx":
        if p.stem != "policy":
            return p.stem
        p = p.parent
    group = group_of(p)
    if group is not None:
        return f"{_label(group)}_seed{p.name.removeprefix('seed_')}"
    return p.parent.name if re.match(r"^\d{4}-\d\d-\d\dT", p.name) else p.name


def expand_runs(paths: list[str] | None) -> list[tuple[str, str | None]]:
    """``--runs`` paths, a seed group expanded into its seeds' runs: ``(path, group)``
    pairs, ``group`` the group's label (None for a lone run). The group's own files
    (``summary.json``, ...) that a ``<group>/*`` glob passes are left out."""
    from octarm_gym.apps.run_dirs import resolve_latest
    from octarm_gym.apps.seed_groups import group_of, group_runs, is_group

    out: list[tuple[str, str | None]] = []
    seen: set[Path] = set()
    for path in paths or []:
        p = Path(path)
        if p.is_file() and p.suffix != ".onnx" and is_group(p.parent):
            continue  # summary.json / summary.md / reference.json of a group glob
        if p.is_dir() and not (p / "config.yml").is_file() and not is_group(p):
            latest = resolve_latest(p)  # a root whose newest run is a seed group
            if latest is not None and is_group(latest):
                p = latest
        runs = group_runs(p) if is_group(p) else [p]
        for run in runs:
            key = run.resolve()
            if key in seen:
                continue
            seen.add(key)
            group = group_of(run)
            out.append((str(run), None if group is None else _label(group)))
    return out


def trained_entry(path: str | Path, cfg: Any = None, name: str | None = None,
                  checkpoint: str = "latest") -> PolicyEntry:
    """A ``kind: trained`` entry for a run directory or ``.onnx`` file; with a leaderboard
    config ``cfg``, restricted to its tasks that fit (``task_names``)."""
    p = resolve_run(path)
    interface, meta = interface_and_meta(p)
    task_names = None if cfg is None else fitting_tasks(interface, cfg)
    label = name or _label(p)
    desc = ", ".join(f"{k} {v}" for k, v in meta.items() if v is not None)
    return PolicyEntry(name=label, factory=functools.partial(make_trained, str(p),
                                                             checkpoint=checkpoint),
                       tasks=(interface["task"],), kind="trained", description=desc,
                       task_names=task_names)


def callable_entry(target: str, name: str | None = None) -> PolicyEntry:
    """A ``kind: user`` entry for ``module:callable`` (checked importable now)."""
    _import_callable(target)
    return PolicyEntry(name=name or target.rpartition(":")[2].split(".")[-1],
                       factory=functools.partial(make_from_callable, target),
                       tasks=None, kind="user", description=target)


def policy_entry(spec: str, registry: PolicyRegistry, cfg: Any = None) -> PolicyEntry:
    """A registered name, a run directory / ``.onnx`` file, or ``module:callable``."""
    if spec in registry:
        return registry.get(spec)
    if Path(spec).exists():
        return trained_entry(spec, cfg)
    if ":" in spec:
        return callable_entry(spec)
    raise ValueError(f"{spec!r} is neither a policy name ({registry.names()}), a run "
                     f"directory or .onnx file, nor module:callable")


def add_entries(registry: PolicyRegistry, runs: list[str] | None, callables: list[str] | None,
                cfg: Any) -> list[str]:
    """Register ``--runs`` and ``--policy`` entries (unique names); their names in order."""
    taken: set[str] = set()
    names = []
    for path, group in expand_runs(runs):
        entry = trained_entry(path, cfg)
        entry = dataclasses.replace(entry, name=_unique_name(entry.name, registry, taken),
                                    group=group)
        registry.register(entry)
        names.append(entry.name)
    for target in callables or []:
        entry = callable_entry(target)
        entry = dataclasses.replace(entry, name=_unique_name(entry.name, registry, taken))
        registry.register(entry)
        names.append(entry.name)
    return names
