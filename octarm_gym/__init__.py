"""OctArm Gym: Gymnasium benchmark suite for extensible continuum manipulators.

The physics follows A. Kapadia, "Modeling, Control, and Motion Analysis of a Class of
Extensible Continuum Manipulators", PhD thesis, Clemson University, 2013 (the thesis).
Equation numbers in docstrings, e.g. ``thesis (3.9)``, refer to it.

Layers (``tests/test_layers.py`` enforces them; arrows only downward):
``octarm_gym.model`` <- ``octarm_gym.envs`` <- ``octarm_gym.baselines`` <- ``octarm_gym.agents``,
``octarm_gym.hardware`` <- ``octarm_gym.apps`` (CLI, leaderboard, reproduce). ``config`` and
``files`` are shared utilities at the bottom. ``import octarm_gym`` registers the envs with
Gymnasium when Gymnasium is installed; the model layer works without it.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("octarm-gym")
except PackageNotFoundError:  # pragma: no cover - running from a bare source tree
    __version__ = "0.0.0+unknown"

from octarm_gym.registration import register_envs

register_envs()

__all__ = ["__version__", "register_envs"]
