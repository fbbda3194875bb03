"""Quadcopter fractional-order SMC FMU: the baseline representative of [31] (docs/paper.md).

s = e' + lambda D^(alpha-1) e per channel; the Grunwald-Letnikov memory is FMU state: it
advances in do_step and starts empty again on reset. Law: :mod:`controllers.quadcopter.fosmc`.
"""

from pythonfmu import DefaultExperiment, Fmi2Slave

from fmus.fmi import Var, errors_reach_host
from fmus.quadcopter.controller import QuadcopterAdapter

__all__ = ["QuadcopterFOSMC"]

_OUTPUTS = (
    (Var("s_z", "m/s", "z surface s = e' + lambda D^(alpha-1) e"), lambda o: o.s_z),
    (Var("s_psi", "rad/s", "psi surface"), lambda o: o.s_psi),
    (Var("s_x", "m/s", "x surface (outer loop)"), lambda o: o.horizontal.s_x),
    (Var("s_y", "m/s", "y surface (outer loop)"), lambda o: o.horizontal.s_y),
    (Var("s_phi", "rad/s", "roll surface (inner loop)"), lambda o: o.horizontal.s_phi),
    (Var("s_theta", "rad/s", "pitch surface (inner loop)"), lambda o: o.horizontal.s_theta),
    (Var("phi_cmd", "rad", "roll command of the outer y loop"), lambda o: o.horizontal.phi_cmd),
    (Var("theta_cmd", "rad", "pitch command of the outer x loop"), lambda o: o.horizontal.theta_cmd),
)


class QuadcopterFOSMC(Fmi2Slave):
    """Fractional-order SMC on z and psi, and x-theta, y-phi cascades; same mixing as the NSTSMC."""

    author = "nstsmc-cosim"
    description = "Quadcopter fractional-order SMC (Grunwald-Letnikov memory); rotor speeds out, sampled in do_step"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=20.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        errors_reach_host(self, kwargs)
        self._adapter = QuadcopterAdapter(self, "fosmc", _OUTPUTS)

    def exit_initialization_mode(self):
        self._adapter.initialize()

    def do_step(self, current_time, step_size):
        return self._adapter.step(current_time, step_size)
