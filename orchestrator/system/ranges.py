"""A variable's declared range, read from its model description: min and max, with open bounds recognised.

FMI has no open bounds. The project's FMUs write an open bound as the next double inside it
(``controllers.parameters.Interval.bounds``: ``alpha1 > 0`` is ``min="5e-324"``), which admits
exactly the same doubles, so any host that honours min/max refuses what the FMU would; the
FMU's own check when initialization ends stays the authority. Here such a bound is shown as
the open bound it stands for, ``(0.0, inf)``: a bound whose neighbour towards outside has a
shorter decimal form is that neighbour, open. Imports base only (nothing of the FMUs').
"""

from __future__ import annotations

import math
from typing import Any, Callable

from fmpy.model_description import ScalarVariable

__all__ = ["declared_range", "range_text"]


def _declared(variable: ScalarVariable, bound: str) -> str | None:
    # A variable's own min/max, else its declared type's (FMI 2.0, 2.2.3: the type's apply unless overridden).
    own = getattr(variable, bound, None)
    return own if own is not None or variable.declaredType is None else getattr(variable.declaredType, bound, None)


def declared_range(variable: ScalarVariable, parse: Callable[[str], Any]) -> tuple[Any, Any]:
    """(min, max) of ``variable`` parsed with ``parse`` (None where it declares none).

    Raises:
        ValueError: a bound ``parse`` cannot read (a malformed model description).
    """
    return tuple(None if text is None else parse(text) for text in (_declared(variable, "min"),
                                                                      _declared(variable, "max")))


def _end(bound: float | int | None, outward: float) -> str:
    if bound is None:
        return "(-inf" if outward < 0 else "inf)"
    if isinstance(bound, float) and math.isfinite(bound):
        neighbour = math.nextafter(bound, outward)
        if len(repr(neighbour)) < len(repr(bound)):
            return f"({neighbour!r}" if outward < 0 else f"{neighbour!r})"
    return f"[{bound!r}" if outward < 0 else f"{bound!r}]"


def range_text(low: float | int | None, high: float | int | None) -> str:
    """The range [low, high] as a reader expects it: ``[0.5, 10.0]``, ``(0.0, inf)``, ``[1, inf)``."""
    return f"{_end(low, -math.inf)}, {_end(high, math.inf)}"
