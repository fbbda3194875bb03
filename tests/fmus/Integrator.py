"""Test FMU: x' = u, integrated exactly over each step with u held (x += h*u)."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

__all__ = ["Integrator"]


class Integrator(Fmi2Slave):
    """Integrator with initial state x0."""

    author = "nstsmc-cosim tests"
    description = "x' = u with u held over the step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x0 = 1.0
        self.u = 0.0
        self.x = 1.0
        self.register_variable(Real("x0", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed, description="initial state"))
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="rate"))
        self.register_variable(Real("x", causality=Fmi2Causality.output, description="state"))

    def exit_initialization_mode(self):
        self.x = self.x0

    def do_step(self, current_time, step_size):
        self.x += step_size * self.u
        return True
