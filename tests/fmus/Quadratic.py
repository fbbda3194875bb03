"""Test FMU for the tuner: outputs with a known minimum in its parameters, failing in a chosen region.

y = 1 + weight ((a - a_opt)^2 + (log10 b - log10 b_opt)^2), minimal (= 1) at (a_opt, b_opt);
s = a + b. Both are constant in time. For a > fail_above, do_step fails with an error
message (fmi2Discard), as a controller that goes unstable would.
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

__all__ = ["Quadratic"]


class Quadratic(Fmi2Slave):
    """A quadratic bowl in (a, log10 b)."""

    author = "nstsmc-cosim tests"
    description = "y = 1 + weight ((a - a_opt)^2 + (log10 b - log10 b_opt)^2), s = a + b"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a = 0.0
        self.b = 1.0
        self.a_opt = 0.3
        self.b_opt = 0.01
        self.weight = 1.0
        self.fail_above = 1e9
        self.y = 0.0
        self.s = 0.0
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self.register_variable(Real("a", description="first parameter", **fixed))
        self.register_variable(Real("b", description="second parameter, > 0", **fixed))
        self.register_variable(Real("a_opt", description="minimizer in a", **fixed))
        self.register_variable(Real("b_opt", description="minimizer in b", **fixed))
        self.register_variable(Real("weight", description="curvature", **fixed))
        self.register_variable(Real("fail_above", description="do_step fails for a above this", **fixed))
        self.register_variable(Real("y", causality=Fmi2Causality.output, description="the bowl"))
        self.register_variable(Real("s", causality=Fmi2Causality.output, description="a + b"))

    def exit_initialization_mode(self):
        self.y = 1.0 + self.weight * ((self.a - self.a_opt) ** 2 + (math.log10(self.b) - math.log10(self.b_opt)) ** 2)
        self.s = self.a + self.b

    def do_step(self, current_time, step_size):
        if self.a > self.fail_above:
            self.log(f"quadratic: a = {self.a} > fail_above = {self.fail_above}", Fmi2Status.error)
            return False
        return True
