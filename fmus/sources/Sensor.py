"""Sensor FMU: four channels u_i in, their measurements y_i out; the chain: :mod:`fmus.sensor`."""

from pythonfmu import DefaultExperiment, Fmi2Slave

from fmus.fmi import FMI2, errors_reach_host
from fmus.sensor_adapter import SensorAdapter

__all__ = ["Sensor"]


class Sensor(Fmi2Slave):
    """Per-channel Gaussian noise (seeded), quantisation, a first-order low-pass, a delay of whole steps."""

    author = "nstsmc-cosim"
    description = "Measurement chain per channel: seeded Gaussian noise, quantiser, first-order low-pass, delay"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        errors_reach_host(self, kwargs)
        self._sensor = SensorAdapter(self, FMI2)

    def exit_initialization_mode(self):
        self._sensor.initialize()

    def do_step(self, current_time, step_size):
        return self._sensor.step(current_time, step_size)
