"""The cart-pendulum plant FMU's interface (paper (42)), for its FMI 2.0 and FMI 3.0 builds."""

from __future__ import annotations

from typing import Any

from fmus.cart_pendulum.physics import RANGES, CartPendulumParams, dynamics
from fmus.slave import Kit, PlantAdapter, Var

__all__ = ["STATES", "cart_plant"]

STATES = (
    Var("x", "m", "cart position"),
    Var("v", "m/s", "cart velocity"),
    Var("theta", "rad", "rod angle from the upright, positive towards +x"),
    Var("omega", "rad/s", "rod angular velocity"),
)
"""The plant's outputs, which are also every cart-pendulum controller's inputs."""


def cart_plant(slave: Any, kit: Kit) -> PlantAdapter:
    """The adapter of the cart-pendulum plant: F in; x, v, theta, omega out; (42)'s parameters.

    Args:
        slave: the FMU object, in its ``__init__``.
        kit: the FMI version's variable registration (``fmus.fmi.FMI2``, ``fmus.fmi3.FMI3``).
    """
    return PlantAdapter(
        slave, dynamics, CartPendulumParams,
        inputs=[Var("F", "N", "horizontal force on the cart")],
        states=STATES,
        params=[Var(name, unit, f"{description}, in {RANGES[name]}", RANGES[name]) for name, unit, description in (
            ("M", "kg", "cart mass"),
            ("m", "kg", "rod mass"),
            ("l", "m", "rod half-length (pivot to centre of mass)"),
            ("g", "m/s2", "gravitational acceleration"),
            ("friction_cart", "N.s/m", "viscous friction coefficient of the cart"),
            ("friction_pivot", "N.m.s/rad", "viscous friction coefficient at the pivot"),
            ("disturbance_amplitude", "N", "amplitude A of the force disturbance A sin(2 pi f t)"),
            ("disturbance_frequency", "Hz", "frequency f of the force disturbance"),
            ("pivot_disturbance_amplitude", "N.m", "amplitude A_p of the unmatched pivot torque A_p sin(2 pi f_p t)"),
            ("pivot_disturbance_frequency", "Hz", "frequency f_p of the unmatched pivot torque"),
        )],
        max_substep=1e-3,
        kit=kit,
    )
