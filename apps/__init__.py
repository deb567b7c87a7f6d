"""The applications on top of every other layer: the ``octarm`` CLI (:mod:`.cli`, one module
per subcommand in :mod:`.commands`), the leaderboard and the thesis reproduction.

Shared by the commands: :mod:`.errors` (``UsageError``: one line ``octarm: error: ...``, exit
code 2), :mod:`.run_dirs` (timestamped run folders, ``latest``), :mod:`.rollout` (the one
episode loop), :mod:`.progress` (the progress bar).

Nothing below (model, envs, baselines, agents, hardware) imports from here
(``tests/test_layers.py``).
"""
