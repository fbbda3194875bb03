"""Parameter tables of the controllers: what an FMU exposes, with defaults, units and checks."""

from __future__ import annotations

import difflib
from typing import Mapping, NamedTuple

from .errors import GainError

__all__ = ["Parameter", "table_of", "resolve"]


class Parameter(NamedTuple):
    """One controller parameter as the FMU exposes it."""

    default: float | int | bool
    unit: str
    description: str


def table_of(tables: Mapping[str, Mapping[str, Parameter]], kind: str) -> dict[str, Parameter]:
    """The table of ``kind``; an unknown kind is a GainError listing the known ones."""
    if kind not in tables:
        raise GainError(f"unknown controller kind {kind!r}; expected one of {', '.join(tables)}")
    return dict(tables[kind])


def resolve(tables: Mapping[str, Mapping[str, Parameter]], kind: str,
            values: Mapping[str, float | int | bool]) -> dict[str, float | int | bool]:
    """Every parameter of ``kind``: the given values, defaults for the rest.

    Raises:
        GainError: an unknown kind, or an unknown name (with the closest valid names).
    """
    table = table_of(tables, kind)
    for name in values:
        if name not in table:
            close = difflib.get_close_matches(name, table, n=3)
            hint = f"; did you mean {', '.join(close)}" if close else ""
            raise GainError(f"unknown parameter {name!r} for {kind}{hint}; valid: {', '.join(table)}")
    return {name: values.get(name, par.default) for name, par in table.items()}
