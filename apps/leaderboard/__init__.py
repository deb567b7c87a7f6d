"""The leaderboard: evaluate registered policies on the OctArm tasks and rank them.

Modules (each usable on its own):

- :mod:`~octarm_gym.evaluation.metrics`: per-episode metrics from the ``info`` dicts, rewards
  and actions, and their aggregation over episodes (the one metrics module of the package).
- :mod:`~octarm_gym.apps.leaderboard.config`: load and validate ``configs/leaderboard.yaml``.
- :mod:`~octarm_gym.apps.leaderboard.policies`: the policy registry (name -> factory(env) -> policy).
- :mod:`~octarm_gym.apps.leaderboard.runner`: run every (task, scenario, policy, seed) episode.
- :mod:`~octarm_gym.apps.leaderboard.report`: ranked tables, ``leaderboard.{md,json,csv}``, plots.
"""
