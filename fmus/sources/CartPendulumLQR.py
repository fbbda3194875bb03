"""Cart-pendulum controller FMU; law: :mod:`controllers.cart_pendulum`, parameters: :mod:`controllers.cart_pendulum_params`."""

from fmus.cart_controller import LQR_OUTPUTS, CartPendulumController

__all__ = ["CartPendulumLQR"]


class CartPendulumLQR(CartPendulumController):
    """LQR on the linearisation of (42) about the upright."""

    description = "LQR on the linearisation of (42) about the upright"
    kind = "lqr"
    outputs = LQR_OUTPUTS
