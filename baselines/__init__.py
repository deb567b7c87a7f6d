"""The thesis controllers and the floor policies as stable-baselines3-shaped policies.

``make_baseline(name, env, **overrides)`` builds one from ``env.unwrapped``'s policy
attributes (docs/INTERFACES.md) and its defaults in ``configs/baselines/<name>.yaml``;
``BASELINES`` lists the names, ``baseline_tasks(name)`` the task families each applies to.
"""

from octarm_gym.baselines.base import BaselinePolicy
from octarm_gym.baselines.registry import BASELINES, baseline_config, baseline_tasks, make_baseline

__all__ = ["BASELINES", "BaselinePolicy", "baseline_config", "baseline_tasks", "make_baseline"]
