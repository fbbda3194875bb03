"""Cart-pendulum controller FMU; law: :mod:`controllers.cart_pendulum`, parameters: :mod:`controllers.cart_pendulum_params`."""

from fmus.cart_controller import SLIDING_OUTPUTS, CartPendulumController

__all__ = ["CartPendulumSMC"]


class CartPendulumSMC(CartPendulumController):
    """Conventional SMC with linear surfaces on the regular form (44) and a boundary-layer reaching law."""

    description = "Conventional SMC with linear surfaces on the regular form (44) and a boundary-layer reaching law"
    kind = "smc"
    outputs = SLIDING_OUTPUTS
