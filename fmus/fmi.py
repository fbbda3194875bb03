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
  empty category list (all) or a list that holds the category. With logging off nothing
  reaches the logger, errors included.

Hence the two error paths of :mod:`fmus.slave`. :func:`guard` wraps a callback: an exception inside it is
logged as an fmi2Error message (a ValueError by its own message, which for a parameter names
it, its value and the valid range) and propagates, so the call returns fmi2Fatal, the nearest
to fmi2Error that pythonfmu offers, and fmpy raises ``FMICallException``; first it takes one
extra reference to each object that pythonfmu will release twice, so that freeing or
resetting the instance afterwards is safe, as after fmi2Error. A non-finite state after a
step, or an arithmetic error during it (:func:`check_finite`, :class:`PlantAdapter`), is
logged with the time and the state and discards the step: fmi2Discard, the outputs stay at
the last finite state, and the instance stays usable.
"""

from __future__ import annotations

from typing import Any

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Variability, Integer, Real

from fmus.slave import Kit, PlantAdapter, Var, check_finite, guard

__all__ = ["FMI2", "Var", "real", "integer", "boolean", "guard", "check_finite", "PlantAdapter"]


class _UnitReal(Real):
    """pythonfmu's Real plus the ``unit`` attribute, which pythonfmu 0.7 does not write."""

    def __init__(self, name: str, unit: str, **kwargs: Any):
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self):
        node = super().to_xml()
        node.find("Real").set("unit", self.unit)
        return node


FMI2 = Kit(_UnitReal, Integer, Boolean, Fmi2Causality, Fmi2Variability, Fmi2Initial)
"""The FMI 2.0 variable registration (pythonfmu)."""

real = FMI2.real
integer = FMI2.integer
boolean = FMI2.boolean
