"""The report's shaping of a results folder's tables (pandas): groups of runs, equal axes, rankings.

Nothing here draws or writes: :mod:`.plots` and :mod:`.page` take these frames and lists.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

__all__ = ["KEY_METRICS", "describe", "label", "groups", "equal_axes", "split_axes", "best_and_worst",
           "key_columns", "distinct_values", "value"]

KEY_METRICS = ("settling_time", "iae", "peak", "energy", "total_variation")
"""The metrics of the comparison at the top of the page: how fast and how well each tracked signal
settles, how much effort (peak, energy, chattering) it took."""


def value(number: object, digits: int = 6) -> str:
    """A number as the report prints it (``digits`` significant digits), anything else as its text."""
    return f"{number:.{digits}g}" if isinstance(number, float) else str(number)


def describe(keys: Sequence[str], values: Sequence[object]) -> str:
    """``key=value, ...``, floats to 4 significant digits."""
    return ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in zip(keys, values))


def label(row: pd.Series, keys: Sequence[str]) -> str:
    """A run's legend label: its id and its values of ``keys``."""
    values = describe(keys, [row[k] for k in keys])
    return f"run {row['run']}" + (f": {values}" if values else "")


def groups(frame: pd.DataFrame, keys: Sequence[str]) -> list[tuple[str, pd.DataFrame]]:
    """The rows grouped by the values of ``keys``, each with a label ('' for one group of all)."""
    if not keys:
        return [("", frame)]
    grouped = frame.groupby(list(keys), sort=False)
    return [(describe(keys, key if isinstance(key, tuple) else (key,)), part) for key, part in grouped]


def equal_axes(frame: pd.DataFrame, axes: Sequence[str]) -> list[list[str]]:
    """``axes`` grouped by equal columns of ``frame`` (e.g. four gains swept together), in order."""
    found: list[list[str]] = []
    for axis in axes:
        same = next((g for g in found if frame[g[0]].equals(frame[axis])), None)
        if same is None:
            found.append([axis])
        else:
            same.append(axis)
    return found


def split_axes(summary: pd.DataFrame, axes: Sequence[str]) -> tuple[list[str], list[str]]:
    """The numeric axes (plotted against) and the others (grouped by), in order."""
    types = pd.api.types
    numeric = [a for a in axes if types.is_numeric_dtype(summary[a]) and not types.is_bool_dtype(summary[a])]
    return numeric, [a for a in axes if a not in numeric]


def _ranking(ok: pd.DataFrame, column: str) -> pd.Series:
    """What makes a run better on a metric column: smaller is better; the size of a signed error; an
    unsettled run (NaN settling time) is the worst."""
    metric = column.rsplit(".", 1)[1]
    values = ok[column].astype(np.float64)
    if metric == "final_error":
        return values.abs()
    if metric == "settling_time":
        return values.fillna(math.inf)
    return values


def best_and_worst(ok: pd.DataFrame, column: str) -> tuple[list[int], list[int]]:
    """The runs best and worst on ``column`` (ties: all of them); none when every run scores the same."""
    rank = _ranking(ok, column)
    finite = rank.dropna()
    if finite.nunique() < 2:
        return [], []
    return ([int(r) for r in ok["run"][rank == finite.min()]], [int(r) for r in ok["run"][rank == finite.max()]])


def key_columns(metrics: Sequence[str]) -> list[str]:
    """The metric columns of the comparison: those of :data:`KEY_METRICS`, in summary order."""
    return [c for c in metrics if c.rsplit(".", 1)[1] in KEY_METRICS]


def distinct_values(column: pd.Series) -> str:
    """The distinct values of a swept axis, all of them if few, else their count and range."""
    distinct = list(dict.fromkeys(column.tolist()))
    if len(distinct) <= 8 or not pd.api.types.is_numeric_dtype(column):
        return ", ".join(value(v) for v in distinct)
    return f"{len(distinct)} values from {value(min(distinct))} to {value(max(distinct))}"
