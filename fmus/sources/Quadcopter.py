"""Quadcopter plant FMU: rotor speeds w1..w4 in, the 12 states out (paper (53)).

The rotor convention is the one in :mod:`fmus.plants.quadcopter`.
"""

from pythonfmu import DefaultExperiment, Fmi2Slave

from fmus.fmi import PlantAdapter, Var
from fmus.plants.quadcopter import QuadcopterParams, dynamics

__all__ = ["Quadcopter"]


class Quadcopter(Fmi2Slave):
    """Attitude/position model (53); p, q, r are the Euler-angle rates, z points up."""

    author = "nstsmc-cosim"
    description = "Quadcopter (53) with per-channel disturbances K sin(2 pi t); rotor convention in fmus.plants.quadcopter"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._plant = PlantAdapter(
            self, dynamics, QuadcopterParams,
            inputs=[Var(f"w{i}", "rad/s", f"speed of rotor {i}") for i in range(1, 5)],
            states=[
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
            ],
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
        )

    def exit_initialization_mode(self):
        self._plant.initialize()

    def do_step(self, current_time, step_size):
        return self._plant.step(current_time, step_size)
