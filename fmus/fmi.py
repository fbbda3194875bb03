"""Helpers every FMU adapter in ``fmus/sources`` uses: variables with units, error reporting.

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

Hence the two error paths here. :func:`guard` wraps a callback: an exception inside it is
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

import contextlib
import ctypes
import dataclasses
import math
from typing import Any, Callable, Iterator, NamedTuple, Sequence

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

from fmus.plants.integrate import Dynamics, rk4
from fmus.plants.validation import FINITE, POSITIVE, check

__all__ = ["Var", "real", "integer", "boolean", "guard", "check_finite", "PlantAdapter"]

# causality -> (FMI causality, variability of a Real, variability of an Integer/Boolean, initial)
_CAUSALITIES = {
    "parameter": (Fmi2Causality.parameter, Fmi2Variability.fixed, Fmi2Variability.fixed, None),
    "calculatedParameter": (Fmi2Causality.calculatedParameter, Fmi2Variability.fixed, Fmi2Variability.fixed,
                            Fmi2Initial.calculated),
    "input": (Fmi2Causality.input, Fmi2Variability.continuous, Fmi2Variability.discrete, None),
    "output": (Fmi2Causality.output, Fmi2Variability.continuous, Fmi2Variability.discrete, None),
}


class _UnitReal(Real):
    """pythonfmu's Real plus the ``unit`` attribute, which pythonfmu 0.7 does not write."""

    def __init__(self, name: str, unit: str, **kwargs: Any):
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self):
        node = super().to_xml()
        node.find("Real").set("unit", self.unit)
        return node


def _register(slave: Fmi2Slave, kind: type, name: str, causality: str, start: Any, description: str,
              getter: Callable[[], Any] | None, **extra: Any) -> None:
    try:
        fmi_causality, real_variability, discrete_variability, initial = _CAUSALITIES[causality]
    except KeyError:
        raise ValueError(f"causality of {name}: expected one of {', '.join(_CAUSALITIES)}, "
                         f"received {causality!r}") from None
    if getter is None:
        setattr(slave, name, start)
    elif causality not in ("output", "calculatedParameter"):
        raise ValueError(f"getter of {name}: expected causality output or calculatedParameter, "
                         f"received {causality!r}")
    variability = real_variability if issubclass(kind, Real) else discrete_variability
    slave.register_variable(kind(name, causality=fmi_causality, variability=variability, initial=initial,
                                 description=description, getter=getter, **extra))


def real(slave: Fmi2Slave, name: str, causality: str, start: float, unit: str, description: str,
         *, getter: Callable[[], float] | None = None) -> None:
    """Register the Real variable ``name`` with a unit; its value lives in ``slave.<name>``.

    Args:
        slave: the FMU object, in its ``__init__``.
        name: variable name, also the attribute that holds the value.
        causality: ``"parameter"`` (fixed), ``"calculatedParameter"``, ``"input"`` or ``"output"``.
        start: initial value of the attribute (the XML start value of parameters and inputs).
        unit: unit symbol, e.g. ``"m/s"``; ``"1"`` for dimensionless.
        description: one line for the model description.
        getter: for outputs and calculated parameters: compute the value instead of keeping
            an attribute.
    """
    _register(slave, _UnitReal, name, causality, float(start), description, getter, unit=unit)


def integer(slave: Fmi2Slave, name: str, causality: str, start: int, description: str) -> None:
    """Register the Integer variable ``name`` (FMI 2.0 gives Integers no unit); value in ``slave.<name>``.

    Args:
        slave: the FMU object, in its ``__init__``.
        name: variable name, also the attribute that holds the value.
        causality: as for :func:`real`; inputs and outputs are discrete.
        start: initial value.
        description: one line for the model description.
    """
    if isinstance(start, bool) or not isinstance(start, int):
        raise TypeError(f"start of {name}: expected an int, received {start!r}")
    _register(slave, Integer, name, causality, start, description, None)


def boolean(slave: Fmi2Slave, name: str, causality: str, start: bool, description: str) -> None:
    """Register the Boolean variable ``name`` (no unit); value in ``slave.<name>``.

    Args:
        slave: the FMU object, in its ``__init__``.
        name: variable name, also the attribute that holds the value.
        causality: as for :func:`real`; inputs and outputs are discrete.
        start: initial value.
        description: one line for the model description.
    """
    if not isinstance(start, bool):
        raise TypeError(f"start of {name}: expected a bool, received {start!r}")
    _register(slave, Boolean, name, causality, start, description, None)


@contextlib.contextmanager
def guard(slave: Fmi2Slave) -> Iterator[None]:
    """Report an exception raised inside the block and make the fmi2Fatal it causes safe.

    Wrap the body of every callback that may raise, above all ``exit_initialization_mode``
    where the parameter dataclass is built: the log then names the parameter, its value and
    the valid range, and the host may free or reset the instance (module docstring).
    """
    try:
        yield
    except Exception as err:
        # ValueErrors are the user's (a parameter, a gain) and say so; anything else is a bug.
        reason = str(err) if isinstance(err, ValueError) else f"{type(err).__name__}: {err}"
        slave.log(f"{slave.instance_name}: {reason}", Fmi2Status.error)
        _outlive_double_release(slave)
        raise


def _outlive_double_release(slave: Fmi2Slave) -> None:
    """Take the reference that pythonfmu 0.7 releases once too often after an exception.

    The objects are those its C++ layer holds: the slave, the class it instantiated and the
    log queue. The references are never returned: after fmi2FreeInstance or fmi2Reset the
    counts are right; if the host never frees the instance, these objects leak.
    """
    for obj in (slave, type(slave), slave.log_queue):
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))


def check_finite(slave: Fmi2Slave, time: float, names: Sequence[str], values: Sequence[float]) -> bool:
    """Whether every value is finite; if not, log an error with the time and every value.

    Use it in ``do_step`` before committing the new state: ``return False`` when it fails
    makes the step end with fmi2Discard, and the old state stays.

    Args:
        slave: the FMU object.
        time: the time the values belong to [s].
        names: the values' names, for the message.
        values: the values to check.
    """
    # One sum is cheaper than a test per value; it is non-finite iff a value is (or iff
    # values near 1e308 overflow, which is no valid state either).
    if math.isfinite(sum(values)):
        return True
    listing = ", ".join(f"{n} = {v!r}" for n, v in zip(names, values))
    slave.log(f"{slave.instance_name}: non-finite state at t = {time!r} s: {listing}", Fmi2Status.error)
    return False


class Var(NamedTuple):
    """Name, unit and description of one FMU variable."""

    name: str
    unit: str
    description: str


class PlantAdapter:
    """The whole behaviour of a plant FMU around a pure function f(t, state, u, params).

    It registers, in this order: the inputs (start 0), the states as outputs, the fields of
    the parameter dataclass (start: the dataclass defaults), the initial state ``<state>0``
    (start 0) and ``max_substep``. ``initialize`` builds the parameters and the initial state
    (under :func:`guard`); ``step`` integrates with :func:`fmus.plants.integrate.rk4`,
    the inputs held, and refuses a non-finite result (:func:`check_finite`). The outputs
    always equal the state at the last communication point (before ``initialize``: the
    initial-state parameters).

    Args:
        slave: the FMU object, in its ``__init__``.
        dynamics: the plant's pure function; ``u`` is the input's value if there is one
            input, else the tuple of inputs in declared order.
        params_type: the frozen parameter dataclass; it validates itself.
        inputs: the inputs.
        states: the state variables, in the order ``dynamics`` uses.
        params: one entry per field of ``params_type``, any order.
        max_substep: default of the ``max_substep`` parameter [s].
    """

    def __init__(self, slave: Fmi2Slave, dynamics: Dynamics, params_type: type, *, inputs: Sequence[Var],
                 states: Sequence[Var], params: Sequence[Var], max_substep: float):
        defaults = {f.name: f.default for f in dataclasses.fields(params_type)}
        if {p.name for p in params} != defaults.keys():
            raise ValueError(f"params of {type(slave).__name__}: expected the fields {sorted(defaults)} of "
                             f"{params_type.__name__}, received {sorted(p.name for p in params)}")
        self._slave = slave
        self._dynamics = dynamics
        self._params_type = params_type
        self._inputs = tuple(v.name for v in inputs)
        self._states = tuple(v.name for v in states)
        self._initial = tuple(f"{name}0" for name in self._states)
        self._state: tuple[float, ...] | None = None
        self._params: Any = None
        for v in inputs:
            real(slave, v.name, "input", 0.0, v.unit, v.description)
        for i, v in enumerate(states):
            real(slave, v.name, "output", 0.0, v.unit, v.description, getter=lambda i=i: self._output(i))
        for v in params:
            real(slave, v.name, "parameter", defaults[v.name], v.unit, v.description)
        for name, v in zip(self._initial, states):
            real(slave, name, "parameter", 0.0, v.unit, f"initial value of {v.name}: {v.description}")
        real(slave, "max_substep", "parameter", max_substep, "s", "longest RK4 substep within a communication step")

    def _output(self, i: int) -> float:
        if self._state is None:
            return getattr(self._slave, self._initial[i])
        return self._state[i]

    def initialize(self) -> None:
        """Build and validate the parameters and the initial state (``exit_initialization_mode``)."""
        slave = self._slave
        with guard(slave):
            self._params = self._params_type(**{f.name: getattr(slave, f.name)
                                                for f in dataclasses.fields(self._params_type)})
            for name in self._initial:
                check(name, getattr(slave, name), FINITE)
            check("max_substep", slave.max_substep, POSITIVE)
        self._state = tuple(getattr(slave, name) for name in self._initial)

    def step(self, current_time: float, step_size: float) -> bool:
        """Advance one communication step with the inputs held (``do_step``); False if refused."""
        slave = self._slave
        with guard(slave):
            values = tuple(getattr(slave, name) for name in self._inputs)
            u = values[0] if len(values) == 1 else values
            try:
                new = rk4(self._dynamics, current_time, self._state, step_size, u, self._params, slave.max_substep)
            except (ArithmeticError, ValueError) as err:
                # e.g. math.sin(inf) in an intermediate stage: the state is lost, not the instance
                inputs = ", ".join(f"{n} = {v!r}" for n, v in zip(self._inputs, values))
                slave.log(f"{slave.instance_name}: step from t = {current_time!r} s failed ({err}) with {inputs}",
                          Fmi2Status.error)
                return False
            if not check_finite(slave, current_time + step_size, self._states, new):
                return False
            self._state = new
            return True
