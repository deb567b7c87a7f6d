"""The model core: kinematics, dynamics, master arm, parameters (numpy, batched).

The arm models are importable from here (lazily, so that importing a light submodule such as
``octarm_gym.model.params`` does not load the compiled kernels): :class:`PlanarPCC`
(the default planar model), :class:`SpatialPCC` (the spatial model in curvature-vector
coordinates) and :class:`AppendixDModel` (the thesis's printed Appendix D model).
"""

from __future__ import annotations

import importlib

_EXPORTS = {"PlanarPCC": "dynamics", "SpatialPCC": "spatial_dynamics",
            "AppendixDModel": "appendix_d"}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
