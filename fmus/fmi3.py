"""FMI 3.0 (pythonfmu3) variable registration with units: the :class:`fmus.slave.Kit` :data:`FMI3`.

pythonfmu3 0.3 handles Python's results as pythonfmu 0.7 does (its C++ layer is the same
code, read there): an exception makes the call return fmi3Fatal (fmi3ExitInitializationMode:
fmi3Error, as :mod:`fmus.build` patches it) and releases the slave's objects once too often
(:func:`fmus.slave.guard` covers it), a falsy ``do_step`` result is fmi3Discard, and
``slave.log`` messages reach the host's logMessage callback with logging on; errors reach it
with logging off too (its C++ logger passes them on itself: tests/test_fmu_messages.py).
FMI 3.0 names the types Float64, Int32 and Boolean; the adapters keep saying real, integer,
boolean. Units are written as ``unit`` attributes; :mod:`fmus.build` adds the
UnitDefinitions. FMI 3.0 also requires one independent variable: :func:`independent_time`.
"""

from __future__ import annotations

from typing import Any, Mapping

from pythonfmu3 import Boolean, DefaultExperiment, Fmi3Causality, Fmi3Initial, Fmi3Variability, Float64, Int32

from fmus import declared
from fmus.slave import Kit, ranged

__all__ = ["FMI3", "independent_time", "Declared"]

FMI3 = Kit(ranged(Float64), ranged(Int32), Boolean, Fmi3Causality, Fmi3Variability, Fmi3Initial, ("get_float64", "set_float64"))
"""The FMI 3.0 variable registration (pythonfmu3)."""


def independent_time(slave: Any) -> None:
    """Register the independent variable ``time`` [s], kept in ``slave.time``.

    The FMU class sets it in ``setup_experiment`` (the start time) and after each successful
    ``do_step`` (the step's end).
    """
    slave.time = 0.0
    slave.register_variable(Float64("time", unit="s", causality=Fmi3Causality.independent,
                                    variability=Fmi3Variability.continuous,
                                    description="independent variable: time of the last communication point"))


class Declared(declared.Declared):
    """The FMI 3.0 behaviour of a project FMU class (:class:`fmus.declared.Declared`): ``class X(Declared, Fmi3Slave)``.

    The independent variable ``time`` comes first (:func:`independent_time`), as FMI 3.0 wants it.
    """

    kit = FMI3
    experiment = DefaultExperiment

    def _before_adapter(self, options: Mapping[str, Any]) -> None:
        independent_time(self)

    def setup_experiment(self, start_time: float) -> None:
        self.time = start_time
        super().setup_experiment(start_time)

    def do_step(self, current_time: float, step_size: float) -> bool:
        done = super().do_step(current_time, step_size)
        if done:
            self.time = current_time + step_size
        return done
