"""Engine overhead: the orchestrator's Simulator vs a minimal hand-written fmpy loop over the same FMUs.

The hand loop does per step, per FMU in the Gauss-Seidel order: set the connected inputs,
doStep, get the connected outputs, and checks the statuses; nothing else (no recording, no
NaN check). Two spellings of it: fmpy's high-level ``setReal/doStep/getReal`` (what a user
writes first) and the raw ctypes functions with preallocated arrays (the floor). The engine
runs twice on its Python loop: recording every output (its default) and recording only the
connected outputs (what the hand loop reads), and once on its compiled loop (issue 26),
recording every output. Target of issue 9, for the Python loop: engine / floor <= 1.15.

    python benchmarks/engine_overhead.py [--quick] [--repeats N]
"""

from __future__ import annotations

from collections.abc import Sequence

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Real, fmi2True, fmi2ValueReference, fmi2Warning

from common import LOOPS, Instance, closed_loop, interleaved, options, print_table, ratio
from orchestrator.engine import kernel
from orchestrator.engine.simulator import Simulator
from orchestrator.system.model import System

__all__ = ["HandLoop", "main"]

TARGET = 1.15
_AGREE = 1e-9  # the loops compute the same arithmetic; only the final state is compared


class HandLoop:
    """The minimal fmpy loop over a system of two FMUs that feed each other (Real connections).

    Args:
        system: two components; every input of one is connected from the other.
        raw: call the ctypes functions directly (else fmpy's setReal/doStep/getReal).
    """

    def __init__(self, system: System, raw: bool) -> None:
        self.system = system
        self.raw = raw
        self._instances = {c.name: Instance(c.fmu, c.name) for c in system.components}
        # Each FMU reads exactly the outputs the other one takes, in connection order, so one
        # array is both the get target of the source and the set source of the target.
        self._plan = []
        for name in system.order:
            into = [c for c in system.connections if c.target_instance == name]
            out_of = [c for c in system.connections if c.source_instance == name]
            sources = {c.source_instance for c in into}
            if len(sources) != 1 or {c.target_instance for c in out_of} != sources:
                raise ValueError("HandLoop: expected two FMUs, each feeding the other")
            instance = self._instances[name]
            self._plan.append((name, instance.vrs([c.target_variable for c in into]),
                               instance.vrs([c.source_variable for c in out_of]), sources.pop(),
                               [c.source for c in out_of]))

    def run(self) -> dict[str, float]:
        """Run once from the start values; return the connected outputs at the end (``instance.variable``)."""
        settings = self.system.settings
        t0, h, n = settings.start_time, settings.step_size, settings.n_steps
        for component in self.system.components:
            self._instances[component.name].start(t0, settings.end_time, component.start)
        outputs = {name: self._instances[name].fmu.getReal(out_vrs) for name, _, out_vrs, _, _ in self._plan}
        (self._loop_raw if self.raw else self._loop_fmpy)(outputs, t0, h, n)
        for instance in self._instances.values():
            instance.fmu.terminate()
        return {qualified: value for name, _, _, _, names in self._plan
                for qualified, value in zip(names, outputs[name])}

    def _loop_fmpy(self, outputs: dict[str, list[float]], t0: float, h: float, n: int) -> None:
        steps = [(name, self._instances[name].fmu, in_vrs, out_vrs, source)
                 for name, in_vrs, out_vrs, source, _ in self._plan]
        for k in range(n):
            t = t0 + k * h
            for name, fmu, in_vrs, out_vrs, source in steps:
                fmu.setReal(in_vrs, outputs[source])
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
                outputs[name] = fmu.getReal(out_vrs)

    def _loop_raw(self, outputs: dict[str, list[float]], t0: float, h: float, n: int) -> None:
        arrays = {name: (fmi2Real * len(values))(*values) for name, values in outputs.items()}
        steps = []
        for name, in_vrs, out_vrs, source, _ in self._plan:
            fmu = self._instances[name].fmu
            steps.append((fmu.component, fmu.dll.fmi2SetReal, (fmi2ValueReference * len(in_vrs))(*in_vrs),
                          len(in_vrs), arrays[source], fmu.dll.fmi2DoStep, fmu.dll.fmi2GetReal,
                          (fmi2ValueReference * len(out_vrs))(*out_vrs), len(out_vrs), arrays[name]))
        for k in range(n):
            t = t0 + k * h
            for c, set_real, in_vr, n_in, in_values, do_step, get_real, out_vr, n_out, out_values in steps:
                status = set_real(c, in_vr, n_in, in_values)
                if status > fmi2Warning:
                    raise FMICallException("fmi2SetReal", status)
                status = do_step(c, t, h, fmi2True)
                if status > fmi2Warning:
                    raise FMICallException("fmi2DoStep", status)
                status = get_real(c, out_vr, n_out, out_values)
                if status > fmi2Warning:
                    raise FMICallException("fmi2GetReal", status)
        for name, values in arrays.items():
            outputs[name] = list(values)

    def close(self) -> None:
        """Free the instances and delete the extracted files."""
        for instance in self._instances.values():
            instance.close()


def main(argv: Sequence[str] | None = None) -> None:
    """Run the comparison for each closed loop and print the table and the ratios."""
    args = options(__doc__.splitlines()[0], argv)
    stop = 1.0 if args.quick else 20.0
    summary = []
    for loop in LOOPS:
        system = closed_loop(loop, stop)
        connected = [c.source for c in system.connections]
        full, lean = Simulator(system, engine="python"), Simulator(system, record=connected, engine="python")
        compiled = Simulator(system, engine="compiled" if kernel.choose("auto") == "compiled" else "python")
        fmpy_loop, raw_loop = HandLoop(system, raw=False), HandLoop(system, raw=True)
        try:
            final = full.run().final()
            for hand in (fmpy_loop, raw_loop):
                for name, value in hand.run().items():
                    if abs(value - final[name]) > _AGREE * max(1.0, abs(value)):
                        raise RuntimeError(f"{loop}: the hand loop ends at {name} = {value!r}, "
                                           f"the engine at {final[name]!r}")
            timings = interleaved({
                "engine, record every output": full.run,
                "engine, record the connected outputs": lean.run,
                f"engine, {compiled.engine} loop, record every output": compiled.run,
                "hand loop, fmpy setReal/doStep/getReal": fmpy_loop.run,
                "hand loop, raw ctypes (floor)": raw_loop.run,
            }, args.repeats)
        finally:
            for closable in (full, lean, compiled, fmpy_loop, raw_loop):
                closable.close()
        floor = timings["hand loop, raw ctypes (floor)"].best
        steps = system.settings.n_steps
        print_table(f"{loop}: {stop:g} s, h = {system.settings.step_size:g} s, {steps} steps, "
                    f"{args.repeats} rounds",
                    ("variant", "best [s]", "median [s]", "us/step", "vs floor"),
                    [(name, t.best, t.median, t.best / steps * 1e6, ratio(t.best, floor))
                     for name, t in timings.items()])
        summary.append((loop, ratio(timings["engine, record every output"].best, floor),
                        ratio(timings["engine, record the connected outputs"].best, floor),
                        ratio(timings[f"engine, {compiled.engine} loop, record every output"].best, floor)))
    print(f"\nratio engine / hand loop (raw ctypes), target <= {TARGET:g}x for the Python loop:")
    for loop, everything, connected, kernel_loop in summary:
        print(f"  {loop}: {everything} recording every output, {connected} recording the connected outputs; "
              f"{compiled.engine} loop {kernel_loop} recording every output")


if __name__ == "__main__":
    main()
