"""The FMU side of the project: one folder per plant (physics, adapters, its FMUs declared), the FMU kit, the builder.

Submodules are imported on demand: the controller FMUs import only what they need, and
nothing here may pull scipy or fmpy into an FMU.
"""

__all__ = ["build", "fmi", "cart_pendulum", "quadcopter"]
