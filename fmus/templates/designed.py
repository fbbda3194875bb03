"""Template of every FMU script ``orchestrate design`` writes: fmus.design fills in the names and copies it.

``Plant`` (the class, the FMU's name), ``designed_plant`` (the plant's package under
``controllers.designed`` and ``fmus.designed``), ``KIND`` and ``STOP_TIME`` are replaced;
nothing else changes. One template, not one class: pythonfmu 0.7 finds the FMU class by its
own ``class Name(Fmi2Slave):`` line, and a subclass of a shared base fails on its second
instantiation in a process (tests/test_fmu_lifecycle.py).
"""

from pythonfmu import DefaultExperiment, Fmi2Slave

from controllers.designed.designed_plant import law
from fmus.designed.designed_plant import physics
from fmus.designed_adapter import STEP, controller, plant
from fmus.fmi import FMI2, errors_reach_host

__all__ = ["Plant"]

KIND = ""  # "" the plant, else the controller kind: nstsmc, smc, lqr
STOP_TIME = 15.0  # [s] the description's stop_time
_WHAT = {"": "the plant (3) from the description",
         "nstsmc": "fixed-time non-singular terminal SMC (8)-(18) on the regular form (4)-(5)",
         "smc": "linear SMC with a boundary layer on the regular form (4)-(5)",
         "lqr": "LQR on the linearisation at the equilibrium"}


class Plant(Fmi2Slave):
    """A designed plant's FMU: the plant or one of its controllers (``KIND``)."""

    author = "nstsmc-cosim (orchestrate design)"
    description = f"{law.NAME}: {_WHAT[KIND]}"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=STOP_TIME, step_size=STEP)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        errors_reach_host(self, kwargs)
        self._adapter = plant(self, FMI2, law, physics.dynamics) if not KIND else controller(self, FMI2, law, KIND)

    def exit_initialization_mode(self):
        self._adapter.initialize()

    def do_step(self, current_time, step_size):
        return self._adapter.step(current_time, step_size)
