"""Test FMU for faulty sweep runs: x' = -rate x, failing in the way ``mode`` chooses.

Once t >= fail_time: mode 1: do_step fails with an error message (fmi2Discard); mode 2: x
becomes NaN; mode 3: do_step hangs (for a per-run time limit); mode 4: the process exits
(os._exit), as a crashing FMU would take down its host. Mode 0 never fails.
"""

import math
import os
import time

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

__all__ = ["Faulty"]


class Faulty(Fmi2Slave):
    """Exponential decay that fails on demand."""

    author = "nstsmc-cosim tests"
    description = "x' = -rate x with selectable failures"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mode = 0
        self.rate = 1.0
        self.x0 = 1.0
        self.fail_time = 0.05
        self.x = 1.0
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self.register_variable(Integer("mode", description="0 ok, 1 error, 2 NaN, 3 hang, 4 exit", **fixed))
        self.register_variable(Real("rate", description="decay rate", **fixed))
        self.register_variable(Real("x0", description="initial state", **fixed))
        self.register_variable(Real("fail_time", description="time of the failure", **fixed))
        self.register_variable(Real("x", causality=Fmi2Causality.output, description="state"))

    def exit_initialization_mode(self):
        self.x = self.x0

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_time:
            if self.mode == 1:
                self.log(f"faulty: failing at t={current_time}", Fmi2Status.error)
                return False
            if self.mode == 2:
                self.x = math.nan
                return True
            if self.mode == 3:
                time.sleep(3600.0)
            if self.mode == 4:
                os._exit(7)
        self.x -= step_size * self.rate * self.x
        return True
