"""The ``octarm`` command line: one subcommand per module in ``octarm_gym.apps.commands``.

Each command module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``
and imports its heavy dependencies inside ``run``, so that ``octarm --help`` stays fast.

User errors, one rule for every command: whatever the user got wrong (a typo in a choice, a
value of the wrong type, a missing or malformed config file, an output path that is a file
or cannot be written) ends in ONE line on stderr, ``octarm: error: <what is wrong>``, and
exit code 2, before any work starts.

- argparse's own errors (unknown option, invalid choice, wrong type) go through
  :meth:`Parser.error`: ``octarm: error: <command>: <argparse's message> (see 'octarm
  <command> --help')``.
- A command raises :class:`octarm_gym.apps.errors.UsageError` for everything else; wrapping
  its validation in ``with user_input():`` (same module) turns the ``ValueError``,
  ``OSError`` and YAML errors of the layers below into one (YAML syntax errors name the file,
  line and column). :func:`main` prints it and returns 2. Any other exception is a bug or a
  failure of the work itself and keeps its traceback.
- Output folders: :mod:`octarm_gym.apps.run_dirs` (a timestamped run folder under the
  ``--out`` root, ``latest`` pointing at the newest, ``--force`` to write into a given one).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from typing import NoReturn

from octarm_gym import __version__
from octarm_gym.apps.errors import UsageError

# subcommand name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("octarm_gym.apps.commands.demo", "simulate the default arm and print its tip trajectory"),
    "leaderboard": ("octarm_gym.apps.commands.leaderboard",
                    "evaluate the baseline policies on the simulated tasks and rank them"),
    "reproduce": ("octarm_gym.apps.commands.reproduce",
                  "re-run the thesis simulation studies and write their figures"),
    "train": ("octarm_gym.apps.commands.train",
              "train an agent from a config (stable-baselines3) into a run directory"),
    "tune": ("octarm_gym.apps.commands.tune",
             "search an agent config's hyperparameters with Optuna (one training per trial)"),
    "evaluate": ("octarm_gym.apps.commands.evaluate",
                 "the leaderboard metrics of one policy (a trained run, an ONNX file, a baseline)"),
    "export": ("octarm_gym.apps.commands.export",
               "export a trained run's policy as ONNX (or TorchScript)"),
    "deploy": ("octarm_gym.apps.commands.deploy",
               "run a policy on the OctArm rig or its emulator (pre-flight, safety, run log)"),
    "hardware": ("octarm_gym.apps.commands.hardware", "the OctArm rig emulator and run-log replay"),
    "identify": ("octarm_gym.apps.commands.identify",
                 "fit the arm's masses, stiffnesses, damping, regulator gains and lag to run logs"),
}


class _StderrNow:
    """``sys.stderr`` as it is at each write: the progress bar (:mod:`.progress`) redirects it,
    so log records print above the bar instead of through it."""

    def write(self, text: str) -> int:
        return sys.stderr.write(text)

    def flush(self) -> None:
        sys.stderr.flush()


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are the one line ``octarm: error: ...``, exit code 2.

    Subcommand parsers are of this class too (argparse uses the parent's class)."""

    def error(self, message: str) -> NoReturn:
        where = self.prog.removeprefix("octarm").strip()
        text = f"{where}: {message}" if where else message
        self.exit(2, f"octarm: error: {' '.join(text.split())} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="octarm",
        description="OctArm Gym: benchmark suite for extensible continuum manipulators.",
    )
    parser.add_argument("--version", action="version", version=f"octarm-gym {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        importlib.import_module(module).add_arguments(p)
    return parser


COMPILE_NOTICE = "compiling the model kernels, once (about a minute)"


def _say_when_compiling() -> None:
    """One line on stderr when the first model kernel compiles (a cold numba cache: a fresh
    clone or a new ``NUMBA_CACHE_DIR``), so a first run is not minutes of silence."""
    from octarm_gym.model.kernel_cache import on_first_compile

    on_first_compile(lambda: print(COMPILE_NOTICE, file=sys.stderr, flush=True))


def main(argv: list[str] | None = None) -> int:
    """Run ``octarm`` with ``argv``; returns the exit code (2: a user error, one line)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) or a usage error (2, already printed)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s",
                        handlers=[logging.StreamHandler(_StderrNow())])
    if args.command is None:
        parser.print_help()
        return 0
    _say_when_compiling()
    try:
        mod = importlib.import_module(args._module)
        return int(mod.run(args) or 0)
    except UsageError as exc:
        print(f"octarm: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
