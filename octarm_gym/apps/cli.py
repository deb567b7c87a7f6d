"""The ``octarm`` command line: one subcommand per module in ``octarm_gym.apps.commands``.

Each command module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``;
modules are imported only when their subcommand runs, so ``octarm --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from octarm_gym import __version__

# subcommand name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("octarm_gym.apps.commands.demo", "simulate the default arm and print its tip trajectory"),
    "leaderboard": ("octarm_gym.apps.commands.leaderboard",
                    "evaluate the baseline policies on the simulated tasks and rank them"),
    "reproduce": ("octarm_gym.apps.commands.reproduce",
                  "re-run the thesis simulation studies and write their figures"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="octarm",
        description="OctArm Gym: benchmark suite for extensible continuum manipulators.",
    )
    parser.add_argument("--version", action="version", version=f"octarm-gym {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:  # a command still being built
            if exc.name != module:
                raise
            p.set_defaults(_missing=True)
            continue
        mod.add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s")
    if args.command is None:
        parser.print_help()
        return 0
    if getattr(args, "_missing", False):
        parser.error(f"command {args.command!r} is not available in this build")
    mod = importlib.import_module(args._module)
    try:
        return int(mod.run(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except ValueError as exc:
        # bad input: a clear message, no traceback
        print(f"octarm {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
