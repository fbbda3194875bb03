"""The cart-pendulum's controllers (paper section 4.1): the laws and their parameter tables.

- :mod:`.law`: the NSTSMC (42)-(52) and its baselines (linear SMC, twisting, LQR);
- :mod:`.params`: one parameter table per controller kind, and the law it builds.

Pure numpy; the FMU side of this plant is :mod:`fmus.cart_pendulum`.
"""

from . import law, params
from .law import (NOMINAL_RANGES, CartPendulumModel, LQRController, SlidingLaw, SlidingOutput, SurfaceTerms, linear_smc,
                  nstsmc, surface_terms, twisting)
from .params import KINDS, cart_pendulum_law, domain, parameters

__all__ = [*law.__all__, *params.__all__]
