"""Typed reading of TOML files and their parsed tables: the one set of readers behind system, sweep and tune files.

A file is read once, by :func:`read_toml` (or its text parsed by :func:`parse_toml`).

Every reader raises :class:`~orchestrator.errors.ConfigError` naming the place (``where``)
and saying expected vs received; unknown keys are refused with the closest valid ones.
"""

from __future__ import annotations

import codecs
import math
import tomllib
import types
import typing
from collections.abc import Iterable, Mapping
from dataclasses import MISSING, fields
from pathlib import Path
from typing import Any

from .errors import ConfigError, unknown_name

__all__ = ["read_text", "parse_toml", "read_toml", "check_keys", "as_table", "typed", "build", "qualified"]

_TYPE_NAMES = {str: "a string", int: "an integer", float: "a finite number", bool: "true or false"}
_BOMS = ((codecs.BOM_UTF8, "UTF-8"), (codecs.BOM_UTF32_LE, "UTF-32"), (codecs.BOM_UTF32_BE, "UTF-32"),
         (codecs.BOM_UTF16_LE, "UTF-16"), (codecs.BOM_UTF16_BE, "UTF-16"))  # UTF-32 LE starts like UTF-16 LE


def read_text(path: Path, what: str) -> str:
    """The text of a TOML file, which must be UTF-8 without a byte-order mark (TOML 1.0 allows nothing else).

    Args:
        path: the file.
        what: what it is, for the messages (``"sweep file"``, ``"system file"``).

    Raises:
        ConfigError: unreadable, a byte-order mark, or not UTF-8; the message names the file.
    """
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read the {what} {path}: {exc.strerror}; expected a readable file") from None
    for bom, encoding in _BOMS:
        if data.startswith(bom):
            saved = "" if encoding == "UTF-8" else f" (the file is {encoding})"
            raise ConfigError(f"{path}: the {what} starts with a {encoding} byte-order mark{saved}; expected UTF-8 "
                              f"text without a byte-order mark: save it as UTF-8 without BOM") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: the {what} is not UTF-8 text ({exc.reason} at byte {exc.start}); expected a "
                          f"UTF-8 TOML file: save it as UTF-8") from None


def parse_toml(text: str, path: Path) -> dict[str, Any]:
    """The parsed table of a TOML file's ``text``; a syntax error names the file (``path``)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}; fix the syntax there") from None


def read_toml(path: str | Path, what: str) -> tuple[Path, str, dict[str, Any]]:
    """The path, text and parsed table of a TOML file; every error names the file.

    Args:
        path: the file.
        what: what it is, for the messages (``"sweep file"``, ``"tune file"``, ``"system file"``).
    """
    path = Path(path)
    text = read_text(path, what)
    return path, text, parse_toml(text, path)


def check_keys(table: Mapping[str, Any], valid: Iterable[str], where: str) -> None:
    """Refuse a key of ``table`` not in ``valid``; ``where`` reads after the key, e.g. ``"in [sweep]"``."""
    valid = tuple(valid)
    for key in table:
        if key not in valid:
            error = unknown_name("key", str(key), valid, where)
            raise ConfigError(f"{error} (valid keys: {', '.join(valid)})")


def as_table(value: object, where: str) -> dict[str, Any]:
    """``value`` if it is a TOML table, else a ConfigError naming ``where``."""
    if not isinstance(value, dict):
        raise ConfigError(f"{where}: expected a table, received {value!r} ({type(value).__name__})")
    return value


def typed(value: object, hint: Any, what: str) -> Any:
    """Check ``value`` against a field type: str, int, float, bool, tuple[str, ...], or a union of them.

    Returns the value as the field holds it: an int given for a float becomes a float, a
    list of strings a tuple.
    """
    options = [a for a in typing.get_args(hint) if a is not type(None)] if isinstance(hint, types.UnionType) else [hint]
    for option in options:
        if typing.get_origin(option) is tuple:
            if isinstance(value, list) and all(isinstance(v, str) for v in value):
                return tuple(value)
        elif option is float:
            if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
                return float(value)
        elif isinstance(value, option) and not (option is int and isinstance(value, bool)):
            return value
    expected = " or ".join("a list of strings" if typing.get_origin(o) is tuple else _TYPE_NAMES[o] for o in options)
    raise ConfigError(f"{what}: expected {expected}, received {value!r} ({type(value).__name__})")


def build(cls: type, table: Mapping[str, Any], where: str, **given: Any) -> Any:
    """Build the dataclass ``cls`` from a TOML table: known keys, typed values, required ones present.

    Args:
        cls: the dataclass; its field types say what each key accepts.
        table: the TOML table.
        where: the table's name for messages, e.g. ``"[executor]"``.
        **given: fields the caller has read already (not accepted as keys of ``table``).
    """
    names = tuple(f.name for f in fields(cls) if f.init and f.name not in given)
    check_keys(table, names, f"in {where}")
    hints = typing.get_type_hints(cls)
    kwargs = dict(given)
    for f in fields(cls):
        if f.name in table:
            kwargs[f.name] = typed(table[f.name], hints[f.name], f"{where} {f.name}")
        elif f.init and f.name not in given and f.default is MISSING and f.default_factory is MISSING:
            raise ConfigError(f"{where}: {f.name} is missing")
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def qualified(key: str, where: str) -> None:
    """Refuse a key that is not ``instance.variable``."""
    instance, dot, variable = key.partition(".")
    if not (dot and instance and variable):
        raise ConfigError(f"{where}: expected a key 'instance.variable' (e.g. \"plant.x0\"), received {key!r}")
