"""What the benchmark scripts share: command line, interleaved timing, tables, the closed loops.

The machines are shared and noisy, so a benchmark never trusts one absolute time: it runs
the variants it compares in rounds, every variant once per round in a rotating order, and
reports the minimum (the least disturbed run) and the median over the rounds, and ratios of
minimums. Single-process runs are timed in CPU time, which other jobs disturb less than
wall-clock time (they still share the caches and the cores' turbo budget).

The scripts run as ``python benchmarks/NAME.py`` (this folder first on sys.path) against the
installed project (``pip install -e .``).
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import shutil
import statistics
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from operator import attrgetter
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from controllers.cart_pendulum.params import cart_pendulum_law
from controllers.quadcopter.params import quadcopter_law
from fmus.inprocess import ClosedLoopRun, simulate_closed_loop
from fmus.cart_pendulum import physics as cart_pendulum
from fmus.quadcopter import physics as quadcopter
from fmus.integrate import Dynamics
from orchestrator.plan.sweep import SweepPlan, parse_sweep, prepare
from orchestrator.system.loader import load_system
from orchestrator.system.model import StartValue, System

__all__ = ["Timing", "Pure", "Instance", "LOOPS", "PURE", "options", "interleaved", "rounds", "print_table", "ratio",
           "fit_exponent", "closed_loop", "with_start", "in_process", "sweep_axis", "sweep_values", "sweep_plan"]

LOOPS = ("cart_pendulum_nstsmc", "quadcopter_nstsmc")
"""The closed loops the issue measures (built-in systems, 1 ms step)."""

_PLANT_DEFAULT_SUBSTEP = 1e-3  # the plant FMUs' default max_substep (fmus/<plant>/plant.py)


@dataclass(frozen=True)
class Pure:
    """The pure functions behind a controller FMU and its plant FMU (the in-process route).

    Attributes:
        law: builds the control law from parameter values (the FMU's parameters).
        to_input: the plant input from the law's step result.
        dynamics: the plant's pure function.
        params: the plant's parameter dataclass.
        states: the plant's state names, in the order ``dynamics`` uses.
    """

    law: Callable[..., Any]
    to_input: Callable[[Any], Any]
    dynamics: Dynamics
    params: type
    states: tuple[str, ...]


_CART = ("x", "v", "theta", "omega")
_QUAD = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")
_cart = partial(Pure, to_input=attrgetter("F"), dynamics=cart_pendulum.dynamics,
                params=cart_pendulum.CartPendulumParams, states=_CART)
_quad = partial(Pure, to_input=attrgetter("w"), dynamics=quadcopter.dynamics,
                params=quadcopter.QuadcopterParams, states=_QUAD)
PURE = {
    "CartPendulumNSTSMC": _cart(partial(cart_pendulum_law, "nstsmc")),
    "CartPendulumTwisting": _cart(partial(cart_pendulum_law, "twisting")),
    "CartPendulumSMC": _cart(partial(cart_pendulum_law, "smc")),
    "CartPendulumLQR": _cart(partial(cart_pendulum_law, "lqr")),
    "QuadcopterNSTSMC": _quad(partial(quadcopter_law, "nstsmc")),
    "QuadcopterFOSMC": _quad(partial(quadcopter_law, "fosmc")),
}
"""The pure functions of each controller FMU (by FMU name) and of its plant."""


@dataclass(frozen=True)
class Timing:
    """Seconds of the rounds of one variant (on the clock :func:`interleaved` used)."""

    samples: tuple[float, ...]

    @property
    def best(self) -> float:
        """The minimum: the run least disturbed by other jobs."""
        return min(self.samples)

    @property
    def median(self) -> float:
        """The median over the rounds."""
        return statistics.median(self.samples)


def options(description: str, argv: Sequence[str] | None = None, *, repeats: int = 5,
            quick_repeats: int = 2) -> argparse.Namespace:
    """Parse ``--quick`` and ``--repeats`` for a benchmark script.

    Args:
        description: the script's one-line purpose, for ``--help``.
        argv: the arguments (default: ``sys.argv[1:]``).
        repeats: default number of rounds.
        quick_repeats: number of rounds with ``--quick``.
    """
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--quick", action="store_true", help="short runs and few rounds (a smoke test)")
    parser.add_argument("--repeats", type=int,
                        help=f"rounds per variant (default {repeats}, {quick_repeats} with --quick)")
    args = parser.parse_args(argv)
    if args.repeats is None:
        args.repeats = quick_repeats if args.quick else repeats
    if args.repeats < 1:
        parser.error(f"--repeats must be >= 1, received {args.repeats}")
    return args


def interleaved(variants: Mapping[str, Callable[[], object]], repeats: int, warmup: bool = True,
                clock: Callable[[], float] = time.process_time) -> dict[str, Timing]:
    """Time every variant ``repeats`` times, one run of each per round, rotating the order.

    Args:
        variants: name -> a callable doing one complete run.
        repeats: number of rounds.
        warmup: run every variant once, untimed, first (imports, caches, first allocations).
        clock: the process's CPU time by default: for a single-threaded run it is what the run
            costs, and other jobs on the machine disturb it far less than wall-clock time.
    """
    if warmup:
        for run in variants.values():
            run()
    samples: dict[str, list[float]] = {name: [] for name in variants}
    for name in rounds(list(variants), repeats):
        gc.collect()  # garbage of the previous variant must not be collected on this one's time
        start = clock()
        variants[name]()
        samples[name].append(clock() - start)
    return {name: Timing(tuple(values)) for name, values in samples.items()}


def rounds(names: Sequence[str], repeats: int) -> Iterator[str]:
    """``names`` ``repeats`` times, rotated by one each round, so no variant always runs first."""
    for round_ in range(repeats):
        shift = round_ % len(names)
        yield from [*names[shift:], *names[:shift]]


def ratio(numerator: float, denominator: float) -> str:
    """``numerator / denominator`` formatted as ``1.23x``."""
    return f"{numerator / denominator:.2f}x"


def print_table(title: str, headers: Sequence[str], rows: Sequence[Sequence[object]]) -> None:
    """Print a left-aligned text table under ``title``; floats with 4 significant digits."""
    cells = [[f"{v:.4g}" if isinstance(v, float) else str(v) for v in row] for row in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) for i, h in enumerate(headers)]
    print(f"\n{title}")
    print("  ".join(h.ljust(w) for h, w in zip(headers, widths)))
    print("  ".join("-" * w for w in widths))
    for row in cells:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)))


def fit_exponent(x: Sequence[float], y: Sequence[float]) -> float:
    """The exponent p of the least-squares fit y = c x^p (a straight line in log-log)."""
    slope, _ = np.polyfit(np.log(x), np.log(y), 1)
    return float(slope)


def closed_loop(name: str, stop_time: float, **settings: object) -> System:
    """A built-in closed loop (``plant`` and ``controller``) with the given stop time and other settings."""
    return load_system(name).with_settings(stop_time=stop_time, **settings)


def with_start(system: System, instance: str, **values: StartValue) -> System:
    """``system`` with more start values for ``instance`` (e.g. ``rbf_on=False``)."""
    components = tuple(dataclasses.replace(c, start={**c.start, **values}) if c.name == instance else c
                       for c in system.components)
    return dataclasses.replace(system, components=components)


def in_process(system: System) -> Callable[[], ClosedLoopRun]:
    """One run of ``system`` without FMI: its FMUs' pure functions in :func:`fmus.inprocess.simulate_closed_loop`.

    The law is built afresh in every run, as the controller FMU builds it at initialization.
    """
    plant, controller = system.component("plant"), system.component("controller")
    pure = PURE[controller.fmu.stem]
    start = dict(plant.start)
    params = pure.params(**{f.name: start[f.name] for f in dataclasses.fields(pure.params) if f.name in start})
    x0 = [float(start.get(f"{name}0", 0.0)) for name in pure.states]
    settings = system.settings
    return lambda: simulate_closed_loop(
        pure.law(**controller.start).step, pure.to_input, pure.dynamics, params, x0,
        step_size=settings.step_size, n_steps=settings.n_steps, start_time=settings.start_time,
        max_substep=float(start.get("max_substep", _PLANT_DEFAULT_SUBSTEP)))


def sweep_axis(loop: str) -> str:
    """The start value the benchmark sweeps vary: the plant's initial angle or height."""
    return "plant.theta0" if loop.startswith("cart") else "plant.z0"


def sweep_values(runs: int) -> list[float]:
    """The swept values of a benchmark sweep of ``runs`` runs (a grid on [0.05, 0.3])."""
    return np.linspace(0.05, 0.3, runs).tolist()


def sweep_plan(folder: Path, loop: str, runs: int, stop_time: float, kind: str = "local") -> SweepPlan:
    """A prepared sweep of ``runs`` runs of a built-in closed loop over :func:`sweep_values`.

    Everything is recorded, as by default. Results go to ``folder/<kind>-<runs>``.

    Args:
        folder: where the sweep file is notionally and the results go.
        loop: a built-in closed loop.
        runs: number of runs.
        stop_time: stop time of every run [s].
        kind: the executor, ``local`` or ``dask``.
    """
    spec = parse_sweep({"name": f"bench-{kind}-{runs}", "system": loop, "simulation": {"stop_time": stop_time},
                        "sweep": {"mode": "grid", "axes": {sweep_axis(loop): {"values": sweep_values(runs)}}},
                        "executor": {"kind": kind}}, folder / f"bench-{kind}-{runs}.toml")
    return prepare(spec, folder / f"{kind}-{runs}")


class Instance:
    """One FMU instantiated with plain fmpy (no engine), for the hand-written loops.

    Args:
        path: the FMU file.
        name: the instance name.
    """

    def __init__(self, path: Path, name: str) -> None:
        description = read_model_description(str(path))
        self.variables = {v.name: v for v in description.modelVariables}
        self._directory = extract(str(path))
        self.fmu = FMU2Slave(guid=description.guid, unzipDirectory=self._directory,
                             modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self._used = False

    def start(self, start_time: float, stop_time: float, values: Mapping[str, StartValue]) -> None:
        """Reset (from the second run on), set up, and initialize with ``values`` by variable name."""
        fmu = self.fmu
        if self._used:
            fmu.reset()
        self._used = True
        fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
        fmu.enterInitializationMode()
        for name, value in values.items():
            variable = self.variables[name]
            setter = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean}[variable.type]
            setter([variable.valueReference], [value])
        fmu.exitInitializationMode()

    def vrs(self, names: Sequence[str]) -> list[int]:
        """The value references of ``names``."""
        return [self.variables[n].valueReference for n in names]

    def close(self) -> None:
        """Free the instance and delete the extracted files."""
        self.fmu.freeInstance()
        shutil.rmtree(self._directory, ignore_errors=True)
