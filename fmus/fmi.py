"""FMI 2.0 (pythonfmu) variable registration with units, and what pythonfmu 0.7 does with errors.

The helpers every adapter uses whatever the FMI version live in :mod:`fmus.slave` and are
re-exported here: :class:`Var`, :func:`guard`, :func:`check_finite`, :class:`PlantAdapter`.
:data:`FMI2` is the :class:`fmus.slave.Kit` of FMI 2.0; :func:`real`, :func:`integer` and
:func:`boolean` are its methods. pythonfmu3 (FMI 3.0, :mod:`fmus.fmi3`) behaves as below too
(fmi3 in place of fmi2).

What pythonfmu 0.7 does with Python's results (read in its C++ layer, confirmed with probe FMUs):

- An exception raised in any callback (``exit_initialization_mode``, ``do_step``, a getter...)
  makes that FMI call return fmi2Fatal. The log gets
  ``Fatal py exception encountered: [exitInitializationMode] PyObject_CallMethod`` plus the
  exception's repr, or ``unknown error`` in its place when the call had queued log messages.
  pythonfmu then releases its references to the slave object, its class and its log queue,
  and releases them again in fmi2FreeInstance or fmi2Reset: a host that frees or resets the
  instance afterwards corrupts the interpreter (a probe segfaulted in the garbage collector).
  FMI 2.0 allows no call at all after fmi2Fatal, but hosts often free anyway.
- The return values of ``setup_experiment``, ``enter_initialization_mode``,
  ``exit_initialization_mode`` and ``terminate`` are ignored: those calls return fmi2OK
  unless they raise. No Python callback can return fmi2Error.
- ``do_step`` returning a falsy value makes fmi2DoStep return fmi2Discard.
- ``slave.log(msg, status)`` queues a message; it reaches the environment's fmi2CallbackLogger
  (fmpy: the ``logger`` of the callbacks passed to ``instantiate``) with that status and the
  category ``logStatus<Status>`` (``logAll`` for ok) when the call ends, returning or raising,
  and only while logging is on: ``instantiate(loggingOn=True)``, or fmi2SetDebugLogging with an
  empty category list (all) or a list that holds the category. With logging off nothing of pythonfmu's
  reaches the logger, errors included.

Hence the two error paths of :mod:`fmus.slave`. :func:`guard` wraps a callback: an exception inside it is
logged as an fmi2Error message (a ValueError by its own message, which for a parameter names
it, its value and the valid range) and propagates; first it takes one extra reference to
each object that pythonfmu will release twice, so that freeing or resetting the instance
afterwards is safe, as after fmi2Error. The call returns fmi2Fatal, except
fmi2ExitInitializationMode, where parameters are checked: :mod:`fmus.build` makes its
binary return fmi2Error there (every project FMU guards that callback), so a bad parameter is
an error the host may recover from by reset, not the end of the process's use of the FMU; fmpy
raises ``FMICallException`` either way. The message reaches the host's logger even with
logging off (:func:`errors_reach_host`). A non-finite state after a
step, or an arithmetic error during it (:func:`check_finite`, :class:`PlantAdapter`), is
logged with the time and the state and discards the step: fmi2Discard, the outputs stay at
the last finite state, and the instance stays usable.
"""

from __future__ import annotations

import ctypes
import sys
from typing import Any, Mapping

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Initial, Fmi2Variability, Integer, Real

from fmus import declared
from fmus.pythonfmu_layout import LOGGER_LAYOUT
from fmus.slave import HOST_CHANNEL, Kit, PlantAdapter, Status, Var, check_finite, guard, ranged

__all__ = ["FMI2", "LOGGER_LAYOUT", "Var", "real", "integer", "boolean", "guard", "check_finite", "PlantAdapter",
           "errors_reach_host", "Declared"]

_STRING_SIZE = 32  # sizeof(std::string), libstdc++ on 64 bits
_ERROR_CATEGORY = b"logStatusError"  # pythonfmu's category for error messages
# fmi2CallbackFunctions (FMI 2.0 fmi2FunctionTypes.h): logger first, componentEnvironment fifth.
_ENVIRONMENT_AT = 4 * ctypes.sizeof(ctypes.c_void_p)
_LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)


def _pointer(address: int) -> int:
    return ctypes.c_void_p.from_address(address).value or 0


class _HostErrors:
    """Calls the host's fmi2CallbackLogger with an error message that pythonfmu would drop."""

    __slots__ = ("_logger",)

    def __init__(self, logger: int) -> None:
        self._logger = logger

    def __call__(self, message: str) -> None:
        at = self._logger
        if ctypes.c_bool.from_address(at + LOGGER_LAYOUT["debug_logging"]).value:
            begin, end = (_pointer(at + LOGGER_LAYOUT["categories"] + i * 8) for i in (0, 1))
            categories = {ctypes.string_at(_pointer(entry)) for entry in range(begin, end, _STRING_SIZE)}
            if not categories or _ERROR_CATEGORY in categories:
                return  # pythonfmu passes this one on itself
        functions = _pointer(at + LOGGER_LAYOUT["callbacks"])
        log = _pointer(functions) if functions else 0
        if not log:
            return  # the host gave no logger
        name = ctypes.string_at(_pointer(at + LOGGER_LAYOUT["instance_name"]))
        # The logger formats printf-style: a literal % must be doubled.
        _LOGGER(log)(_pointer(functions + _ENVIRONMENT_AT), name, int(Status.error), _ERROR_CATEGORY,
                     message.replace("%", "%%").encode("utf-8", "replace"))


def errors_reach_host(slave: Any, options: Mapping[str, Any]) -> None:
    """Make the error messages of ``slave`` reach the host's logger whether or not logging is on.

    Call it in the FMU class's ``__init__`` with the keyword arguments pythonfmu passed:
    ``options["logger"]`` is the address of pythonfmu's C++ logger (:data:`LOGGER_LAYOUT`).
    Messages logged with :func:`fmus.slave.log_error` then go to the host as FMI 2.0 says
    fmi2Error messages should, as the Modelica Reference FMUs do; without that address (a
    Python host instantiating the class itself), or on Windows, nothing changes.
    """
    logger = options.get("logger")
    # Linux only: the build checks the layout in the Linux binary; the Windows one is as shipped.
    if sys.platform.startswith("linux") and isinstance(logger, int) and logger:
        setattr(slave, HOST_CHANNEL, _HostErrors(logger))


class _UnitReal(Real):
    """pythonfmu's Real plus the ``unit`` attribute, which pythonfmu 0.7 does not write."""

    def __init__(self, name: str, unit: str, **kwargs: Any):
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self):
        node = super().to_xml()
        node.find("Real").set("unit", self.unit)
        return node


FMI2 = Kit(ranged(_UnitReal, "Real"), ranged(Integer, "Integer"), Boolean, Fmi2Causality, Fmi2Variability,
           Fmi2Initial)
"""The FMI 2.0 variable registration (pythonfmu)."""

real = FMI2.real
integer = FMI2.integer
boolean = FMI2.boolean


class Declared(declared.Declared):
    """The FMI 2.0 behaviour of a project FMU class (:class:`fmus.declared.Declared`): ``class X(Declared, Fmi2Slave)``."""

    kit = FMI2
    experiment = DefaultExperiment

    def _before_adapter(self, options: Mapping[str, Any]) -> None:
        errors_reach_host(self, options)
