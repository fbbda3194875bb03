"""Quadcopter plant FMU: rotor speeds w1..w4 in, the 12 states out (paper (53)).

The rotor convention is the one in :mod:`fmus.quadcopter.physics`.
"""

from pythonfmu import DefaultExperiment, Fmi2Slave

from fmus.fmi import FMI2, errors_reach_host
from fmus.quadcopter.plant import quadcopter_plant

__all__ = ["Quadcopter"]


class Quadcopter(Fmi2Slave):
    """Attitude/position model (53); p, q, r are the Euler-angle rates, z points up."""

    author = "nstsmc-cosim"
    description = "Quadcopter (53) with per-channel disturbances K sin(2 pi t); rotor convention in fmus.quadcopter.physics"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        errors_reach_host(self, kwargs)
        self._plant = quadcopter_plant(self, FMI2)

    def exit_initialization_mode(self):
        self._plant.initialize()

    def do_step(self, current_time, step_size):
        return self._plant.step(current_time, step_size)
