"""The ``[checks]`` table of sweep and tune files: pass/fail bounds on metric columns.

A check is a bound on one metric column of the summary (``<instance.variable>.<metric>``, as
``[metrics]`` makes them), on every run (``over = "each"``, the default) or on a statistic of
all runs (``over = "max"``, ``"min"``, ``"mean"``, ``"median"``)::

    [checks]
    "plant.theta.settling_time" = { max = 6.0 }
    "controller.F.peak" = { max = 80.0 }
    "plant.theta.iae" = { max = 0.5, over = "mean" }

    [checks.reference]                 # a results folder of the same runs
    folder = "reference/cart_pendulum"
    rtol = 0.05                        # no metric worse by more than 5 %

Every metric here is better smaller (``final_error`` by its magnitude), so "worse" means
|value| > |reference| * (1 + rtol) + atol. A run that failed, or a NaN metric (a signal that
did not settle), fails every per-run check on it; a NaN reference value is compared with
nothing. Which rows are checked: every run of a sweep; the best candidate's tuning scenarios
of a tuning. The checks change no result, so adding or editing them resumes a results folder.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import ConfigError, counted, unknown_name
from ..tables import as_table, build, check_keys, typed

__all__ = ["OVER", "CHECK_FAILED", "Bound", "Reference", "Checks", "CheckResult", "parse_checks", "checked_rows",
           "match_reference", "finished", "evaluate", "plain", "format_table"]

OVER = ("each", "max", "min", "mean", "median")
CHECK_FAILED = 3
"""The exit status of ``orchestrate`` when every run finished but a check failed."""
_REFERENCE = "reference"


def _number(value: float) -> str:
    return "NaN" if math.isnan(value) else f"{value:.4g}"


@dataclass(frozen=True)
class Bound:
    """A bound on one metric column.

    Attributes:
        metric: the column, ``<instance.variable>.<metric>``.
        max: the largest allowed value, or None.
        min: the smallest allowed value, or None.
        over: ``each`` (every run must hold it) or the statistic of all runs that must
            (``max``, ``min``, ``mean``, ``median``; NaN if a run failed or a value is NaN).
    """

    metric: str
    max: float | None = None
    min: float | None = None
    over: str = "each"

    def __post_init__(self) -> None:
        if self.max is None and self.min is None:
            raise ConfigError("expected max = <limit> and/or min = <limit>, received neither")
        if self.max is not None and self.min is not None and not self.min <= self.max:
            raise ConfigError(f"expected min <= max, received min = {self.min!r}, max = {self.max!r}")
        if self.over not in OVER:
            raise unknown_name("over", str(self.over), OVER)

    @property
    def label(self) -> str:
        """The check as the table and the JUnit report name it."""
        subject = self.metric if self.over == "each" else f"{self.over} of {self.metric} over all runs"
        return f"{subject} {self.bound}"

    @property
    def bound(self) -> str:
        """The bound as text: ``<= 6``, ``>= 0.1``, ``in [0.1, 6]``."""
        if self.min is not None and self.max is not None:
            return f"in [{self.min:g}, {self.max:g}]"
        return f"<= {self.max:g}" if self.max is not None else f">= {self.min:g}"

    def holds(self, value: float) -> bool:
        """Whether ``value`` is within the bound (NaN never is)."""
        return not math.isnan(value) and (self.max is None or value <= self.max) and \
            (self.min is None or value >= self.min)


@dataclass(frozen=True)
class Reference:
    """The ``[checks.reference]`` table: no metric worse than in a reference results folder.

    Attributes:
        folder: a finished results folder of the same runs (relative paths: to the file's folder).
        rtol: allowed relative worsening, >= 0 (0.05: 5 %).
        atol: allowed absolute worsening, >= 0, for values near 0.
        metrics: the compared metric columns; empty means every metric column of the file.
    """

    folder: Path
    rtol: float = 0.05
    atol: float = 0.0
    metrics: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("rtol", "atol"):
            value = getattr(self, name)
            if not (value >= 0 and math.isfinite(value)):
                raise ConfigError(f"{name}: expected a finite number >= 0, received {value!r}")

    @property
    def label(self) -> str:
        """The check as the table and the JUnit report name it."""
        slack = f"{self.rtol:.4g} relative" + (f" + {self.atol:g}" if self.atol else "")
        return f"no metric worse than {self.folder} by more than {slack}"

    def limit(self, reference: float) -> float:
        """The largest allowed magnitude against a reference value."""
        return abs(reference) * (1.0 + self.rtol) + self.atol


@dataclass(frozen=True)
class Checks:
    """The ``[checks]`` table.

    Attributes:
        bounds: the bounds, in file order.
        reference: the comparison with a reference folder, or None.
    """

    bounds: tuple[Bound, ...] = ()
    reference: Reference | None = None

    def __bool__(self) -> bool:
        return bool(self.bounds) or self.reference is not None


@dataclass(frozen=True)
class CheckResult:
    """One check on one run (or on all runs).

    Attributes:
        check: the check's label.
        run: the run it is about (``run 3``, ``scenario tune-0``), or None for a check over all runs.
        passed: whether it holds.
        message: the measured value and the bound (for a failure: why it failed).
        value: the measured value (for a reference check: the worst ratio of a metric to its
            limit; NaN for ``run finishes``).
        bound: what ``value`` is held to: ``<= 6``, ``in [0.1, 6]``, ``<= 1`` for a reference
            check's ratio, ``""`` for ``run finishes``.
    """

    check: str
    run: str | None
    passed: bool
    message: str
    value: float
    bound: str = ""


def parse_checks(value: object, columns: Sequence[str], base: Path) -> Checks:
    """Build :class:`Checks` from the ``[checks]`` table; ``columns`` are the file's metric columns.

    Raises:
        ConfigError: an unknown key or metric column (with the closest names), a wrong type
            or an inconsistent bound, with its place.
    """
    table = dict(as_table(value, "[checks]"))
    reference = None
    if _REFERENCE in table:
        where = "[checks.reference]"
        entry = dict(as_table(table.pop(_REFERENCE), where))
        check_keys(entry, ("folder", "rtol", "atol", "metrics"), f"in {where}")
        if "folder" not in entry:
            raise ConfigError(f"{where}: folder is missing: expected folder = \"<a results folder of the same runs>\"")
        folder = base / typed(entry.pop("folder"), str, f"{where} folder")
        metrics = typed(entry.pop("metrics", []), tuple[str, ...], f"{where} metrics")
        for metric in metrics:
            _known(metric, columns, f"{where} metrics")
        reference = build(Reference, entry, where, folder=folder, metrics=metrics or tuple(columns))
    bounds = []
    for metric, entry in table.items():
        where = f"[checks] {metric!r}"
        _known(metric, columns, "[checks]")
        bounds.append(build(Bound, as_table(entry, f"{where} (expected e.g. {{ max = 6.0 }})"), where, metric=metric))
    return Checks(tuple(bounds), reference)


def _known(name: str, columns: Sequence[str], where: str) -> None:
    if name not in columns:
        error = unknown_name("metric column", name, columns, f"in {where}")
        raise ConfigError(f"{error} (the [metrics] table makes the columns '<instance.variable>.<metric>'"
                          f"{'' if columns else '; this file has no [metrics] table'})")


def checked_rows(summary: pd.DataFrame, tune: Mapping[str, Any] | None = None) -> pd.DataFrame:
    """The summary rows that the checks judge, indexed by their label (``run 3``, ``scenario tune-0``).

    Args:
        summary: a summary table (``orchestrate`` writes one per results folder).
        tune: a tuning's result (``tune.json``): then the best candidate's tuning scenarios.
    """
    if tune is None:
        return summary.set_index(summary["run"].map(lambda run: f"run {run}"))
    rows = summary[(summary["candidate"] == tune["best"]["candidate"]) & summary["scenario"].str.startswith("tune-")]
    return rows.set_index(rows["scenario"].map(lambda scenario: f"scenario {scenario}"))


def match_reference(reference: Reference, rows: pd.DataFrame, expected: Mapping[str, Mapping[str, Any]]) -> None:
    """Check a reference folder's checked rows against the runs of this file (before any run).

    Args:
        reference: the ``[checks.reference]`` table.
        rows: the reference folder's checked rows (see :func:`checked_rows`).
        expected: this file's runs by label, each with the swept values that must match.

    Raises:
        ConfigError: other runs, other swept values, or a compared column missing.
    """
    where = f"[checks.reference] folder {str(reference.folder)!r}"
    if list(rows.index) != list(expected):
        raise ConfigError(f"{where} holds {len(rows)} checked runs ({', '.join(list(rows.index)[:3])}...), this file "
                          f"{len(expected)}; expected a results folder of the same runs")
    for label, values in expected.items():
        for key, value in values.items():
            if key in rows.columns and (held := plain(rows.at[label, key])) != value:
                raise ConfigError(f"{where}: {label} has {key} = {held!r}, this file {value!r}; "
                                  f"expected a results folder of the same runs")
    missing = [m for m in reference.metrics if m not in rows.columns]
    if missing:
        raise ConfigError(f"{where} has no column {', '.join(missing)}; expected a results folder with the same "
                          f"[metrics] (or list the compared ones in metrics = [...])")


def plain(value: Any) -> Any:
    """A table cell as the Python scalar it holds (numpy's scalars print as np.float64(...))."""
    return value.item() if isinstance(value, np.generic) else value


def _value(rows: pd.DataFrame, label: str, metric: str) -> float:
    return float(rows.at[label, metric]) if rows.at[label, "status"] == "ok" else math.nan


def _why(rows: pd.DataFrame, label: str, metric: str) -> str:
    if rows.at[label, "status"] != "ok":
        return f"the run failed: {rows.at[label, 'error']}"
    return f"{metric} = NaN (e.g. a signal that did not settle)"


def finished(rows: pd.DataFrame) -> list[CheckResult]:
    """One result per run: whether it finished (the JUnit report's first test case of each run)."""
    return [CheckResult("run finishes", label, rows.at[label, "status"] == "ok",
                        f"{label}: " + ("finished" if rows.at[label, "status"] == "ok"
                                        else f"the run failed: {rows.at[label, 'error']}"), math.nan)
            for label in rows.index]


def _statistic(values: np.ndarray, over: str) -> float:
    return float({"max": np.max, "min": np.min, "mean": np.mean, "median": np.median}[over](values)) \
        if len(values) else math.nan


def evaluate(checks: Checks, rows: pd.DataFrame, reference: pd.DataFrame | None = None) -> list[CheckResult]:
    """Every check on ``rows`` (see :func:`checked_rows`): one result per run and check, one per check over all runs.

    Args:
        checks: the ``[checks]`` table.
        rows: the checked summary rows, by label.
        reference: the reference's checked rows (see :func:`match_reference`), when
            ``checks.reference`` is given.
    """
    results = []
    for bound in checks.bounds:
        if bound.over != "each":
            values = np.array([_value(rows, label, bound.metric) for label in rows.index])
            value = _statistic(values, bound.over)
            passed = bound.holds(value)
            message = f"{bound.over} of {bound.metric} over {len(values)} runs = {_number(value)}, expected " \
                      f"{bound.bound}" + ("" if passed or not math.isnan(value) else
                                          " (NaN: a run failed or did not settle)")
            results.append(CheckResult(bound.label, None, passed, message, value, bound.bound))
            continue
        for label in rows.index:
            value = _value(rows, label, bound.metric)
            passed = bound.holds(value)
            measured = _why(rows, label, bound.metric) if math.isnan(value) else f"{bound.metric} = {_number(value)}"
            results.append(CheckResult(bound.label, label, passed, f"{label}: {measured}, expected {bound.bound}",
                                       value, bound.bound))
    if checks.reference is not None and reference is not None:
        results += _compare(checks.reference, rows, reference)
    return results


def _compare(reference: Reference, rows: pd.DataFrame, old: pd.DataFrame) -> list[CheckResult]:
    results = []
    for label in rows.index:
        worse, worst = [], 0.0
        for metric in reference.metrics:
            was = float(old.at[label, metric]) if old.at[label, "status"] == "ok" else math.nan
            if math.isnan(was):
                continue  # nothing to compare with
            now = _value(rows, label, metric)
            limit = reference.limit(was)
            if math.isnan(now):
                worse.append(f"{_why(rows, label, metric)} (reference {_number(was)})")
                worst = math.inf
                continue
            ratio = abs(now) / limit if limit > 0 else (math.inf if abs(now) > 0 else 0.0)
            worst = max(worst, ratio)
            if abs(now) > limit:
                worse.append(f"{metric} = {_number(now)}, reference {_number(was)}: expected |value| <= "
                             f"{_number(limit)} ({(abs(now) / abs(was) - 1) * 100 if was else math.inf:+.3g} %)")
        message = f"{label}: " + ("; ".join(worse) if worse else
                                  f"{len(reference.metrics)} metrics within {reference.rtol:.4g} relative of the "
                                  f"reference")
        results.append(CheckResult(reference.label, label, not worse, message, worst, "<= 1"))
    return results


def format_table(results: Sequence[CheckResult], shown: int = 20) -> str:
    """The pass/fail table ``orchestrate`` prints: one line per check, then the failures (at most ``shown``)."""
    checks = list(dict.fromkeys(r.check for r in results))
    lines = []
    width = max(len(c) for c in checks)
    failed = [r for r in results if not r.passed]
    passed_checks = sum(all(r.passed for r in results if r.check == c) for c in checks)
    lines.append(f"checks: {passed_checks} of {len(checks)} passed"
                 + (f" ({counted(len(failed), 'failed result')})" if failed else ""))
    for check in checks:
        mine = [r for r in results if r.check == check]
        bad = sum(not r.passed for r in mine)
        if mine[0].run is None:
            verdict = "FAIL" if bad else "pass"
            detail = mine[0].message
        else:
            verdict = f"FAIL {bad} of {len(mine)} runs" if bad else f"pass {len(mine)} runs"
            detail = "" if not bad else "first: " + next(r.run for r in mine if not r.passed)
        lines.append(f"  {check:<{width}}  {verdict}" + (f"  ({detail})" if detail else ""))
    for result in failed[:shown]:
        lines.append(f"  failed: {result.message}")
    if len(failed) > shown:
        lines.append(f"  ... and {len(failed) - shown} more failures (all of them in --junit FILE.xml)")
    return "\n".join(lines)
