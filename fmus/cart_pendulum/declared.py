"""The cart-pendulum's FMUs, declared once: :mod:`fmus.build` renders each one's script from them.

The plant (paper (42)) and its four controllers; the plant and the NSTSMC are built for FMI
3.0 too (``fmus/dist/fmi3/``), on the same adapters. Laws and parameters:
:mod:`controllers.cart_pendulum` (.law, .params). What a declaration holds:
:class:`fmus.declared.FmuDeclaration`.
"""

from __future__ import annotations

from typing import Any

from fmus.cart_pendulum.plant import cart_plant
from fmus.declared import FmuDeclaration, catalogue
from fmus.slave import Kit

__all__ = ["FMUS"]

_SAMPLED = "x, v, theta, omega sampled in do_step, F held over the step"


def _adapter(slave: Any, kit: Kit, kind: str) -> Any:
    """:func:`fmus.cart_pendulum.controller.cart_controller`, imported here: the plant FMU never loads the laws."""
    from fmus.cart_pendulum.controller import cart_controller
    return cart_controller(slave, kit, kind)


def _controller(name: str, kind: str, description: str, fmi_versions: tuple[str, ...] = ("2.0",)) -> FmuDeclaration:
    return FmuDeclaration(name, description, f"{description}; {_SAMPLED}.", _adapter, (kind,),
                          fmi_versions=fmi_versions)


FMUS = catalogue(
    FmuDeclaration("CartPendulum",
                   "Cart-pendulum (42) with viscous friction and a matched force disturbance A sin(2 pi f t)",
                   "Uniform rod of half-length l on a cart; theta = 0 is upright; the rod may fall over.",
                   cart_plant, fmi_versions=("2.0", "3.0")),
    _controller("CartPendulumLQR", "lqr", "LQR on the linearisation of (42) about the upright"),
    _controller("CartPendulumNSTSMC", "nstsmc",
                "Fixed-time non-singular fast terminal SMC (47)-(52) with RBF estimator (29)-(39)", ("2.0", "3.0")),
    _controller("CartPendulumSMC", "smc", "Conventional SMC with linear surfaces on the regular form (44) and a "
                                          "boundary-layer reaching law"),
    _controller("CartPendulumTwisting", "twisting",
                "Twisting second-order SMC on the regular form (44), representative of Riachy et al. [21]"),
)
"""Name -> declaration of every cart-pendulum FMU."""
