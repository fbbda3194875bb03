"""The master loop's floor: us per step of a plain C loop, the Python loop, the compiled loop and libcosim.

Per step cost = (time of a long run - time of a short run) / (difference in steps), so that
instantiation, initialization and the first calls drop out, as in issue 26's table. Every
variant runs the same FMUs (FMI 2.0, h = 1 ms):

- native trivial pair: a pass-through and an integrator built with the native runtime
  (tests/fmus/native/: NativeGain y = -k u, NativeIntegrator x' = u; no model cost, so the
  engine's floor shows), x' = -k x;
- trivial pair: the same pair as pythonfmu test FMUs (tests/fmus/Gain.py, Integrator.py);
- cart-pendulum LQR: the built-in ``cart_pendulum_lqr`` (pythonfmu, the cheapest law);
- native cart-pendulum NSTSMC and LQR: the native twins of the designed cart-pendulum
  (``orchestrate build --native`` puts them in fmus/dist/native/; left out, with a note, where
  they are not built).

Variants: ``plain C loop`` (benchmarks/plain_loop.c: set, doStep, get per FMU, nothing
recorded), ``orchestrate, Python loop`` and ``orchestrate, compiled loop`` (the Simulator,
recording every output), ``libcosim`` (libcosimpy in a child process, the system exported as
SSP, ``simulate_until``; its fixed-step master is Jacobi). The final states are compared
between the plain loop and the two engine loops (bit for bit: the same calls in the same order).

    python benchmarks/master_floor.py [--quick] [--repeats N]
"""

from __future__ import annotations

import ctypes
import subprocess
import sys
import tempfile
import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from common import Instance, interleaved, options, print_table
from fmus.build import DIST, build_script
from fmus.native.build import build_model
from orchestrator.engine import kernel
from orchestrator.engine.simulator import Simulator
from orchestrator.system.loader import load_system
from orchestrator.system.model import Component, Connection, MasterSettings, System
from orchestrator.system.ssp import export_ssp

__all__ = ["PlainLoop", "main"]

GOAL = 3.0  # issue 26: the compiled loop within 3x of a plain C loop
_HERE = Path(__file__).parent
_TESTS = _HERE.parent / "tests" / "fmus"


class _Fmu(ctypes.Structure):
    _fields_ = [("instance", ctypes.c_void_p), ("set", ctypes.c_void_p), ("get", ctypes.c_void_p),
                ("step", ctypes.c_void_p), ("in_vr", ctypes.POINTER(ctypes.c_uint)),
                ("in_slot", ctypes.POINTER(ctypes.c_int64)), ("out_vr", ctypes.POINTER(ctypes.c_uint)),
                ("n_in", ctypes.c_int64), ("n_out", ctypes.c_int64), ("out_slot", ctypes.c_int64)]


def _plain_library(folder: Path) -> ctypes.CDLL:
    command, _ = kernel._compilers()[0]  # the compiler that built the kernel
    target = folder / "plain_loop.so"
    subprocess.run([*command, "-std=c99", "-O2", "-Wall", "-Wextra", "-ffp-contract=off", "-shared", "-fPIC",
                    "-o", str(target), str(_HERE / "plain_loop.c")], check=True)
    library = ctypes.CDLL(str(target))
    library.plain_loop.restype = ctypes.c_int
    return library


class PlainLoop:
    """A two-FMU Gauss-Seidel loop over Real connections in plain C, the FMUs instantiated with fmpy."""

    def __init__(self, system: System, library: ctypes.CDLL) -> None:
        self.system = system
        self._loop = library.plain_loop
        self._instances = {c.name: Instance(c.fmu, c.name) for c in system.components}
        outputs = [c.source for c in system.connections]
        self._values = np.zeros(len(outputs))
        self._inputs = np.zeros(len(outputs))
        self._fmus = (_Fmu * len(system.order))()
        self._keep: list[object] = []
        for fmu, name in zip(self._fmus, system.order):
            instance = self._instances[name]
            into = [c for c in system.connections if c.target_instance == name]
            out_of = [i for i, c in enumerate(system.connections) if c.source_instance == name]
            if out_of != list(range(out_of[0], out_of[0] + len(out_of))):
                raise ValueError("PlainLoop: expected each FMU's outputs to be consecutive connections")
            in_vr = (ctypes.c_uint * len(into))(*instance.vrs([c.target_variable for c in into]))
            in_slot = (ctypes.c_int64 * len(into))(*[outputs.index(c.source) for c in into])
            out_vr = (ctypes.c_uint * len(out_of))(
                *instance.vrs([system.connections[i].source_variable for i in out_of]))
            self._keep += [in_vr, in_slot, out_vr]
            dll = instance.fmu.dll
            fmu.instance = instance.fmu.component
            fmu.set, fmu.get, fmu.step = (ctypes.cast(getattr(dll, f), ctypes.c_void_p).value
                                          for f in ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep"))
            fmu.in_vr, fmu.in_slot, fmu.out_vr = in_vr, in_slot, out_vr
            fmu.n_in, fmu.n_out, fmu.out_slot = len(into), len(out_of), out_of[0]
        self._outputs = outputs

    def run(self) -> dict[str, float]:
        """One run from the start values: the connected outputs at the end."""
        settings = self.system.settings
        for component in self.system.components:
            self._instances[component.name].start(settings.start_time, settings.end_time, component.start)
        for name in self.system.order:
            fmu = self._instances[name].fmu
            for i, connection in enumerate(self.system.connections):
                if connection.source_instance == name:
                    self._values[i] = fmu.getReal(self._instances[name].vrs([connection.source_variable]))[0]
        status = self._loop(self._fmus, len(self._fmus), self._values.ctypes.data_as(ctypes.c_void_p),
                            self._inputs.ctypes.data_as(ctypes.c_void_p), ctypes.c_double(settings.start_time),
                            ctypes.c_double(settings.step_size), ctypes.c_int64(settings.n_steps))
        if status:
            raise RuntimeError(f"plain loop: an FMI call failed ({status})")
        for instance in self._instances.values():
            instance.fmu.terminate()
        return dict(zip(self._outputs, self._values.tolist()))

    def close(self) -> None:
        """Free the instances."""
        for instance in self._instances.values():
            instance.close()


_LIBCOSIM = textwrap.dedent("""
    import sys, time
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    archive, step_ns, repeats = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    for steps in map(int, sys.argv[4:]):
        best = None
        for _ in range(repeats):
            execution = CosimExecution.from_ssp_file(ssp_path=archive, step_size=step_ns)
            start = time.process_time()
            assert execution.simulate_until(target_time=steps * step_ns)
            elapsed = time.process_time() - start
            best = elapsed if best is None else min(best, elapsed)
        print(steps, best)
""")


def _libcosim(system: System, folder: Path, steps: Sequence[int], repeats: int) -> dict[int, float]:
    """Best CPU seconds of libcosim's simulate_until for each number of steps (Jacobi)."""
    archive = export_ssp(system.with_settings(coupling="jacobi"), folder / f"{system.name}.ssp")
    child = subprocess.run([sys.executable, "-c", _LIBCOSIM, str(archive), str(round(system.settings.step_size * 1e9)),
                            str(repeats), *map(str, steps)], capture_output=True, text=True, timeout=1800)
    if child.returncode:
        raise RuntimeError(f"libcosim failed: {child.stderr[-2000:]}")
    return {int(n): float(s) for n, s in (line.split() for line in child.stdout.split("\n") if line)}


def trivial_pair(folder: Path, native: bool = False) -> System:
    """Gain -> Integrator, x' = -k x: the pythonfmu test FMUs, or (``native``) their native-runtime twins."""
    if native:
        names = [build_model(_TESTS / "native" / f"Native{name}", folder).stem for name in ("Gain", "Integrator")]
    else:
        names = [build_script(_TESTS / f"{name}.py", folder).stem for name in ("Gain", "Integrator")]
    return System((Component("gain", folder / f"{names[0]}.fmu", {"k": 2.0}),
                   Component("integ", folder / f"{names[1]}.fmu", {"x0": 1.0})),
                  (Connection("integ.x", "gain.u"), Connection("gain.y", "integ.u")),
                  MasterSettings(stop_time=1.0, step_size=1e-3, output_interval=1e-2),
                  "native_trivial_pair" if native else "trivial_pair")


def native_pairs() -> list[System]:
    """The native cart-pendulum loops, if built (fmus/dist/native/), named ``native_<system>``."""
    systems = []
    for name in ("cart_pendulum_nstsmc", "cart_pendulum_lqr"):
        path = DIST / "native" / f"{name}.toml"
        if path.exists():
            system = load_system(path)
            systems.append(System(system.components, system.connections, system.settings, f"native_{name}"))
        else:
            print(f"(no {path}: run orchestrate build --native to time the native pairs too)")
    return systems


def main(argv: Sequence[str] | None = None) -> None:
    """Time every variant on every pair at two run lengths; print us per step and ratios to the plain C loop."""
    args = options(__doc__.splitlines()[0], argv, repeats=3)
    short, long = (0.5, 2.0) if args.quick else (2.0, 10.0)
    print(f"compiled loop: {kernel.describe('compiled')}")
    summary = []
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        library = _plain_library(folder)
        for base in (trivial_pair(folder, native=True), trivial_pair(folder), load_system("cart_pendulum_lqr"), *native_pairs()):
            runs = {stop: base.with_settings(stop_time=stop) for stop in (short, long)}
            steps = {stop: system.settings.n_steps for stop, system in runs.items()}
            closables, variants = [], {}
            for stop, system in runs.items():
                plain = PlainLoop(system, library)
                python, compiled = Simulator(system, engine="python"), Simulator(system, engine="compiled")
                closables += [plain, python, compiled]
                variants[("plain C loop", stop)] = plain.run
                variants[("orchestrate, Python loop", stop)] = python.run
                variants[("orchestrate, compiled loop", stop)] = compiled.run
                if stop == long:
                    final = python.run().final()
                    for other in (plain.run(), compiled.run().final()):
                        for name, value in other.items():
                            if name in final and value != final[name]:
                                raise RuntimeError(f"{base.name}: {name} ends at {value!r}, not {final[name]!r}")
            try:
                timings = interleaved({f"{name} {stop}": run for (name, stop), run in variants.items()}, args.repeats)
            finally:
                for closable in closables:
                    closable.close()
            cosim = _libcosim(base, folder, [steps[short], steps[long]], args.repeats)
            per_step = {name: (timings[f"{name} {long}"].best - timings[f"{name} {short}"].best)
                        / (steps[long] - steps[short]) * 1e6 for name, _ in variants if _ == long}
            per_step["libcosim (Jacobi)"] = (cosim[steps[long]] - cosim[steps[short]]) / (steps[long] - steps[short]) * 1e6
            floor = per_step["plain C loop"]
            print_table(f"{base.name}: {short:g} s and {long:g} s at h = {base.settings.step_size:g} s, "
                        f"best of {args.repeats} rounds (CPU time)",
                        ("master", "us/step", "vs plain C loop"),
                        [(name, value, f"{value / floor:.2f}x") for name, value in per_step.items()])
            summary.append((base.name, per_step))
    print(f"\nratio compiled loop / plain C loop (goal <= {GOAL:g}x), compiled / Python loop, libcosim / Python loop:")
    for name, per_step in summary:
        compiled, python = per_step["orchestrate, compiled loop"], per_step["orchestrate, Python loop"]
        print(f"  {name}: {compiled / per_step['plain C loop']:.2f}x, {compiled / python:.2f}x, "
              f"{per_step['libcosim (Jacobi)'] / python:.2f}x")


if __name__ == "__main__":
    main()
