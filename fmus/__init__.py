"""The FMU side of the project: plant physics, adapter helpers, FMU sources and their builder.

Submodules are imported on demand: the controller FMUs import only what they need, and
nothing here may pull scipy or fmpy into an FMU.
"""

__all__ = ["build", "fmi", "plants"]
