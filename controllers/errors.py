"""Exceptions of the control laws (built on builtins, as python-control does)."""

__all__ = ["ControllerError", "GainError"]


class ControllerError(Exception):
    """Base class of every error raised by :mod:`controllers`."""


class GainError(ControllerError, ValueError):
    """A gain or setting is outside its valid range; the message names it."""


def require(name: str, value: float, ok: bool, expected: str) -> None:
    """Raise :class:`GainError` naming ``name`` unless ``ok``.

    Args:
        name: the gain's name as the user sets it (FMU parameter name).
        value: the value received.
        ok: whether the value is valid.
        expected: the valid range, in words (e.g. ``"> 1"``).
    """
    if not ok or value != value:  # value != value: NaN passes every comparison check
        raise GainError(f"{name} must be {expected}, received {value!r}")
