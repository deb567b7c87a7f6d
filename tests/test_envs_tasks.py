"""The task family list is defined once, by the envs, and imported by the layers above."""

from __future__ import annotations

import octarm_gym.baselines.base as baselines_base
import octarm_gym.envs.config as env_config
import octarm_gym.evaluation.metrics as metrics
from octarm_gym.envs.reach import ReachCore
from octarm_gym.envs.self_motion import SelfMotionCore
from octarm_gym.envs.spatial_tracking import SpatialTrackingCore
from octarm_gym.envs.teleop import TeleopCore
from octarm_gym.envs.tracking import TrackingCore


def test_tasks_are_the_env_task_families_and_one_object():
    cores = (TrackingCore, SelfMotionCore, TeleopCore, ReachCore, SpatialTrackingCore)
    assert env_config.TASKS == tuple(c.task for c in cores)
    assert baselines_base.TASKS is env_config.TASKS
    assert metrics.TASKS is env_config.TASKS
