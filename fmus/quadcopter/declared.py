"""The quadcopter's FMUs, declared once: :mod:`fmus.build` renders each one's script from them.

The plant (paper (53); the rotor convention is the one in :mod:`fmus.quadcopter.physics`) and
its two flight controllers, FMI 2.0 only. The NSTSMC's law, what it keeps and what it leaves
out: :mod:`controllers.quadcopter.nstsmc`; parameters, defaults and why:
:mod:`controllers.quadcopter.params`. The fractional-order SMC is the baseline representative
of [31] (docs/paper.md): s = e' + lambda D^(alpha-1) e per channel, its Grunwald-Letnikov
memory FMU state that advances in do_step and starts empty again on reset
(:mod:`controllers.quadcopter.fosmc`).
"""

from __future__ import annotations

from typing import Any

from fmus.declared import FmuDeclaration, catalogue
from fmus.quadcopter.plant import quadcopter_plant
from fmus.slave import Kit

__all__ = ["FMUS"]


def _controller(slave: Any, kit: Kit, kind: str) -> Any:
    """:func:`fmus.quadcopter.controller.quadcopter_controller`, imported here: the plant FMU never loads the laws."""
    from fmus.quadcopter.controller import quadcopter_controller
    return quadcopter_controller(slave, kit, kind)


FMUS = catalogue(
    FmuDeclaration("Quadcopter",
                   "Quadcopter (53) with per-channel disturbances K sin(2 pi t); rotor convention in "
                   "fmus.quadcopter.physics",
                   "Attitude/position model (53); p, q, r are the Euler-angle rates, z points up.",
                   quadcopter_plant),
    FmuDeclaration("QuadcopterFOSMC",
                   "Quadcopter fractional-order SMC (Grunwald-Letnikov memory); rotor speeds out, sampled in do_step",
                   "Fractional-order SMC on z and psi, and x-theta, y-phi cascades; same mixing as the NSTSMC.",
                   _controller, ("fosmc",), stop_time=20.0),
    FmuDeclaration("QuadcopterNSTSMC",
                   "Quadcopter fixed-time NSTSMC with RBF estimators; rotor speeds out, sampled in do_step",
                   "Fixed-time NSTSMC: z and psi (58)-(61), x-theta and y-phi with nested attractors (62)-(68).",
                   _controller, ("nstsmc",), stop_time=20.0),
)
"""Name -> declaration of every quadcopter FMU."""
