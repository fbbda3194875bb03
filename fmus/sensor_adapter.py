"""The Sensor FMU's interface: channels u_i in, measurements y_i out, the chain of :mod:`fmus.sensor`.

Channels are generic (u1..u4 -> y1..y4), not named after a plant's states: one Sensor FMU then
serves any plant, the cart-pendulum's x, v, theta, omega through one instance, the
quadcopter's 12 states through three, and it depends on no plant's files. The price: FMI 2.0
fixes units in the model description when the FMU is built, so the channels, their sigma and
their quantum are declared dimensionless ("1"); each carries the unit of the signal connected
to it.

Timing as the controllers' (:mod:`fmus.controller_adapter`): ``do_step(t_k, h)`` samples the
inputs and the outputs show the measurement of u(t_k) from then on; before the first step every
output is 0. Placed before the controller in the Gauss-Seidel order (sensor, controller, plant)
it adds no delay of its own beyond ``delay_steps``.
"""

from __future__ import annotations

from operator import attrgetter
from typing import Any

from fmus.sensor import Sensor, SensorParams
from fmus.slave import Kit, guard, keep_state
from fmus.validation import NON_NEGATIVE

__all__ = ["CHANNELS", "SensorAdapter"]

CHANNELS = 4
"""Channels of the Sensor FMU: the cart-pendulum's four states."""


class SensorAdapter:
    """The behaviour of the Sensor FMU around :class:`fmus.sensor.Sensor`.

    Args:
        slave: the FMU object, in its ``__init__``.
        kit: the FMI version's variable registration (``fmus.fmi.FMI2``, ``fmus.fmi3.FMI3``).
    """

    def __init__(self, slave: Any, kit: Kit) -> None:
        self._slave = slave
        self._sensor: Sensor | None = None
        self._out: tuple[float, ...] | None = None
        channels = range(1, CHANNELS + 1)
        self._sample = attrgetter(*(f"u{i}" for i in channels))
        for i in channels:
            kit.real(slave, f"u{i}", "input", 0.0, "1", f"channel {i}: the true signal, in the unit of what is connected")
        for i in channels:
            kit.real(slave, f"y{i}", "output", 0.0, "1",
                     f"channel {i}: the measurement of u{i} at the last sample, in u{i}'s unit",
                     getter=lambda i=i: 0.0 if self._out is None else self._out[i - 1])
        for i in channels:
            kit.real(slave, f"sigma{i}", "parameter", 0.0, "1",
                     f"standard deviation of channel {i}'s Gaussian noise, in u{i}'s unit, >= 0", valid=NON_NEGATIVE)
        for i in channels:
            kit.real(slave, f"quantum{i}", "parameter", 0.0, "1",
                     f"quantisation step of channel {i}, in u{i}'s unit, >= 0 (0: none)", valid=NON_NEGATIVE)
        for i in channels:
            kit.real(slave, f"tau{i}", "parameter", 0.0, "s",
                     f"time constant of channel {i}'s first-order low-pass filter, >= 0 (0: none)", valid=NON_NEGATIVE)
        kit.integer(slave, "delay_steps", "parameter", 0, "delay of every channel in whole communication steps, >= 0",
                    NON_NEGATIVE)
        kit.integer(slave, "seed", "parameter", 0, "seed of the noise generator (numpy PCG64), >= 0", NON_NEGATIVE)
        keep_state(slave, self, ("_sensor", "_out"))
        kit.fast_reals(slave)

    def initialize(self) -> None:
        """Build the sensor from the parameters (``exit_initialization_mode``); a bad one is named in the log."""
        slave = self._slave
        channels = range(1, CHANNELS + 1)
        with guard(slave):
            self._sensor = Sensor(SensorParams(
                sigma=tuple(getattr(slave, f"sigma{i}") for i in channels),
                quantum=tuple(getattr(slave, f"quantum{i}") for i in channels),
                tau=tuple(getattr(slave, f"tau{i}") for i in channels),
                delay_steps=slave.delay_steps, seed=slave.seed))
        self._out = None

    def step(self, current_time: float, step_size: float) -> bool:
        """Sample the inputs at t_k and show their measurement over [t_k, t_k + h] (``do_step``)."""
        with guard(self._slave):
            self._out = self._sensor.step(self._sample(self._slave), step_size)
        return True
