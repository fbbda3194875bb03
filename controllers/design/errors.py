"""Exceptions of the designer: every refusal names the thing, what was expected and what was received."""

from __future__ import annotations

import difflib
from collections.abc import Iterable

from ..errors import ControllerError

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


def closest(received: str, valid: Iterable[str]) -> str:
    """' (did you mean 'a' or 'b'?)' for the names of ``valid`` closest to ``received``, else ''."""
    near = difflib.get_close_matches(received, sorted(valid), n=3, cutoff=0.5)
    return f" (did you mean {' or '.join(repr(n) for n in near)}?)" if near else ""


class DerivationCheckError(RuntimeError):
    """Internal error: a numerical check of the derivation failed (a defect of the designer, not of
    the description); nothing has been written."""
