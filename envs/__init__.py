"""OctArm Gym environments (registered with Gymnasium on ``import octarm_gym``).

Ids: ``OctArm/ConfigTracking-v0`` (thesis Chapter 3), ``OctArm/SelfMotion-v0`` (Chapter 4),
``OctArm/Teleop-v0`` (Chapter 5), ``OctArm/Reach-v0`` (point reaching past obstacles),
``OctArm/SpatialTracking-v0`` (Chapter 3 on the 9-DOF spatial arm); the task table
:mod:`octarm_gym.envs.tasks` lists them. See ``envs/README.md`` for the observation and
action layouts, rewards, termination and kwargs, and ``docs/INTERFACES.md`` for the contract.

The env classes are imported on first use (``octarm_gym.envs.ConfigTrackingEnv``), so that
importing one module of this package (the task table, the config) loads no env.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from octarm_gym.envs.tasks import TASK_SPECS

# exported class name -> its module, from the task table
_EXPORTS = {f"{s.stem}{kind}": s.module for s in TASK_SPECS for kind in ("Env", "VectorEnv")}


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = sorted(_EXPORTS)
