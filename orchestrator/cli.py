"""Command line ``orchestrate``.

    orchestrate build [NAME ...]          bring the named project FMUs (FMI 2.0 and 3.0), or all, up to date
    orchestrate design PLANT.toml [--out DIR] [--quiet]  the paper's design for a plant description: FMUs,
                                          systems, a sweep and a tune file in DIR, then a check run (docs/designer.md);
                                          each step and its time on stderr unless --quiet
    orchestrate run SYSTEM [options]      run a built-in system or a system TOML file once
    orchestrate FILE.toml [options]       run a sweep file (docs/sweeps.md); --junit FILE.xml: its [checks] (docs/ci.md)
    orchestrate tune FILE [options]       tune parameters by differential evolution (docs/tuning.md)
    orchestrate report DIR [--signal S]   plots and report.html of a finished sweep
    orchestrate export DIR [--mat]        MATLAB .mat files of a sweep's runs and summary
    orchestrate export-ssp SOURCE OUT.ssp  a system or sweep file as an SSP 1.0 archive (docs/fmu-hosts.md)
    orchestrate export-fmu SYSTEM OUT.fmu  a system as one co-simulation FMU (fmpy's container FMU)

Exit status: 0 on success; 1 when a run fails (SimulationError: the partial result is still
written to ``--out``), for a sweep when some runs failed (each is recorded with its
reason), or when results could not be written (OutputError: what was written is kept); 2
for an invalid system, sweep file, name, value, output location or usage (ConfigError),
with nothing run and nothing written (``design``: a refused plant description, too); 3 when a
sweep's or tuning's ``[checks]`` failed and every run finished (the results are kept:
docs/ci.md); 130 for any
command interrupted by Ctrl-C (SIGINT), 143 for one ended by SIGTERM, each with one line and no
temporary file left behind (a sweep or tuning keeps its finished runs: run it again to finish
it). A tuning exits 0 when it found a feasible candidate, 1 when none was. A first argument
that is not a command is a sweep file. One handler (:func:`_reported`) turns every error into
its line and status; a command's handler only raises.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import logging
import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from importlib.metadata import version
from pathlib import Path
from typing import TYPE_CHECKING

from fmus import build

from .engine.result import Result, SimulationError
from .engine.kernel import ENGINE_VARIABLE, ENGINES
from .engine.layout import check_record
from .engine.simulator import Simulator
from .interrupts import Terminated, interruptible
from .errors import ConfigError, OutputError, counted, unknown_name
from .paths import check_distinct, check_file_target, check_folder_target, output_path
from .plan.metrics import tracking_metrics
from .system.builtin import builtin_systems
from .system.check import models_of
from .system.loader import load_system
from .system.model import System
from .tables import read_toml

if TYPE_CHECKING:
    from .results.checks import Checking

__all__ = ["COMMANDS", "DONE", "FAILED", "BAD_INPUT", "INTERRUPTED", "TERMINATED", "Terminated", "main"]

COMMANDS = ("build", "design", "run", "tune", "report", "export", "export-ssp", "export-fmu")
DONE, FAILED, BAD_INPUT, INTERRUPTED, TERMINATED = 0, 1, 2, 130, 143
"""The exit statuses (module docstring): 130 is 128 + SIGINT, 143 is 128 + SIGTERM, as a shell reports them."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="orchestrate", description="Co-simulation of the project's FMUs.",
                                     epilog="orchestrate FILE.toml [--out DIR] [--fresh] [--workers N] runs a sweep "
                                            "file (orchestrate FILE.toml --help for details).")
    parser.add_argument("--version", action="version", version=f"%(prog)s {version('nstsmc-cosim')}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    build_command = commands.add_parser("build", help="build project FMUs that are missing or out of date, FMI 2.0 "
                                                      "into fmus/dist/, FMI 3.0 into fmus/dist/fmi3/")
    build_command.add_argument("names", nargs="*", metavar="NAME", help="FMUs to build (default: all)")
    build_command.add_argument("--native", action="store_true",
                               help="also build the native twins (C FMUs) of the cart-pendulum's design and their "
                                    "system files, FMI 2.0 into fmus/dist/native/, FMI 3.0 into "
                                    "fmus/dist/fmi3/native/ (docs/fmu-hosts.md)")
    build_command.add_argument("--fmi-version", choices=("2.0", "3.0"), metavar="VERSION",
                               help="with --native: build the twins of this FMI version only, 2.0 or 3.0 (default: "
                                    "both, as the pythonfmu FMUs)")
    _platforms_option(build_command, "with --native: ")
    build_command.set_defaults(handler=_build)

    design = commands.add_parser("design", help="derive the paper's design for a plant description file (or a "
                                                "shipped example's name), build its FMUs, and check that its gains "
                                                "stabilise it")
    design.add_argument("description", metavar="PLANT.toml",
                        help="the plant description (docs/designer.md), or a shipped example's name (gantry_crane)")
    design.add_argument("--out", metavar="DIR", help="the design folder (default: ./<plant name in snake case>/)")
    design.add_argument("--quiet", action="store_true", help="no progress lines (each step and its time) on stderr")
    design.add_argument("--no-native", action="store_true",
                        help="skip the native twins (C FMUs in DIR/native/, docs/fmu-hosts.md)")
    design.add_argument("--fmi-version", choices=("2.0", "3.0"), default="2.0", metavar="VERSION",
                        help="the native twins' FMI version, 2.0 or 3.0 (default 2.0); the pythonfmu FMUs of a "
                             "design are FMI 2.0 (pythonfmu 0.7) either way")
    _platforms_option(design, "")
    design.set_defaults(handler=_design)

    run = commands.add_parser("run", help="run a system once and print the final values")
    run.add_argument("system", metavar="SYSTEM",
                     help=f"a system TOML file or a built-in system ({', '.join(builtin_systems())})")
    run.add_argument("--stop-time", type=float, metavar="T", help="stop time [s]")
    run.add_argument("--step-size", type=float, metavar="H", help="communication step [s]")
    run.add_argument("--output-interval", type=float, metavar="DT",
                     help="recording interval [s], a multiple of the step (default: the file's, else the step)")
    run.add_argument("--set", action="append", default=[], metavar="INSTANCE.VAR=VALUE",
                     help="start value for this run (repeatable)")
    run.add_argument("--record", action="append", metavar="NAME",
                     help="record INSTANCE.VAR, INSTANCE.* or * (repeatable; default: every output)")
    run.add_argument("--out", metavar="FILE.csv", help="write the recorded signals as CSV")
    _engine_option(run)
    run.set_defaults(handler=_run)

    tune = commands.add_parser("tune", help="tune parameters by differential evolution (a file with [tune])")
    tune.add_argument("file", metavar="FILE", help="the tune file: a sweep-style file with a [tune] table")
    _session_options(tune)
    tune.set_defaults(handler=_tune)

    report = commands.add_parser("report", help="write the plots and report.html of a finished sweep or tuning")
    report.add_argument("folder", metavar="DIR", help="the sweep's results folder, e.g. results/<name>")
    report.add_argument("--signal", action="append", metavar="NAME",
                        help="signal of a time-history plot (repeatable; default: the metric signals)")
    report.set_defaults(handler=_report)

    export = commands.add_parser("export", help="export a sweep's runs and summary")
    export.add_argument("folder", metavar="DIR", help="the sweep's results folder, e.g. results/<name>")
    export.add_argument("--mat", action="store_true",
                        help="MATLAB .mat files (scipy.io.savemat) into DIR/mat/ (the default, and the only format)")
    export.set_defaults(handler=_export)

    export_ssp = commands.add_parser("export-ssp", help="write a system or a sweep file as an SSP 1.0 archive")
    export_ssp.add_argument("source", metavar="SOURCE",
                            help="a built-in system, a system TOML file, or a sweep file (each run: an .ssv)")
    export_ssp.add_argument("out", metavar="OUT.ssp", help="the archive to write")
    export_ssp.set_defaults(handler=_export_ssp)

    export_fmu = commands.add_parser("export-fmu", help="write a system as one co-simulation FMU (Jacobi inside)")
    export_fmu.add_argument("system", metavar="SYSTEM", help="a built-in system, a system TOML file or an .ssp")
    export_fmu.add_argument("out", metavar="OUT.fmu", help="the FMU to write")
    export_fmu.set_defaults(handler=_export_fmu)
    return parser


def _sweep_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="orchestrate", description="Run a sweep file.")
    parser.add_argument("sweep", metavar="FILE.toml", help="the sweep file")
    _session_options(parser)
    return parser


def _platforms_option(parser: argparse.ArgumentParser, prefix: str) -> None:
    parser.add_argument("--platforms", metavar="LIST", default="",
                        help=f"{prefix}cross-compile the native twins for these platforms too (zig, the ziglang "
                             f"package): all (FMI 3.0's include aarch64-darwin), or a list: FMI 2.0 "
                             f"linux64,win64,darwin64; FMI 3.0 x86_64-linux,x86_64-windows,x86_64-darwin,"
                             f"aarch64-darwin (the FMI 2.0 names stand for the x86_64 ones)")


def _engine_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--engine", choices=ENGINES, metavar="LOOP",
                        help="the master loop: python, compiled (the C kernel), or auto (default: compiled where "
                             "a C compiler builds it, else python)")


def _session_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", metavar="DIR", help="results folder (default: results/<name>/ here)")
    parser.add_argument("--fresh", action="store_true",
                        help="delete the folder's earlier results and start over (default: resume)")
    parser.add_argument("--workers", type=int, metavar="N",
                        help="worker processes (default: the file's [executor] workers, else every core)")
    parser.add_argument("--junit", metavar="FILE.xml",
                        help="write a JUnit XML report: one test case per run and check (docs/ci.md)")
    _engine_option(parser)


def _build(args: argparse.Namespace) -> int:
    names = sorted({name for fmi in build.FMI_VERSIONS for name in build.available(fmi_version=fmi)})
    for name in args.names:
        if name not in names:
            raise unknown_name("project FMU", name, names)
    if not args.native and (args.fmi_version or args.platforms):
        raise ConfigError("--fmi-version and --platforms choose the native twins: expected --native with them "
                          "(the pythonfmu FMUs are built in both FMI versions, for this machine)")
    versions = (args.fmi_version,) if args.fmi_version else ("2.0", "3.0")
    platforms = {fmi: _platforms(args.platforms, fmi) for fmi in versions} if args.native else {}
    for path, why in build.update(args.names):
        print(f"built: {path} ({why})" if why else f"up to date: {path}")
    if args.native:
        from fmus import design as designer  # the designer (sympy) and the C back-end: for --native only

        for fmi in versions:
            for path, why in designer.native_dist(platforms=platforms[fmi], fmi_version=fmi):
                print(f"built: {path} ({why})" if why else f"up to date: {path}")
    return 0


def _design(args: argparse.Namespace) -> int:
    from fmus import design as designer  # the designer (sympy): loaded for this command only

    platforms = _platforms(args.platforms, args.fmi_version)
    try:
        out = designer.default_folder(args.description) if args.out is None else args.out
        check_folder_target(out, "--out", "give --out DIR")  # before the derivation: a bad folder must not cost it
        made = designer.design(args.description, out, native=not args.no_native, platforms=platforms,
                               fmi_version=args.fmi_version, progress=designer.Progress(enabled=not args.quiet))
    except designer.DesignError as exc:  # a refused description: nothing was written
        raise ConfigError(str(exc)) from None
    except designer.NativeBuildError as exc:  # the pythonfmu FMUs are built; a C compiler failed or is missing
        print(f"orchestrate design: the native twins were not built: {exc}\n(--no-native skips them)", file=sys.stderr)
        return 1
    print(f"designed {made.name}: {made.report}")
    for path in (*made.fmus, *made.systems.values(), made.sweep, made.tune, *made.native):
        print(f"wrote {path}")
    return _check_design(made, designer.SETTLED_FOR)


def _platforms(text: str, fmi_version: str = "2.0") -> tuple[str, ...]:
    """``--platforms``: "" (this machine's only), "all", or a comma-separated list of the version's platforms."""
    from fmus.native.build import LAYOUTS, platform_name

    known = tuple(LAYOUTS[fmi_version].platforms)
    if text.strip() == "all":
        return known
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    for name in names:
        if platform_name(name, fmi_version) not in known:
            raise unknown_name(f"FMI {fmi_version} platform", name, known)
    return tuple(platform_name(name, fmi_version) for name in names)


def _check_design(made, window: float) -> int:
    """Run the NSTSMC system once from the description's initial state and say whether it stays in
    the design's bands over the last ``window`` seconds."""
    system = load_system(str(made.systems["nstsmc"]))
    y_unit, z_unit = made.units
    start = ", ".join(f"{name} = {value:g}" for name, value in made.initial.items())
    tune = f"orchestrate tune {made.tune}"
    with Simulator(system, [made.tracking, made.unactuated], models=models_of(system)) as simulator:
        try:
            result = simulator.run()
        except SimulationError as exc:
            print(f"check: {made.systems['nstsmc']} from {start} failed: {exc}\n"
                  f"{made.gains} do not stabilise {made.name}; tune them: {tune}")
            return 0
    band_y, band_z = made.bands
    # Settled: inside both bands for the last window, as the sweeps' settling_time with hold says.
    settled = all(
        math.isfinite(tracking_metrics(result.time, result[signal], target, band, hold=window)["settling_time"])
        for signal, target, band in ((made.tracking, 0.0, band_y), (made.unactuated, made.z_target, band_z)))
    tail = result.time >= result.time[-1] - window  # the largest errors there, for the reader
    y_error = float(max(abs(result[made.tracking][tail])))
    z_error = float(max(abs(result[made.unactuated][tail] - made.z_target)))
    print(f"check: {made.systems['nstsmc']} for {result.time[-1]:g} s from {start}: over the last "
          f"{window:g} s max |y - y*| = {y_error:.3g} {y_unit} (band {band_y:.3g}), "
          f"max |{made.unactuated} - {made.z_target:g}| = {z_error:.3g} {z_unit} (band {band_z:.3g})")
    print(f"{made.gains} stabilise {made.name}" if settled
          else f"{made.gains} do not stabilise {made.name}; tune them: {tune}")
    return 0


def _inputs(source: str, system: System) -> list[Path]:
    """What a command that runs or exports ``system`` reads: its file (unless built in) and its components' FMUs."""
    return [*([Path(source)] if Path(source).is_file() else []), *(c.fmu for c in system.components)]


def _overrides(assignments: Sequence[str]) -> dict[str, str]:
    overrides = {}
    for assignment in assignments:
        name, eq, value = assignment.partition("=")
        if not eq or not name.strip():
            raise ConfigError(f"--set: expected INSTANCE.VAR=VALUE, received {assignment!r}")
        overrides[name.strip()] = value  # converted to the variable's FMI type by the engine
    return overrides


def _format(value: float | int | bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value) if isinstance(value, int) else f"{value:.6g}"


def _summary(name: str, result: Result, seconds: float, engine: str) -> str:
    values = " ".join(f"{signal}={_format(value)}" for signal, value in result.final().items())
    return f"{name}: t = {result.time[-1]:g} s, {len(result.time)} rows in {seconds:.3g} s ({engine} loop); {values}"


def _run(args: argparse.Namespace) -> int:
    given = {"stop_time": args.stop_time, "step_size": args.step_size, "output_interval": args.output_interval}
    if args.out is not None:
        check_file_target(args.out, "--out", "result.csv")  # before the run: a bad path must not cost it
    system = _load_run_system(args.system, {key: value for key, value in given.items() if value is not None})
    if args.out is not None:
        check_distinct([args.out], _inputs(args.system, system), "--out")
    overrides = _overrides(args.set)
    check_record(system, models := models_of(system), args.record)  # the system was checked on loading
    start = time.perf_counter()
    with Simulator(system, args.record, models=models) as simulator:
        try:
            result = simulator.run(overrides)
        except SimulationError as exc:
            if args.out is not None:
                exc.result.to_csv(args.out)
                print(f"orchestrate: partial result ({len(exc.result.time)} rows) written to {args.out}",
                      file=sys.stderr)
            raise
    if args.out is not None:
        result.to_csv(args.out)
    print(_summary(system.name, result, time.perf_counter() - start, simulator.engine))
    return 0


def _load_run_system(source: str, settings: dict[str, float]):
    """The system of ``orchestrate run``; a --step-size that the file's output_interval does not fit is blamed."""
    try:
        return load_system(source, settings)
    except ConfigError:
        if "step_size" not in settings or "output_interval" in settings:
            raise
        error = sys.exc_info()[1]
    try:
        own = load_system(source, {k: v for k, v in settings.items() if k != "step_size"})
    except ConfigError:
        raise error from None
    h, dt = settings["step_size"], own.settings.output_interval
    if dt is None or abs(dt / h - round(dt / h)) <= 1e-9 * (dt / h):
        raise error
    fits = h * math.ceil(dt / h)
    raise ConfigError(f"--step-size {h:g}: the system's output_interval = {dt:g} s is not a whole number of steps "
                      f"({dt / h:.6g}); pass --output-interval too (a multiple of the step, e.g. --output-interval "
                      f"{fits:.6g}), or choose a step that divides {dt:g} s (e.g. --step-size "
                      f"{dt / math.ceil(dt / h):.6g})") from None


def _report(args: argparse.Namespace) -> int:
    from .results.report import write_report

    print(write_report(Path(args.folder), args.signal))
    return 0


def _export(args: argparse.Namespace) -> int:
    from .results.mat import export_mat

    written = export_mat(Path(args.folder))
    print(f"{len(written)} .mat files in {Path(args.folder) / 'mat'}")
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from .api import read_sweep
    from .execution.sweep import run_sweep
    from .results.checks import checking

    if not args.sweep.endswith(".toml") and not Path(args.sweep).is_file():
        raise ConfigError(f"{args.sweep!r} is neither a command ({', '.join(COMMANDS)}) nor a sweep file; "
                          f"expected a command or a .toml file")
    plan = read_sweep(args.sweep, None if args.out is None else output_path(args.out, "--out")).plan
    ready = checking(plan, args.junit)  # before the runs: a bad --junit or reference costs none
    with _kept(plan.out, "finish the sweep"):
        outcome = run_sweep(plan, fresh=args.fresh, workers=args.workers)
    print(f"{plan.spec.name}: {counted(outcome.total, 'run')}, {outcome.ok} ok, {outcome.failed} failed "
          f"({counted(outcome.ran, 'run')} now in {outcome.seconds:.1f} s); results in {outcome.out}")
    if outcome.failed:
        failed = outcome.summary.loc[outcome.summary["status"] == "failed", "run"].tolist()
        shown = ", ".join(map(str, failed[:20])) + (", ..." if len(failed) > 20 else "")
        print(f"orchestrate: failed runs: {shown} (reasons in the 'error' column of summary.csv)", file=sys.stderr)
    return _after_checks(ready, outcome.out, args.junit, bool(outcome.failed))


def _after_checks(ready: Checking, folder: Path, junit: str | None, failed: bool) -> int:
    """Judge ``[checks]`` on the finished folder, print the table, write --junit; the exit status."""
    from .plan.checks import CHECK_FAILED

    report = ready.judge(folder)
    if report.results:
        print(report.table())
    if junit is not None:
        print(f"JUnit report: {report.write_junit(junit)}")
    if failed:
        return FAILED
    if not all(result.passed for result in report.results):
        print(f"orchestrate: {sum(not r.passed for r in report.results)} check results failed (exit status "
              f"{CHECK_FAILED}); the results are kept in {folder}", file=sys.stderr)
        return CHECK_FAILED
    return DONE


def _tune(args: argparse.Namespace) -> int:
    from .api import read_tune
    from .execution.tune import run_tune
    from .results.checks import checking

    plan = read_tune(args.file, None if args.out is None else output_path(args.out, "--out")).plan
    ready = checking(plan, args.junit)
    with _kept(plan.out, "resume the tuning"):
        outcome = run_tune(plan, fresh=args.fresh, workers=args.workers)
    best, default = outcome.best, outcome.default
    values = ", ".join(f"{key} = {value:.6g}" for key, value in best.values.items())
    print(f"{plan.spec.sweep.name}: {counted(outcome.candidates, 'candidate')} ({counted(outcome.ran, 'run')} now in "
          f"{outcome.seconds:.1f} s); {outcome.message}")
    print(f"best: candidate {best.id}: {values}; objective {best.score.objective:.6g} (defaults: "
          f"{default.score.objective:.6g})")
    if outcome.holdout:
        tuned, untuned = outcome.holdout["tuned"], outcome.holdout["default"]
        print(f"held-out scenarios: objective {tuned.objective:.6g} (defaults: {untuned.objective:.6g})")
    print(f"results in {outcome.out}")
    if not best.score.feasible:
        print(f"orchestrate: no feasible candidate: {best.score.reason}", file=sys.stderr)
    return _after_checks(ready, outcome.out, args.junit, not best.score.feasible)


def _export_ssp(args: argparse.Namespace) -> int:
    from .plan.sources import export_source

    check_file_target(args.out, "OUT.ssp", "system.ssp")
    check_distinct([args.out], [args.source] if Path(args.source).is_file() else [], "OUT.ssp")
    print(export_source(args.source, args.out))
    return 0


def _export_fmu(args: argparse.Namespace) -> int:
    from .system.container import export_fmu

    check_file_target(args.out, "OUT.fmu", "system.fmu")
    _refuse_study_file(args.system)
    system = load_system(args.system)
    check_distinct([args.out], _inputs(args.system, system), "OUT.fmu")
    print(export_fmu(system, args.out, models=models_of(system)))  # checked on loading
    return 0


def _refuse_study_file(source: str) -> None:
    """export-fmu takes one system: a sweep or tune file gets the command that takes it."""
    path = Path(source)
    if path.suffix != ".toml" or not path.is_file():
        return
    try:
        data = read_toml(path, "file")[2]
    except ConfigError:
        return  # load_system gives the precise message
    if "components" not in data and any(key in data for key in ("sweep", "tune", "metrics", "system", "name")):
        also = "" if "tune" in data else f", or export the sweep's runs with orchestrate export-ssp {source} OUT.ssp"
        raise ConfigError(f"{source} is a {'tune' if 'tune' in data else 'sweep'} file; export-fmu takes one system "
                          f"(a built-in name, a system file or an .ssp): give its system file{also}")


@contextlib.contextmanager
def _kept(folder: Path, finish: str) -> Iterator[None]:
    """Say, when a sweep or a tuning is interrupted or cannot write, that its finished runs are kept and how to go on."""
    try:
        yield
    except KeyboardInterrupt as exc:
        exc.add_note(f"the finished runs are kept in {folder}: run the same command again to {finish}")
        raise
    except OutputError as exc:
        exc.add_note(f"the finished runs are kept in {folder}: make it writable (or free space) and run the same "
                     f"command again to {finish}")
        raise


def _line(exc: BaseException, text: str) -> str:
    return "; ".join([text, *getattr(exc, "__notes__", ())])


def _reported(handler: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """The one error handler of every command: each error the project raises, Ctrl-C and SIGTERM become one
    line on stderr and the exit status of the module docstring."""

    @functools.wraps(handler)
    def run(args: argparse.Namespace) -> int:
        try:
            with interruptible():
                return handler(args)
        except KeyboardInterrupt as exc:
            terminated = isinstance(exc, Terminated)
            print(f"orchestrate: {_line(exc, 'terminated (SIGTERM)' if terminated else 'interrupted')}", file=sys.stderr)
            return TERMINATED if terminated else INTERRUPTED
        except ConfigError as exc:
            print(f"orchestrate: error: {_line(exc, str(exc))}", file=sys.stderr)
            return BAD_INPUT
        except OutputError as exc:
            print(f"orchestrate: error: {_line(exc, str(exc))}", file=sys.stderr)
            return FAILED
        except SimulationError as exc:
            print(f"orchestrate: simulation failed: {_line(exc, str(exc))}", file=sys.stderr)
            return FAILED
        except MemoryError:
            print("orchestrate: error: out of memory; what was written before is kept (a shorter run, fewer "
                  "recorded signals or fewer workers need less)", file=sys.stderr)
            return FAILED
        except OSError as exc:  # the file system failed where no check could foresee it (a full disk, say)
            where = f"{exc.filename}: " if exc.filename else ""
            print(f"orchestrate: error: {where}{exc.strerror or exc}; what was written before is kept", file=sys.stderr)
            return FAILED

    return run


class _BuildNotes(logging.Handler):
    """The builder's notes (which FMU an automatic build makes, and why) on the current stderr."""

    def emit(self, record: logging.LogRecord) -> None:
        print(f"orchestrate: {record.getMessage()}", file=sys.stderr)


def _show_build_notes() -> None:
    notes = logging.getLogger(build.__name__)
    if not any(isinstance(handler, _BuildNotes) for handler in notes.handlers):
        notes.addHandler(_BuildNotes())
        notes.setLevel(logging.INFO)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``orchestrate``; returns the exit status."""
    args = list(sys.argv[1:] if argv is None else argv)
    _show_build_notes()
    if args and not args[0].startswith("-") and args[0] not in COMMANDS:
        namespace = _sweep_parser().parse_args(args)
        namespace.handler = _sweep
    else:
        namespace = _parser().parse_args(args)
    engine = os.environ.get(ENGINE_VARIABLE)
    if getattr(namespace, "engine", None):  # the environment carries it to the worker processes
        os.environ[ENGINE_VARIABLE] = namespace.engine
    try:
        return _reported(namespace.handler)(namespace)
    finally:
        if engine is None:
            os.environ.pop(ENGINE_VARIABLE, None)
        else:
            os.environ[ENGINE_VARIABLE] = engine


if __name__ == "__main__":
    sys.exit(main())
