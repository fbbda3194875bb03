"""Cart-pendulum controller FMU; law: :mod:`controllers.cart_pendulum`, parameters: :mod:`controllers.cart_pendulum_params`."""

from fmus.cart_controller import SLIDING_OUTPUTS, CartPendulumController

__all__ = ["CartPendulumNSTSMC"]


class CartPendulumNSTSMC(CartPendulumController):
    """Fixed-time non-singular fast terminal SMC (47)-(52) with RBF estimator (29)-(39)."""

    description = "Fixed-time non-singular fast terminal SMC (47)-(52) with RBF estimator (29)-(39)"
    kind = "nstsmc"
    outputs = SLIDING_OUTPUTS
