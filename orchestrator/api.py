"""The Python API, for notebooks and scripts: sweeps, tunings, reports, exports and one-off runs.

    import orchestrator as orc

    sweep = orc.read_sweep("sweeps/cart_pendulum_gains.toml", out="results/gains")
    results = sweep.run(workers=2)   # progress: tqdm's widget in a notebook, a bar on a terminal
    results.summary                  # DataFrame, one row per run (summary.parquet)
    results.run(12)                  # run 12's time series (runs/run-000012.parquet)
    results.report()                 # plots/*.png and report.html; returns the figures' paths
    orc.simulate("cart_pendulum_nstsmc", start_values={"plant.theta0": 0.5}, stop_time=5.0)

Each call runs the code of its ``orchestrate`` command (:mod:`orchestrator.cli` loads sweeps
and tunings through this module) and reads or writes the same files. Errors are the CLI's:
:class:`~orchestrator.errors.ConfigError` (a ``ValueError``) for a bad file, name, value or
results folder, raised before anything runs or is written;
:class:`~orchestrator.engine.result.SimulationError` for a one-off run that fails, carrying its
partial result; :class:`~orchestrator.errors.OutputError` (an ``OSError``) when results
cannot be written (a folder turned read-only, a full disk), keeping what was written. A sweep's failed runs raise nothing, as the CLI's exit status 1 stops
nothing: they are the summary's rows with ``status == "failed"`` and the reason in ``error``.
A failed ``[checks]`` bound raises nothing either (the CLI's exit status 3):
``results.checks().passed`` is False and ``results.checks()`` prints the CLI's table.
Ctrl-C (the notebook's *Interrupt*) raises ``KeyboardInterrupt`` and keeps every finished run;
``run()`` again finishes the rest.

Names follow pandas (``read_*`` reads a file into an object; tables are DataFrames with the
files' columns) and fmpy (``fmpy.simulate_fmu``'s keywords ``start_values``, ``start_time``,
``stop_time``, ``step_size``, ``output_interval``). :func:`read_sweep` and :func:`read_tune`
return runnable objects; :func:`orchestrator.plan.sweep.load_sweep` and
:func:`orchestrator.plan.tune.load_tune` stay the lower-level loaders of the typed file contents.
"""

from __future__ import annotations

import contextlib
import json
import math
import numbers
import operator
import os
from collections.abc import Iterator, Mapping, Sequence
from html.parser import HTMLParser
from pathlib import Path
from typing import Any, TextIO

import pandas as pd

from .engine import simulator
from .engine.layout import check_record
from .engine.result import Result
from .errors import ConfigError, counted
from .paths import output_path
from .results.checks import CheckReport, Checking, checking, manifest_checking
from .results.folder import read_run, read_summary
from .results.schema import CANDIDATES, RUNS, TUNE_RESULT, read_manifest, run_stem
from .plan.sweep import SweepPlan, load_sweep, prepare
from .plan.tune import TunePlan, load_tune, prepare_tune
from .system.check import models_of
from .system.loader import load_system
from .system.model import StartValue, System

__all__ = ["Results", "Sweep", "Tuning", "read_results", "read_sweep", "read_tune", "simulate"]

PathLike = str | os.PathLike[str]


class _Images(HTMLParser):
    """The ``src`` of every ``<img>`` of a page, in page order."""

    def __init__(self) -> None:
        super().__init__()
        self.sources: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "img":
            self.sources += [value for name, value in attrs if name == "src" and value]


def _names(names: str | Sequence[str] | None, what: str) -> list[str] | None:
    """One name or several, as a list (a lone string is one name, not its characters).

    Raises:
        TypeError: ``names`` is neither None, a string nor an iterable of strings (naming ``what``).
    """
    if names is None or isinstance(names, str):
        return None if names is None else [names]
    try:
        listed = list(names)
    except TypeError:
        listed = None
    if listed is None or not all(isinstance(name, str) for name in listed):
        raise TypeError(f"{what}: expected a name or a sequence of names (strings), received "
                        f"{type(names).__name__} {names!r}")
    return listed


def _flag(value: object, what: str) -> bool:
    if not isinstance(value, bool):
        raise TypeError(f"{what}: expected True or False, received {type(value).__name__} {value!r}")
    return value


def _workers(workers: object) -> int | None:
    """``workers`` checked where it enters: None, or a whole number of processes >= 1."""
    if workers is None:
        return None
    if isinstance(workers, bool) or not hasattr(type(workers), "__index__"):  # numpy integers are whole numbers too
        raise TypeError(f"workers: expected a whole number of processes or None, received "
                        f"{type(workers).__name__} {workers!r}")
    workers = operator.index(workers)
    if workers < 1:
        raise ConfigError(f"workers: expected at least 1 worker process, received {workers}")
    return int(workers)


def _seconds(value: object, what: str) -> float | None:
    """A master setting in seconds, checked where it enters: None, or a finite real number."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{what}: expected a number of seconds or None, received {type(value).__name__} {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{what}: expected a finite number of seconds, received {value!r}")
    return float(value)


def _path(value: object, what: str, optional: bool = False) -> Path | None:
    """A file or folder argument, checked where it enters: a str or os.PathLike (None only when ``optional``)."""
    if value is None and optional:
        return None
    if not isinstance(value, (str, os.PathLike)):
        raise TypeError(f"{what}: expected a path (str or os.PathLike){' or None' if optional else ''}, received "
                        f"{type(value).__name__} {value!r}")
    return Path(value)


class Results:
    """A results folder of a sweep or a tuning, as ``orchestrate report`` and ``export`` read it.

    Tables are read from the files on each access, so they are those on disk.

    Args:
        folder: the results folder, e.g. ``results/cart_pendulum_gains``.

    Attributes:
        folder: the results folder.
        manifest: its ``manifest.json`` as read when opened: the sweep as run (file text,
            expanded table, systems, FMU hashes, versions, sessions, counts, status).

    Raises:
        ConfigError: ``folder`` has no readable manifest.json: it is not a results folder.
    """

    _checking: Checking | None = None  # the file's [checks] as Sweep.run or Tuning.run made them ready

    def __init__(self, folder: PathLike) -> None:
        self.folder = Path(folder)
        self.manifest: dict[str, Any] = read_manifest(self.folder)

    def __repr__(self) -> str:
        counts = self.manifest["counts"]
        kind = "tuning" if self.is_tuning else "sweep"
        runs = counted(len(self.manifest["table"]), "run")
        return (f"Results({str(self.folder)!r}): {kind} {self.name!r}, {runs}: {counts['ok']} ok, "
                f"{counts['failed']} failed, {counts['missing']} missing ({self.manifest['status']})")

    @property
    def name(self) -> str:
        """The sweep's name."""
        return self.manifest["name"]

    @property
    def is_tuning(self) -> bool:
        """Whether the folder holds a tuning (``orchestrate tune``) rather than a sweep."""
        return "tune" in self.manifest

    @property
    def summary(self) -> pd.DataFrame:
        """``summary.parquet``: one row per run (``run``, the axes, ``status``, ``error``, ``wall_time``, metrics).

        Raises:
            ConfigError: the sweep has not finished (no summary yet).
        """
        return read_summary(self.folder)

    def run(self, run: int) -> pd.DataFrame:
        """Run ``run``'s time series, ``runs/run-<run>.parquet``: ``time`` and every recorded signal.

        A failed run has the rows recorded before it failed.

        Raises:
            ConfigError: no such run in this folder, or it has not finished.
        """
        ids = [entry["run"] for entry in self.manifest["table"]]
        try:
            run = operator.index(run)
        except TypeError:
            raise ConfigError(f"run: expected an integer run id, received {run!r}") from None
        if run not in ids:
            span = f"from 0 to {len(ids) - 1}" if ids else "(the folder has none)"
            raise ConfigError(f"{self.folder}: no run {run}; expected a run id {span}")
        if not (self.folder / RUNS / f"{run_stem(run)}.json").is_file():
            raise ConfigError(f"{self.folder}: run {run} has not finished; expected a finished run (run the sweep "
                              f"again to finish it)")
        return read_run(self.folder, run)

    def checks(self) -> CheckReport:
        """The verdicts of the file's ``[checks]`` on this folder: what ``orchestrate FILE.toml`` prints and exits with.

        The checks are those of the file that :meth:`Sweep.run` or :meth:`Tuning.run` ran, with
        the reference folder read before the runs; for a folder opened with
        :func:`read_results`, those of the file as last run into it (its manifest's text, its
        reference folder relative to the file's folder as the manifest names it). A failed
        check raises nothing, as a failed run does not: ``.passed`` says whether every run
        finished and every check holds (the CLI's exit status 0), ``.failures`` lists what
        did not, each with its measured ``value``, ``bound`` and ``run``; ``str()`` is the
        CLI's table, ``.to_frame()`` a DataFrame, ``.write_junit(path)`` the ``--junit`` file.

        Raises:
            ConfigError: the sweep has not finished, or (opened from disk) the recorded
                file no longer loads or its reference folder is unusable.
        """
        ready = self._checking if self._checking is not None else manifest_checking(self.manifest)
        return ready.judge(self.folder)

    def report(self, signals: str | Sequence[str] | None = None) -> list[Path]:
        """Write ``plots/*.png`` and ``report.html`` (``orchestrate report``); return the report's figures.

        Args:
            signals: the signals of the time histories (default: the metric signals).

        Returns:
            The paths of the PNG figures that report.html shows, in page order.

        Raises:
            TypeError: ``signals`` is not a name or a sequence of names.
            ConfigError: the sweep has not finished, the folder is damaged or cannot be
                written, or an unknown signal (with the closest names).
        """
        from .results.report import write_report  # late: matplotlib is needed only here

        page = write_report(self.folder, _names(signals, "signals"))
        images = _Images()
        images.feed(page.read_text(encoding="utf-8"))
        return [page.parent / source for source in images.sources]

    def export_mat(self) -> list[Path]:
        """Write ``mat/*.mat`` for MATLAB (``orchestrate export``); return the files written.

        Raises:
            ConfigError: the folder is damaged (naming the damaged files) or cannot be written.
        """
        from .results.mat import export_mat

        return export_mat(self.folder)

    @property
    def candidates(self) -> pd.DataFrame:
        """A tuning's ``candidates.parquet``: one row per candidate, tuned values, scores, metrics.

        Raises:
            ConfigError: the folder holds a sweep, not a tuning, or the tuning wrote no table yet.
        """

        return pd.read_parquet(self._tuning_file(CANDIDATES))

    @property
    def tune(self) -> dict[str, Any]:
        """A tuning's ``tune.json``: ``best``, ``default``, ``holdout``, ``search``, ``pareto``.

        Raises:
            ConfigError: the folder holds a sweep, not a tuning, or the tuning has not finished.
        """

        return json.loads(self._tuning_file(TUNE_RESULT).read_text(encoding="utf-8"))

    def _tuning_file(self, name: str) -> Path:
        if not self.is_tuning:
            raise ConfigError(f"{self.folder} holds the sweep {self.name!r}; expected a tuning's results folder "
                              f"(orchestrate tune) for {name}")
        path = self.folder / name
        if not path.is_file():
            raise ConfigError(f"{self.folder}: no {name} yet; expected a finished tuning (run it, or run it again "
                              f"to finish it)")
        return path


@contextlib.contextmanager
def _progress(progress: bool) -> Iterator[TextIO | None]:
    """Where run progress goes: None for stderr (the CLI's choice), else nowhere."""
    if progress:
        yield None
        return
    with open(os.devnull, "w", encoding="utf-8") as nowhere:
        yield nowhere


class Sweep:
    """A sweep file checked against its FMUs and expanded, ready to run; nothing is written yet.

    Made by :func:`read_sweep`.

    Attributes:
        plan: the checked plan (:class:`orchestrator.plan.sweep.SweepPlan`).
    """

    def __init__(self, plan: SweepPlan) -> None:
        self.plan = plan

    def __repr__(self) -> str:
        systems = ", ".join(self.plan.systems)
        return f"Sweep({self.name!r}: {counted(len(self), 'run')} of {systems} into {str(self.out)!r})"

    def __len__(self) -> int:
        return len(self.plan.runs)

    @property
    def name(self) -> str:
        """The sweep's name."""
        return self.plan.spec.name

    @property
    def out(self) -> Path:
        """The results folder."""
        return self.plan.out

    @property
    def table(self) -> pd.DataFrame:
        """The expanded runs: ``run``, ``system`` and the swept values, one row per run (the manifest's table)."""
        return pd.DataFrame([{"run": run.id, "system": run.system, **run.values} for run in self.plan.runs])

    def run(self, workers: int | None = None, *, fresh: bool = False, progress: bool = True,
            junit: PathLike | None = None) -> Results:
        """Run every unfinished run and write the results folder (``orchestrate FILE.toml``).

        Args:
            workers: worker processes (``--workers``); None means the file's ``[executor]
                workers``, else every core.
            fresh: delete the folder's earlier results and start over (``--fresh``); without
                it, the runs already finished there are kept and only the others run.
            progress: show progress on stderr (the notebook widget in Jupyter).
            junit: write the JUnit XML report of the file's ``[checks]`` there (``--junit``).

        Returns:
            The results folder; ``.checks()`` holds the verdicts of the file's ``[checks]``. A
            failed check raises nothing (``.checks().passed`` is False), as a failed run does not:
            the caller keeps the results in hand and decides what a failure means.

        Raises:
            TypeError: ``workers`` is not a whole number or None, ``fresh`` or ``progress`` not
                a bool, ``junit`` not a path.
            ConfigError: ``workers`` < 1, the folder holds another sweep or is in use, ``junit``
                cannot be written, or the ``[checks.reference]`` folder is missing or of other
                runs: all before any run.
            OutputError: a result could not be written; every finished run is kept.
            KeyboardInterrupt: interrupted; every finished run is kept.
        """
        from .execution.sweep import run_sweep  # late: the executors import Dask

        workers, fresh, progress = _workers(workers), _flag(fresh, "fresh"), _flag(progress, "progress")
        ready = checking(self.plan, _path(junit, "junit", optional=True), "junit")
        with _progress(progress) as stream:
            run_sweep(self.plan, fresh=fresh, workers=workers, stream=stream)
        return _judged(self.out, ready, junit)


class Tuning:
    """A tune file checked against its FMUs, its scenarios expanded, ready to run.

    Made by :func:`read_tune`.

    Attributes:
        plan: the checked plan (:class:`orchestrator.plan.tune.TunePlan`).
    """

    def __init__(self, plan: TunePlan) -> None:
        self.plan = plan

    def __repr__(self) -> str:
        tuned = ", ".join(p.key for p in self.plan.spec.tune.parameters)
        scenarios = counted(len(self.plan.scenarios), "scenario")
        return f"Tuning({self.name!r}: {tuned} on {scenarios} into {str(self.out)!r})"

    @property
    def name(self) -> str:
        """The tuning's name."""
        return self.plan.spec.sweep.name

    @property
    def out(self) -> Path:
        """The results folder."""
        return self.plan.out

    @property
    def defaults(self) -> dict[str, float]:
        """The tuned parameters' values without tuning: candidate 0."""
        return dict(self.plan.defaults)

    def run(self, workers: int | None = None, *, fresh: bool = False, progress: bool = True,
            junit: PathLike | None = None) -> Results:
        """Tune (``orchestrate tune FILE``), re-using the runs recorded in the folder, and write its results.

        Args:
            workers: worker processes; None means the file's ``[executor] workers``, else every core.
            fresh: delete the folder's earlier results and start over.
            progress: show one line per batch of runs on stderr.
            junit: write the JUnit XML report of the file's ``[checks]`` there (``--junit``).

        Returns:
            The results folder; ``.tune["best"]`` is the best candidate, ``.candidates`` all of
            them, ``.checks()`` the verdicts of ``[checks]`` on the best candidate's scenarios.

        Raises:
            TypeError: ``workers`` is not a whole number or None, ``fresh`` or ``progress`` not
                a bool, ``junit`` not a path.
            ConfigError: ``workers`` < 1, the folder holds another sweep or tuning or is in use,
                ``junit`` cannot be written, or the ``[checks.reference]`` folder is unusable:
                all before any run.
            OutputError: a result could not be written; every finished run is kept.
            KeyboardInterrupt: interrupted; every finished run is kept, and a re-run resumes.
        """
        from .execution.tune import run_tune

        workers, fresh, progress = _workers(workers), _flag(fresh, "fresh"), _flag(progress, "progress")
        ready = checking(self.plan, _path(junit, "junit", optional=True), "junit")
        with _progress(progress) as stream:
            run_tune(self.plan, fresh=fresh, workers=workers, stream=stream)
        return _judged(self.out, ready, junit)


def _judged(folder: Path, ready: Checking, junit: PathLike | None) -> Results:
    """The results folder of a finished session, holding the file's checks; its JUnit report written if asked."""
    results = Results(folder)
    results._checking = ready
    if junit is not None:
        results.checks().write_junit(junit)
    return results


def read_sweep(path: PathLike, out: PathLike | None = None) -> Sweep:
    """Load a sweep file and check it against its FMUs, writing nothing (``orchestrate FILE.toml`` up to the runs).

    Args:
        path: the sweep file (docs/sweeps.md gives its keys).
        out: the results folder (``--out``); None means ``results/<name>/`` under the
            current directory.

    Raises:
        ConfigError: anything wrong in the file (unknown keys, types, names against the
            FMUs' model descriptions, with the closest names), or an unusable results folder.
    """
    _path(path, "path"), _path(out, "out", optional=True)
    return Sweep(prepare(load_sweep(path), None if out is None else output_path(out, "out")))


def read_tune(path: PathLike, out: PathLike | None = None) -> Tuning:
    """Load a tune file (a sweep file with a ``[tune]`` table) and check it, writing nothing.

    Args:
        path: the tune file.
        out: the results folder; None means ``results/<name>/`` under the current directory.

    Raises:
        ConfigError: anything wrong in the file or its names, or an unusable results folder.
    """
    _path(path, "path"), _path(out, "out", optional=True)
    return Tuning(prepare_tune(load_tune(path), None if out is None else output_path(out, "out")))


def read_results(folder: PathLike) -> Results:
    """Open an existing results folder of a sweep or a tuning.

    Raises:
        ConfigError: ``folder`` is not a results folder.
    """
    return Results(_path(folder, "folder"))


def simulate(system: System | PathLike, start_values: Mapping[str, StartValue] | None = None,
             record: str | Sequence[str] | None = None, *, start_time: float | None = None,
             stop_time: float | None = None, step_size: float | None = None,
             output_interval: float | None = None) -> Result:
    """Run a system once (``orchestrate run``); nothing is written.

    Args:
        system: a built-in system name (``"cart_pendulum_nstsmc"``), a system TOML file, an
            SSP archive, or a :class:`~orchestrator.system.model.System`.
        start_values: ``"instance.variable"`` -> value, set on top of the system's own start
            values (``--set``); checked against the FMUs' model descriptions.
        record: ``instance.variable``, ``instance.*`` or ``*`` (default: every output).
        start_time, stop_time, step_size, output_interval: master settings that override the
            system's ``[simulation]`` table [s].

    Returns:
        The recorded signals; ``result.to_frame()`` is a DataFrame with ``time`` and every
        signal, ``result.log`` the FMUs' log messages.

    Raises:
        TypeError: an argument of the wrong type, named: ``start_values`` not a mapping of
            names, ``record`` not a name or names, a setting not a number, ``system`` not a path.
        ConfigError: an unknown system, instance or variable (with the closest names), or a
            bad value or setting; nothing ran.
        SimulationError: the run failed; ``.result`` holds every row recorded before.
    """
    given = {"start_time": start_time, "stop_time": stop_time, "step_size": step_size,
             "output_interval": output_interval}
    checked = {key: _seconds(value, key) for key, value in given.items()}
    settings = {key: value for key, value in checked.items() if value is not None}
    if start_values is not None and not isinstance(start_values, Mapping):
        raise TypeError(f"start_values: expected a mapping 'instance.variable' -> value or None, received "
                        f"{type(start_values).__name__} {start_values!r}")
    if start_values is not None and not all(isinstance(name, str) for name in start_values):
        raise TypeError(f"start_values: expected 'instance.variable' strings as keys, received {list(start_values)!r}")
    names = _names(record, "record")
    if isinstance(system, System):  # checked by the Simulator
        return simulator.simulate(system.with_settings(**settings) if settings else system, start_values, names)
    _path(system, "system")
    system = load_system(system, settings)  # checked on loading; the record here, where it comes in
    models = models_of(system)
    check_record(system, models, names)
    return simulator.simulate(system, start_values, names, models=models)
