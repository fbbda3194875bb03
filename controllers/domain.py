"""The domain of a control law: the inputs it is defined for, checked at every sample.

A law is declared beside its parameters with a domain: input name -> the open interval of
values where it is defined (e.g. the cart's |theta| < pi/2, where G_n = cos(theta) / (...)
changes sign and tan(theta) leaves the reals). Every input, declared or not, must also be
finite. The FMU adapter (fmus/controller_adapter.py) checks the sampled inputs against it
before each step and refuses the step outside it; the native runtime checks the same text.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple, Protocol

__all__ = ["Range", "Interval", "FINITE", "Domain", "outside", "domain_message"]


class Range(Protocol):
    """What a domain entry provides: membership and its text (an :class:`Interval`, or any such interval)."""

    def __contains__(self, value: float) -> bool: ...  # pragma: no cover - a protocol

    def __str__(self) -> str: ...  # pragma: no cover - a protocol


class Interval(NamedTuple):
    """The interval (low, high) of finite reals, or [low, high] when ``closed``."""

    low: float = -math.inf
    high: float = math.inf
    closed: bool = False

    def __contains__(self, value: object) -> bool:  # type: ignore[override]  # membership, not tuple's
        if not (isinstance(value, float | int) and math.isfinite(value)):
            return False
        return self.low <= value <= self.high if self.closed else self.low < value < self.high

    def __str__(self) -> str:
        low, high = ("[", "]") if self.closed else ("(", ")")
        return f"{low}{self.low:.6g}, {self.high:.6g}{high}"


FINITE = Interval()
"""The domain of an input without a declared range: every finite value."""

Domain = Mapping[str, Range]
"""Input name -> where the law is defined; inputs not named need only be finite."""


def outside(domain: Domain, names: Sequence[str], values: Sequence[float]) -> tuple[str, float, Range] | None:
    """The first input outside ``domain`` as (name, value, range), or None when all are inside.

    Args:
        domain: the law's domain.
        names: the inputs' names, in the order of ``values``.
        values: the sampled inputs.
    """
    # One sum is finite exactly when every term is (barring an overflow of the sum, which the
    # loop below then clears): the common case costs one C call.
    if not domain and math.isfinite(sum(values)):
        return None
    for name, value in zip(names, values):
        where = domain.get(name, FINITE)
        if value not in where or not math.isfinite(value):
            return name, value, where
    return None


def domain_message(instance: str, name: str, value: float, where: Range, t: float) -> str:
    """The log line of a step refused outside the domain."""
    return f"{instance}: {name} = {value!r} at t = {t!r} s is outside the controller's domain {where}"
