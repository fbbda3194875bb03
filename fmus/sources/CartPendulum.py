"""Cart-pendulum plant FMU: the force F in, the cart and rod state out (paper (42))."""

from pythonfmu import DefaultExperiment, Fmi2Slave

from fmus.fmi import PlantAdapter, Var
from fmus.plants.cart_pendulum import CartPendulumParams, dynamics

__all__ = ["CartPendulum"]


class CartPendulum(Fmi2Slave):
    """Uniform rod of half-length l on a cart; theta = 0 is upright; the rod may fall over."""

    author = "nstsmc-cosim"
    description = "Cart-pendulum (42) with viscous friction and a matched force disturbance A sin(2 pi f t)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._plant = PlantAdapter(
            self, dynamics, CartPendulumParams,
            inputs=[Var("F", "N", "horizontal force on the cart")],
            states=[
                Var("x", "m", "cart position"),
                Var("v", "m/s", "cart velocity"),
                Var("theta", "rad", "rod angle from the upright, positive towards +x"),
                Var("omega", "rad/s", "rod angular velocity"),
            ],
            params=[
                Var("M", "kg", "cart mass, > 0"),
                Var("m", "kg", "rod mass, > 0"),
                Var("l", "m", "rod half-length (pivot to centre of mass), > 0"),
                Var("g", "m/s2", "gravitational acceleration, >= 0"),
                Var("friction_cart", "N.s/m", "viscous friction coefficient of the cart, >= 0"),
                Var("friction_pivot", "N.m.s/rad", "viscous friction coefficient at the pivot, >= 0"),
                Var("disturbance_amplitude", "N", "amplitude A of the force disturbance A sin(2 pi f t)"),
                Var("disturbance_frequency", "Hz", "frequency f of the force disturbance, >= 0"),
            ],
            max_substep=1e-3,
        )

    def exit_initialization_mode(self):
        self._plant.initialize()

    def do_step(self, current_time, step_size):
        return self._plant.step(current_time, step_size)
