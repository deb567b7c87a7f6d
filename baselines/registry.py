"""The baseline registry: ``make_baseline(name, env, **overrides)``.

Each baseline has a row in :data:`REGISTRY` (``name -> (entry point "module:Class", tasks)``)
and a YAML file ``configs/baselines/<name>.yaml`` with its default keyword arguments. The
overrides ``make_baseline`` accepts are the keywords of the class's signature
(:func:`baseline_keywords`); a keyword the YAML leaves out takes the class's default. The
class is imported when it is made or its keywords are asked for.

To add a baseline: append a row to :data:`REGISTRY` and add its YAML file; the class takes
``(env, **config)`` (see :class:`octarm_gym.baselines.base.BaselinePolicy`).
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any

from octarm_gym.baselines.base import TASKS
from octarm_gym.config import load_yaml
from octarm_gym.envs.interfaces import Policy, TaskEnv

__all__ = ["REGISTRY", "BASELINES", "make_baseline", "baseline_tasks", "baseline_config",
           "baseline_class", "baseline_keywords"]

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
    # nonlinear MPC on the nominal model (CasADi + IPOPT), the planar arm only
    "mpc": ("octarm_gym.baselines.mpc:NonlinearMPC", ("tracking",)),
    "teleop_feedback_linearization": ("octarm_gym.baselines.teleop:TeleopFeedbackLinearization",
                                      ("teleop",)),
    # the same law with a joint-limit margin on its commanded acceleration (configs: guard_margin)
    "teleop_feedback_linearization_margin": (
        "octarm_gym.baselines.teleop:TeleopFeedbackLinearization", ("teleop",)),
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

    A YAML with ``extends: <other baseline>`` starts from the other's config and sets the
    keys it lists (keywords of the class of ``name``, :func:`baseline_keywords`)."""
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
    unknown, allowed = _unknown_keys(name, base, data)
    if unknown:
        raise ValueError(f"configs/baselines/{name}.yaml: unknown key(s) {unknown} for "
                         f"{parent!r}; allowed keys are {allowed}")
    base.update(data)
    return base


def baseline_class(name: str) -> type:
    """The class of ``name`` (imported on first use)."""
    _check_name(name)
    module, _, attr = REGISTRY[name][0].partition(":")
    return getattr(importlib.import_module(module), attr)


def baseline_keywords(name: str) -> tuple[str, ...]:
    """The keyword arguments the class of ``name`` takes besides the env (its signature)."""
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    params = inspect.signature(baseline_class(name)).parameters
    return tuple(k for k, p in params.items() if k != "env" and p.kind in kinds)


def _unknown_keys(name: str, config: dict[str, Any], keys: Any) -> tuple[list[str], list[str]]:
    """The ``keys`` that are neither in ``config`` nor keywords of the class of ``name``, and
    the allowed keys (both sorted)."""
    allowed = set(config) | set(baseline_keywords(name))
    return sorted(set(keys) - allowed), sorted(allowed)


def make_baseline(name: str, env: TaskEnv, **overrides: Any) -> Policy:
    """A policy ``name`` for ``env``, with its YAML defaults updated by ``overrides``.

    Raises a ValueError listing the valid names for an unknown ``name``, the allowed keys
    for an unknown override, and the tasks of ``name`` when the env's task is not one.
    """
    config = baseline_config(name)
    unknown, allowed = _unknown_keys(name, config, overrides)
    if unknown:
        raise ValueError(f"baseline {name!r}: unknown override(s) {unknown}; allowed keys "
                         f"are {allowed}")
    task = getattr(getattr(env, "unwrapped", env), "task", None)
    tasks = baseline_tasks(name)
    if task not in tasks:
        raise ValueError(f"baseline {name!r} applies to the tasks {list(tasks)}, but the "
                         f"env's task is {task!r}")
    config.update(overrides)
    return baseline_class(name)(env, **config)
