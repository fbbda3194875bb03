"""Range checks for plant parameters, shared by every parameter dataclass."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any, Mapping

__all__ = ["ParameterError", "Interval", "POSITIVE", "NON_NEGATIVE", "FINITE", "check", "check_fields"]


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


POSITIVE = Interval(low=0.0)
NON_NEGATIVE = Interval(low=0.0, low_open=False)
FINITE = Interval()


class ParameterError(ValueError):
    """A parameter is outside its valid range.

    Attributes:
        name: the parameter's name (its FMU parameter name).
        value: the value received.
        valid: the valid range.
    """

    def __init__(self, name: str, value: Any, valid: Interval):
        super().__init__(f"parameter {name}: expected a value in {valid}, received {value!r}")
        self.name = name
        self.value = value
        self.valid = valid


def check(name: str, value: float, valid: Interval) -> None:
    """Raise :class:`ParameterError` unless ``value`` is a real number in ``valid``.

    Args:
        name: the parameter's name, for the message.
        value: the value to check.
        valid: the valid range.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or value not in valid:
        raise ParameterError(name, value, valid)


def check_fields(obj: object, ranges: Mapping[str, Interval]) -> None:
    """Check every attribute named in ``ranges`` against its range (for ``__post_init__``).

    Args:
        obj: the object whose attributes are checked.
        ranges: attribute name -> valid range.
    """
    for name, valid in ranges.items():
        check(name, getattr(obj, name), valid)
