"""The FMI price: a closed loop through its FMUs (the engine) vs the same pure functions in one Python loop.

The in-process route (:mod:`fmus.inprocess`) runs the law's ``step`` and the plant's RK4 with
the same sampled-data timing and no FMI at all, so the difference is what FMI costs. A
third route splits it: the FMU classes (:func:`fmus.build.fmu_class`)
instantiated as plain Python objects and driven with the calls the engine makes through FMI
(set_real, do_step, get_real of every recorded Real output), without the FMI C layer (ctypes, pythonfmu's C++
wrapper) and the engine. All routes must end in the same state (checked before timing).

    python benchmarks/fmi_price.py [--quick] [--repeats N]
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from common import LOOPS, PURE, closed_loop, in_process, interleaved, options, print_table, ratio
from fmus.build import fmu_class
from orchestrator.engine.simulator import Simulator
from orchestrator.system.model import System

__all__ = ["AdapterLoop", "main"]

_AGREE = 1e-9  # relative: the routes do the same arithmetic (tests: round-off only)


class AdapterLoop:
    """The closed loop through the FMU classes as Python objects: our adapters without FMI.

    Args:
        system: a built-in closed loop of project FMUs, Real connections only.
    """

    def __init__(self, system: System) -> None:
        self.system = system
        self._classes = {c.name: fmu_class(c.fmu.stem) for c in system.components}

    def run(self) -> dict[str, float]:
        """One run from the start values; return the final recorded Reals (``instance.variable``)."""
        system, settings = self.system, self.system.settings
        slaves, outputs = {}, {}
        for component in system.components:
            slave = slaves[component.name] = self._classes[component.name](instance_name=component.name)
            variables = {v.name: v for v in slave.vars.values()}
            for name, value in component.start.items():
                setter = {"Real": slave.set_real, "Integer": slave.set_integer, "Boolean": slave.set_boolean}
                setter[type(variables[name]).__name__.removeprefix("_Unit")]([variables[name].value_reference],
                                                                           [value])
            slave.enter_initialization_mode()
            slave.exit_initialization_mode()
            outputs[component.name] = [v for v in variables.values()
                                       if v.causality.name == "output" and type(v).__name__ != "Integer"]
        index = {f"{name}.{v.name}": (name, i) for name, vs in outputs.items() for i, v in enumerate(vs)}
        steps = []
        for name in system.order:
            slave = slaves[name]
            into = [c for c in system.connections if c.target_instance == name]
            targets = {v.name: v.value_reference for v in slave.vars.values()}
            steps.append((name, slave, [targets[c.target_variable] for c in into], [index[c.source] for c in into],
                          [v.value_reference for v in outputs[name]]))
        values = {name: slaves[name].get_real([v.value_reference for v in vs]) for name, vs in outputs.items()}
        t0, h = settings.start_time, settings.step_size
        for k in range(settings.n_steps):
            t = t0 + k * h
            for name, slave, in_vrs, sources, out_vrs in steps:
                slave.set_real(in_vrs, [values[source][i] for source, i in sources])
                if not slave.do_step(t, h):
                    raise RuntimeError(f"{name}: do_step failed at t = {t}")
                values[name] = slave.get_real(out_vrs)
        return {qualified: values[name][i] for qualified, (name, i) in index.items()}


def main(argv: Sequence[str] | None = None) -> None:
    """Time the routes for each closed loop; print the table and the ratios."""
    args = options(__doc__.splitlines()[0], argv)
    stop = 1.0 if args.quick else 20.0
    summary = []
    for loop in LOOPS:
        system = closed_loop(loop, stop)
        states = [f"plant.{s}" for s in PURE[system.component("controller").fmu.stem].states]
        plain, adapters = in_process(system), AdapterLoop(system)
        with Simulator(system) as simulator:  # the default record: every output, as users run it
            through_fmus = simulator.run()
            end = np.array([through_fmus[s][-1] for s in states])
            for route, state in (("in-process", plain().states[-1]), ("adapters", [adapters.run()[s] for s in states])):
                if not np.allclose(end, state, rtol=_AGREE, atol=_AGREE):
                    raise RuntimeError(f"{loop}: the FMUs end at {end}, the {route} route at {state}")
            timings = interleaved({"through the FMUs (engine)": simulator.run,
                                   "FMU classes in Python (no FMI)": adapters.run,
                                   "in-process (no FMI, no adapters)": plain}, args.repeats)
        steps = system.settings.n_steps
        fmi, python, pure = (t.best for t in timings.values())
        print_table(f"{loop}: {stop:g} s, {steps} steps, {args.repeats} rounds",
                    ("route", "best [s]", "median [s]", "us/step", "vs in-process"),
                    [(name, t.best, t.median, t.best / steps * 1e6, ratio(t.best, pure))
                     for name, t in timings.items()])
        summary.append((loop, ratio(fmi, pure), (fmi - pure) / steps * 1e6, (python - pure) / steps * 1e6,
                        (fmi - python) / steps * 1e6))
    print("\nratio FMUs / in-process (the FMI price), and its parts per step:")
    for loop, price, per_step, adapters, c_layer in summary:
        print(f"  {loop}: {price} ({per_step:.1f} us per step: adapters {adapters:.1f} us, "
              f"FMI C layer and engine {c_layer:.1f} us)")


if __name__ == "__main__":
    main()
