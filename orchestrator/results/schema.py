"""The names of a results folder's files and the manifest's one reader: what every reader and writer agrees on.

A leaf (standard library and :mod:`orchestrator.errors` only), so that the sweep's
preparation can recognise a results folder before anything is written
(:func:`orchestrator.study.sweep.prepare`), and the results layer, the runs, the report and
the export all name the same files.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from ..errors import ConfigError

__all__ = [
    "MANIFEST", "SUMMARY", "SUMMARY_CSV", "RUNS", "CANDIDATES", "CANDIDATES_CSV", "TUNE_RESULT", "REPORT",
    "REPORT_MARK", "PLOTS", "MAT", "LOCK", "OURS_TOP", "OURS_IN", "MANIFEST_FORMAT",
    "run_stem", "is_our_manifest", "read_manifest",
]

MANIFEST = "manifest.json"
SUMMARY = "summary.parquet"
SUMMARY_CSV = "summary.csv"
RUNS = "runs"
"""The folder of the runs' files: ``run-000012.parquet`` (time series) and ``run-000012.json`` (record)."""
CANDIDATES = "candidates.parquet"
CANDIDATES_CSV = "candidates.csv"
TUNE_RESULT = "tune.json"
REPORT = "report.html"
PLOTS = "plots"
MAT = "mat"
LOCK = ".lock"
REPORT_MARK = '<meta name="generator" content="orchestrate report">'
"""What report.html carries so that a results folder's own report is told from someone else's."""
MANIFEST_FORMAT = 1

OURS_TOP = (MANIFEST, SUMMARY, SUMMARY_CSV, CANDIDATES, CANDIDATES_CSV, TUNE_RESULT, REPORT, LOCK)
"""Everything a sweep, a tuning and the report write at the top of the folder: all that --fresh may delete there."""
OURS_IN = {RUNS: re.compile(r"run-\d{6}\.(json|parquet)"),
           PLOTS: re.compile(r"(time|metrics_vs|metrics_by|heatmap|tune)_.+\.png"),
           MAT: re.compile(r"(run-\d{6}|summary)\.mat")}
"""Per subfolder, the names of what we write into it."""


def run_stem(run: int) -> str:
    """File name stem of a run's files, e.g. ``run-000012``."""
    return f"run-{run:06d}"


def is_our_manifest(manifest: object) -> bool:
    """Whether a parsed manifest.json is one a sweep of ours wrote (format 1, a fingerprint)."""
    return isinstance(manifest, dict) and manifest.get("format") == MANIFEST_FORMAT \
        and isinstance(manifest.get("fingerprint"), str)


def read_manifest(folder: Path) -> dict[str, Any]:
    """The manifest of a results folder.

    Raises:
        ConfigError: no readable manifest.json: not a sweep's results folder.
    """
    try:
        manifest = json.loads((Path(folder) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{folder}: no readable {MANIFEST} ({exc}); expected a sweep's results folder") from None
    if not is_our_manifest(manifest):
        raise ConfigError(f"{folder}: its {MANIFEST} was not written by a sweep (expected a JSON object with format 1 "
                          f"and a fingerprint); expected a sweep's results folder")
    return manifest
