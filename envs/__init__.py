"""OctArm Gym environments (registered with Gymnasium on ``import octarm_gym``).

Ids: ``OctArm/ConfigTracking-v0`` (thesis Chapter 3), ``OctArm/SelfMotion-v0`` (Chapter 4),
``OctArm/Teleop-v0`` (Chapter 5), ``OctArm/Reach-v0`` (point reaching past obstacles),
``OctArm/SpatialTracking-v0`` (Chapter 3 on the 9-DOF spatial arm). See ``envs/README.md``
for the observation and action layouts, rewards, termination and kwargs, and
``docs/INTERFACES.md`` for the contract.
"""

from octarm_gym.envs.reach import ReachEnv, ReachVectorEnv
from octarm_gym.envs.self_motion import SelfMotionEnv, SelfMotionVectorEnv
from octarm_gym.envs.spatial_tracking import SpatialTrackingEnv, SpatialTrackingVectorEnv
from octarm_gym.envs.teleop import TeleopEnv, TeleopVectorEnv
from octarm_gym.envs.tracking import ConfigTrackingEnv, ConfigTrackingVectorEnv

__all__ = [
    "ConfigTrackingEnv", "ConfigTrackingVectorEnv", "SelfMotionEnv", "SelfMotionVectorEnv",
    "TeleopEnv", "TeleopVectorEnv", "ReachEnv", "ReachVectorEnv",
    "SpatialTrackingEnv", "SpatialTrackingVectorEnv",
]
