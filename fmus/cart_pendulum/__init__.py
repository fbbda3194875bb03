"""The cart-pendulum plant (paper (42)) on the FMU side: its physics, its adapters, its FMUs.

- :mod:`.physics`: the pure dynamics ``f(t, x, u, params)`` and its frozen parameters;
- :mod:`.plant`: the plant FMU's interface; :mod:`.controller`: what its controller FMUs share
  (the laws themselves are in :mod:`controllers.cart_pendulum`);
- :mod:`.declared`: its FMUs, declared once; :mod:`fmus.build` renders each one's script
  from them (``fmus/templates/fmu.py``).

Submodules are imported on demand: the plant FMU never imports the controllers (:mod:`.declared`
imports a controller's adapter when a controller FMU is instantiated).
"""

__all__ = ["controller", "declared", "physics", "plant"]
