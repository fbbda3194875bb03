"""Fixed-step co-simulation master over FMI 2.0 and 3.0 Co-Simulation FMUs (fmpy's FMU2Slave, FMU3Slave).

Time grid: t_k = t0 + k*h for k = 0..N (computed from k, never accumulated). Outputs are
recorded every n = output_interval/h steps, t0 included, so the recorded times are exactly
t0 + (j*n)*h.

Coupling semantics, for the step from t_k to t_(k+1):

- Gauss-Seidel in order [c1, c2, ...]: for each component in order, set its inputs from the
  latest outputs of their sources (already at t_(k+1) for sources earlier in the order, still
  at t_k for the others), then doStep(t_k, h), then read its outputs.
- Jacobi: set all inputs from the outputs at t_k, then doStep(t_k, h) for every component,
  then read all outputs.

Before the first step, right after exitInitializationMode, the outputs are read as the t0
record; nothing is propagated through connections during initialization, so each input
starts at its own start value. Our controller FMUs sample their inputs in do_step(t_k) and
expose u_k right after, so Gauss-Seidel(controller, plant) is the delay-free sampled-data
loop, and Jacobi adds one step of delay (the plant integrates u_(k-1) over [t_k, t_(k+1)]).

A recorded variable is read from its component right after that component's doStep
(after initialization for t0); for an input this is the value it held over the last step.

Failures: an FMU call that returns discard, error or fatal, or a NaN/inf Real value, ends
the run with SimulationError, which carries every row recorded before (and the bad row if
it falls on the output grid), the instance, the time and the FMUs' log messages. The next
run resets every instance, whatever it returned: pythonfmu 0.7 reports a Python exception
as fmi2Fatal (in exitInitializationMode, where parameters are checked, fmi2Error: fmus.build),
and the project's FMUs keep themselves resettable after it (``fmus.fmi.guard``, design.md). Re-instantiating instead would be no safer: pythonfmu 0.7
crashes on a second instantiation of a slave class that derives from Fmi2Slave indirectly.

Per step the engine makes, per component, at most one set call per FMI type for its inputs,
the doStep, and one get call per FMI type for its connected and recorded variables, into
preallocated buffers through ctypes arrays of value references prepared once. It calls the
FMI functions themselves (ctypes, statuses checked here), not fmpy's Python wrappers around
them. Connected variables and recorded Reals are read at every step, and every Real value
read is checked for NaN/inf at every step; a recorded Integer or Boolean that is not
connected is read only on the steps that end on the output grid, the only values of it that
are recorded (it cannot be NaN, so nothing else needs it). Nothing here knows which FMU it runs.

The loops never ask which FMI version an FMU implements: each instance is a
:class:`~.binding.Binding` (FMI 2.0 or 3.0) that gives them its calls with the FMI 2.0
signatures.

Two loops run the steps, with the same semantics and the same numbers bit for bit
(tests/test_kernel.py): the Python loops here, the reference and the fallback, and the
compiled loop (:mod:`.kernel`), a small C function that calls the FMUs' C functions itself
and returns to Python only every few thousand steps (for Ctrl-C), at a failure and at the
end. ``engine`` chooses: ``"python"``, ``"compiled"``, or ``"auto"`` (compiled when a C
compiler builds the kernel here). Why not libcosim or fmpy's container FMU as the inner loop:
libcosim took 1.6x-6.5x the Python loop's time per step here (13.5-148 us against 7.7-42.5;
the compiled loop 0.24-28), and the container couples by Jacobi only (docs/benchmarks.md,
"The master loop's floor").

Length: one class, because its step loops, the ctypes arrays they unpack and the lifetime of
the FMU instances and their extracted files must change together; the layout (what goes
where) is apart in :mod:`.layout`, the results in :mod:`.result`, the FMI versions in
:mod:`.binding`, the compiled loop in :mod:`.kernel`.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import sys
import weakref
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real, fmi2True, fmi2ValueReference, fmi2Warning
from fmpy.model_description import ScalarVariable

from ..errors import ConfigError, OrchestratorError, unknown_name
from ..system.check import check_system
from ..system.fmu import Model
from ..system.model import Component, StartValue, System, split_name
from ..system.values import check_start, typed_start
from . import kernel
from .binding import Binding, LogSink, bind, status_name
from .layout import KIND_ORDER, check_record, layout, select_record
from .result import Result, SimulationError

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["Simulator", "simulate"]

# FMI type -> (API kind, ctypes element, numpy dtype); Enumeration uses the Integer API.
_KINDS = {
    "Real": ("Real", fmi2Real, np.float64),
    "Integer": ("Integer", fmi2Integer, np.int32),
    "Enumeration": ("Integer", fmi2Integer, np.int32),
    "Boolean": ("Boolean", fmi2Boolean, np.int32),
}


class _Set(NamedTuple):
    """One set call of a component's inputs of one kind, before its doStep.

    ``values``, ``idx`` and ``buffer`` are None when the sources are a contiguous slice of
    the value buffer, which ``pointer`` then points into; otherwise ``idx`` gathers them from
    ``values`` into ``buffer`` first.
    """

    values: np.ndarray | None
    idx: np.ndarray | None
    buffer: np.ndarray | None
    setter: Any
    vr: Any
    n: int
    pointer: Any
    function: str


class _Get(NamedTuple):
    """One get call of a component's values of one kind, after its doStep, into the value buffer at ``pointer``."""

    getter: Any
    vr: Any
    n: int
    pointer: Any
    function: str


_Override = tuple[str, str, tuple[ScalarVariable, StartValue]]
"""An override as the start values hold it: instance, variable name, (variable, value of its FMI type)."""


class _Failure(Exception):
    """Internal: a run phase failed; run() turns it into SimulationError with the rows done."""

    def __init__(self, instance: str | None, time: float, detail: str, rows: int) -> None:
        super().__init__(detail)
        self.instance = instance
        self.time = time
        self.detail = detail
        self.rows = rows

    @classmethod
    def of_call(cls, function: str, status: int, instance: str | None, time: float, rows: int,
                during: str = "") -> _Failure:
        """The failure of the FMI call ``function`` that returned ``status`` (discard, error or fatal)."""
        return cls(instance, time, f"{function} returned {status_name(status)}{during}", rows)


# The one place that makes the set and get calls of a step and checks their statuses, for
# both couplings and for the t0 read: a function call per component and step costs about
# 0.1 us, against the 100 us of a step (benchmarks/engine_overhead.py).
def _set_inputs(instance: str, component: Any, writes: tuple[_Set, ...], t: float, row: int) -> None:
    """Set a component's inputs from the value buffer; raise _Failure if a call fails."""
    for values, idx, buffer, setter, vr, n, pointer, function in writes:
        if idx is not None:
            np.take(values, idx, out=buffer)
        status = setter(component, vr, n, pointer)
        if status > fmi2Warning:
            raise _Failure.of_call(function, status, instance, t, row)


def _get_values(instance: str, component: Any, reads: tuple[_Get, ...], t: float, row: int, during: str = "") -> None:
    """Read a component's values into the value buffer; raise _Failure if a call fails."""
    for getter, vr, n, pointer, function in reads:
        status = getter(component, vr, n, pointer)
        if status > fmi2Warning:
            raise _Failure.of_call(function, status, instance, t, row, during)


def _pointer(array: np.ndarray, offset: int, ctype: type) -> Any:
    return ctypes.cast(array.ctypes.data + offset * array.itemsize, ctypes.POINTER(ctype))


def _release(bindings: list[Binding], directories: list[str], paths: list[str], sink: LogSink) -> None:
    # sink: the instances may log while being freed, so its callbacks must outlive them.
    for binding in bindings:
        binding.free()
    sink.close()
    for path in paths:
        while path in sys.path:
            sys.path.remove(path)
    for directory in directories:
        shutil.rmtree(directory, ignore_errors=True)


def _demote_inserted_paths(before: list[str], added: list[str]) -> None:
    """Move the entries an instantiation put in front of sys.path to its end, once each.

    pythonfmu inserts the FMU's resources folder at the front of sys.path. Our FMUs keep only
    privately named modules there (fmus.build), but another FMU may carry a package the host
    imports later under its public name, which would then come from a temporary folder; at the
    end of sys.path the FMU's own late imports still resolve, and the host's packages keep
    precedence.
    """
    inserted = len(sys.path) - len(before)
    if inserted <= 0 or sys.path[inserted:] != before:
        return  # not the pythonfmu pattern: leave sys.path alone
    front = sys.path[:inserted]
    del sys.path[:inserted]
    for path in front:
        if path not in sys.path:
            sys.path.append(path)
            added.append(path)


class Simulator:
    """Runs one system many times: extracts and instantiates each FMU once, resets between runs.

    Args:
        system: the system to run; it and ``record`` are checked against its FMUs first,
            unless ``models`` is given.
        models: the models of ``system``, by instance, when a caller has checked ``system``
            and ``record`` already (:func:`orchestrator.system.check.check_system`,
            :func:`.layout.resolve_record`; a worker process trusts its parent's ``prepare``);
            nothing is checked again. None checks both here (the engine's own boundary).
        record: what to record: ``instance.variable`` names (any causality), ``instance.*``
            (every output of an instance) or ``*`` (every output). None means ``["*"]``.
            String variables cannot be recorded.

    Raises:
        ConfigError: a name, causality or type in ``system`` or ``record`` is invalid.
    """

    def __init__(self, system: System, record: Sequence[str] | None = None, *,
                 models: Mapping[str, Model] | None = None, engine: str | None = None) -> None:
        self.system = system
        self.engine = kernel.choose(engine)
        if models is None:  # the engine's own boundary: nobody checked this system or record
            self._models = check_system(system)
            recorded = check_record(system, self._models, record)
        else:
            self._models = dict(models)
            recorded = select_record(self._models, [c.name for c in system.components],
                                     ["*"] if record is None else record)
        # Checked once above or by the caller (check_system): converted, not checked again.
        self._start = {c.name: {name: typed_start(self._models[c.name], name, value) for name, value in c.start.items()}
                       for c in system.components}
        self._layout = layout(system, self._models, recorded)
        self._values = {kind: np.zeros(len(names), dtype=_KINDS[kind][2]) for kind, names in self._layout.names.items()}
        self._record_plan = [(kind, np.array(idx, dtype=np.intp)) for kind, idx in self._layout.records]
        self._sink = LogSink()
        self._log = self._sink.messages
        self._bindings: dict[str, Binding] = {}
        self._used = False
        instances: list[Binding] = []
        self._directories: list[str] = []
        self._paths: list[str] = []  # sys.path entries the instantiations added
        self._unzipped: dict[Path, str] = {}
        # The finalizer holds the lists, not self, so a forgotten Simulator is still released.
        self._finalizer = weakref.finalize(self, _release, instances, self._directories, self._paths, self._sink)
        try:
            for component in system.components:
                self._bindings[component.name] = self._instantiate(component)
                instances.append(self._bindings[component.name])
        except BaseException:
            self.close()
            raise
        self._build_sequences()
        self._compiled = None if self.engine == "python" else kernel.CompiledLoop(
            [self._bindings[name] for name in system.order], self._layout, self._values, system.settings)

    # -- setup ---------------------------------------------------------------------------

    def _instantiate(self, component: Component) -> Binding:
        model = self._models[component.name]
        if model.path not in self._unzipped:
            self._unzipped[model.path] = extract(str(model.path))
            self._directories.append(self._unzipped[model.path])
        binding = bind(model, self._unzipped[model.path], component.name)
        before = list(sys.path)
        try:
            binding.instantiate(self._sink)
            _demote_inserted_paths(before, self._paths)
        except Exception as exc:
            binding.free_library()
            raise SimulationError(
                f"{component.name}: {binding.instantiate_function} failed ({exc}); "
                f"FMU log: {self._sink.text(component.name)}",
                result=self._empty_result(), instance=component.name,
                time=self.system.settings.start_time, log=tuple(self._log),
            ) from None
        return binding

    def _build_sequences(self) -> None:
        """Prepare, once, the tuples the step loops unpack: C functions, handles, ctypes arrays.

        Two versions of the reads: ``step`` for the steps inside an output interval, ``grid``
        (everything) for the steps that end on the output grid and for t0.
        """
        # fmpy's FMU2Slave methods add a Python call, an argument tuple and a dict lookup per
        # call around the C function they wrap (fmpy.fmi1._FMU._call): the loops call the C
        # functions (fmu.dll, argument types set by fmpy) and check the statuses themselves.
        writes, reads, do_steps = {}, {"step": {}, "grid": {}}, {}
        self._step_function = {}
        for name, binding in self._bindings.items():
            ops: list[_Set] = []
            for kind, vrs, sources in self._layout.writes[name]:
                values, ctype = self._values[kind], _KINDS[kind][1]
                setter, function = binding.access("Set", kind), binding.function("Set", kind)
                vr = (fmi2ValueReference * len(vrs))(*vrs)
                idx = np.array(sources, dtype=np.intp)
                if np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
                    ops.append(_Set(None, None, None, setter, vr, len(vrs), _pointer(values, int(idx[0]), ctype),
                                    function))
                else:
                    buffer = np.zeros(len(vrs), dtype=values.dtype)
                    ops.append(_Set(values, idx, buffer, setter, vr, len(vrs), _pointer(buffer, 0, ctype), function))
            writes[name] = tuple(ops)
            for when in ("step", "grid"):
                gets: list[_Get] = []
                for kind, vrs, offset, n, every in self._layout.reads[name]:
                    count = every if when == "step" else n
                    if count:
                        gets.append(_Get(binding.access("Get", kind), (fmi2ValueReference * count)(*vrs[:count]),
                                         count, _pointer(self._values[kind], offset, _KINDS[kind][1]),
                                         binding.function("Get", kind)))
                reads[when][name] = tuple(gets)
            do_steps[name] = binding.do_step()
            self._step_function[name] = binding.step_function
        order = self.system.order
        self._gauss_seidel = {
            when: tuple((name, do_steps[name], self._bindings[name].handle, writes[name], reads[when][name])
                        for name in order)
            for when in ("step", "grid")}
        self._jacobi_writes = tuple((name, self._bindings[name].handle, writes[name]) for name in order if writes[name])
        self._jacobi_steps = tuple((name, do_steps[name], self._bindings[name].handle) for name in order)
        self._read_all = {
            when: tuple((name, self._bindings[name].handle, reads[when][name]) for name in order if reads[when][name])
            for when in ("step", "grid")}
        # sum() over a memoryview is the cheapest finite check per step (a few 0.1 us): NaN
        # and inf propagate into the sum; a finite overflow is sorted out by _check_finite.
        self._real_view = memoryview(self._values["Real"])
        self._rank = {name: i for i, name in enumerate(order)}

    # -- running -------------------------------------------------------------------------

    def run(self, overrides: Mapping[str, StartValue] | None = None) -> Result:
        """Run the system once from its start values.

        Args:
            overrides: ``instance.variable`` start values for this run only, checked here
                (:func:`~orchestrator.system.values.check_start`).

        Raises:
            ConfigError: an override names an unknown or non-settable variable, or has the
                wrong type; nothing ran.
            SimulationError: an FMU call failed or a value became NaN/inf; carries the
                partial result.
        """
        self._ensure_open()
        return self._run(self._checked(overrides or {}))

    def run_planned(self, overrides: Mapping[str, StartValue]) -> Result:
        """:meth:`run` with overrides that ``check_start`` returned already (a plan's, in a worker process).

        Nothing is checked again: the values are set as they are.
        """
        self._ensure_open()
        return self._run(self._planned(overrides))

    def _ensure_open(self) -> None:
        if not self._finalizer.alive:
            raise OrchestratorError("this Simulator is closed; create a new one")

    def _run(self, overrides: list[_Override]) -> Result:
        starts = self._start_values(overrides)
        settings = self.system.settings
        rows = settings.n_outputs
        self._log.clear()
        time = settings.start_time + (np.arange(rows) * settings.output_every) * settings.step_size
        records = {kind: np.empty((rows, len(idx)), dtype=self._values[kind].dtype)
                   for kind, idx in self._record_plan}
        targets = tuple((self._values[kind], idx, records[kind]) for kind, idx in self._record_plan if len(idx))
        try:
            self._initialize(starts, targets)
            with kernel.held_signals() as interrupted:
                if self._compiled is not None:
                    self._loop_compiled(targets, records, interrupted)
                elif settings.coupling == "jacobi":
                    self._loop_jacobi(targets, interrupted)
                else:
                    self._loop_gauss_seidel(targets, interrupted)
            self._terminate(rows)
        except _Failure as failure:
            result = self._result(time, records, failure.rows, complete=False)
            where = f"{failure.instance} at t = {failure.time!r}" if failure.instance else f"t = {failure.time!r}"
            log = self._sink.text(failure.instance)
            raise SimulationError(
                f"{where}: {failure.detail}" + (f"; FMU log: {log}" if log else ""),
                result=result, instance=failure.instance, time=failure.time, log=result.log,
            ) from None
        return self._result(time, records, rows, complete=True)

    def _checked(self, overrides: Mapping[str, StartValue]) -> list[_Override]:
        typed, instances = [], list(self._models)
        for qualified, value in overrides.items():
            instance, dot, name = qualified.partition(".") if isinstance(qualified, str) else ("", "", "")
            if not dot or not name:  # an empty instance is an unknown one, named so below
                raise ConfigError(f"override: expected 'instance.variable', received {qualified!r}")
            if instance not in self._models:
                raise unknown_name("instance", instance, instances, f"in override {qualified!r}")
            model = self._models[instance]
            typed.append((instance, name, check_start(model, instance, name, value, "in the overrides")))
        return typed

    def _planned(self, overrides: Mapping[str, StartValue]) -> list[_Override]:
        # check_start's values, of their FMI types already: only put beside their variables.
        parts = [(qualified.partition("."), value) for qualified, value in overrides.items()]
        return [(instance, name, (self._models[instance].variables[name], value))
                for (instance, _, name), value in parts]

    def _start_values(self, overrides: list[_Override]) -> dict[str, list[tuple[str, list[int], list[Any]]]]:
        merged = {name: dict(values) for name, values in self._start.items()}
        for instance, name, typed in overrides:
            merged[instance][name] = typed
        grouped = {}
        for instance, values in merged.items():
            by_kind: dict[str, tuple[list[int], list[Any]]] = {}
            for variable, value in values.values():
                kind = "Integer" if variable.type == "Enumeration" else variable.type
                vrs, vals = by_kind.setdefault(kind, ([], []))
                vrs.append(variable.valueReference)
                vals.append(value)
            grouped[instance] = [(kind, vrs, vals) for kind, (vrs, vals) in by_kind.items()]
        return grouped

    def _initialize(self, starts: dict[str, list[tuple[str, list[int], list[Any]]]], targets: tuple) -> None:
        settings = self.system.settings
        t0 = settings.start_time
        instance = None
        try:
            for instance, binding in self._bindings.items():
                if self._used:
                    binding.reset()
                binding.initialize(t0, settings.end_time, starts[instance])
            for instance, component, reads in self._read_all["grid"]:
                _get_values(instance, component, reads, t0, 0, " during initialization")
        except FMICallException as exc:
            raise _Failure.of_call(exc.function, exc.status, instance, t0, 0, " during initialization") from None
        finally:
            self._used = True
        self._check_finite(0, targets)
        for values, idx, out in targets:
            np.take(values, idx, out=out[0])

    def _loop_gauss_seidel(self, targets: tuple, interrupted: list[int]) -> None:
        settings = self.system.settings
        t0, h, every, of_call = settings.start_time, settings.step_size, settings.output_every, _Failure.of_call
        step_function = self._step_function
        inside, grid = self._gauss_seidel["step"], self._gauss_seidel["grid"]
        view, take, isfinite, set_inputs, get_values = self._real_view, np.take, math.isfinite, _set_inputs, _get_values
        for row in range(1, settings.n_outputs):
            first = (row - 1) * every
            last = first + every - 1
            for k in range(first, last + 1):
                if interrupted:  # a held Ctrl-C: raised on leaving held_signals, outside the FMUs
                    return
                t = t0 + k * h
                for instance, do_step, component, writes, reads in grid if k == last else inside:
                    if writes:
                        set_inputs(instance, component, writes, t, row)
                    status = do_step(component, t, h, fmi2True)
                    if status > fmi2Warning:
                        raise of_call(step_function[instance], status, instance, t, row)
                    if reads:
                        get_values(instance, component, reads, t, row)
                if not isfinite(sum(view)):
                    self._check_finite(k + 1, targets)
            for values, idx, out in targets:
                take(values, idx, out=out[row])

    def _loop_jacobi(self, targets: tuple, interrupted: list[int]) -> None:
        settings = self.system.settings
        t0, h, every, of_call = settings.start_time, settings.step_size, settings.output_every, _Failure.of_call
        step_function = self._step_function
        set_all, step_all = self._jacobi_writes, self._jacobi_steps
        inside, grid = self._read_all["step"], self._read_all["grid"]
        take, isfinite, view, set_inputs, get_values = np.take, math.isfinite, self._real_view, _set_inputs, _get_values
        for row in range(1, settings.n_outputs):
            first = (row - 1) * every
            last = first + every - 1
            for k in range(first, last + 1):
                if interrupted:
                    return
                t = t0 + k * h
                for instance, component, writes in set_all:
                    set_inputs(instance, component, writes, t, row)
                for instance, do_step, component in step_all:
                    status = do_step(component, t, h, fmi2True)
                    if status > fmi2Warning:
                        raise of_call(step_function[instance], status, instance, t, row)
                for instance, component, reads in grid if k == last else inside:
                    get_values(instance, component, reads, t, row)
                if not isfinite(sum(view)):
                    self._check_finite(k + 1, targets)
            for values, idx, out in targets:
                take(values, idx, out=out[row])

    def _loop_compiled(self, targets: tuple, records: dict[str, np.ndarray], interrupted: list[int]) -> None:
        """Both couplings in the kernel; its stops become the same failures as the Python loops'."""
        settings = self.system.settings
        t0, h, every = settings.start_time, settings.step_size, settings.output_every
        k, end = 0, (settings.n_outputs - 1) * every
        while (stop := self._compiled.run(records, k, end, interrupted)) is not None:
            if stop.function is not None:
                raise _Failure.of_call(stop.function, stop.status, stop.instance, t0 + stop.k * h, stop.k // every + 1)
            self._check_finite(stop.k + 1, targets)  # raises: the kernel stops at a non-finite value only
            k = stop.k + 1
            if k % every == 0:
                for values, idx, out in targets:
                    np.take(values, idx, out=out[k // every])

    def _check_finite(self, k: int, targets: tuple) -> None:
        """Raise _Failure naming the non-finite Real values after step k (the sum may only overflow)."""
        real = self._values["Real"]
        bad = np.flatnonzero(~np.isfinite(real))
        if not len(bad):
            return
        settings = self.system.settings
        # Earliest in execution order first: that component is the likely origin.
        found = sorted(((self._layout.names["Real"][i], real[i].item()) for i in bad),
                       key=lambda item: self._rank[split_name(item[0], "value")[0]])
        row, rest = divmod(k, settings.output_every)
        if rest == 0:  # the bad values fall on the output grid: keep them in the result
            for values, idx, out in targets:
                np.take(values, idx, out=out[row])
        detail = "non-finite value " + ", ".join(f"{name} = {value!r}" for name, value in found)
        raise _Failure(split_name(found[0][0], "value")[0], settings.start_time + k * settings.step_size, detail, row + 1)

    def _terminate(self, rows: int) -> None:
        instance = None
        try:
            for instance, binding in self._bindings.items():
                binding.terminate()
        except FMICallException as exc:
            raise _Failure.of_call(exc.function, exc.status, instance, self.system.settings.end_time, rows) from None

    def _result(self, time: np.ndarray, records: dict[str, np.ndarray], rows: int, complete: bool) -> Result:
        columns = {kind: 0 for kind in KIND_ORDER}
        signals = {}
        for name, kind, boolean in self._layout.recorded:
            column = records[kind][:rows, columns[kind]]
            columns[kind] += 1
            signals[name] = column.astype(bool) if boolean else column
        return Result(time[:rows], MappingProxyType(signals), complete, tuple(self._log))

    def _empty_result(self) -> Result:
        records = {kind: np.empty((0, len(idx)), dtype=self._values[kind].dtype) for kind, idx in self._record_plan}
        return self._result(np.empty(0), records, 0, complete=False)

    # -- lifetime ------------------------------------------------------------------------

    def close(self) -> None:
        """Free the FMU instances and delete the extracted files (idempotent)."""
        self._finalizer()

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def simulate(system: System, overrides: Mapping[str, StartValue] | None = None,
             record: Sequence[str] | None = None, *, models: Mapping[str, Model] | None = None) -> Result:
    """Run ``system`` once (a one-shot Simulator); see :class:`Simulator`."""
    with Simulator(system, record, models=models) as simulator:
        return simulator.run(overrides)
