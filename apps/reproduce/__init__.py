"""Re-runs of the thesis's simulation studies on this package's model (``octarm reproduce``).

One module per chapter, each with ``run(out_dir: Path, quick: bool = False, progress=None) ->
dict``: it writes its PNG figures into ``out_dir``, calls ``progress(what)`` after each episode
(``count_episodes()`` says how many) and returns the figures' numbers (JSON-ready), which
``octarm reproduce`` writes into the run folder's ``summary.json``. The episodes run through
:func:`octarm_gym.evaluation.rollout.rollout`, as on the leaderboard.

- :mod:`~octarm_gym.apps.reproduce.chapter3`: PD vs sliding-mode configuration tracking,
  Figures 3.1-3.4 on trajectory (3.24), and the experiment trajectory (3.25) in simulation.
- :mod:`~octarm_gym.apps.reproduce.chapter4`: self-motion (Figures 4.4-4.7).
- :mod:`~octarm_gym.apps.reproduce.chapter5`: teleoperation (Figures 5.1-5.4).
- :mod:`~octarm_gym.apps.reproduce.experiment3`: the thesis's experiment (Section 3.4) on the
  emulated rig, PD vs sliding mode, its claims judged from the numbers (not in ``all``).
- :mod:`~octarm_gym.apps.reproduce.common`: shared plotting and atomic file writes.
"""

CHAPTERS = ("chapter3", "chapter4", "chapter5")  # `all`; experiment3 runs by name only

__all__ = ["CHAPTERS"]
