"""Quadcopter NSTSMC flight controller FMU (paper (58)-(68), RBF estimators (29)-(39)).

Law, what it keeps and what it leaves out: :mod:`controllers.quadcopter.nstsmc`; parameters,
defaults and why: :mod:`controllers.quadcopter.params`.
"""

from pythonfmu import DefaultExperiment, Fmi2Slave

from fmus.fmi import Var, errors_reach_host
from fmus.quadcopter.controller import QuadcopterAdapter

__all__ = ["QuadcopterNSTSMC"]

_CHANNELS = (("z", "m/s2"), ("phi", "rad/s2"), ("theta", "rad/s2"), ("psi", "rad/s2"))


def _axis(a: str, i: int) -> list:
    """Diagnostics of the x (i = 0) or y (i = 1) chain."""
    return [
        (Var(f"varpi_{a}", "m/s", f"{a} manifold varpi (62)"), lambda o: o.horizontal[i].varpi),
        (Var(f"ups1_{a}", "m/s2", f"{a} attractor Upsilon_1 (64)"), lambda o: o.horizontal[i].ups1),
        (Var(f"ups2_{a}", "m/s3", f"{a} attractor Upsilon_2 (65), driven by (66)"), lambda o: o.horizontal[i].ups2),
    ]


_OUTPUTS = (
    (Var("s_z", "m/s", "z sliding variable Upsilon_z (58)"), lambda o: o.s_z),
    (Var("s_psi", "rad/s", "psi sliding variable Upsilon_psi (58)"), lambda o: o.s_psi),
    *_axis("x", 0),
    *_axis("y", 1),
    *((Var(f"f_hat_{c}", unit, f"estimate of the drift of {c}'' (RBF-corrected, or nominal) (29)"),
       lambda o, i=i: o.f_hat[i]) for i, (c, unit) in enumerate(_CHANNELS)),
    *((Var(f"g_hat_{c}", "1", f"estimate of the input gain of {c}'' over its nominal value (29)"),
       lambda o, i=i: o.g_hat[i]) for i, (c, _) in enumerate(_CHANNELS)),
)


class QuadcopterNSTSMC(Fmi2Slave):
    """Fixed-time NSTSMC: z and psi (58)-(61), x-theta and y-phi with nested attractors (62)-(68)."""

    author = "nstsmc-cosim"
    description = "Quadcopter fixed-time NSTSMC with RBF estimators; rotor speeds out, sampled in do_step"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=20.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        errors_reach_host(self, kwargs)
        self._adapter = QuadcopterAdapter(self, "nstsmc", _OUTPUTS)

    def exit_initialization_mode(self):
        self._adapter.initialize()

    def do_step(self, current_time, step_size):
        return self._adapter.step(current_time, step_size)
