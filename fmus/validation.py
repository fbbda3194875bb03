"""Range checks for plant parameters, shared by every parameter dataclass (:class:`Interval`: controllers.parameters)."""

from __future__ import annotations

import numbers
from typing import Any, Mapping

from controllers.parameters import ANY, NON_NEGATIVE, POSITIVE, Interval

__all__ = ["ParameterError", "Interval", "POSITIVE", "NON_NEGATIVE", "FINITE", "check", "check_fields"]


FINITE = ANY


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
