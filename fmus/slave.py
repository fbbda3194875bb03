"""What every FMU adapter shares whatever its FMI version: variables, error paths, state, the plant.

pythonfmu (FMI 2.0, :mod:`fmus.fmi`) and pythonfmu3 (FMI 3.0, :mod:`fmus.fmi3`) differ only in
their variable classes; their slaves log, fail and keep state the same way, so everything here
works on either. The version-specific part comes in as a :class:`Kit` (``fmus.fmi.FMI2`` or
``fmus.fmi3.FMI3``). Nothing here imports pythonfmu or pythonfmu3: an FMU carries only one
of them.

Speed: a co-simulation calls get/set and do_step at every step, so these paths avoid
per-variable work. The packages' ``get_real``/``set_real`` (FMI 3.0: ``get_float64``/
``set_float64``) test each variable's class with ``isinstance`` (an ABC check, ~0.2 us) and
reach its value through two lambdas; :meth:`Kit.fast_reals` installs versions that look up a
prepared getter or setter per value reference (attribute access in C through
``functools.partial``) and defer to the package's method for anything else, which then
raises its usual error.

Error paths (what pythonfmu 0.7 and pythonfmu3 0.3 do with exceptions: ``fmus/fmi.py``):
:func:`guard` logs an exception as an error message (:func:`log_error`: it reaches the host
with logging off too) and makes the fmiFatal (exitInitializationMode: fmiError) it causes safe to
free or reset; :func:`check_finite` turns a non-finite state into a discarded step.

State (fmi2GetFMUstate / fmi2SetFMUstate, fmi3GetFMUState / fmi3SetFMUState): both packages
call the slave's ``_get_fmu_state()`` and ``_set_fmu_state(state)`` and keep the returned
object as the FMU state. Their defaults save only the variables' values; :func:`keep_state`
replaces them with deep copies of everything the instance holds, so a rolled-back instance
reruns bit for bit.
"""

from __future__ import annotations

import copy
import ctypes
import dataclasses
import math
from enum import IntEnum
from functools import partial
from operator import attrgetter
from types import TracebackType
from typing import Any, Callable, NamedTuple, Sequence

from fmus.integrate import Dynamics, rk4
from fmus.validation import FINITE, POSITIVE, Interval, check

__all__ = ["Var", "Kit", "ranged", "Status", "HOST_CHANNEL", "log_error", "guard", "check_finite", "keep_state",
           "PlantAdapter"]


class Var(NamedTuple):
    """Name, unit and description of one FMU variable, and the values it accepts (None: any of its type)."""

    name: str
    unit: str
    description: str
    valid: Interval | None = None


def ranged(base: type, element: str | None = None) -> type:
    """``base`` (a package's variable class) taking ``minimum=`` and ``maximum=``, written as min and max.

    pythonfmu 0.7 and pythonfmu3 0.3 write neither. ``element``: the child that carries them
    (FMI 2.0: ``"Real"``, ``"Integer"``); None: the variable's own element (FMI 3.0). Written
    with repr, so an open bound's next double (:meth:`controllers.parameters.Interval.bounds`)
    survives the model description exactly.
    """
    class Ranged(base):
        def __init__(self, name: str, minimum: float | int | None = None, maximum: float | int | None = None,
                     **kwargs: Any) -> None:
            super().__init__(name, **kwargs)
            self.minimum, self.maximum = minimum, maximum

        def to_xml(self):
            node = super().to_xml()
            target = node if element is None else node.find(element)
            for key, value in (("min", self.minimum), ("max", self.maximum)):
                if value is not None:
                    target.set(key, repr(value))
            return node

    # The package's own name: a Real with a range is still a Real to whoever asks (benchmarks/fmi_price.py).
    Ranged.__name__, Ranged.__qualname__ = base.__name__, base.__qualname__
    return Ranged


_CAUSALITIES = ("parameter", "calculatedParameter", "input", "output")


class Kit:
    """The variable registration of one FMI version, from its package's variable classes and enums.

    Values live in attributes of the slave named as the variables (outputs may compute theirs
    with a getter instead). Parameters are fixed, inputs and outputs continuous (Reals) or
    discrete (Integers, Booleans), calculated parameters calculated.

    Args:
        real_type: the Real (FMI 3.0: Float64) class; called with ``unit=`` too.
        integer_type: the Integer (Int32) class.
        boolean_type: the Boolean class.
        causality: the package's causality enum.
        variability: the package's variability enum.
        initial: the package's initial enum.
        real_methods: the names of the slave's get and set methods for Reals (FMI 3.0:
            ``get_float64``, ``set_float64``).
    """

    def __init__(self, real_type: type, integer_type: type, boolean_type: type, causality: Any,
                 variability: Any, initial: Any, real_methods: tuple[str, str] = ("get_real", "set_real")) -> None:
        self._types = {"real": real_type, "integer": integer_type, "boolean": boolean_type}
        self._causality = causality
        self._variability = variability
        self._initial = initial
        self._real_methods = real_methods

    def _register(self, slave: Any, kind: str, name: str, causality: str, start: Any, description: str,
                  getter: Callable[[], Any] | None, valid: Interval | None = None, **extra: Any) -> None:
        if valid is not None:
            low, high = valid.bounds(integer=kind == "integer")
            extra |= {"minimum": low, "maximum": high}
        if causality not in _CAUSALITIES:
            raise ValueError(f"causality of {name}: expected one of {', '.join(_CAUSALITIES)}, "
                             f"received {causality!r}")
        setter = None
        if getter is None:
            setattr(slave, name, start)
            # What the packages would make (lambdas reading slave.<name>), as C calls.
            getter, setter = partial(getattr, slave, name), partial(setattr, slave, name)
        elif causality not in ("output", "calculatedParameter"):
            raise ValueError(f"getter of {name}: expected causality output or calculatedParameter, "
                             f"received {causality!r}")
        if causality in ("parameter", "calculatedParameter"):
            variability = self._variability.fixed
        else:
            variability = self._variability.continuous if kind == "real" else self._variability.discrete
        initial = self._initial.calculated if causality == "calculatedParameter" else None
        slave.register_variable(self._types[kind](name, causality=self._causality[causality], variability=variability,
                                                  initial=initial, description=description, getter=getter,
                                                  setter=setter, **extra))

    def fast_reals(self, slave: Any) -> None:
        """Install fast Real get and set methods on ``slave`` (module docstring, "Speed").

        They serve the scalar Reals the slave has when called (variables registered later
        count too) and defer to the package's methods for any other value reference.
        """
        access = _FastReals(slave, self._types["real"], *(getattr(type(slave), m) for m in self._real_methods))
        get_name, set_name = self._real_methods
        setattr(slave, get_name, access.get)
        setattr(slave, set_name, access.set)

    def real(self, slave: Any, name: str, causality: str, start: float, unit: str, description: str,
             *, getter: Callable[[], float] | None = None, valid: Interval | None = None) -> None:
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
            valid: the values accepted, written as min and max (an open bound as the next double inside).
        """
        self._register(slave, "real", name, causality, float(start), description, getter, valid, unit=unit)

    def integer(self, slave: Any, name: str, causality: str, start: int, description: str,
                valid: Interval | None = None) -> None:
        """Register the Integer variable ``name`` (no unit); value in ``slave.<name>``.

        Args:
            slave: the FMU object, in its ``__init__``.
            name: variable name, also the attribute that holds the value.
            causality: as for :meth:`real`; inputs and outputs are discrete.
            start: initial value.
            description: one line for the model description.
            valid: the values accepted, written as min and max.
        """
        if isinstance(start, bool) or not isinstance(start, int):
            raise TypeError(f"start of {name}: expected an int, received {start!r}")
        self._register(slave, "integer", name, causality, start, description, None, valid)

    def boolean(self, slave: Any, name: str, causality: str, start: bool, description: str) -> None:
        """Register the Boolean variable ``name`` (no unit); value in ``slave.<name>``.

        Args:
            slave: the FMU object, in its ``__init__``.
            name: variable name, also the attribute that holds the value.
            causality: as for :meth:`real`; inputs and outputs are discrete.
            start: initial value.
            description: one line for the model description.
        """
        if not isinstance(start, bool):
            raise TypeError(f"start of {name}: expected a bool, received {start!r}")
        self._register(slave, "boolean", name, causality, start, description, None)


class Status(IntEnum):
    """Log statuses, numbered as fmi2Status and fmi3Status: both packages' ``slave.log`` take them."""

    ok = 0
    warning = 1
    discard = 2
    error = 3
    fatal = 4


class _Defer(Exception):
    """A value reference the fast path does not serve: the package's method takes the call."""


def _defer() -> None:
    raise _Defer


def _defer_set(_value: Any) -> None:
    raise _Defer


class _FastReals:
    """Real get/set by value reference through prepared getters and setters (:meth:`Kit.fast_reals`)."""

    def __init__(self, slave: Any, real_type: type, package_get: Callable, package_set: Callable) -> None:
        self._slave = slave
        self._real_type = real_type
        self._package_get = package_get
        self._package_set = package_set
        self._count = -1
        self._getters: dict[int, Callable[[], Any]] = {}
        self._setters: dict[int, Callable[[Any], None]] = {}

    def _refresh(self) -> None:
        """Prepare the table for the variables registered so far."""
        getters, setters = {}, {}
        for vr, var in self._slave.vars.items():
            # Scalars only (pythonfmu3's arrays have dimensions); no setter: the package refuses.
            scalar = isinstance(var, self._real_type) and not getattr(var, "dimensions", None)
            getters[vr] = var.getter if scalar else _defer
            setters[vr] = var.setter if scalar and var.setter is not None else _defer_set
        self._getters, self._setters, self._count = getters, setters, len(self._slave.vars)

    def get(self, vrs: Sequence[int]) -> list[float]:
        """The values of ``vrs`` as floats (as the package's method returns them)."""
        if len(self._slave.vars) != self._count:
            self._refresh()
        getters = self._getters
        try:
            return [float(getters[vr]()) for vr in vrs]
        except (_Defer, KeyError):
            return self._package_get(self._slave, vrs)

    def set(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        """Set ``vrs`` to ``values``; on a value reference it does not serve, the package's method sets them all."""
        if len(self._slave.vars) != self._count:
            self._refresh()
        setters = self._setters
        try:
            for vr, value in zip(vrs, values):
                setters[vr](value)
        except (_Defer, KeyError):
            self._package_set(self._slave, vrs, values)


HOST_CHANNEL = "_errors_to_host"
"""The slave attribute that holds a function delivering an error message to the host's logger
whatever the host's logging settings (FMI 2.0: :func:`fmus.fmi.errors_reach_host`)."""


def log_error(slave: Any, message: str) -> None:
    """Log ``message`` as an error, and make it reach the host's logger even with logging off.

    pythonfmu passes queued messages on only while the host has logging on; errors, as the
    Modelica Reference FMUs do, reach the host's logger regardless, through the slave's
    :data:`HOST_CHANNEL` when the FMU installed one (each message once: the channel stays
    silent when pythonfmu will pass the message on itself).
    """
    slave.log(message, Status.error)
    channel = getattr(slave, HOST_CHANNEL, None)
    if channel is not None:
        channel(message)


class guard:  # noqa: N801  a context manager used like a function, as contextlib.suppress
    """Report an exception raised inside the block and make the failed call it causes safe.

    Wrap the body of every callback that may raise, above all ``exit_initialization_mode``
    where the parameter dataclass is built: the log then names the parameter, its value and
    the valid range, and the host may free or reset the instance (``fmus/fmi.py``). A class,
    not a generator-based context manager: it wraps every do_step, and costs a third.

    Args:
        slave: the FMU object.
    """

    __slots__ = ("_slave",)

    def __init__(self, slave: Any) -> None:
        self._slave = slave

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None,
                 traceback: TracebackType | None) -> bool:
        if isinstance(err, Exception):
            slave = self._slave
            # ValueErrors are the user's (a parameter, a gain) and say so; anything else is a bug.
            reason = str(err) if isinstance(err, ValueError) else f"{type(err).__name__}: {err}"
            log_error(slave, f"{slave.instance_name}: {reason}")
            _outlive_double_release(slave)
        return False  # the exception propagates: fmiFatal (exitInitializationMode: fmiError, fmus.build)


def _outlive_double_release(slave: Any) -> None:
    """Take the reference that pythonfmu releases once too often after an exception.

    The objects are those its C++ layer holds: the slave, the class it instantiated and the
    log queue. The references are never returned: after the free or reset the counts are
    right; if the host never frees the instance, these objects leak.
    """
    for obj in (slave, type(slave), slave.log_queue):
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))


def check_finite(slave: Any, time: float, names: Sequence[str], values: Sequence[float]) -> bool:
    """Whether every value is finite; if not, log an error with the time and every value.

    Use it in ``do_step`` before committing the new state: ``return False`` when it fails
    makes the step end with fmiDiscard, and the old state stays.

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
    log_error(slave, f"{slave.instance_name}: non-finite state at t = {time!r} s: {listing}")
    return False


def keep_state(slave: Any, owner: object, attributes: Sequence[str]) -> None:
    """Make the FMU state of ``slave`` the values of its variables plus ``owner``'s ``attributes``.

    Installs ``_get_fmu_state`` and ``_set_fmu_state`` on the instance (the FMU class must
    derive from the package's slave class directly, so adapters cannot add methods to it).
    Both directions deep-copy: the saved state never aliases the running instance, so it
    can be restored any number of times. Variables registered later count too.

    Args:
        slave: the FMU object.
        owner: the adapter that holds the instance's internal state.
        attributes: the names of ``owner``'s attributes that make up that state.
    """
    def get_state() -> tuple[dict[str, Any], dict[str, Any]]:
        # Variables backed by an attribute have a setter; outputs computed by a getter have none.
        values = {v.name: getattr(slave, v.name) for v in slave.vars.values() if v.setter is not None}
        return copy.deepcopy((values, {a: getattr(owner, a) for a in attributes}))

    def set_state(state: tuple[dict[str, Any], dict[str, Any]]) -> None:
        values, internal = copy.deepcopy(state)
        for name, value in values.items():
            setattr(slave, name, value)
        for name, value in internal.items():
            setattr(owner, name, value)

    slave._get_fmu_state = get_state
    slave._set_fmu_state = set_state


class PlantAdapter:
    """The whole behaviour of a plant FMU around a pure function f(t, state, u, params).

    It registers, in this order: the inputs (start 0), the states as outputs, the fields of
    the parameter dataclass (start: the dataclass defaults), the initial state ``<state>0``
    (start 0) and ``max_substep``. ``initialize`` builds the parameters and the initial state
    (under :func:`guard`); ``step`` integrates with :func:`fmus.integrate.rk4`,
    the inputs held, and refuses a non-finite result (:func:`check_finite`). The outputs
    always equal the state at the last communication point (before ``initialize``: the
    initial-state parameters). The FMU state is kept whole (:func:`keep_state`).

    Args:
        slave: the FMU object, in its ``__init__``.
        dynamics: the plant's pure function; ``u`` is the input's value if there is one
            input, else the tuple of inputs in declared order.
        params_type: the frozen parameter dataclass; it validates itself.
        inputs: the inputs.
        states: the state variables, in the order ``dynamics`` uses.
        params: one entry per field of ``params_type``, any order.
        max_substep: default of the ``max_substep`` parameter [s].
        kit: the FMI version's variable registration (``fmus.fmi.FMI2``, ``fmus.fmi3.FMI3``).
    """

    def __init__(self, slave: Any, dynamics: Dynamics, params_type: type, *, inputs: Sequence[Var],
                 states: Sequence[Var], params: Sequence[Var], max_substep: float, kit: Kit):
        defaults = {f.name: f.default for f in dataclasses.fields(params_type)}
        if {p.name for p in params} != defaults.keys():
            raise ValueError(f"params of {type(slave).__name__}: expected the fields {sorted(defaults)} of "
                             f"{params_type.__name__}, received {sorted(p.name for p in params)}")
        real = kit.real
        self._slave = slave
        self._dynamics = dynamics
        self._params_type = params_type
        self._inputs = tuple(v.name for v in inputs)
        # u: the input's value if there is one, else the tuple of inputs (attrgetter's results)
        self._sample = attrgetter(*self._inputs) if self._inputs else lambda _slave: ()
        self._states = tuple(v.name for v in states)
        self._initial = tuple(f"{name}0" for name in self._states)
        self._state: tuple[float, ...] | None = None
        self._params: Any = None
        for v in inputs:
            real(slave, v.name, "input", 0.0, v.unit, v.description)
        for i, v in enumerate(states):
            real(slave, v.name, "output", 0.0, v.unit, v.description,
                 getter=lambda i=i: getattr(slave, self._initial[i]) if self._state is None else self._state[i])
        for v in params:
            real(slave, v.name, "parameter", defaults[v.name], v.unit, v.description, valid=v.valid)
        for name, v in zip(self._initial, states):
            real(slave, name, "parameter", 0.0, v.unit, f"initial value of {v.name}: {v.description}")
        real(slave, "max_substep", "parameter", max_substep, "s", "longest RK4 substep within a communication step",
             valid=POSITIVE)
        keep_state(slave, self, ("_state", "_params"))
        kit.fast_reals(slave)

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
            u = self._sample(slave)
            try:
                new = rk4(self._dynamics, current_time, self._state, step_size, u, self._params, slave.max_substep)
            except (ArithmeticError, ValueError) as err:
                # e.g. math.sin(inf) in an intermediate stage: the state is lost, not the instance
                values = u if len(self._inputs) > 1 else (u,)
                inputs = ", ".join(f"{n} = {v!r}" for n, v in zip(self._inputs, values))
                log_error(slave,
                          f"{slave.instance_name}: step from t = {current_time!r} s failed ({err}) with {inputs}")
                return False
            if not check_finite(slave, current_time + step_size, self._states, new):
                return False
            self._state = new
            return True
