"""Command line ``orchestrate``.

    orchestrate build [NAME ...]          build the named project FMUs, or all of them
    orchestrate run SYSTEM [options]      run a built-in system or a system TOML file once

Exit status: 0 on success; 1 when a run fails (SimulationError: the partial result is still
written to ``--out``); 2 for an invalid system, name, value or usage (ConfigError).
A first argument that is not a command is reserved for sweep files (``orchestrate sweep.toml``).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

from fmus import build

from .engine import Result, Simulator
from .errors import ConfigError, SimulationError, unknown_name
from .system import builtin_systems, load_system

__all__ = ["COMMANDS", "main"]

COMMANDS = ("build", "run")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="orchestrate", description="Co-simulation of the project's FMUs.")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    build_command = commands.add_parser("build", help="build project FMUs into fmus/dist/")
    build_command.add_argument("names", nargs="*", metavar="NAME", help="FMUs to build (default: all)")
    build_command.set_defaults(handler=_build)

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
    run.set_defaults(handler=_run)
    return parser


def _build(args: argparse.Namespace) -> int:
    names = build.available()
    for name in args.names:
        if name not in names:
            raise unknown_name("project FMU", name, names)
    for path in [build.build(name) for name in args.names] if args.names else build.build_all():
        print(path)
    return 0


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


def _summary(name: str, result: Result, seconds: float) -> str:
    values = " ".join(f"{signal}={_format(value)}" for signal, value in result.final().items())
    return f"{name}: t = {result.time[-1]:g} s, {len(result.time)} rows in {seconds:.3g} s; {values}"


def _run(args: argparse.Namespace) -> int:
    given = {"stop_time": args.stop_time, "step_size": args.step_size, "output_interval": args.output_interval}
    system = load_system(args.system, {key: value for key, value in given.items() if value is not None})
    overrides = _overrides(args.set)
    start = time.perf_counter()
    with Simulator(system, args.record) as simulator:
        try:
            result = simulator.run(overrides)
        except SimulationError as exc:
            if args.out:
                exc.result.to_csv(args.out)
                print(f"orchestrate: partial result ({len(exc.result.time)} rows) written to {args.out}",
                      file=sys.stderr)
            raise
    if args.out:
        result.to_csv(args.out)
    print(_summary(system.name, result, time.perf_counter() - start))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``orchestrate``; returns the exit status."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args and not args[0].startswith("-") and args[0] not in COMMANDS:
        print(f"orchestrate: {args[0]!r} is not a command (expected one of {', '.join(COMMANDS)}); "
              "sweep files are not supported yet", file=sys.stderr)
        return 2
    namespace = _parser().parse_args(args)
    try:
        return namespace.handler(namespace)
    except ConfigError as exc:
        print(f"orchestrate: error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"orchestrate: simulation failed: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
