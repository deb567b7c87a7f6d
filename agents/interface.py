"""What a trained policy assumes about its env, and the check that an env provides it.

An agent trained on one env acts only on envs with the same task, observation layout,
action shape and control period (an agent trained at 100 Hz does not run a 1 kHz loop).
:func:`env_interface` records these of the training env (in ``run.json`` and in an exported
ONNX file); :func:`interface_mismatch` says what differs in another env (or None).

Torch-free (used by the ONNX policy).
"""

from __future__ import annotations

import math
from typing import Any

from octarm_gym.envs.interfaces import TaskEnv

__all__ = ["env_interface", "interface_mismatch", "check_interface"]


def env_interface(env: TaskEnv) -> dict[str, Any]:
    """``{task, level, obs_dim, action_dim, obs_layout, control_dt}`` of an env (or wrapper)."""
    u: Any = getattr(env, "unwrapped", env)
    obs_space = getattr(env, "single_observation_space", None) or env.observation_space
    act_space = getattr(env, "single_action_space", None) or env.action_space
    slices = dict(getattr(u, "obs_slices", {}) or {})
    return {
        "task": getattr(u, "task", None),
        "level": getattr(u, "level", None),
        "obs_dim": int(obs_space.shape[0]),
        "action_dim": int(act_space.shape[0]),
        "obs_layout": [[k, s.start, s.stop] for k, s in slices.items()],
        "control_dt": float(u.control_dt),
    }


def interface_mismatch(expected: dict[str, Any], env: TaskEnv) -> str | None:
    """Why ``env`` does not provide the interface ``expected`` (None if it does)."""
    got = env_interface(env)
    for key in ("task", "level", "obs_dim", "action_dim"):
        if expected.get(key) != got[key]:
            return f"{key} is {got[key]!r}, the policy was trained with {expected.get(key)!r}"
    if [list(x) for x in expected.get("obs_layout", [])] != got["obs_layout"]:
        return (f"the observation layout is {got['obs_layout']}, the policy was trained with "
                f"{expected.get('obs_layout')}")
    if not math.isclose(float(expected["control_dt"]), got["control_dt"], rel_tol=1e-9):
        return (f"control_dt is {got['control_dt']:g} s, the policy was trained at "
                f"{float(expected['control_dt']):g} s")
    return None


def check_interface(expected: dict[str, Any], env: TaskEnv, what: str = "policy") -> None:
    """Raise a ValueError naming the difference when ``env`` does not fit ``expected``."""
    why = interface_mismatch(expected, env)
    if why is not None:
        raise ValueError(f"{what} does not fit this env: {why}")
