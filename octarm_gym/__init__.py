"""OctArm Gym: Gymnasium benchmark suite for extensible continuum manipulators.

The physics follows A. Kapadia, "Modeling, Control, and Motion Analysis of a Class of
Extensible Continuum Manipulators", PhD thesis, Clemson University, 2013 (the thesis).
Equation numbers in docstrings, e.g. ``thesis (3.9)``, refer to it.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("octarm-gym")
except PackageNotFoundError:  # pragma: no cover - running from a bare source tree
    __version__ = "0.0.0+unknown"

from octarm_gym.registration import register_envs

register_envs()

__all__ = ["__version__", "register_envs"]
