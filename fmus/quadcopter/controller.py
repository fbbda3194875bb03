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
from typing import Any, Sequence

from controllers.quadcopter import FlightLaw, FlightOutput
from controllers.quadcopter.params import domain, parameters, quadcopter_law
from fmus.controller_adapter import ControllerAdapter, Output
from fmus.quadcopter.plant import STATES
from fmus.slave import Kit, Var

__all__ = ["COMMON_OUTPUTS", "NSTSMC_OUTPUTS", "FOSMC_OUTPUTS", "QuadcopterAdapter", "quadcopter_controller"]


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


_CHANNELS = (("z", "m/s2"), ("phi", "rad/s2"), ("theta", "rad/s2"), ("psi", "rad/s2"))


def _axis(a: str, i: int) -> list[Output]:
    """Diagnostics of the x (i = 0) or y (i = 1) chain of the NSTSMC."""
    return [
        (Var(f"varpi_{a}", "m/s", f"{a} manifold varpi (62)"), lambda o: o.horizontal[i].varpi),
        (Var(f"ups1_{a}", "m/s2", f"{a} attractor Upsilon_1 (64)"), lambda o: o.horizontal[i].ups1),
        (Var(f"ups2_{a}", "m/s3", f"{a} attractor Upsilon_2 (65), driven by (66)"), lambda o: o.horizontal[i].ups2),
    ]


NSTSMC_OUTPUTS: tuple[Output, ...] = (
    (Var("s_z", "m/s", "z sliding variable Upsilon_z (58)"), lambda o: o.s_z),
    (Var("s_psi", "rad/s", "psi sliding variable Upsilon_psi (58)"), lambda o: o.s_psi),
    *_axis("x", 0),
    *_axis("y", 1),
    *((Var(f"f_hat_{c}", unit, f"estimate of the drift of {c}'' (RBF-corrected, or nominal) (29)"),
       lambda o, i=i: o.f_hat[i]) for i, (c, unit) in enumerate(_CHANNELS)),
    *((Var(f"g_hat_{c}", "1", f"estimate of the input gain of {c}'' over its nominal value (29)"),
       lambda o, i=i: o.g_hat[i]) for i, (c, _) in enumerate(_CHANNELS)),
)
"""The NSTSMC's own diagnostics (:mod:`controllers.quadcopter.nstsmc`)."""

FOSMC_OUTPUTS: tuple[Output, ...] = (
    (Var("s_z", "m/s", "z surface s = e' + lambda D^(alpha-1) e"), lambda o: o.s_z),
    (Var("s_psi", "rad/s", "psi surface"), lambda o: o.s_psi),
    (Var("s_x", "m/s", "x surface (outer loop)"), lambda o: o.horizontal.s_x),
    (Var("s_y", "m/s", "y surface (outer loop)"), lambda o: o.horizontal.s_y),
    (Var("s_phi", "rad/s", "roll surface (inner loop)"), lambda o: o.horizontal.s_phi),
    (Var("s_theta", "rad/s", "pitch surface (inner loop)"), lambda o: o.horizontal.s_theta),
    (Var("phi_cmd", "rad", "roll command of the outer y loop"), lambda o: o.horizontal.phi_cmd),
    (Var("theta_cmd", "rad", "pitch command of the outer x loop"), lambda o: o.horizontal.theta_cmd),
)
"""The fractional-order SMC's own diagnostics (:mod:`controllers.quadcopter.fosmc`)."""


def _hold(law: FlightLaw, out: FlightOutput, t: float) -> FlightOutput:
    """Between samples the speeds are held, the reference outputs follow the reference to t."""
    return out._replace(ref_next=law.reference.sample(t))


class QuadcopterAdapter:
    """The adapter of the quadcopter controller ``kind`` (of :mod:`controllers.quadcopter.params`).

    Args:
        slave: the FMU object, in its ``__init__``.
        kit: the FMI version's variable registration (``fmus.fmi.FMI2``).
        kind: ``"nstsmc"`` or ``"fosmc"``.
        outputs: the law's own diagnostics, registered after :data:`COMMON_OUTPUTS`
            (:data:`NSTSMC_OUTPUTS`, :data:`FOSMC_OUTPUTS`).
    """

    def __init__(self, slave: Any, kit: Kit, kind: str, outputs: Sequence[Output]) -> None:
        self._slave = slave
        self._adapter = ControllerAdapter(slave, partial(quadcopter_law, kind), parameters(kind), STATES,
                                          (*COMMON_OUTPUTS, *outputs), kit, hold=_hold, domain=domain(kind))
        kit.integer(slave, "n_limited", "output", 0, "rotors held at w_min or w_max in the last step (0: no limit active)")
        kit.integer(slave, "limit_steps", "output", 0, "steps so far in which a rotor limit was active")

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


def quadcopter_controller(slave: Any, kit: Kit, kind: str) -> QuadcopterAdapter:
    """The adapter of the quadcopter controller ``kind``, ``"nstsmc"`` or ``"fosmc"``, with its own diagnostics."""
    return QuadcopterAdapter(slave, kit, kind, {"nstsmc": NSTSMC_OUTPUTS, "fosmc": FOSMC_OUTPUTS}[kind])
