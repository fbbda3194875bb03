"""The ``[checks]`` of a finished results folder: the reference read before the runs, the verdicts after, JUnit XML.

The JUnit file is the format GitLab (``artifacts:reports:junit``) and Jenkins (the JUnit
plugin) read: ``<testsuites>`` holding one ``<testsuite name tests failures errors skipped
time>`` per file, one ``<testcase classname name time>`` per run and check, and a
``<failure message type>`` in each failed one whose message gives the measured value and the
bound. Written with the standard library's ElementTree (a document of three element kinds
needs no XML package).
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from ..errors import ConfigError
from ..plan.checks import CheckResult, Checks, checked_rows, evaluate, match_reference
from .atomic import atomic_write
from .folder import read_summary
from .schema import TUNE_RESULT

__all__ = ["folder_rows", "read_reference", "check_folder", "write_junit"]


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


def check_folder(checks: Checks, folder: Path, reference: pd.DataFrame | None = None) -> list[CheckResult]:
    """Every check on a finished results folder (see :func:`orchestrator.plan.checks.evaluate`)."""
    return evaluate(checks, folder_rows(folder), reference)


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
