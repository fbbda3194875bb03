"""Controller cost: one do_step of each controller FMU in microseconds, and of its law without FMI.

Each controller FMU runs alone: its inputs are set, untimed, to the states of its closed
loop (from the in-process route), and every fmi2DoStep is timed on its own; a fresh law
steps through the same states in lockstep, each of its ``step`` calls timed right next to
the FMU's. The median over the calls is robust to the other jobs on the machine (a
preempted call is an outlier, not a shift). The NSTSMC runs
with its RBF estimator on and off; the baselines are twisting, linear SMC, LQR (cart-pendulum)
and the fractional-order SMC (quadcopter).

    python benchmarks/controller_cost.py [--quick] [--repeats N]
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence

from fmpy.fmi2 import fmi2Real, fmi2True, fmi2ValueReference, fmi2Warning

from common import PURE, Instance, closed_loop, in_process, options, print_table, ratio, with_start
from orchestrator.system.model import System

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


def _lockstep(instance: Instance, system: System, states: list[tuple[float, ...]]) -> tuple[list[int], list[int]]:
    """One pass over the states, the FMU and a fresh law in lockstep: each one's step durations [ns].

    At every state both run, one right after the other (which one first alternates), so a
    disturbance from another job hits both alike.
    """
    settings = system.settings
    controller = system.component("controller")
    instance.start(settings.start_time, settings.end_time, controller.start)
    pure = PURE[controller.fmu.stem]
    law = pure.law(**controller.start).step
    fmu = instance.fmu
    vr = (fmi2ValueReference * len(pure.states))(*instance.vrs(pure.states))
    values = (fmi2Real * len(pure.states))()
    set_real, do_step, c, n = fmu.dll.fmi2SetReal, fmu.dll.fmi2DoStep, fmu.component, len(pure.states)
    t0, h, clock = settings.start_time, settings.step_size, time.perf_counter_ns
    fmu_ns, law_ns = [], []
    for k, state in enumerate(states):
        t = t0 + k * h
        values[:] = state
        if set_real(c, vr, n, values) > fmi2Warning:
            raise RuntimeError(f"fmi2SetReal failed at t = {t}")
        for which in ((0, 1) if k % 2 else (1, 0)):
            start = clock()
            if which:
                status = do_step(c, t, h, fmi2True)
                fmu_ns.append(clock() - start)
                if status > fmi2Warning:
                    raise RuntimeError(f"fmi2DoStep failed at t = {t}")
            else:
                law(t, state, h)
                law_ns.append(clock() - start)
    fmu.terminate()
    return fmu_ns, law_ns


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
            for _ in range(args.repeats):
                fmu_ns, law_ns = _lockstep(instance, system, states)
                fmu_us.append(statistics.median(fmu_ns) / 1e3)
                law_us.append(statistics.median(law_ns) / 1e3)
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
