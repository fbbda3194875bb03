"""The Signal FMU: one closed-form signal of time (:class:`controllers.reference.Reference`) as an output.

What drives an input of another FMU with a sine or a smooth step: the reference of a controller
that takes it at run time (the cart controllers' ``ref_input`` with ``ref_shape`` = 3), say. Its
output is generic (unit "1", as the Sensor's channels): it carries the unit of what it is
connected to.

Timing as a plant's, not as the sampled Sensor's and controllers': after initialization the
output is y(t0), after ``do_step(t_k, h)`` y(t_k + h), the value at the communication point
(what a host expects of a source). So a controller that samples it at t_k reads x*(t_k) when it
steps before the Signal in the Gauss-Seidel order (controller, signal, plant), as it reads the
plant, and under Jacobi coupling, where every input is the outputs at t_k.
"""

from __future__ import annotations

from typing import Any

from controllers.parameters import ANY, POSITIVE, REFERENCE_SHAPES, Parameter, resolve
from controllers.reference import trusted_reference
from fmus.slave import Kit, guard, keep_state

__all__ = ["PARAMETERS", "SignalAdapter"]

PARAMETERS = {
    "offset": Parameter(0.0, "1", "value up to start, in the unit of what is connected"),
    "shape": Parameter(0, "1", "shape: 0 constant, 1 sine, 2 smooth step (C6)", REFERENCE_SHAPES),
    "amplitude": Parameter(0.0, "1", "sine amplitude or smooth-step height, in the unit of what is connected"),
    "period": Parameter(10.0, "s", "sine period or smooth-step duration, > 0", POSITIVE),
    "start": Parameter(0.0, "s", "time at which the sine or the step begins", ANY),
}
"""The Signal's parameters, in :class:`controllers.reference.Reference`'s order."""


class SignalAdapter:
    """The Signal FMU's behaviour: it registers ``y`` and :data:`PARAMETERS` on ``slave`` (the FMU
    object, in its ``__init__``) through ``kit`` (``fmus.fmi.FMI2`` or ``fmus.fmi3.FMI3``), and
    evaluates a :class:`controllers.reference.Reference` built from them.
    """

    def __init__(self, slave: Any, kit: Kit) -> None:
        self._slave, self._signal = slave, None  # the Reference, once initialize() has built it
        self._time, self._out = 0.0, 0.0  # [s] the last communication point (t0 until the first step), y there
        kit.real(slave, "y", "output", 0.0, "1", "the signal at the last communication point, in the unit of what is "
                                                 "connected",
                 getter=lambda: self._out)
        for name, par in PARAMETERS.items():
            if isinstance(par.default, int):
                kit.integer(slave, name, "parameter", par.default, par.description, par.valid)
            else:
                kit.real(slave, name, "parameter", par.default, par.unit, par.description, valid=par.valid)
        keep_state(slave, self, ("_signal", "_time", "_out"))
        kit.fast_reals(slave)

    def start(self, start_time: float) -> None:
        """The experiment's start time t0 (``setup_experiment``): y(t0) is the output until the first step."""
        self._time = start_time

    def initialize(self) -> None:
        """Build the signal from the parameters (``exit_initialization_mode``); a bad one is named in the log."""
        slave = self._slave
        with guard(slave):
            values = resolve({"signal": PARAMETERS}, "signal", {name: getattr(slave, name) for name in PARAMETERS})
            self._signal = trusted_reference(*values.values())  # checked once, by resolve
        self._out = self._signal.derivatives(self._time)[0]

    def step(self, current_time: float, step_size: float) -> bool:
        """Advance to t_k + h and show y(t_k + h) (``do_step``)."""
        self._time = current_time + step_size
        self._out = self._signal.derivatives(self._time)[0]
        return True
