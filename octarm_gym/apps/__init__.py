"""The applications on top of every other layer: the ``octarm`` CLI (:mod:`.cli`, one module
per subcommand in :mod:`.commands`), the leaderboard and the thesis reproduction.

Nothing below (model, envs, baselines, agents, hardware) imports from here
(``tests/test_layers.py``).
"""
