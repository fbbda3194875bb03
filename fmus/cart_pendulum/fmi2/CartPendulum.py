"""Cart-pendulum plant FMU: the force F in, the cart and rod state out (paper (42))."""

from pythonfmu import DefaultExperiment, Fmi2Slave

from fmus.cart_pendulum.plant import cart_plant
from fmus.fmi import FMI2, errors_reach_host

__all__ = ["CartPendulum"]


class CartPendulum(Fmi2Slave):
    """Uniform rod of half-length l on a cart; theta = 0 is upright; the rod may fall over."""

    author = "nstsmc-cosim"
    description = "Cart-pendulum (42) with viscous friction and a matched force disturbance A sin(2 pi f t)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        errors_reach_host(self, kwargs)
        self._plant = cart_plant(self, FMI2)

    def exit_initialization_mode(self):
        self._plant.initialize()

    def do_step(self, current_time, step_size):
        return self._plant.step(current_time, step_size)
