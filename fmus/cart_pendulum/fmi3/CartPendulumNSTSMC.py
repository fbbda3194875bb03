"""FMI 3.0 build of the cart-pendulum NSTSMC controller FMU: the FMI 2.0 one's adapter (../fmi2/)."""

from pythonfmu3 import DefaultExperiment, Fmi3Slave

from fmus.cart_pendulum.controller import SLIDING_OUTPUTS, cart_controller
from fmus.fmi3 import FMI3, independent_time

__all__ = ["CartPendulumNSTSMC"]


class CartPendulumNSTSMC(Fmi3Slave):
    """Fixed-time non-singular fast terminal SMC (47)-(52) with RBF estimator (29)-(39); x, v, theta, omega sampled in do_step, F held over the step."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # pythonfmu3 reads these from the instance, which its __init__ has just set to None.
        self.author = "nstsmc-cosim"
        self.description = "Fixed-time non-singular fast terminal SMC (47)-(52) with RBF estimator (29)-(39)"
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)
        independent_time(self)
        self._adapter = cart_controller(self, "nstsmc", SLIDING_OUTPUTS, FMI3)

    def setup_experiment(self, start_time):
        self.time = start_time

    def exit_initialization_mode(self):
        self._adapter.initialize()

    def do_step(self, current_time, step_size):
        done = self._adapter.step(current_time, step_size)
        if done:
            self.time = current_time + step_size
        return done
