"""Test FMU: y = -k*u, sampled in do_step (the controller timing convention)."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

__all__ = ["Gain"]


class Gain(Fmi2Slave):
    """Negative gain whose output is updated only by do_step."""

    author = "nstsmc-cosim tests"
    description = "y = -k*u sampled at the start of each step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = 1.0
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("k", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed, description="gain"))
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="input"))
        self.register_variable(Real("y", causality=Fmi2Causality.output, description="output"))

    def do_step(self, current_time, step_size):
        self.y = -self.k * self.u
        return True
