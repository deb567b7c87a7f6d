"""The task table: one :class:`TaskSpec` per OctArm Gym task, read by everything that lists tasks.

Registration (``octarm_gym.registration``), the task configs (``envs/config.py``), the SB3
vector env (``agents/vec_env.py``), the agent configs, ``octarm deploy`` and the hardware
layer, and the leaderboard's metrics all read this table; adding a task means adding its
row here and writing its module. The module imports nothing of the package (only the
standard library), so the bottom utility layer may read it and importing it loads no env,
no Gymnasium and no model.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

# the scalar metrics of every configuration-tracking family (planar or spatial)
_TRACKING_METRICS = ("rms_config_error", "max_config_error", "rms_length_error",
                     "rms_curvature_error")
_TRACKING_KEY = ("rms_config_error", "max_config_error", "control_effort_normalized",
                 "chattering")


@dataclass(frozen=True)
class TaskSpec:
    """One task: its Gymnasium id, family, classes, YAML defaults, metrics and rig support.

    Attributes:
        id: the Gymnasium id, e.g. ``OctArm/ConfigTracking-v0``.
        family: the task family (``env.unwrapped.task``, the leaderboard's task kind).
        module: the env module (``octarm_gym.envs.<name>``).
        stem: class-name stem; the module defines ``<stem>Env`` and ``<stem>VectorEnv``.
        core: the name of its batched core class in ``module``.
        yaml: the task's defaults under ``configs/`` (read after ``tasks/common.yaml``).
        metrics: the task's own scalar episode metrics (``apps/leaderboard/metrics.py``).
        key_metrics: the few metrics the leaderboard tables show per task.
        error_label: axis label of the per-step error whose RMS is the task's main error.
        dofs_per_section: the ``config_error`` layout of a tracking task (DOFs per section:
            lengths every ``dofs_per_section``-th entry), ``None`` for the others.
        rig: whether the hardware layer runs the task (``octarm deploy``, the emulator).
    """

    id: str
    family: str
    module: str
    stem: str
    core: str
    yaml: str
    metrics: tuple[str, ...]
    key_metrics: tuple[str, ...]
    error_label: str
    dofs_per_section: int | None = None
    rig: bool = False

    @property
    def entry_point(self) -> str:
        """``module:Class`` of the single env (Gymnasium's ``entry_point``)."""
        return f"{self.module}:{self.stem}Env"

    @property
    def vector_entry_point(self) -> str:
        """``module:Class`` of the natively batched vector env."""
        return f"{self.module}:{self.stem}VectorEnv"

    def load_core(self) -> Any:
        """The batched core class (imports the env module)."""
        return getattr(importlib.import_module(self.module), self.core)


TASK_SPECS: tuple[TaskSpec, ...] = (
    TaskSpec("OctArm/ConfigTracking-v0", "tracking", "octarm_gym.envs.tracking",
             "ConfigTracking", "TrackingCore", "tasks/tracking.yaml", _TRACKING_METRICS,
             _TRACKING_KEY, "RMS configuration error [m, 1/m]", dofs_per_section=2, rig=True),
    TaskSpec("OctArm/SelfMotion-v0", "self_motion", "octarm_gym.envs.self_motion",
             "SelfMotion", "SelfMotionCore", "tasks/self_motion.yaml",
             ("rms_tip_drift", "max_tip_drift", "final_shape_error"),
             ("rms_tip_drift", "final_shape_error", "control_effort_normalized", "chattering"),
             "tip drift [m]", rig=True),
    TaskSpec("OctArm/Teleop-v0", "teleop", "octarm_gym.envs.teleop", "Teleop", "TeleopCore",
             "tasks/teleop.yaml", ("rms_e1", "rms_e2", "min_beta"),
             ("rms_e1", "rms_e2", "min_beta", "control_effort_normalized", "chattering"),
             "||e2|| [m]", rig=True),
    TaskSpec("OctArm/Reach-v0", "reach", "octarm_gym.envs.reach", "Reach", "ReachCore",
             "tasks/reach.yaml", ("rms_tip_error", "final_tip_error", "min_clearance"),
             ("final_tip_error", "rms_tip_error", "min_clearance", "control_effort_normalized"),
             "tip error [m]"),
    TaskSpec("OctArm/SpatialTracking-v0", "spatial_tracking", "octarm_gym.envs.spatial_tracking",
             "SpatialTracking", "SpatialTrackingCore", "tasks/spatial_tracking.yaml",
             _TRACKING_METRICS, _TRACKING_KEY, "RMS configuration error [m, 1/m]",
             dofs_per_section=3),
)
BY_ID: dict[str, TaskSpec] = {s.id: s for s in TASK_SPECS}
BY_FAMILY: dict[str, TaskSpec] = {s.family: s for s in TASK_SPECS}
ENV_IDS: tuple[str, ...] = tuple(BY_ID)
FAMILIES: tuple[str, ...] = tuple(BY_FAMILY)
RIG_IDS: tuple[str, ...] = tuple(s.id for s in TASK_SPECS if s.rig)


def task_spec(key: str) -> TaskSpec:
    """The spec of a task id or family name (ValueError listing the ids otherwise)."""
    spec = BY_ID.get(key) or BY_FAMILY.get(key)
    if spec is None:
        raise ValueError(f"unknown task {key!r}; valid ids are {list(ENV_IDS)} (families "
                         f"{list(FAMILIES)})")
    return spec


__all__ = ["BY_FAMILY", "BY_ID", "ENV_IDS", "FAMILIES", "RIG_IDS", "TASK_SPECS", "TaskSpec",
           "task_spec"]
