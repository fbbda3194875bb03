"""The quadcopter plant FMU's interface (paper (53)): rotor speeds in, the 12 states out."""

from __future__ import annotations

from typing import Any

from fmus.slave import Kit, PlantAdapter, Var
from fmus.quadcopter.physics import QuadcopterParams, dynamics

__all__ = ["STATES", "quadcopter_plant"]

STATES = (
    Var("x", "m", "position x"),
    Var("y", "m", "position y"),
    Var("z", "m", "altitude (z up)"),
    Var("vx", "m/s", "velocity x"),
    Var("vy", "m/s", "velocity y"),
    Var("vz", "m/s", "velocity z"),
    Var("phi", "rad", "roll angle"),
    Var("theta", "rad", "pitch angle"),
    Var("psi", "rad", "yaw angle"),
    Var("p", "rad/s", "roll rate phi'"),
    Var("q", "rad/s", "pitch rate theta'"),
    Var("r", "rad/s", "yaw rate psi'"),
)
"""The plant's outputs, which are also every quadcopter controller's inputs."""


def quadcopter_plant(slave: Any, kit: Kit) -> PlantAdapter:
    """The adapter of the quadcopter plant (rotor convention: :mod:`fmus.quadcopter.physics`).

    Args:
        slave: the FMU object, in its ``__init__``.
        kit: the FMI version's variable registration (``fmus.fmi.FMI2``).
    """
    return PlantAdapter(
        slave, dynamics, QuadcopterParams,
        inputs=[Var(f"w{i}", "rad/s", f"speed of rotor {i}") for i in range(1, 5)],
        states=STATES,
        params=[
            Var("b", "N.s2", "thrust coefficient (rotor thrust b w^2), > 0"),
            Var("l", "m", "arm length, > 0"),
            Var("m", "kg", "mass, > 0"),
            Var("Ix", "kg.m2", "moment of inertia about body x, > 0"),
            Var("Iy", "kg.m2", "moment of inertia about body y, > 0"),
            Var("Iz", "kg.m2", "moment of inertia about body z, > 0"),
            Var("d", "N.m.s2", "drag coefficient (yaw torque d U4), >= 0"),
            Var("Jr", "kg.m2", "rotor moment of inertia, >= 0"),
            Var("g", "m/s2", "gravitational acceleration, >= 0"),
            Var("K_x", "m/s2", "disturbance amplitude on x''"),
            Var("K_y", "m/s2", "disturbance amplitude on y''"),
            Var("K_z", "m/s2", "disturbance amplitude on z''"),
            Var("K_phi", "rad/s2", "disturbance amplitude on phi''"),
            Var("K_theta", "rad/s2", "disturbance amplitude on theta''"),
            Var("K_psi", "rad/s2", "disturbance amplitude on psi''"),
        ],
        max_substep=1e-3,
        kit=kit,
    )
