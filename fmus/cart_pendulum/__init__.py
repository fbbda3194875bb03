"""The cart-pendulum plant (paper (42)) on the FMU side: its physics, its adapters, its FMUs.

- :mod:`.physics`: the pure dynamics ``f(t, x, u, params)`` and its frozen parameters;
- :mod:`.plant`: the plant FMU's interface; :mod:`.controller`: what its controller FMUs share
  (the laws themselves are in :mod:`controllers.cart_pendulum`);
- ``fmi2/<Name>.py``, ``fmi3/<Name>.py``: one thin pythonfmu (pythonfmu3) class per FMU,
  found by :mod:`fmus.build`; they are FMU scripts, not modules of this package.

Submodules are imported on demand: the plant FMU never imports the controllers.
"""

__all__ = ["controller", "physics", "plant"]
