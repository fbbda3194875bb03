"""Controller cost: one do_step of each controller FMU in microseconds, and of its law without FMI.

Each controller FMU runs alone: its inputs are set, untimed, to the states of its closed
loop (from the in-process route), and every fmi2DoStep is timed on its own; the law's
``step`` is timed the same way on the same states. The median over the calls is robust to
the other jobs on the machine (a preempted call is an outlier, not a shift). The NSTSMC runs
with its RBF estimator on and off; the baselines are twisting, linear SMC, LQR (cart-pendulum)
and the fractional-order SMC (quadcopter).

    python benchmarks/controller_cost.py [--quick] [--repeats N]
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence

from fmpy.fmi2 import fmi2Real, fmi2True, fmi2ValueReference

from common import PURE, Instance, closed_loop, in_process, options, print_table, ratio, with_start
from orchestrator.system import System

__all__ = ["CONTROLLERS", "main"]

CONTROLLERS = (
    ("cart NSTSMC, RBF on", "cart_pendulum_nstsmc", {}),
    ("cart NSTSMC, RBF off", "cart_pendulum_nstsmc", {"rbf_on": False}),
    ("cart twisting", "cart_pendulum_twisting", {}),
    ("cart linear SMC", "cart_pendulum_smc", {}),
    ("cart LQR", "cart_pendulum_lqr", {}),
    ("quadcopter NSTSMC, RBF on", "quadcopter_nstsmc", {}),
    ("quadcopter NSTSMC, RBF off", "quadcopter_nstsmc", {"rbf_on": False}),
    ("quadcopter FOSMC", "quadcopter_fosmc", {}),
)
"""(label, built-in system, controller start values)."""


def _fmu_pass(instance: Instance, system: System, states: list[tuple[float, ...]]) -> list[int]:
    """One pass of the controller FMU over the states: the duration of every fmi2DoStep [ns]."""
    settings = system.settings
    controller = system.component("controller")
    instance.start(settings.start_time, settings.end_time, controller.start)
    fmu, names = instance.fmu, PURE[controller.fmu.stem].states
    vr = (fmi2ValueReference * len(names))(*instance.vrs(names))
    values = (fmi2Real * len(names))()
    set_real, do_step, c, n = fmu.dll.fmi2SetReal, fmu.dll.fmi2DoStep, fmu.component, len(names)
    t0, h, clock = settings.start_time, settings.step_size, time.perf_counter_ns
    durations = []
    for k, state in enumerate(states):
        values[:] = state
        if set_real(c, vr, n, values) > 1:
            raise RuntimeError("fmi2SetReal failed")
        start = clock()
        status = do_step(c, t0 + k * h, h, fmi2True)
        durations.append(clock() - start)
        if status > 1:
            raise RuntimeError(f"fmi2DoStep failed at t = {t0 + k * h}")
    fmu.terminate()
    return durations


def _law_pass(system: System, states: list[tuple[float, ...]]) -> list[int]:
    """One pass of the law (built afresh) over the states: the duration of every ``step`` [ns]."""
    settings = system.settings
    controller = system.component("controller")
    step = PURE[controller.fmu.stem].law(**controller.start).step
    t0, h, clock = settings.start_time, settings.step_size, time.perf_counter_ns
    durations = []
    for k, state in enumerate(states):
        start = clock()
        step(t0 + k * h, state, h)
        durations.append(clock() - start)
    return durations


def main(argv: Sequence[str] | None = None) -> None:
    """Time every controller and print the table."""
    args = options(__doc__.splitlines()[0], argv)
    stop = 0.2 if args.quick else 2.0
    rows, cost = [], {}
    for label, loop, start in CONTROLLERS:
        system = with_start(closed_loop(loop, stop), "controller", **start)
        states = [tuple(map(float, s)) for s in in_process(system)().states[:-1]]
        instance = Instance(system.component("controller").fmu, "controller")
        try:
            fmu_us, law_us = [], []
            for _ in range(args.repeats):  # interleaved: a disturbance hits both the same way
                fmu_us.append(statistics.median(_fmu_pass(instance, system, states)) / 1e3)
                law_us.append(statistics.median(_law_pass(system, states)) / 1e3)
        finally:
            instance.close()
        cost[label] = fmu_best = min(fmu_us)
        law_best = min(law_us)
        nstsmc = cost[f"{label.split()[0]} NSTSMC, RBF on"]  # the first row of each plant
        rows.append((label, fmu_best, law_best, fmu_best - law_best, ratio(fmu_best, law_best),
                     ratio(fmu_best, nstsmc)))
    print_table(f"one do_step, median over {len(states)} steps, best of {args.repeats} rounds",
                ("controller", "FMU do_step [us]", "law.step [us]", "FMI part [us]", "FMU / law",
                 "vs NSTSMC RBF on"), rows)
    print("\nratio NSTSMC do_step with RBF on / off:")
    for plant in ("cart", "quadcopter"):
        print(f"  {plant}: {ratio(cost[f'{plant} NSTSMC, RBF on'], cost[f'{plant} NSTSMC, RBF off'])}")


if __name__ == "__main__":
    main()
