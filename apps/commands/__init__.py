"""Subcommands of the ``octarm`` CLI (see ``octarm_gym.apps.cli``)."""
