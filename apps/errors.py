"""User errors of the ``octarm`` CLI: :class:`UsageError` and :func:`user_input`.

A command raises :class:`UsageError` for anything the user got wrong (an option value, a
config file, an output path); :func:`octarm_gym.apps.cli.main` prints it as the one line
``octarm: error: <message>`` and exits with code 2. Code below the applications (model,
envs, baselines, agents, hardware) raises ``ValueError`` as usual; a command wraps the part
that reads and validates the user's input in ``with user_input():``, which turns
``ValueError``, ``OSError`` and YAML errors into a :class:`UsageError` (YAML syntax errors
name the file, line and column). Everything raised later, while the work runs, is a real
error and keeps its traceback.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["UsageError", "user_input", "describe"]


class UsageError(ValueError):
    """Something the user asked for is wrong; the message says what (one line).

    A ValueError, so that code catching the ``ValueError`` of bad input still catches it."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))  # one line, whatever the source


def _yaml_message(exc: Exception) -> str:
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    context = getattr(exc, "context", None)
    text = f"{problem} ({context})" if context else str(problem)
    if mark is None:
        return f"invalid YAML: {text}"
    return f"{mark.name}:{mark.line + 1}:{mark.column + 1}: invalid YAML: {text}"


def describe(exc: BaseException) -> str:
    """A one-line message for an error caused by user input."""
    import yaml

    if isinstance(exc, yaml.YAMLError):
        return _yaml_message(exc)
    if isinstance(exc, OSError) and exc.filename is not None:
        return f"{exc.filename}: {exc.strerror or exc}"
    return str(exc) or type(exc).__name__


@contextmanager
def user_input() -> Iterator[None]:
    """Turn ``ValueError``, ``OSError`` and YAML errors raised inside into :class:`UsageError`."""
    import yaml

    try:
        yield
    except UsageError:
        raise
    except (ValueError, OSError, yaml.YAMLError) as exc:
        raise UsageError(describe(exc)) from None
