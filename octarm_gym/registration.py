"""Registration of the OctArm Gym environments with Gymnasium (string entry points only, so
importing this module does not import the env modules).

Gymnasium is imported only here and only if it is installed: the model layer
(``octarm_gym.model``) must stay importable without Gymnasium or stable-baselines3.
"""

from __future__ import annotations

ENV_IDS = {
    "OctArm/ConfigTracking-v0": "octarm_gym.envs.tracking:ConfigTracking",
    "OctArm/SelfMotion-v0": "octarm_gym.envs.self_motion:SelfMotion",
    "OctArm/Teleop-v0": "octarm_gym.envs.teleop:Teleop",
    "OctArm/Reach-v0": "octarm_gym.envs.reach:Reach",
    "OctArm/SpatialTracking-v0": "octarm_gym.envs.spatial_tracking:SpatialTracking",
}


def register_envs() -> bool:
    """Register every id of :data:`ENV_IDS` (idempotent), with a ``vector_entry_point`` so that
    ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` builds the
    natively batched vector env. Returns False (and registers nothing) without Gymnasium."""
    try:
        import gymnasium
    except ImportError:
        return False
    for env_id, base in ENV_IDS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(id=env_id, entry_point=base + "Env",
                           vector_entry_point=base + "VectorEnv")
    return True


__all__ = ["ENV_IDS", "register_envs"]
