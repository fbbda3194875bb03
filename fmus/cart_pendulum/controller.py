"""What the cart-pendulum controller FMUs share: the plant's four outputs in (and the reference, if it is an input), F
and diagnostics out."""

from __future__ import annotations

from functools import partial
from typing import Any

from controllers.cart_pendulum.params import cart_pendulum_law, domain, parameters
from fmus.cart_pendulum.plant import STATES
from fmus.controller_adapter import ControllerAdapter, Output
from fmus.slave import Kit, Var

__all__ = ["REFERENCE_INPUT", "SLIDING_OUTPUTS", "LQR_OUTPUTS", "cart_controller"]

REFERENCE_INPUT = Var("ref_input", "m", "reference arriving at run time, read with ref_shape = 3: the cart "
                                       "position x* minus x_ref (ref_target 0), or the output's y* (ref_target 1)")

_FORCE: Output = (Var("F", "N", "force on the cart, held over the step (after F_max)"), lambda o: o.F)

SLIDING_OUTPUTS: tuple[Output, ...] = (
    _FORCE,
    (Var("U", "N", "U = F + m l omega^2 sin(theta) of (42)"), lambda o: o.U),
    (Var("y", "m", "transformed cart position y (43)"), lambda o: o.terms.y),
    (Var("xi1", "m", "tracking error xi_1 = y - y* (45)"), lambda o: o.terms.xi),
    (Var("varpi1", "m/s", "manifold varpi_1 (47)"), lambda o: o.terms.varpi),
    (Var("ups1", "1", "attractor Upsilon_1 = tan(theta) - y*''/g + varpi_1 (49')"), lambda o: o.terms.ups1),
    (Var("ups2", "1/s", "attractor Upsilon_2 (50), the outermost sliding variable"), lambda o: o.ups2),
    (Var("reaching", "1/s2", "Upsilon_2' the reaching law asks for (51)"), lambda o: o.reaching),
    (Var("residual_gain", "s", "D: Upsilon_2' - reaching = D theta'' on the nominal model"), lambda o: o.residual_gain),
    (Var("f_hat", "1/s2", "estimate of Fbar_2 (nominal, or RBF-corrected) (29)"), lambda o: o.f_hat),
    (Var("g_hat", "1/(kg.m)", "estimate of Gbar_2 (nominal, or RBF-corrected) (29)"), lambda o: o.g_hat),
)

LQR_OUTPUTS: tuple[Output, ...] = (
    _FORCE,
    (Var("x_error", "m", "x - x*, x* = y* - (4l/3) y*''/g the cart position that holds y = y* (linearised)"),
     lambda o: o.x_error),
    (Var("xi1", "m", "tracking error xi_1 = y - y* (45), y of (43), as the sliding laws' xi1"), lambda o: o.xi),
)


def cart_controller(slave: Any, kit: Kit, kind: str) -> ControllerAdapter:
    """The adapter of the cart-pendulum controller ``kind`` (a kind of :mod:`controllers.cart_pendulum.params`).

    Args:
        slave: the FMU object, in its ``__init__``.
        kit: the FMI version's variable registration (``fmus.fmi.FMI2``, ``fmus.fmi3.FMI3``).
        kind: the controller kind, e.g. ``"nstsmc"``: its outputs are :data:`LQR_OUTPUTS` for
            ``"lqr"``, else :data:`SLIDING_OUTPUTS`.
    """
    outputs = LQR_OUTPUTS if kind == "lqr" else SLIDING_OUTPUTS
    return ControllerAdapter(slave, partial(cart_pendulum_law, kind), parameters(kind), STATES, outputs, kit,
                             domain=domain(kind), reference_input=REFERENCE_INPUT)
