"""Running OctArm Gym policies on the OctArm rig, safely, and an emulator to test it all.

``OctArmEnv`` (a simulated task's spaces on the rig), the wire protocol (``PROTOCOL.md``),
transports chosen by URI, the safety supervisor, run logs, the emulator. See
``hardware/README.md``.
"""

from __future__ import annotations

from typing import Any

__all__ = ["OctArmEnv", "PreflightError", "Emulator", "EmulatorConfig", "run_policy",
           "load_calibration"]

_LAZY = {
    "OctArmEnv": "octarm_gym.hardware.env", "PreflightError": "octarm_gym.hardware.env",
    "Emulator": "octarm_gym.hardware.emulator", "EmulatorConfig": "octarm_gym.hardware.emulator",
    "run_policy": "octarm_gym.hardware.runner",
    "load_calibration": "octarm_gym.hardware.calibration",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'octarm_gym.hardware' has no attribute {name!r}")
