"""Exceptions of the designer: every refusal names the thing, what was expected and what was received."""

from __future__ import annotations

from ..errors import ControllerError, closest

__all__ = ["DesignError", "DescriptionError", "ExpressionError", "DimensionError", "ClassError", "DerivationCheckError",
           "closest"]


class DesignError(ControllerError, ValueError):
    """Base class of every refusal of :mod:`controllers.design`; nothing has been written."""


class DescriptionError(DesignError):
    """The description file is malformed: an unknown key, a wrong type, a missing unit."""


class ExpressionError(DescriptionError):
    """An expression does not parse, or names an unknown symbol or function."""


class DimensionError(DescriptionError):
    """An expression mixes dimensions, or has the wrong dimension for its place."""


class ClassError(DesignError):
    """The plant is outside the paper's class (3) or fails a condition of the design."""


class DerivationCheckError(RuntimeError):
    """Internal error: a numerical check of the derivation failed (a defect of the designer, not of
    the description); nothing has been written."""
