"""The baseline registry: ``make_baseline(name, env, **overrides)``.

Each baseline has a row in :data:`REGISTRY` (``name -> (entry point "module:Class", tasks)``)
and a YAML file ``configs/baselines/<name>.yaml`` with its default keyword arguments: the
YAML's keys are exactly the overrides ``make_baseline`` accepts. The class is imported only
when it is made.

To add a baseline: append a row to :data:`REGISTRY` and add its YAML file; the class takes
``(env, **config)`` (see :class:`octarm_gym.baselines.base.BaselinePolicy`).
"""

from __future__ import annotations

import importlib
from typing import Any

from octarm_gym.baselines.base import TASKS
from octarm_gym.config import load_yaml
from octarm_gym.envs.interfaces import Policy, TaskEnv

__all__ = ["REGISTRY", "BASELINES", "make_baseline", "baseline_tasks", "baseline_config",
           "baseline_class"]

# name -> ("module:Class", task families it applies to). Order = leaderboard order.
# A new baseline: a row here and its defaults in configs/baselines/<name>.yaml.
REGISTRY: dict[str, tuple[str, tuple[str, ...]]] = {
    "computed_torque_pd": ("octarm_gym.baselines.computed_torque:ComputedTorquePD",
                           ("tracking", "spatial_tracking")),
    "sliding_mode": ("octarm_gym.baselines.sliding_mode:SlidingModeController",
                     ("tracking", "spatial_tracking")),
    # the same law with the boundary layer sat(r/phi) on (configs: extends sliding_mode)
    "sliding_mode_boundary_layer": ("octarm_gym.baselines.sliding_mode:SlidingModeController",
                                    ("tracking", "spatial_tracking")),
    # the same laws with the pneumatic pressure lag compensated (configs: actuator_aware: true)
    "computed_torque_pd_lag_comp": ("octarm_gym.baselines.computed_torque:ComputedTorquePD",
                                    ("tracking", "spatial_tracking")),
    # the PD with integral action against static force errors (configs: integral_gain)
    "computed_torque_pid": ("octarm_gym.baselines.computed_torque:ComputedTorquePD",
                            ("tracking", "spatial_tracking")),
    "sliding_mode_boundary_layer_lag_comp": (
        "octarm_gym.baselines.sliding_mode:SlidingModeController",
        ("tracking", "spatial_tracking")),
    "teleop_feedback_linearization": ("octarm_gym.baselines.teleop:TeleopFeedbackLinearization",
                                      ("teleop",)),
    "resolved_rate_self_motion": ("octarm_gym.baselines.self_motion:ResolvedRateSelfMotion",
                                  ("self_motion",)),
    "resolved_rate_reach": ("octarm_gym.baselines.reach:ResolvedRateReach", ("reach",)),
    "zero": ("octarm_gym.baselines.floor:ZeroPolicy", TASKS),
    "random": ("octarm_gym.baselines.floor:RandomPolicy", TASKS),
}


def _names() -> list[str]:
    return list(REGISTRY)


BASELINES: tuple[str, ...] = tuple(REGISTRY)


def _check_name(name: str) -> None:
    if name not in REGISTRY:
        raise ValueError(f"unknown baseline {name!r}; valid baselines are {_names()}")


def baseline_tasks(name: str) -> tuple[str, ...]:
    """The task families (``"tracking"``, ``"self_motion"``, ``"teleop"``) ``name`` applies to."""
    _check_name(name)
    return tuple(REGISTRY[name][1])


def baseline_config(name: str) -> dict[str, Any]:
    """The default keyword arguments of ``name`` (``configs/baselines/<name>.yaml``).

    A YAML with ``extends: <other baseline>`` starts from the other's config and changes only
    the keys it lists (which must exist there)."""
    _check_name(name)
    try:
        data = dict(load_yaml(f"baselines/{name}.yaml"))
    except FileNotFoundError:
        raise ValueError(f"baseline {name!r} has no config file "
                         f"configs/baselines/{name}.yaml") from None
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if parent == name:
        raise ValueError(f"configs/baselines/{name}.yaml extends itself")
    base = baseline_config(parent)
    unknown = sorted(set(data) - set(base))
    if unknown:
        raise ValueError(f"configs/baselines/{name}.yaml: unknown key(s) {unknown} for "
                         f"{parent!r}; allowed keys are {sorted(base)}")
    base.update(data)
    return base


def baseline_class(name: str) -> type:
    """The class of ``name`` (imported on first use)."""
    _check_name(name)
    module, _, attr = REGISTRY[name][0].partition(":")
    return getattr(importlib.import_module(module), attr)


def make_baseline(name: str, env: TaskEnv, **overrides: Any) -> Policy:
    """A policy ``name`` for ``env``, with its YAML defaults updated by ``overrides``.

    Raises a ValueError listing the valid names for an unknown ``name``, the allowed keys
    for an unknown override, and the tasks of ``name`` when the env's task is not one.
    """
    config = baseline_config(name)
    unknown = sorted(set(overrides) - set(config))
    if unknown:
        raise ValueError(f"baseline {name!r}: unknown override(s) {unknown}; allowed keys "
                         f"are {sorted(config)}")
    task = getattr(getattr(env, "unwrapped", env), "task", None)
    tasks = baseline_tasks(name)
    if task not in tasks:
        raise ValueError(f"baseline {name!r} applies to the tasks {list(tasks)}, but the "
                         f"env's task is {task!r}")
    config.update(overrides)
    return baseline_class(name)(env, **config)
