"""Evaluation: how an episode is run and scored, below every command that scores one.

- :mod:`~octarm_gym.evaluation.rollout`: one closed-loop episode of a policy on an env
  (the seeding and the ``predict`` loop the leaderboard, reproduce and deploy share).
- :mod:`~octarm_gym.evaluation.metrics`: per-episode metrics from the ``info`` dicts,
  rewards and actions, and their aggregation over episodes with bootstrap intervals.
- :mod:`~octarm_gym.evaluation.ranking`: the ranking rule of a (task, scenario) cell:
  arm failures first, then the task's ranking metric; cells where the policy raised apart.
- :mod:`~octarm_gym.evaluation.seed_spread`: the spread across the seeds of a seed group.

It reads the envs layer only (the task table, the ``info`` keys); the leaderboard, the
training's evaluation, ``reproduce``, ``deploy`` and ``tune`` use it.
"""
