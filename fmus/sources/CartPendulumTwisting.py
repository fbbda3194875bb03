"""Cart-pendulum controller FMU; law: :mod:`controllers.cart_pendulum`, parameters: :mod:`controllers.cart_pendulum_params`."""

from fmus.cart_controller import SLIDING_OUTPUTS, CartPendulumController

__all__ = ["CartPendulumTwisting"]


class CartPendulumTwisting(CartPendulumController):
    """Twisting second-order SMC on the regular form (44), representative of Riachy et al. [21]."""

    description = "Twisting second-order SMC on the regular form (44), representative of Riachy et al. [21]"
    kind = "twisting"
    outputs = SLIDING_OUTPUTS
