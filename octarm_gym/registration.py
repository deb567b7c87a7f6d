"""Registration of the OctArm Gym environments with Gymnasium (string entry points only, so
importing this module does not import the env modules)."""

from __future__ import annotations

import gymnasium

ENV_IDS = {
    "OctArm/ConfigTracking-v0": "octarm_gym.envs.tracking:ConfigTracking",
    "OctArm/SelfMotion-v0": "octarm_gym.envs.self_motion:SelfMotion",
    "OctArm/Teleop-v0": "octarm_gym.envs.teleop:Teleop",
}


def register_envs() -> None:
    """Register every id of :data:`ENV_IDS` (idempotent), with a ``vector_entry_point`` so that
    ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` builds the
    natively batched vector env."""
    for env_id, base in ENV_IDS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(id=env_id, entry_point=base + "Env",
                           vector_entry_point=base + "VectorEnv")


__all__ = ["ENV_IDS", "register_envs"]
