"""Cart-pendulum controller FMU; law and parameters: :mod:`controllers.cart_pendulum` (.law, .params)."""

from pythonfmu import DefaultExperiment, Fmi2Slave

from fmus.cart_pendulum.controller import SLIDING_OUTPUTS, cart_controller
from fmus.fmi import FMI2, errors_reach_host

__all__ = ["CartPendulumNSTSMC"]


class CartPendulumNSTSMC(Fmi2Slave):
    """Fixed-time non-singular fast terminal SMC (47)-(52) with RBF estimator (29)-(39); x, v, theta, omega sampled in do_step, F held over the step."""

    author = "nstsmc-cosim"
    description = "Fixed-time non-singular fast terminal SMC (47)-(52) with RBF estimator (29)-(39)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        errors_reach_host(self, kwargs)
        self._adapter = cart_controller(self, "nstsmc", SLIDING_OUTPUTS, FMI2)

    def exit_initialization_mode(self):
        self._adapter.initialize()

    def do_step(self, current_time, step_size):
        return self._adapter.step(current_time, step_size)
