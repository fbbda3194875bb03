"""Assertions on a finished results folder, for pytest users: the ``[checks]`` of a sweep file, in Python.

Each is a thin layer over the metrics the summary and the report use
(:mod:`orchestrator.plan.metrics`), judged per run like a ``[checks]`` bound, and raises
``AssertionError`` listing every run that fails it, each with the measured value, the bound
and the run's swept values::

    from orchestrator import read_sweep
    from orchestrator.testing import assert_settles, assert_bounded, assert_close_to

    results = read_sweep("sweeps/my_plant.toml").run(workers=2)
    assert_settles(results, "plant.theta", within=6.0)
    assert_bounded(results, "controller.F", 80.0)
    assert_close_to(results, "reference/my_plant", rtol=0.05)

A metric column of the summary (``[metrics]``) is used as it is; given ``band`` (or for a
signal without an effort column), the metric is computed from the run's recorded time series
with the same functions. Failed runs fail every assertion.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from os import PathLike
from pathlib import Path

import pandas as pd

from .api import Results
from .results.checks import folder_rows
from .plan.checks import Bound, CheckResult, Checks, Reference, evaluate, match_reference, plain as _plain
from .plan.metrics import TRACKING, effort_metrics, tracking_metrics

__all__ = ["assert_settles", "assert_tracks", "assert_bounded", "assert_close_to"]

Folder = Results | str | PathLike[str]


def _results(results: Folder) -> Results:
    return results if isinstance(results, Results) else Results(results)


def _rows(results: Results, runs: Iterable[int] | None) -> pd.DataFrame:
    rows = folder_rows(results.folder)
    if runs is None:
        return rows
    wanted = [f"run {run}" for run in runs]
    unknown = [label for label in wanted if label not in rows.index]
    if unknown:
        raise ValueError(f"{results.folder} has no {', '.join(unknown)}; expected runs among "
                         f"{', '.join(rows.index[:5])}{', ...' if len(rows) > 5 else ''}")
    return rows.loc[wanted]


def _axes(rows: pd.DataFrame) -> list[str]:
    """The swept columns: the summary holds run, the axes, status, error, wall_time, then the metrics."""
    columns = list(rows.columns)
    return columns[1:columns.index("status")]


def _metric_columns(rows: pd.DataFrame) -> list[str]:
    columns = list(rows.columns)
    return columns[columns.index("wall_time") + 1:]


def _values(rows: pd.DataFrame, label: str) -> str:
    values = ", ".join(f"{c} = {_plain(rows.at[label, c])!r}" for c in _axes(rows))
    return f" ({values})" if values else ""


def _fail(results: Results, rows: pd.DataFrame, checked: Sequence[CheckResult], what: str) -> None:
    failed = [r for r in checked if not r.passed]
    if failed:
        lines = [f"{r.message}{_values(rows, r.run) if r.run in rows.index else ''}" for r in failed]
        raise AssertionError(f"{what}: {len(failed)} of {len(checked)} runs of {results.folder} fail:\n  "
                             + "\n  ".join(lines))


def _with_column(results: Results, rows: pd.DataFrame, column: str, compute: Callable | None) -> pd.DataFrame:
    """``rows`` with ``column``: the summary's when present, else ``compute(time, series)`` per ok run."""
    if column in rows.columns and compute is None:
        return rows
    rows = rows.copy()
    values = []
    signal = column.rsplit(".", 1)[0]
    for label in rows.index:
        if rows.at[label, "status"] != "ok":
            values.append(math.nan)
            continue
        series = results.run(int(rows.at[label, "run"]))
        if signal not in series.columns:
            raise ValueError(f"{signal} is not recorded in {results.folder}; expected one of "
                             f"{', '.join(c for c in series.columns if c != 'time')}")
        values.append(compute(series["time"].to_numpy(), series[signal].to_numpy()))
    rows[column] = values
    return rows


def _bounded(results: Results, rows: pd.DataFrame, bound: Bound, what: str) -> None:
    _fail(results, rows, evaluate(Checks((bound,)), rows), what)


def assert_settles(results: Folder, signal: str, within: float, *, band: float | None = None, target: float = 0.0,
                   hold: float = 0.0, runs: Iterable[int] | None = None) -> None:
    """Every run's ``signal`` settles within ``within`` seconds (the ``settling_time`` metric).

    Args:
        results: a results folder (or :class:`~orchestrator.api.Results`).
        signal: ``instance.variable``.
        within: the latest allowed settling time [s].
        band: the settling band's half-width; None uses the summary's ``<signal>.settling_time``
            (the band of the file's ``[metrics]``).
        target: the value to settle to (with ``band``).
        hold: the least time [s] inside the band at the end (with ``band``).
        runs: the run ids to check (default: all).

    Raises:
        AssertionError: a run that failed, did not settle, or settled later; each named.
    """
    found = _results(results)
    column = f"{signal}.settling_time"
    compute = None if band is None else \
        lambda t, y: tracking_metrics(t, y, target, band, hold)["settling_time"]
    rows = _with_column(found, _need(found, _rows(found, runs), column, compute), column, compute)
    _bounded(found, rows, Bound(column, max=float(within)), f"{signal} settles within {within:g} s")


def assert_tracks(results: Folder, signal: str, max: float, *, metric: str = "iae",  # noqa: A002 - the bound's name
                  target: float = 0.0, band: float | None = None, runs: Iterable[int] | None = None) -> None:
    """Every run's tracking ``metric`` of ``signal`` (``iae``, ``ise``, ``itae``, ``overshoot``, |final_error|) <= max.

    Args:
        results: a results folder (or :class:`~orchestrator.api.Results`).
        signal: ``instance.variable``.
        max: the largest allowed value (``final_error`` by its magnitude).
        metric: one of the tracking metrics of :mod:`orchestrator.plan.metrics`.
        target: the reference value, with ``band`` (computed from the time series).
        band: with it, the metric is computed from the recorded series against ``target``;
            without it the summary's column is used.
        runs: the run ids to check (default: all).

    Raises:
        AssertionError: a run that failed or tracks worse; each named.
        ValueError: an unknown metric.
    """
    if metric not in TRACKING or metric == "settling_time":
        raise ValueError(f"metric: expected one of {', '.join(m for m in TRACKING if m != 'settling_time')} "
                         f"(settling times: assert_settles), received {metric!r}")
    found = _results(results)
    column = f"{signal}.{metric}"
    compute = None if band is None else lambda t, y: abs(tracking_metrics(t, y, target, band)[metric])
    rows = _with_column(found, _need(found, _rows(found, runs), column, compute), column, compute)
    if metric == "final_error":
        rows = rows.copy()
        rows[column] = rows[column].abs()
    _bounded(found, rows, Bound(column, max=float(max)), f"{signal} {metric} <= {max:g}")


def assert_bounded(results: Folder, signal: str, max: float, *,  # noqa: A002 - the bound's name
                   runs: Iterable[int] | None = None) -> None:
    """Every run's peak |``signal``| <= ``max`` (the ``peak`` metric; from the time series without an effort column).

    Raises:
        AssertionError: a run that failed or exceeds the bound; each named.
    """
    found = _results(results)
    column = f"{signal}.peak"
    rows = _rows(found, runs)
    compute = None if column in rows.columns else lambda t, y: effort_metrics(t, y)["peak"]
    rows = _with_column(found, rows, column, compute)
    _bounded(found, rows, Bound(column, max=float(max)), f"|{signal}| <= {max:g}")


def assert_close_to(results: Folder, reference_folder: str | PathLike[str], *, rtol: float = 0.05,
                    atol: float = 0.0, metrics: Sequence[str] | None = None) -> None:
    """No metric of any run worse than in ``reference_folder`` by more than ``rtol`` (relative) + ``atol``.

    The ``[checks.reference]`` comparison: |value| <= |reference| (1 + rtol) + atol for every
    metric column (or those of ``metrics``), run by run; a NaN reference is compared with nothing.

    Raises:
        AssertionError: a run with a worse metric; each run named with every such metric.
        ConfigError: the reference is not a finished results folder of the same runs.
    """
    found = _results(results)
    rows = folder_rows(found.folder)
    old = folder_rows(Path(reference_folder))
    columns = tuple(metrics) if metrics is not None else tuple(c for c in _metric_columns(rows) if c in old.columns)
    reference = Reference(Path(reference_folder), rtol, atol, columns)
    match_reference(reference, old, {label: {c: rows.at[label, c] for c in _axes(rows)} for label in rows.index})
    _fail(found, rows, evaluate(Checks((), reference), rows, old), f"close to {reference_folder}")


def _need(results: Results, rows: pd.DataFrame, column: str, compute: Callable | None) -> pd.DataFrame:
    if compute is None and column not in rows.columns:
        raise ValueError(f"{results.folder} has no column {column}; give band= (the metric is then computed from "
                         f"the recorded series) or add the signal to the file's [metrics]")
    return rows
