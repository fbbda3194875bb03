"""The results folder of a sweep: per-run files, summary, manifest, lock and resume.

Layout of ``results/<name>/`` (the names: :mod:`.schema`)::

    manifest.json            the sweep as run: file text, expanded table, systems, FMU sha256,
                             versions, seed, sessions with start/end times, counts, status
    summary.parquet          one row per run (written when every run is finished)
    summary.csv              the same table as CSV
    runs/run-000012.parquet  time series of run 12: ``time`` and every recorded signal
    runs/run-000012.json     run 12's record: status, error, wall time, metrics
    .lock                    held (flock) by the sweep writing into the folder
    candidates.*, tune.json  a tuning's own tables (written by :mod:`orchestrator.execution.tune`)

Every file is written under a temporary name, flushed to disk and renamed, so a kill leaves
either the old file or the new one, never half of one. A run's record is written after its
time series and is what marks the run finished: a re-run of the sweep (same fingerprint)
keeps every run with a valid record and runs only the others, so each run is present
exactly once. The manifest's counts, written when a session ends (also by Ctrl-C), are
read from the same records, so they always agree with what a re-run keeps. A tuning does
not know its runs in advance: it adds them as its search asks for them
(:meth:`ResultsFolder.extend`), in an order that its seed fixes, so a re-run finds the same
runs under the same ids. Folders are only ever created below the results folder, under
names made here from run ids.

Length: the lock, the records, the manifest's counts and resume are one protocol (what marks
a run finished, read back the same way on resume and at a session's end); the names and the
manifest's format are apart in :mod:`.schema`.
"""

from __future__ import annotations

import contextlib
import datetime
import fcntl
import json
import math
import os
import platform
import re
from collections.abc import Mapping, Sequence
from dataclasses import replace
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import ConfigError, OutputError
from ..plan.metrics import metric_columns, score
from ..plan.sweep import Run, SweepPlan
from ..system.check import system_units
from ..system.serial import system_description
from .outcome import Outcome
from .schema import (
    CANDIDATES,
    LOCK,
    MANIFEST,
    Manifest,
    OURS_IN,
    OURS_TOP,
    REPORT_MARK,
    RUNS,
    SUMMARY,
    SUMMARY_CSV,
    TUNE_RESULT,
    ManifestError,
    load_manifest,
    run_stem,
    write_manifest,
)
from .atomic import TEMP as _TEMP
from .atomic import atomic_write

__all__ = [
    "check_folder",
    "check_intact",
    "ResultsFolder",
    "read_summary",
    "read_run",
]

# How a report written before REPORT_MARK began and went on: ours too, for --fresh.
_EARLIER_REPORT = (b'<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>',
                   b"</title><style>body{font-family:sans-serif;margin:2em} img{max-width:100%;display:block;")
_TEMPORARY = re.compile(rf"\..+{re.escape(_TEMP)}\d+-\d+")
_SHOWN = 5  # foreign entries named in a message
_PACKAGES = ("nstsmc-cosim", "numpy", "scipy", "fmpy", "pythonfmu", "pandas", "pyarrow", "dask", "distributed")


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="milliseconds")


def _write_json(path: Path, data: Any) -> None:
    atomic_write(path, lambda tmp: tmp.write_text(json.dumps(data, indent=1), encoding="utf-8"))


def read_summary(folder: Path) -> pd.DataFrame:
    """The summary table of a finished sweep.

    Raises:
        ConfigError: the sweep has not finished (no summary yet), or the summary is damaged.
    """
    path = Path(folder) / SUMMARY
    if not path.is_file():
        raise ConfigError(f"{folder}: no {SUMMARY} yet; expected a finished sweep (run it, or run it again to "
                          f"finish it)")
    try:
        return pd.read_parquet(path)
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise ConfigError(f"{path} is damaged ({exc}); expected an intact summary: run the sweep again to "
                          f"rewrite it") from None


def _unreadable(path: Path) -> str:
    """Why the Parquet file ``path`` cannot be read ('' if it can): its footer says whether it is whole."""
    try:
        pq.read_metadata(path)
    except FileNotFoundError:
        return "missing"
    except (OSError, ValueError, pa.ArrowException) as exc:
        return f"unreadable: {exc}"
    return ""


def _unreadable_json(path: Path) -> str:
    """Why the JSON file ``path`` cannot be read ('' if it can)."""
    try:
        json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return "missing"
    except (OSError, ValueError) as exc:
        return f"unreadable: {exc}"
    return ""


def check_intact(folder: Path) -> Manifest:
    """The manifest of a results folder whose files all read back, for the report and the export.

    A finished sweep (one with a summary) must have every run's record and time series (and
    a finished tuning its candidates and result); an unfinished one those of its finished runs
    (a record without its time series is damaged).

    Raises:
        ConfigError: no manifest of a sweep, or damaged files: the message names them, says
            what is intact and how to repair the folder.
    """
    folder = Path(folder)
    manifest = load_manifest(folder)
    finished = (folder / SUMMARY).is_file()
    checks = [(SUMMARY, _unreadable)] if finished else []
    if finished and manifest.is_tuning:
        checks += [(CANDIDATES, _unreadable), (TUNE_RESULT, _unreadable_json)]
    damaged = {name: why for name, check in checks if (why := check(folder / name))}
    table = manifest.table
    intact = 0
    for entry in table:
        stem = f"{RUNS}/{run_stem(entry['run'])}"
        record = folder / f"{stem}.json"
        if not finished and not record.exists():
            continue  # not run yet
        if why := _unreadable_json(record):
            damaged[f"{stem}.json"] = why
            continue
        if why := _unreadable(folder / f"{stem}.parquet"):
            damaged[f"{stem}.parquet"] = why
            continue
        intact += 1
    if damaged:
        (first, why), *rest = damaged.items()
        more = f" and {len(rest)} more damaged file{'s' if len(rest) > 1 else ''}" if rest else ""
        summary = "".join(f", {name}" for name, _ in checks if name not in damaged)
        command = "orchestrate tune" if manifest.is_tuning else "orchestrate"
        raise ConfigError(f"results folder {folder} is damaged: {first} is {why}{more}; intact: {MANIFEST}{summary} "
                          f"and {intact} of {len(table)} runs (record and time series); expected intact files: run "
                          f"{command} {manifest.sweep_file} --out {folder} again to redo the damaged "
                          f"runs and rewrite the summary")
    return manifest


def read_run(folder: Path, run: int) -> pd.DataFrame:
    """The time series of one run: ``time`` and every recorded signal."""
    return pd.read_parquet(Path(folder) / RUNS / f"{run_stem(run)}.parquet")


def _our_manifest(folder: Path, damaged: bool = False) -> Manifest | None:
    """The folder's manifest if a sweep of ours wrote it (format 1, a fingerprint), else None.

    A manifest of ours with a damaged field raises :class:`ManifestError`, unless ``damaged``
    (--fresh, which replaces it): then it is an empty Manifest.
    """
    try:
        return load_manifest(folder)
    except ManifestError:
        if damaged:
            return Manifest()
        raise
    except ConfigError:
        return None


def _is_ours(path: Path, pattern: re.Pattern[str] | None) -> bool:
    if path.is_symlink() or not path.is_file():
        return False
    if _TEMPORARY.fullmatch(path.name):
        return True
    if pattern is not None:
        return pattern.fullmatch(path.name) is not None
    if path.name == "report.html":
        with open(path, "rb") as handle:
            head = handle.read(4096)
        start, style = _EARLIER_REPORT
        return REPORT_MARK.encode() in head or (head.startswith(start) and style in head)
    return path.name in OURS_TOP


def _entries(folder: Path) -> list[tuple[Path, bool]]:
    """Every entry of a results folder, files inside our subfolders included, with whether we wrote it."""
    found = []
    for entry in sorted(folder.iterdir()):
        pattern = OURS_IN.get(entry.name)
        if pattern is not None and entry.is_dir() and not entry.is_symlink():
            found += [(sub, _is_ours(sub, pattern)) for sub in sorted(entry.iterdir())]
        else:
            found.append((entry, _is_ours(entry, None)))
    return found


def _foreign(folder: Path) -> str:
    """The entries of ``folder`` that no sweep of ours wrote, as a phrase; '' if there are none."""
    names = [path.relative_to(folder).as_posix() for path, ours in _entries(folder) if not ours]
    more = f" and {len(names) - _SHOWN} more" if len(names) > _SHOWN else ""
    return ", ".join(names[:_SHOWN]) + more


def check_folder(plan: SweepPlan, fresh: bool) -> None:
    """Refuse a results folder that holds another sweep (unless ``fresh``) or is not ours; writes nothing.

    ``fresh`` deletes only what a sweep of ours wrote, so it is refused for a folder that also
    holds anything else, and never suggested for one.
    """
    if not (plan.out / MANIFEST).exists():
        return  # a new or empty folder (prepare refused a non-empty one without a manifest)
    manifest = _our_manifest(plan.out, damaged=fresh)
    if manifest is None:
        raise ConfigError(f"results folder {plan.out} holds a {MANIFEST} that no sweep wrote (expected a JSON object "
                          f"with format 1 and a fingerprint), so it is not a sweep's results folder; expected a "
                          f"sweep's results folder or a new one: give --out DIR")
    foreign = _foreign(plan.out)
    if fresh and foreign:
        raise ConfigError(f"--fresh deletes only what a sweep wrote, but results folder {plan.out} also holds "
                          f"{foreign}; expected a folder with a sweep's files only: move those away, or give --out DIR")
    if not fresh and manifest.fingerprint != plan.fingerprint:
        start_over = f"give --out DIR (--fresh is refused here: the folder also holds {foreign})" if foreign \
            else "give --fresh to start over, or --out DIR"
        raise ConfigError(f"results folder {plan.out} holds a different sweep (the file, its FMUs or its expansion "
                          f"changed); expected the same sweep to resume: {start_over}")


def _delete_ours(folder: Path) -> None:
    """What --fresh deletes: every file a sweep of ours wrote (not the lock), then our emptied subfolders."""
    for path, ours in _entries(folder):
        if ours and path.name != LOCK:
            path.unlink()
    for name in OURS_IN:
        with contextlib.suppress(OSError):  # absent, or not empty (then it is not ours to remove)
            (folder / name).rmdir()


def _versions() -> dict[str, str]:
    versions = {"python": platform.python_version(), "platform": platform.platform()}
    for package in _PACKAGES:
        with contextlib.suppress(metadata.PackageNotFoundError):
            versions[package] = metadata.version(package)
    return versions


class ResultsFolder:
    """The results folder of one sweep session, locked while it is open.

    Use as a context manager: entering locks the folder (refusing if another sweep holds
    it), applies ``fresh``, loads the finished runs and writes the manifest.

    Args:
        plan: the prepared sweep.
        fresh: delete earlier results of this folder and start over.
        executor: how this session runs (recorded in the manifest).
        manifest: :class:`~orchestrator.results.schema.Manifest` fields that replace the
            sweep's, e.g. a tuning's mode and settings.
    """

    def __init__(self, plan: SweepPlan, fresh: bool, executor: Mapping[str, Any],
                 manifest: Mapping[str, Any] | None = None) -> None:
        self.plan = plan
        self.out = plan.out
        self._fresh = fresh
        self._executor = dict(executor)
        self._extra = dict(manifest or {})
        self._lock: int | None = None
        self._manifest = Manifest()
        self.records: dict[int, dict[str, Any]] = {}
        self._columns = metric_columns(plan.spec.metrics)

    # -- session ---------------------------------------------------------------------------

    def __enter__(self) -> ResultsFolder:
        check_folder(self.plan, self._fresh)
        try:
            self.out.mkdir(parents=True, exist_ok=True)
            self._acquire()
        except OSError as exc:
            raise OutputError(f"results folder {self.out} cannot be used: {exc.strerror or exc}") from None
        try:
            check_folder(self.plan, self._fresh)  # again, now that no other sweep can change it
            if self._fresh:
                _delete_ours(self.out)
            (self.out / RUNS).mkdir(exist_ok=True)
            for folder in (self.out, self.out / RUNS):
                for stale in folder.glob(f".*{_TEMP}*"):  # left by a killed session; ours alone under the lock
                    stale.unlink()
            self.records = self._finished(self.plan.runs)
            if len(self.records) < len(self.plan.runs):
                for name in (SUMMARY, SUMMARY_CSV):
                    (self.out / name).unlink(missing_ok=True)
            self._start_manifest()
        except OSError as exc:
            self._release()
            raise OutputError(f"results folder {self.out} cannot be used: {exc.strerror or exc}"
                              f"{f' ({exc.filename})' if exc.filename else ''}") from None
        except BaseException:
            self._release()
            raise
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *_: object) -> None:
        try:
            self._end_manifest(interrupted=exc_type is not None)
        except OutputError:
            if exc_type is None:
                raise
            # The error that ends the session is the one to report; a resume rewrites the manifest.
        finally:
            self._release()

    def _acquire(self) -> None:
        fd = os.open(self.out / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 64).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise ConfigError(f"results folder {self.out} is in use by another sweep (process {holder}); expected "
                              f"one sweep per folder: wait for it to finish, or give --out DIR") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._lock = fd

    def _release(self) -> None:
        if self._lock is not None:
            os.close(self._lock)  # releases the flock
            self._lock = None

    def _finished(self, runs: Sequence[Run]) -> dict[int, dict[str, Any]]:
        """The valid records of ``runs`` on disk: what marks a run finished, here and on resume."""
        with os.scandir(self.out / RUNS) as entries:  # one listing, not one failed open per unfinished run
            present = {entry.name for entry in entries}
        records = {}
        for run in runs:
            stem = self.out / RUNS / run_stem(run.id)
            if f"{stem.name}.json" not in present:
                continue
            try:
                record = json.loads(stem.with_suffix(".json").read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            # JSON gives floats back exactly, so equal values mean the same run.
            if (record.get("fingerprint") == self.plan.fingerprint and record.get("run") == run.id
                    and record.get("values") == dict(run.values) and self._series_whole(stem, record)):
                records[run.id] = record
        return records

    @staticmethod
    def _series_whole(stem: Path, record: Mapping[str, Any]) -> bool:
        # A truncated time series (a full disk, a copy cut short) has another size than the record says.
        try:
            size = stem.with_suffix(".parquet").stat().st_size
        except FileNotFoundError:
            return False
        return record.get("series_bytes", size) == size  # records before series_bytes: presence only

    def extend(self, runs: Sequence[Run]) -> list[int]:
        """Add runs to the plan (ids following on); return the ids of those without a record.

        Raises:
            ValueError: the ids do not follow on from the plan's.
        """
        first = len(self.plan.runs)
        if [run.id for run in runs] != list(range(first, first + len(runs))):
            raise ValueError(f"expected run ids from {first} on, received {[run.id for run in runs]}")
        self.plan = replace(self.plan, runs=self.plan.runs + tuple(runs))
        self.records |= self._finished(runs)
        return [run.id for run in runs if run.id not in self.records]

    @property
    def pending(self) -> list[int]:
        """Ids of the runs without a record, in id order."""
        return [run.id for run in self.plan.runs if run.id not in self.records]

    def counts(self) -> dict[str, int]:
        """Finished runs by status, and the missing ones."""
        failed = sum(r["status"] == "failed" for r in self.records.values())
        return {"ok": len(self.records) - failed, "failed": failed, "missing": len(self.plan.runs) - len(self.records)}

    def _start_manifest(self) -> None:
        plan, spec = self.plan, self.plan.spec
        earlier = load_manifest(self.out) if (self.out / MANIFEST).exists() else Manifest()
        started = _now()
        self._manifest = replace(Manifest(
            name=spec.name,
            description=spec.description,
            fingerprint=plan.fingerprint,
            sweep_file=str(spec.path),
            sweep_text=spec.text,
            mode=spec.sweep.mode,
            samples=spec.sweep.samples,
            seed=spec.sweep.seed,
            axes=list(plan.axes),
            fixed_parameters=dict(spec.parameters),
            record=list(plan.record),
            metrics=[{"signal": m.signal, "target": m.target, "band": m.band, "effort": m.effort}
                     for m in spec.metrics],
            metric_columns=self._columns,
            table=self._table(),
            systems={label: system_description(system, plan.fmus) for label, system in plan.systems.items()},
            fmus={str(path): sha for path, sha in plan.fmus.items()},
            versions=_versions(),
            started=started if earlier.started is None else earlier.started,
            finished=None,
            sessions=[*earlier.sessions, {"started": _now(), "finished": None, "executor": self._executor}],
            status="running",
            counts=self.counts(),
            units=self._units(),
        ), **self._extra)
        write_manifest(self.out, self._manifest)

    def _units(self) -> dict[str, str]:
        units: dict[str, str] = {}
        for system in self.plan.systems.values():
            for key, unit in system_units(system).items():
                units.setdefault(key, unit)  # the first system's unit where two differ
        return units

    def _table(self) -> list[dict[str, Any]]:
        return [{"run": r.id, "system": r.system, **r.values} for r in self.plan.runs]

    def _end_manifest(self, interrupted: bool) -> None:
        # The records on disk are the truth, as they are on resume: a Ctrl-C landing after a record's
        # rename but before add() returns leaves a finished run that memory has not counted.
        self.records |= self._finished([self.plan.runs[i] for i in self.pending])
        counts = self.counts()
        complete = counts["missing"] == 0 and not interrupted  # a tuning has no missing runs until it is done
        now = _now()
        sessions = [*self._manifest.sessions[:-1], {**self._manifest.sessions[-1], "finished": now}]
        self._manifest = replace(self._manifest, sessions=sessions, counts=counts, table=self._table(),
                                 status="complete" if complete else "interrupted" if interrupted else "incomplete",
                                 finished=now if complete else None)
        write_manifest(self.out, self._manifest)

    # -- runs --------------------------------------------------------------------------------

    def add(self, outcome: Outcome) -> dict[str, Any]:
        """Write one run's time series and then its record (which marks it finished)."""
        run = self.plan.runs[outcome.run]
        metrics = score(outcome.time, outcome.signals, self.plan.spec.metrics) if outcome.ok \
            else dict.fromkeys(self._columns, math.nan)
        record = {
            "run": run.id,
            "fingerprint": self.plan.fingerprint,
            "system": run.system,
            "values": dict(run.values),
            "status": "ok" if outcome.ok else "failed",
            "error": outcome.error,
            "wall_time": outcome.wall_time,
            "rows": int(len(outcome.time)),
            "metrics": metrics,
        }
        stem = self.out / RUNS / run_stem(run.id)
        columns = {"time": np.asarray(outcome.time, dtype=np.float64), **outcome.signals}
        described = {k: v for k, v in record.items() if k != "metrics"}
        table = pa.table(columns).replace_schema_metadata({"orchestrator": json.dumps(described)})
        try:
            atomic_write(stem.with_suffix(".parquet"), lambda tmp: pq.write_table(table, tmp))
            record["series_bytes"] = stem.with_suffix(".parquet").stat().st_size
            _write_json(stem.with_suffix(".json"), record)
        except OutputError as exc:
            raise OutputError(f"run {run.id} could not be recorded: {exc}") from None
        self.records[run.id] = record
        return record

    def summary(self) -> pd.DataFrame:
        """The summary table of the finished runs: run, swept values, status, error, wall time, metrics."""
        rows = [{"run": r["run"], **r["values"], "status": r["status"], "error": r["error"],
                 "wall_time": r["wall_time"], **{c: r["metrics"].get(c, math.nan) for c in self._columns}}
                for _, r in sorted(self.records.items())]
        columns = ["run", *self.plan.axes, "status", "error", "wall_time", *self._columns]
        frame = pd.DataFrame(rows, columns=columns)
        return frame.astype({"run": "int64", "wall_time": "float64", **dict.fromkeys(self._columns, "float64")})

    def write_summary(self) -> pd.DataFrame:
        """Write summary.parquet and summary.csv (every run must be finished)."""
        frame = self.summary()
        atomic_write(self.out / SUMMARY, lambda tmp: frame.to_parquet(tmp, index=False))
        atomic_write(self.out / SUMMARY_CSV, lambda tmp: frame.to_csv(tmp, index=False))
        return frame
