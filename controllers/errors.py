"""Exceptions of the control laws (built on builtins, as python-control does)."""

import difflib
from collections.abc import Iterable

__all__ = ["ControllerError", "GainError", "require", "closest"]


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


def closest(received: str, valid: Iterable[str]) -> str:
    """' (did you mean 'a' or 'b'?)' for the names of ``valid`` closest to ``received``, else ''.

    The one did-you-mean of :mod:`controllers` (the orchestrator, which imports nothing of
    ours outside itself, has its own: ``orchestrator.errors.unknown_name``).
    """
    near = difflib.get_close_matches(received, sorted(valid), n=3, cutoff=0.5)
    return f" (did you mean {' or '.join(repr(n) for n in near)}?)" if near else ""
