"""Range checks for plant parameters, shared by every parameter dataclass: the one check
(:func:`controllers.interval.check_value`) and its words, raising the plants' :class:`ParameterError`."""

from __future__ import annotations

from typing import Any, Mapping

from controllers.interval import ANY, NON_NEGATIVE, POSITIVE, Interval, check_value, refusal

__all__ = ["ParameterError", "Interval", "POSITIVE", "NON_NEGATIVE", "FINITE", "check", "check_fields"]


FINITE = ANY


class ParameterError(ValueError):
    """A parameter is outside its valid range; worded as the controllers' refusals (:func:`refusal`).

    Attributes:
        name: the parameter's name (its FMU parameter name).
        value: the value received.
        valid: the valid range.
    """

    def __init__(self, name: str, value: Any, valid: Interval):
        super().__init__(refusal(name, value, valid))
        self.name = name
        self.value = value
        self.valid = valid


def check(name: str, value: object, valid: Interval) -> None:
    """Raise :class:`ParameterError` unless ``value`` is a real number in ``valid`` (the one check).

    Args:
        name: the parameter's name, for the message.
        value: the value to check.
        valid: the valid range.
    """
    check_value(name, value, valid, ParameterError)


def check_fields(obj: object, ranges: Mapping[str, Interval]) -> None:
    """Check every attribute named in ``ranges`` against its range (for ``__post_init__``).

    Args:
        obj: the object whose attributes are checked.
        ranges: attribute name -> valid range.
    """
    for name, valid in ranges.items():
        check(name, getattr(obj, name), valid)
