"""The one range type of the project's control side: :class:`Interval`, and its one check.

Every declared range is an Interval: a parameter's valid range in its table
(:class:`controllers.parameters.Parameter`), the fields of the laws' gain objects
(:mod:`controllers.fixed_time`), a law's domain (:mod:`controllers.domain`), a plant's
parameter ranges (``fmus.validation``), the FMUs' min/max (:meth:`Interval.bounds`) and the
native twins' checks; the named ranges of the tables (``POSITIVE``, ``G_LOW``, ...) are in
:mod:`controllers.parameters`. :func:`check_value` is the laws' check of a value against one.
A leaf: it imports only :mod:`controllers.errors`, so that the declarations and the objects
they build can both use it.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from .errors import GainError

__all__ = ["Interval", "check_value"]


@dataclass(frozen=True)
class Interval:
    """A range of finite reals; an infinite bound is always open.

    Attributes:
        low: lower bound.
        high: upper bound.
        low_open: whether ``low`` itself is excluded.
        high_open: whether ``high`` itself is excluded.
    """

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = True
    high_open: bool = True

    def __contains__(self, value: float) -> bool:
        # isfinite first: NaN fails every comparison and inf is never a valid parameter.
        if not math.isfinite(value):
            return False
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below

    def __str__(self) -> str:
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"

    def expected(self) -> str:
        """The range in words, as the laws' messages say it: ``> 0``, ``>= 0``, ``in (0, 1]``, ``finite``."""
        if math.isfinite(self.low) and math.isfinite(self.high):
            return f"in {self}"
        if math.isfinite(self.low):
            return f"{'>' if self.low_open else '>='} {self.low:g}"
        if math.isfinite(self.high):
            return f"{'<' if self.high_open else '<='} {self.high:g}"
        return "finite"

    def bounds(self, integer: bool = False) -> tuple[float | int | None, float | int | None]:
        """(min, max) of the closed range of doubles (``integer``: of integers) equal to this one; None: unbounded.

        An open bound becomes the next double inside it (next integer), which admits exactly
        the same values: how a model description's min/max carry open bounds.
        """
        def one(bound: float, is_open: bool, inward: float) -> float | int | None:
            if math.isinf(bound):
                return None
            if integer and inward > 0:
                return math.floor(bound) + 1 if is_open else math.ceil(bound)
            if integer:
                return math.ceil(bound) - 1 if is_open else math.floor(bound)
            return math.nextafter(bound, inward) if is_open else float(bound)

        return one(self.low, self.low_open, math.inf), one(self.high, self.high_open, -math.inf)


def check_value(name: str, value: object, valid: Interval) -> None:
    """Raise :class:`GainError` naming ``name`` unless ``value`` is a real number in ``valid``.

    The message is the laws' own (:func:`controllers.errors.require`): ``alpha1 must be > 0,
    received -1.0``, the name as the FMU parameter.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or value not in valid:
        raise GainError(f"{name} must be {valid.expected()}, received {value!r}")
