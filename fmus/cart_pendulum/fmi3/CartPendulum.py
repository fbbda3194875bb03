"""FMI 3.0 build of the cart-pendulum plant FMU (paper (42)): the FMI 2.0 one's adapter (../fmi2/)."""

from pythonfmu3 import DefaultExperiment, Fmi3Slave

from fmus.cart_pendulum.plant import cart_plant
from fmus.fmi3 import FMI3, independent_time

__all__ = ["CartPendulum"]


class CartPendulum(Fmi3Slave):
    """Uniform rod of half-length l on a cart; theta = 0 is upright; the rod may fall over."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # pythonfmu3 reads these from the instance, which its __init__ has just set to None.
        self.author = "nstsmc-cosim"
        self.description = "Cart-pendulum (42) with viscous friction and a matched force disturbance A sin(2 pi f t)"
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)
        independent_time(self)
        self._plant = cart_plant(self, FMI3)

    def setup_experiment(self, start_time):
        self.time = start_time

    def exit_initialization_mode(self):
        self._plant.initialize()

    def do_step(self, current_time, step_size):
        done = self._plant.step(current_time, step_size)
        if done:
            self.time = current_time + step_size
        return done
