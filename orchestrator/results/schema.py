"""The results folder's format: every file name, and the manifest as a typed object with one reader and one writer.

A leaf (standard library, :mod:`orchestrator.errors` and the atomic writer), so that the
sweep's preparation can recognise a results folder before anything is written
(:func:`orchestrator.plan.sweep.prepare`), and the results layer, the runs, the report and
the export all name the same files. :class:`Manifest` is manifest.json: :func:`load_manifest`
reads it, :func:`write_manifest` writes it; :func:`read_manifest` is the same reading as
the JSON object (what the Python API shows as ``Results.manifest``).
"""

from __future__ import annotations

import dataclasses
import json
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .atomic import atomic_write

__all__ = [
    "MANIFEST", "SUMMARY", "SUMMARY_CSV", "RUNS", "CANDIDATES", "CANDIDATES_CSV", "TUNE_RESULT", "REPORT",
    "REPORT_MARK", "PLOTS", "MAT", "LOCK", "OURS_TOP", "OURS_IN", "MANIFEST_FORMAT",
    "run_stem", "is_our_manifest", "ManifestError", "Manifest", "load_manifest", "read_manifest", "write_manifest",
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


class ManifestError(ConfigError):
    """A manifest.json that a sweep of ours wrote (format 1, a fingerprint) with a field of the wrong shape."""


def _strings(value: object) -> bool:
    return isinstance(value, list) and all(isinstance(item, str) for item in value)


def _tables(*keys: str) -> Any:
    """A list of JSON objects, each with ``keys`` (``run`` an integer, the others strings)."""
    def check(value: object) -> bool:
        return isinstance(value, list) and all(
            isinstance(item, dict) and all(isinstance(item.get(key), int if key == "run" else str) for key in keys)
            for item in value)
    return check


def _optional(kind: type) -> Any:
    return lambda value: value is None or (isinstance(value, kind) and not isinstance(value, bool))


_FIELDS: dict[str, tuple[Any, str]] = {
    # field: (check, what it must be, for the message); types as the writer makes them (Manifest)
    **{name: (lambda value: isinstance(value, str), "a string")
       for name in ("name", "description", "fingerprint", "sweep_file", "sweep_text", "mode", "status")},
    "samples": (_optional(int), "an integer or null"),
    "seed": (_optional(int), "an integer or null"),
    "started": (_optional(str), "a string or null"),
    "finished": (_optional(str), "a string or null"),
    **{name: (_strings, "a list of strings") for name in ("axes", "record", "metric_columns")},
    "metrics": (_tables("signal"), "a list of objects, each with a signal"),
    "table": (_tables("run", "system"), "a list of objects, each with an integer run and a system"),
    "sessions": (_tables(), "a list of objects"),
    **{name: (lambda value: isinstance(value, dict), "an object") for name in ("fixed_parameters", "systems", "versions")},
    "fmus": (lambda value: isinstance(value, dict) and all(isinstance(v, str) for v in value.values()),
             "an object of FMU path -> sha256"),
    "counts": (lambda value: isinstance(value, dict) and all(
        isinstance(value.get(key), int) for key in ("ok", "failed", "missing")),
               "an object with integer ok, failed and missing"),
    "tune": (_optional(dict), "an object"),
}


def _check_fields(manifest: dict[str, Any], path: Path) -> None:
    """Refuse a manifest whose fields have not the shape the writer gives them, naming the first such field."""
    for name, (check, expected) in _FIELDS.items():
        if name in manifest and not check(manifest[name]):
            value = manifest[name]
            shown = repr(value) if len(repr(value)) <= 60 else f"{repr(value)[:57]}..."
            raise ManifestError(f"{path} is damaged: its field {name!r} is {type(value).__name__} {shown}; expected "
                                f"{expected} (run the sweep again with --fresh to start over)")


def read_manifest(folder: Path) -> dict[str, Any]:
    """The manifest of a results folder, every field checked for the shape the writer gives it.

    Raises:
        ConfigError: no readable manifest.json: not a sweep's results folder.
        ManifestError: a manifest of ours (a ConfigError) with a damaged field, named.
    """
    try:
        manifest = json.loads((Path(folder) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{folder}: no readable {MANIFEST} ({exc}); expected a sweep's results folder") from None
    if not is_our_manifest(manifest):
        raise ConfigError(f"{folder}: its {MANIFEST} was not written by a sweep (expected a JSON object with format 1 "
                          f"and a fingerprint); expected a sweep's results folder")
    _check_fields(manifest, Path(folder) / MANIFEST)
    return manifest


@dataclass(frozen=True, kw_only=True)
class Manifest:
    """manifest.json: the sweep (or tuning) as run. Fields in the order the file has them.

    Attributes:
        format: the manifest format, :data:`MANIFEST_FORMAT`.
        name, description: the sweep's.
        fingerprint: sha256 of everything that determines the results (a resume needs the same).
        sweep_file, sweep_text: the file, and its text as run.
        mode, samples, seed: the expansion (a tuning: ``"tune"``, None, its seed).
        axes: the summary's value columns.
        fixed_parameters: ``[parameters]``, as written.
        record: what every run records.
        metrics: per ``[metrics]`` entry, ``signal``, ``target``, ``band``, ``effort``.
        metric_columns: the summary's metric columns.
        table: per run, ``run``, ``system`` and its values.
        systems: per label, :func:`orchestrator.system.serial.system_description`.
        fmus: FMU path -> sha256.
        versions: Python, platform and package versions.
        started, finished: the first session's start, the finishing session's end (None until then).
        sessions: per session, ``started``, ``finished``, ``executor``.
        status: ``running``, ``complete``, ``incomplete`` or ``interrupted``.
        counts: finished runs by status (``ok``, ``failed``) and ``missing``.
        tune: a tuning's settings, defaults and scenarios; None for a sweep (and absent from the file).
        units: the unit of every variable of the systems that declares one, by ``instance.variable``
            (where systems differ, the first system's), read from the FMUs when the sweep runs so
            that the report needs no FMU; None in a folder written before units were recorded.
    """

    format: int = MANIFEST_FORMAT
    name: str = ""
    description: str = ""
    fingerprint: str = ""
    sweep_file: str = "FILE"
    sweep_text: str = ""
    mode: str = ""
    samples: int | None = None
    seed: int | None = None
    axes: list[str] = field(default_factory=list)
    fixed_parameters: dict[str, Any] = field(default_factory=dict)
    record: list[str] = field(default_factory=list)
    metrics: list[dict[str, Any]] = field(default_factory=list)
    metric_columns: list[str] = field(default_factory=list)
    table: list[dict[str, Any]] = field(default_factory=list)
    systems: dict[str, dict[str, Any]] = field(default_factory=dict)
    fmus: dict[str, str] = field(default_factory=dict)
    versions: dict[str, str] = field(default_factory=dict)
    started: str | None = None
    finished: str | None = None
    sessions: list[dict[str, Any]] = field(default_factory=list)
    status: str = ""
    counts: dict[str, int] = field(default_factory=dict)
    tune: dict[str, Any] | None = None
    units: dict[str, str] | None = None

    @property
    def is_tuning(self) -> bool:
        """Whether a tuning wrote the folder."""
        return self.tune is not None

    def to_json(self) -> dict[str, Any]:
        """The JSON object of manifest.json (``tune`` only for a tuning)."""
        data = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        if self.tune is None:
            del data["tune"]
        return data

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Manifest:
        """The manifest of a parsed manifest.json (keys it lacks take their defaults)."""
        known = {f.name for f in dataclasses.fields(cls)}
        return cls(**{key: value for key, value in data.items() if key in known})


def load_manifest(folder: Path) -> Manifest:
    """The manifest of a results folder, typed.

    Raises:
        ConfigError: no readable manifest.json: not a sweep's results folder.
    """
    return Manifest.from_json(read_manifest(folder))


def write_manifest(folder: Path, manifest: Manifest) -> None:
    """Write ``folder``'s manifest.json (atomically: the old one or the new one, never half).

    Raises:
        OutputError: it could not be written.
    """
    text = json.dumps(manifest.to_json(), indent=1)
    atomic_write(Path(folder) / MANIFEST, lambda tmp: tmp.write_text(text, encoding="utf-8"))
