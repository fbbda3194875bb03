"""The one range type of the project: :class:`Interval`, its one check and its one wording.

Every declared range is an Interval: a parameter's valid range in its table
(:class:`controllers.parameters.Parameter`), the fields of the laws' gain and settings objects
(:mod:`controllers.fixed_time`, :mod:`controllers.rbf`), a law's domain (:mod:`controllers.domain`),
a plant's parameter ranges (``fmus.validation``), the FMUs' min/max (:meth:`Interval.bounds`) and
the native twins' checks. :func:`check_value` is the one check of a value against one, worded by
:func:`refusal` (also the native twins' words); :func:`trusted` builds a checking object from
values that check already passed, without checking them again. A leaf: it imports only
:mod:`controllers.errors`, so that the declarations and the objects they build can both use it.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

from .errors import GainError

__all__ = ["Interval", "ANY", "POSITIVE", "NON_NEGATIVE", "AT_LEAST_ONE", "check_value", "refusal", "trusted"]

T = TypeVar("T")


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


ANY = Interval()
"""Every finite real."""
POSITIVE = Interval(low=0.0)
NON_NEGATIVE = Interval(low=0.0, low_open=False)
AT_LEAST_ONE = Interval(low=1.0, low_open=False)


def refusal(name: str, value: object, valid: Interval) -> str:
    """The one wording of a refused value, expected vs received: ``alpha1 must be > 0, received -1.0``.

    ``name`` is the parameter's name as the user sets it (the FMU parameter's); the native
    twins' ``run_checks`` (fmus/native/runtime/ns_core.c) print the same words.
    """
    return f"{name} must be {valid.expected()}, received {value!r}"


def check_value(name: str, value: object, valid: Interval,
                error: Callable[[str, object, Interval], Exception] | None = None) -> None:
    """Raise unless ``value`` is a real number in ``valid``: the one range check.

    Args:
        name: the parameter's name, for the message (:func:`refusal`).
        value: the value to check (a bool is not a number here).
        valid: the valid range.
        error: builds the exception from (name, value, valid); default :class:`GainError`,
            the laws' (``fmus.validation.ParameterError`` is the plants').
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or value not in valid:
        raise error(name, value, valid) if error else GainError(refusal(name, value, valid))


def trusted(cls: type[T], **fields: object) -> T:
    """A ``cls`` built from ``fields`` that passed its checks already, without its ``__post_init__`` check.

    ``cls`` is a frozen dataclass that checks its fields when built (a user's values: the API
    boundary). An FMU's values are checked once, by :func:`controllers.parameters.resolve`
    against the same declaration, and the objects built from them come through here, so that
    no value is checked twice. Every field must be given.
    """
    names = [f.name for f in dataclasses.fields(cls)]
    if sorted(fields) != sorted(names):
        raise TypeError(f"{cls.__name__}: expected the fields {names}, received {list(fields)}")
    obj = object.__new__(cls)
    for name in names:
        object.__setattr__(obj, name, fields[name])  # a frozen dataclass's own way past its __setattr__
    return obj
