"""CartPendulum (FMI 2.0): Cart-pendulum (42) with viscous friction and a matched force disturbance A sin(2 pi f t).

This script is fmus/templates/fmu.py rendered from the FMU's declaration (fmus.builder.scripts),
which holds its description, adapter and default experiment: FMUS["CartPendulum"] of fmus.cart_pendulum.declared.
What every project FMU class does, and why it is a class: fmus.declared.Declared.
"""

from pythonfmu import Fmi2Slave

from fmus.cart_pendulum.declared import FMUS
from fmus.fmi import Declared

__all__ = ["CartPendulum"]


class CartPendulum(Declared, Fmi2Slave):
    """Uniform rod of half-length l on a cart; theta = 0 is upright; the rod may fall over."""

    declaration = FMUS["CartPendulum"]

    def __init__(self, **kwargs):  # a function of the class's own, as pythonfmu 0.7 needs (fmus.declared)
        super().__init__(**kwargs)
