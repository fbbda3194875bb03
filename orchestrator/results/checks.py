"""The ``[checks]`` of a finished results folder: the reference read before the runs, the verdicts after, JUnit XML.

The JUnit file is the format GitLab (``artifacts:reports:junit``) and Jenkins (the JUnit
plugin) read: ``<testsuites>`` holding one ``<testsuite name tests failures errors skipped
time>`` per file, one ``<testcase classname name time>`` per run and check, and a
``<failure message type>`` in each failed one whose message gives the measured value and the
bound. Written with the standard library's ElementTree (a document of three element kinds
needs no XML package).

``orchestrate`` and the Python API judge a folder through the same two steps: :func:`checking`
before the runs (the JUnit target and the reference folder, so that a bad one costs no run),
:meth:`Checking.judge` after them, giving a :class:`CheckReport`.
"""

from __future__ import annotations

import json
import os
import tomllib
import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from ..errors import ConfigError, counted
from ..paths import check_file_target
from ..plan.checks import CheckResult, Checks, checked_rows, evaluate, finished, format_table, match_reference
from ..plan.sweep import SweepPlan, parse_sweep
from ..plan.tune import TunePlan, parse_tune
from .atomic import atomic_write
from .folder import read_summary
from .schema import TUNE_RESULT


__all__ = ["folder_rows", "read_reference", "write_junit", "CheckReport", "Checking", "checking",
           "manifest_checking"]


def folder_rows(folder: Path) -> pd.DataFrame:
    """The checked rows of a finished results folder: every run of a sweep, the best candidate's scenarios of a tuning.

    Raises:
        ConfigError: not a finished results folder.
    """
    summary = read_summary(folder)
    tune_file = Path(folder) / TUNE_RESULT
    try:
        tune = json.loads(tune_file.read_text(encoding="utf-8")) if tune_file.is_file() else None
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{tune_file} is unreadable ({exc}); expected the tuning's result") from None
    return checked_rows(summary, tune)


def read_reference(checks: Checks, expected: Mapping[str, Mapping[str, Any]]) -> pd.DataFrame | None:
    """The reference folder's checked rows, matched against this file's runs; None without ``[checks.reference]``.

    Called before any run, so that a wrong reference costs nothing.

    Args:
        checks: the file's ``[checks]``.
        expected: this file's runs by label (``run 3``, ``scenario tune-0``), each with its swept values.

    Raises:
        ConfigError: no finished results folder there, or one of other runs.
    """
    reference = checks.reference
    if reference is None:
        return None
    try:
        rows = folder_rows(reference.folder)
    except ConfigError as exc:
        raise ConfigError(f"[checks.reference] folder {str(reference.folder)!r} (a finished results folder of the same "
                          f"runs, e.g. a copy of results/<name>/ from a run you trust): {exc}") from None
    match_reference(reference, rows, expected)
    return rows


def write_junit(path: Path, name: str, results: Sequence[CheckResult], folder: Path) -> Path:
    """Write ``results`` as a JUnit XML report: one test case per run and check.

    Args:
        path: the file to write.
        name: the suite's name (the sweep's).
        results: the check results.
        folder: the results folder, named in each test case's output.
    """
    failures = sum(not r.passed for r in results)
    suites = ElementTree.Element("testsuites", name=name, tests=str(len(results)), failures=str(failures),
                                 errors="0", skipped="0", time="0")
    suite = ElementTree.SubElement(suites, "testsuite", name=name, tests=str(len(results)), failures=str(failures),
                                   errors="0", skipped="0", time="0")
    for result in results:
        case = ElementTree.SubElement(suite, "testcase", classname=f"{name}.{result.run or 'all runs'}",
                                      name=result.check, time="0")
        if not result.passed:
            failure = ElementTree.SubElement(case, "failure", message=result.message, type="CheckFailed")
            failure.text = f"{result.message}\nresults folder: {folder}"
        else:
            ElementTree.SubElement(case, "system-out").text = result.message
    ElementTree.indent(suites)
    data = ElementTree.tostring(suites, encoding="utf-8", xml_declaration=True)
    atomic_write(Path(path), lambda tmp: tmp.write_bytes(data + b"\n"))
    return Path(path)


@dataclass(frozen=True, repr=False)
class CheckReport:
    """The verdicts of a file's ``[checks]`` on a finished results folder: ``orchestrate``'s table and JUnit report.

    Attributes:
        name: the sweep's (or tuning's) name, the JUnit suite's.
        folder: the results folder judged.
        results: one verdict per run and check, one per check over all runs, in file order
            (the table's; empty without ``[checks]``).
        runs: one ``run finishes`` verdict per checked run (the JUnit report's first test
            case of each run).
    """

    name: str
    folder: Path
    results: tuple[CheckResult, ...]
    runs: tuple[CheckResult, ...]

    @property
    def passed(self) -> bool:
        """Whether every checked run finished and every check holds (every JUnit test case passes)."""
        return all(result.passed for result in (*self.runs, *self.results))

    @property
    def failures(self) -> list[CheckResult]:
        """The failed verdicts: runs that did not finish, then checks that do not hold."""
        return [result for result in (*self.runs, *self.results) if not result.passed]

    def table(self) -> str:
        """The pass/fail table that ``orchestrate`` prints (one line per check, then the failures)."""
        return format_table(self.results) if self.results else "checks: none (the file has no [checks] table)"

    def __str__(self) -> str:
        return self.table()

    def __repr__(self) -> str:
        checks = list(dict.fromkeys(r.check for r in self.results))
        held = sum(all(r.passed for r in self.results if r.check == c) for c in checks)
        ran = sum(r.passed for r in self.runs)
        return (f"CheckReport({self.name!r}: {held} of {counted(len(checks), 'check')} passed, {ran} of "
                f"{counted(len(self.runs), 'run')} finished{'' if self.passed else '; FAILED'})")

    def to_frame(self) -> pd.DataFrame:
        """The verdicts as a DataFrame: ``check``, ``run``, ``passed``, ``value``, ``bound``, ``message``."""
        return pd.DataFrame([{"check": r.check, "run": r.run, "passed": r.passed, "value": r.value,
                              "bound": r.bound, "message": r.message} for r in (*self.runs, *self.results)],
                            columns=["check", "run", "passed", "value", "bound", "message"])

    def write_junit(self, path: str | os.PathLike[str]) -> Path:
        """Write the JUnit XML report (``--junit``): one test case per run and check; return its path."""
        return write_junit(Path(path), self.name, [*self.runs, *self.results], self.folder)


@dataclass(frozen=True)
class Checking:
    """A file's ``[checks]`` made ready before the runs: the reference folder's rows already read.

    Attributes:
        name: the sweep's (or tuning's) name.
        checks: the ``[checks]`` table.
        reference: the reference folder's checked rows, or None without ``[checks.reference]``.
    """

    name: str
    checks: Checks
    reference: pd.DataFrame | None = None

    def judge(self, folder: Path) -> CheckReport:
        """Every check on the finished results folder ``folder``.

        Raises:
            ConfigError: ``folder`` is not a finished results folder.
        """
        rows = folder_rows(folder)
        results = evaluate(self.checks, rows, self.reference) if self.checks else []
        return CheckReport(self.name, Path(folder), tuple(results), tuple(finished(rows)))


def _checking(path: Path, name: str, checks: Checks, runs: Mapping[str, Mapping[str, Any]]) -> Checking:
    try:
        return Checking(name, checks, read_reference(checks, runs))
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def checking(plan: SweepPlan | TunePlan, junit: str | os.PathLike[str] | None = None,
             what: str = "--junit") -> Checking:
    """Before any run: check the JUnit report's target and read the reference folder of ``[checks]``.

    Args:
        plan: the prepared sweep or tuning; a tuning's checks judge its tuning scenarios.
        junit: where the JUnit report will go, or None.
        what: the option or argument that gave ``junit``, for the messages.

    Raises:
        ConfigError: ``junit`` cannot be written, or the reference folder is missing, unfinished
            or of other runs (the message names the file).
    """
    if junit is not None:
        check_file_target(junit, what, "checks.xml")
    if isinstance(plan, TunePlan):  # a tuning: the best candidate's tuning scenarios are judged
        spec = plan.spec.sweep
        runs = {f"scenario tune-{j}": scenario.values for j, scenario in enumerate(plan.scenarios)}
    else:
        spec = plan.spec
        runs = {f"run {run.id}": run.values for run in plan.runs}
    return _checking(spec.path, spec.name, spec.checks, runs)


def manifest_checking(manifest: Mapping[str, Any]) -> Checking:
    """The ``[checks]`` of the file as last run into a results folder (its manifest's text), made ready.

    Relative paths in the file (the reference folder) are taken from the file's folder as the
    manifest names it, as when it ran.

    Raises:
        ConfigError: the file's text no longer loads, or its reference folder is missing,
            unfinished or of other runs.
    """
    path, text = Path(manifest["sweep_file"]), manifest["sweep_text"]
    try:
        data = tomllib.loads(text)
        if "tune" in data:
            tuned = parse_tune(data, path, text)
            spec, skipped = tuned.sweep, {"candidate", "scenario", *(p.key for p in tuned.tune.parameters)}
            table = [e for e in manifest["table"] if e["candidate"] == 0 and str(e["scenario"]).startswith("tune-")]
            runs = {f"scenario {e['scenario']}": e for e in table}
        else:
            spec, skipped = parse_sweep(data, path, text), set()
            runs = {f"run {e['run']}": e for e in manifest["table"]}
    except (tomllib.TOMLDecodeError, ConfigError) as exc:
        raise ConfigError(f"{path} (as recorded in the results folder's manifest): {exc}") from None
    skipped |= {"run"} | (set() if "system" in manifest.get("axes", ()) else {"system"})  # the label, unless swept
    values = {label: {k: v for k, v in entry.items() if k not in skipped} for label, entry in runs.items()}
    return _checking(path, spec.name, spec.checks, values)
