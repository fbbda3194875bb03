"""What the quadcopter controller FMUs share: the plant's 12 outputs in, rotor speeds and diagnostics out.

Built on :class:`fmus.controller_adapter.ControllerAdapter` (sampled in do_step, parameters
from the law's table); on top of it the rotor-limit diagnostics ``n_limited`` (this step)
and ``limit_steps`` (steps so far with a limit active), which count from 0 at every reset.

The reference outputs ``x_ref``.. ``psi_ref`` after do_step(t_k, h) are the reference at
t_k + h, the communication point at which a host reads them together with the plant's state
at t_k + h: a recorded row pairs them at the same instant whatever the coupling (and between
samples, with ``sample_period`` > 0), so metrics compare them sample by sample
(orchestrator.plan.metrics). The rotor speeds and sliding variables are what the law computed from
the last sample, held.
"""

from __future__ import annotations

from functools import partial
from typing import Sequence

from pythonfmu import Fmi2Slave

from controllers.quadcopter import FlightLaw, FlightOutput
from controllers.quadcopter.params import domain, parameters, quadcopter_law
from fmus.controller_adapter import ControllerAdapter, Output
from fmus.quadcopter.plant import STATES
from fmus.fmi import FMI2, Var, integer

__all__ = ["COMMON_OUTPUTS", "QuadcopterAdapter"]


COMMON_OUTPUTS: tuple[Output, ...] = (
    *((Var(f"w{i + 1}", "rad/s", f"speed of rotor {i + 1}, held over the step"), lambda o, i=i: o.w[i])
      for i in range(4)),
    (Var("U1", "rad2/s2", "U1 = sum w_i^2 of the speeds sent (after the limits)"), lambda o: o.U[0]),
    (Var("U2", "rad2/s2", "U2 = w4^2 - w2^2 of the speeds sent (roll)"), lambda o: o.U[1]),
    (Var("U3", "rad2/s2", "U3 = w1^2 - w3^2 of the speeds sent (pitch)"), lambda o: o.U[2]),
    (Var("U4", "rad2/s2", "U4 = sum (-1)^i w_i^2 of the speeds sent (yaw)"), lambda o: o.U[3]),
    *((Var(f"{a}_ref", unit, f"reference {a} at t_k + h, the instant at which the output is read"),
       lambda o, a=a: getattr(o.ref_next, a)[0]) for a, unit in (("x", "m"), ("y", "m"), ("z", "m"), ("psi", "rad"))),
)


def _hold(law: FlightLaw, out: FlightOutput, t: float) -> FlightOutput:
    """Between samples the speeds are held, the reference outputs follow the reference to t."""
    return out._replace(ref_next=law.reference.sample(t))


class QuadcopterAdapter:
    """The adapter of the quadcopter controller ``kind`` (of :mod:`controllers.quadcopter.params`).

    Args:
        slave: the FMU object, in its ``__init__``.
        kind: ``"nstsmc"`` or ``"fosmc"``.
        outputs: the law's own diagnostics, registered after :data:`COMMON_OUTPUTS`.
    """

    def __init__(self, slave: Fmi2Slave, kind: str, outputs: Sequence[Output]) -> None:
        self._slave = slave
        self._adapter = ControllerAdapter(slave, partial(quadcopter_law, kind), parameters(kind), STATES,
                                          (*COMMON_OUTPUTS, *outputs), FMI2, hold=_hold, domain=domain(kind))
        integer(slave, "n_limited", "output", 0, "rotors held at w_min or w_max in the last step (0: no limit active)")
        integer(slave, "limit_steps", "output", 0, "steps so far in which a rotor limit was active")

    def initialize(self) -> None:
        """Build the law from the parameters (``exit_initialization_mode``)."""
        self._adapter.initialize()

    def step(self, current_time: float, step_size: float) -> bool:
        """Sample, compute and expose the rotor speeds (``do_step``), then count the limits."""
        if not self._adapter.step(current_time, step_size):
            return False
        limited = self._adapter.last.n_limited
        self._slave.n_limited = limited
        self._slave.limit_steps += limited > 0
        return True
