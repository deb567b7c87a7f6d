"""Registration of the OctArm Gym environments with Gymnasium (string entry points only, so
importing this module does not import the env modules).

The ids and entry points come from the task table :mod:`octarm_gym.envs.tasks`, which imports
nothing of the package. Gymnasium is imported only here and only if it is installed: the
model layer (``octarm_gym.model``) must stay importable without Gymnasium or
stable-baselines3.
"""

from __future__ import annotations

from octarm_gym.envs.tasks import TASK_SPECS


def register_envs() -> bool:
    """Register every task of the table (idempotent), with a ``vector_entry_point`` so that
    ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` builds the
    natively batched vector env. Returns False (and registers nothing) without Gymnasium."""
    try:
        import gymnasium
    except ImportError:
        return False
    for spec in TASK_SPECS:
        if spec.id in gymnasium.registry:
            continue
        gymnasium.register(id=spec.id, entry_point=spec.entry_point,
                           vector_entry_point=spec.vector_entry_point)
    return True


__all__ = ["register_envs"]
