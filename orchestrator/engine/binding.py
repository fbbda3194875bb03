"""One FMU instance behind one interface, whatever its FMI version: :class:`Binding`.

The master loops (:mod:`.simulator`, :mod:`.kernel`) never ask which FMI version they drive:
they get from a binding its set and get calls per API kind and its doStep, all with the FMI
2.0 signatures ``(instance, vr, n, values)`` and ``(instance, t, h, flag)``, and the raw C
function pointers for the compiled loop. Each version is one subclass: :class:`Fmi2Binding`
(fmpy's FMU2Slave) and :class:`Fmi3Binding` (FMU3Slave; Float64 is Real, Int32 Integer:
``orchestrator.system.fmu``). :func:`bind` picks it from the model description.

Log messages: FMI 2.0 sends them through a callbacks struct with one process-wide logger
(see ``_LOGGER``); FMI 3.0 through a logMessage callback per instance. Both land in the
:class:`LogSink` of the Simulator that owns the instance.
"""

from __future__ import annotations

import ctypes
import itertools
from collections import deque
from collections.abc import Sequence
from typing import Any, Callable

from fmpy import calloc, free
from fmpy.fmi1 import printLogMessage
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3True

from ..system.fmu import Model
from .result import LogMessage

__all__ = ["STATUS", "LogSink", "Binding", "Fmi2Binding", "Fmi3Binding", "bind"]

STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
"""FMI status codes by value (FMI 3.0 has no pending)."""
_LOG_LIMIT = 1000  # messages kept per run: enough context, bounded memory for chatty FMUs

Access = Callable[[Any, Any, int, Any], int]
"""A set or get call with the FMI 2.0 signature: (instance, value references, n, values) -> status."""
DoStep = Callable[[Any, float, float, int], int]
"""A doStep with the FMI 2.0 signature: (instance, t, h, noSetFMUStatePriorToCurrentPoint) -> status."""


def status_name(status: int) -> str:
    """An FMI status code by its name (the number itself if it is none)."""
    return STATUS[status] if 0 <= status < len(STATUS) else str(status)


def _text(value: bytes | None) -> str:
    return value.decode(errors="replace") if value else ""


class LogSink:
    """The log messages of one Simulator's instances, the last :data:`_LOG_LIMIT` of a run."""

    def __init__(self) -> None:
        self.messages: deque[LogMessage] = deque(maxlen=_LOG_LIMIT)
        self.token = next(_TOKENS)
        self._fmi2: fmi2CallbackFunctions | None = None

    def fmi2_callbacks(self) -> fmi2CallbackFunctions:
        """The FMI 2.0 callbacks struct of this sink (made once; it must outlive the instances)."""
        if self._fmi2 is None:
            callbacks = fmi2CallbackFunctions()
            callbacks.logger = _LOGGER
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            callbacks.componentEnvironment = self.token  # passed back as the logger's first argument
            # The proxy formats the printf-style arguments that ctypes cannot pass to Python.
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(callbacks))
            _SINKS[self.token] = self.messages
            self._fmi2 = callbacks
        return self._fmi2

    def close(self) -> None:
        """Stop routing FMI 2.0 messages here (after the instances are freed)."""
        _SINKS.pop(self.token, None)

    def text(self, instance: str | None) -> str:
        """The messages of ``instance`` (None: all) on one line, for error messages."""
        return " | ".join(" ".join(m.message.split()) for m in self.messages
                          if instance is None or m.instance == instance)


def _dispatch(environment: int | None, instance: bytes | None, status: int, category: bytes | None,
              message: bytes | None) -> None:
    log = _SINKS.get(environment)
    if log is None:  # an instance this module did not create (e.g. with fmpy's default callbacks)
        printLogMessage(environment, instance, status, category, message)
        return
    log.append(LogMessage(_text(instance), status_name(status), _text(category), _text(message)))


# One logger for the whole process, never freed: fmpy's logger proxy keeps a single static
# pointer to the last Python logger registered, whichever callbacks struct it came with, so a
# logger per Simulator would be called for every FMU and crash once its Simulator is gone.
# The callbacks' componentEnvironment (a token per LogSink) routes each message.
_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)
_SINKS: dict[int, deque[LogMessage]] = {}
_TOKENS = itertools.count(1)


def _address(function: Any) -> int:
    return ctypes.cast(function, ctypes.c_void_p).value or 0


class Binding:
    """One instance of an FMU of one FMI version: lifetime, initialization, the loops' calls.

    Args:
        model: the FMU's model.
        directory: where its archive is extracted.
        instance: the instance name.
    """

    version = ""
    """The FMI version: ``"2.0"`` or ``"3.0"``."""
    _slave: type = FMU2Slave
    _prefix = ""
    _types: dict[str, str] = {}

    def __init__(self, model: Model, directory: str, instance: str) -> None:
        self.instance = instance
        self.fmu = self._slave(guid=model.description.guid, unzipDirectory=directory,
                               modelIdentifier=model.description.coSimulation.modelIdentifier,
                               instanceName=instance)

    @property
    def handle(self) -> Any:
        """The instance handle the C functions take."""
        return self.fmu.component

    @property
    def instantiate_function(self) -> str:
        """The name of the FMI function that instantiates, for error messages."""
        raise NotImplementedError

    def function(self, direction: str, kind: str) -> str:
        """The FMI function's name of a ``direction`` (Get/Set) call of API kind ``kind`` (Real, Integer, Boolean)."""
        return f"{self._prefix}{direction}{self._types[kind]}"

    @property
    def step_function(self) -> str:
        """The name of the doStep function, for error messages."""
        return f"{self._prefix}DoStep"

    def instantiate(self, sink: LogSink) -> None:
        """Instantiate with logging into ``sink``; raise on failure (fmpy's exception)."""
        raise NotImplementedError

    def initialize(self, start_time: float, stop_time: float,
                   starts: Sequence[tuple[str, Sequence[int], Sequence[Any]]]) -> None:
        """Set up the experiment, set the start values (kind, value references, values), leave initialization.

        Raises:
            fmpy.fmi1.FMICallException: a call returned error or fatal.
        """
        raise NotImplementedError

    def _set_starts(self, starts: Sequence[tuple[str, Sequence[int], Sequence[Any]]]) -> None:
        for kind, vrs, values in starts:
            getattr(self.fmu, f"set{self._types[kind]}")(vrs, values)

    def access(self, direction: str, kind: str) -> Access:
        """The ``direction`` (Get/Set) call of ``kind`` with the FMI 2.0 signature."""
        return getattr(self.fmu.dll, self.function(direction, kind))

    def do_step(self) -> DoStep:
        """The doStep call with the FMI 2.0 signature."""
        return self.fmu.dll.fmi2DoStep

    def pointer(self, direction: str, kind: str) -> int:
        """The address of the C function of a ``direction`` call of ``kind`` (the compiled loop's)."""
        return _address(getattr(self.fmu.dll, self.function(direction, kind)))

    def step_pointer(self) -> int:
        """The address of the C doStep function (the compiled loop's)."""
        return _address(getattr(self.fmu.dll, self.step_function))

    def reset(self) -> None:
        """Reset the instance to its state after instantiation."""
        self.fmu.reset()

    def terminate(self) -> None:
        """Terminate the run."""
        self.fmu.terminate()

    def free(self) -> None:
        """Free the instance."""
        self.fmu.freeInstance()

    def free_library(self) -> None:
        """Unload the shared library of an instance that failed to instantiate."""
        self.fmu.freeLibrary()


class Fmi2Binding(Binding):
    """An FMI 2.0 Co-Simulation instance: the loops call its C functions as they are."""

    version = "2.0"
    _slave = FMU2Slave
    _prefix = "fmi2"
    _types = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String"}
    instantiate_function = "fmi2Instantiate"

    def instantiate(self, sink: LogSink) -> None:
        self.fmu.instantiate(callbacks=sink.fmi2_callbacks(), loggingOn=True)

    def initialize(self, start_time: float, stop_time: float,
                   starts: Sequence[tuple[str, Sequence[int], Sequence[Any]]]) -> None:
        self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
        self.fmu.enterInitializationMode()
        self._set_starts(starts)
        self.fmu.exitInitializationMode()


class Fmi3Binding(Binding):
    """An FMI 3.0 Co-Simulation instance: thin wrappers give its calls the FMI 2.0 signatures."""

    version = "3.0"
    _slave = FMU3Slave
    _prefix = "fmi3"
    _types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
    instantiate_function = "fmi3InstantiateCoSimulation"

    def instantiate(self, sink: LogSink) -> None:
        messages, instance = sink.messages, self.instance

        # FMI 3.0 passes no instance name to the callback: one closure per instance names it.
        def log_message(_environment: Any, status: int, category: bytes | None, message: bytes | None) -> None:
            messages.append(LogMessage(instance, status_name(status), _text(category), _text(message)))

        self.fmu.instantiate(loggingOn=True, logMessage=log_message)

    def initialize(self, start_time: float, stop_time: float,
                   starts: Sequence[tuple[str, Sequence[int], Sequence[Any]]]) -> None:
        self.fmu.enterInitializationMode(startTime=start_time, stopTime=stop_time)
        self._set_starts(starts)
        self.fmu.exitInitializationMode()

    def access(self, direction: str, kind: str) -> Access:
        function = getattr(self.fmu.dll, self.function(direction, kind))
        if kind != "Boolean":
            return lambda instance, vr, n, values: function(instance, vr, n, values, n)

        def boolean(instance: Any, vr: Any, n: int, values: Any) -> int:
            flags = (fmi3Boolean * n)()  # an fmi3Boolean is a C bool, the engine's buffers hold ints
            if direction == "Set":
                flags[:] = [bool(values[i]) for i in range(n)]
                return function(instance, vr, n, flags, n)
            status = function(instance, vr, n, flags, n)
            for i in range(n):
                values[i] = flags[i]
            return status
        return boolean

    def do_step(self) -> DoStep:
        # Its four results are not needed: no event mode, no early return.
        function = self.fmu.dll.fmi3DoStep
        results = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
        refs = tuple(ctypes.byref(r) for r in results)
        return lambda instance, t, h, _no_set_fmu_state_prior: function(instance, t, h, fmi3True, *refs)


def bind(model: Model, directory: str, instance: str) -> Binding:
    """The binding of ``model``'s FMI version for one instance (not instantiated yet)."""
    binding = Fmi3Binding if model.description.fmiVersion == "3.0" else Fmi2Binding  # read_model checked it
    return binding(model, directory, instance)
