"""The domain of a control law: the inputs it is defined for, checked at every sample.

A law is declared beside its parameters with a domain: input name -> the
:class:`~controllers.interval.Interval` of values where it is defined (e.g. the cart's
|theta| < pi/2, where G_n = cos(theta) / (...) changes sign and tan(theta) leaves the reals),
the one range type of the parameter declarations. Every input, declared or not, must also be
finite. The FMU adapter (fmus/controller_adapter.py) checks the sampled inputs against it
before each step and refuses the step outside it; the native runtime checks the same text.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from .interval import Interval

__all__ = ["Interval", "FINITE", "Domain", "outside", "domain_message"]


FINITE = Interval()
"""The domain of an input without a declared range: every finite value."""

Domain = Mapping[str, Interval]
"""Input name -> where the law is defined; inputs not named need only be finite."""


def outside(domain: Domain, names: Sequence[str], values: Sequence[float]) -> tuple[str, float, Interval] | None:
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


def domain_message(instance: str, name: str, value: float, where: Interval, t: float) -> str:
    """The log line of a step refused outside the domain."""
    return f"{instance}: {name} = {value!r} at t = {t!r} s is outside the controller's domain {where}"
