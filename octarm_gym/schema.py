"""One way to declare and validate a config: a pydantic model per config, one-line errors.

A config is declared as a :class:`Schema` (a pydantic v2 model with ``extra="forbid"`` and
strict types: ``True`` is not a number, ``"3"`` is not an int); each field's docstring or
``Field(description=...)`` says what it means. :func:`read_yaml` reads a YAML file and
remembers the line of every key; :func:`validate` checks data against a schema and turns the
first pydantic error into one line naming the file, the line and the key::

    configs/leaderboard.yaml:12: key 'tasks.tracking.episodes': Input should be a valid integer, got 'x'
    configs/leaderboard.yaml:3: key 'episdoes': unknown key; did you mean 'episodes'?

Validators raise ``ValueError`` with the message the user should read; it appears after
the key as written. A config merged from several files (defaults, then overrides) names the
file each key came from: :data:`Origins` maps a key to its file and line.
"""

from __future__ import annotations

import difflib
import types
import typing
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import AfterValidator, BaseModel, ConfigDict, GetCoreSchemaHandler, ValidationError
from pydantic_core import core_schema

__all__ = ["Schema", "Shaped", "one_of", "Lines", "Origins", "read_yaml", "read_mapping",
           "validate", "error_line", "key_error", "unknown_key", "load"]

M = TypeVar("M", bound=BaseModel)
Lines = dict[tuple[str, ...], int]  # key path (as strings) -> 1-based line of the key
# key path -> (the file, or the caller, it came from; its line there, None if not a file)
Origins = dict[tuple[str, ...], tuple[str, int | None]]


@dataclass(frozen=True)
class Shaped:
    """``Annotated`` marker of a plain-data field (a mapping kept as the user wrote it) whose
    shape is the schema ``model``: validated against it, and named in the errors' hints."""

    model: type[BaseModel]

    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler) -> Any:
        def check(value: Any) -> Any:
            if value is not None:
                self.model.model_validate(value)
            return value

        return core_schema.no_info_after_validator_function(check, handler(source))


def one_of(allowed: Collection[str], what: str) -> AfterValidator:
    """A field check: the value is one of ``allowed`` (``unknown <what> 'x'; valid ones are
    [...]``), e.g. ``algo: Annotated[str, one_of(ALGOS, "algorithm")]``."""

    def check(value: str) -> str:
        if value not in allowed:
            raise ValueError(f"unknown {what} {value!r}; valid ones are {list(allowed)}")
        return value

    return AfterValidator(check)


class Schema(BaseModel):
    """Base of every config schema: unknown keys are errors, types are strict."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True,
                              use_attribute_docstrings=True)


def _record(node: yaml.Node, path: tuple[str, ...], lines: Lines) -> None:
    if isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            if isinstance(key, yaml.ScalarNode):
                sub = (*path, str(key.value))
                lines.setdefault(sub, key.start_mark.line + 1)
                _record(value, sub, lines)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            sub = (*path, str(i))
            lines.setdefault(sub, item.start_mark.line + 1)
            _record(item, sub, lines)


def read_yaml(path: str | Path) -> tuple[Any, Lines]:
    """The parsed YAML document of ``path`` and the line of each of its keys (YAML errors as
    PyYAML raises them, with the file, line and column)."""
    with Path(path).open() as fh:
        loader = yaml.SafeLoader(fh)
        try:
            node = loader.get_single_node()
            data = None if node is None else loader.construct_document(node)
        finally:
            loader.dispose()
    lines: Lines = {(): 1 if node is None else node.start_mark.line + 1}
    if node is not None:
        _record(node, (), lines)
    return data, lines


def _unwrap(ann: Any) -> Any:
    """The schema (or mapping / list) inside ``Optional[...]``, ``Annotated[...]``, unions."""
    origin = typing.get_origin(ann)
    if origin is typing.Annotated:
        return _unwrap(typing.get_args(ann)[0])
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(ann):
            inner = _unwrap(arg)
            if _is_schema(inner) or typing.get_origin(inner) in (dict, list):
                return inner
    return ann


def _is_schema(t: Any) -> bool:
    return isinstance(t, type) and issubclass(t, BaseModel)


def _keys_at(model: type[BaseModel], path: tuple[str, ...]) -> list[str]:
    """The keys a schema allows at ``path`` (empty if the path leads to no schema)."""
    t: Any = model
    for part in path:
        t = _unwrap(t)
        if _is_schema(t):
            field = next((f for n, f in t.model_fields.items() if (f.alias or n) == part), None)
            if field is None:
                return []
            shaped = [m.model for m in field.metadata if isinstance(m, Shaped)]
            t = shaped[0] if shaped else field.annotation
        elif typing.get_origin(t) in (dict, Mapping):
            t = typing.get_args(t)[1]
        elif typing.get_origin(t) is list:
            t = typing.get_args(t)[0]
        else:
            return []
    t = _unwrap(t)
    return [f.alias or n for n, f in t.model_fields.items()] if _is_schema(t) else []


def _data_path(data: Any, loc: tuple[Any, ...]) -> tuple[str, ...]:
    """The part of a pydantic error location that is a path in ``data`` (union members'
    tags dropped); a key the data lacks (missing or unknown) ends the path."""
    out: list[str] = []
    node = data
    for i, part in enumerate(loc):
        if part == "[key]":  # the error is in the key itself
            continue
        if isinstance(node, Mapping):
            if part not in node and i < len(loc) - 1:
                continue  # a union member's tag: missing and unknown keys end a location
            out.append(str(part))
            if part not in node:
                break
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int):
            out.append(str(part))
            if not 0 <= part < len(node):
                break
            node = node[part]
    return tuple(out)


def unknown_key(key: str, allowed: Collection[str]) -> str:
    """``unknown key; did you mean 'x'?`` (the nearest allowed key), else the allowed keys."""
    near = difflib.get_close_matches(key, list(allowed), n=1)
    hint = f"did you mean {near[0]!r}?" if near else f"allowed keys are {sorted(allowed)}"
    return f"unknown key; {hint}"


def key_error(source: str, line: int | None, path: tuple[str, ...], text: str) -> str:
    """One error line: ``SOURCE:LINE: key 'a.b': text`` (no line, no key where unknown)."""
    where = source if line is None else f"{source}:{line}"
    return f"{where}: key {'.'.join(path)!r}: {text}" if path else f"{where}: {text}"


def _message(err: Mapping[str, Any], model: type[BaseModel], path: tuple[str, ...]) -> str:
    kind, msg = err["type"], str(err["msg"])
    if kind == "extra_forbidden":
        return unknown_key(path[-1], _keys_at(model, path[:-1]))
    if kind == "missing":
        return "missing (a required key)"
    for prefix in ("Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            return msg[len(prefix):]
    return f"{msg}, got {err.get('input')!r}"


def error_line(exc: ValidationError, model: type[BaseModel], data: Any, source: str,
               lines: Lines | None = None, prefix: tuple[str, ...] = (),
               origins: Origins | None = None) -> str:
    """The first error of ``exc`` as ``SOURCE:LINE: key 'a.b': message`` (``prefix``: the
    path of ``data`` inside the file, for a schema that checks one block of it; ``origins``:
    of data merged from several files, the file and line of each key)."""
    errors = exc.errors(include_url=False)
    # a misspelt key is both unknown and missing: the unknown one says what to fix
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    path = _data_path(data, tuple(err["loc"]))
    full = (*prefix, *path)
    line = lines.get(()) if lines and not full else None
    for n in range(len(full), 0, -1):  # the key, else the nearest enclosing key in the file
        if origins and full[:n] in origins:
            source, line = origins[full[:n]]
            break
        if lines and full[:n] in lines:
            line = lines[full[:n]]
            break
    return key_error(source, line, full, _message(err, model, path))


def validate(model: type[M], data: Any, source: str, lines: Lines | None = None,
             prefix: tuple[str, ...] = (), origins: Origins | None = None) -> M:
    """``data`` as a ``model``, else a one-line ValueError (see :func:`error_line`)."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ValueError(error_line(exc, model, data, source, lines, prefix, origins)) from None


def read_mapping(path_or_name: str | Path) -> tuple[dict[str, Any], Lines, Path]:
    """A YAML mapping from a file path or a packaged config name (as
    :func:`octarm_gym.config.load_yaml`), the lines of its keys and the file's path
    (FileNotFoundError for neither)."""
    from octarm_gym.config import config_path

    path = Path(path_or_name)
    if not path.is_file():
        path = config_path(str(path_or_name))
    data, lines = read_yaml(path)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a YAML mapping at the top level, got "
                         f"{type(data).__name__}")
    return data, lines, path


def load(path_or_name: str | Path, model: type[M]) -> tuple[M, dict[str, Any]]:
    """:func:`read_mapping` validated as ``model``: the model and the data."""
    data, lines, path = read_mapping(path_or_name)
    return validate(model, data, str(path), lines), data
