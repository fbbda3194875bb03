"""Reference trajectories with exact time derivatives, for tracking laws.

A law of relative degree r needs the reference and its first r derivatives; every
shape here returns derivatives up to order 4 in closed form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from .errors import require

__all__ = ["Shape", "Reference"]

ORDER = 4  # highest derivative any law of this package needs (the cart-pendulum's y*'''' in (52))


class Shape(IntEnum):
    """Reference shapes; the integer is what an FMU parameter ``*_shape`` holds."""

    CONSTANT = 0
    SINE = 1
    SMOOTH_STEP = 2


@dataclass(frozen=True)
class Reference:
    """A scalar reference r(t) = offset + amplitude * shape(t).

    Attributes:
        offset: value at t <= start [unit of the signal].
        shape: one of :class:`Shape`.
        amplitude: sine amplitude, or the height of the smooth step [unit of the signal].
        period: sine period, or the duration of the smooth step [s], > 0.
        start: time at which the sine or the step begins [s].
    """

    offset: float = 0.0
    shape: Shape = Shape.CONSTANT
    amplitude: float = 0.0
    period: float = 1.0
    start: float = 0.0

    def __post_init__(self) -> None:
        require("shape", self.shape, self.shape in tuple(Shape), f"one of {[int(s) for s in Shape]}")
        require("period", self.period, self.period > 0.0, "> 0")
        object.__setattr__(self, "shape", Shape(self.shape))

    def derivatives(self, t: float) -> tuple[float, float, float, float, float]:
        """r(t) and its derivatives r', r'', r''', r''''."""
        tau = t - self.start
        if self.shape is Shape.CONSTANT or tau <= 0.0:
            return (self.offset, 0.0, 0.0, 0.0, 0.0)
        if self.shape is Shape.SINE:
            w = 2.0 * math.pi / self.period
            s, c = math.sin(w * tau), math.cos(w * tau)
            a = self.amplitude
            return (self.offset + a * s, a * w * c, -a * w**2 * s, -a * w**3 * c, a * w**4 * s)
        return self._smooth_step(tau)

    def _smooth_step(self, tau: float) -> tuple[float, float, float, float, float]:
        # The degree-9 polynomial with zero derivatives up to order 4 at both ends: C4, so
        # every derivative a law needs is continuous.
        T, a = self.period, self.amplitude
        if tau >= T:
            return (self.offset + a, 0.0, 0.0, 0.0, 0.0)
        s = tau / T
        coeffs = (126.0, -420.0, 540.0, -315.0, 70.0)  # s^5 .. s^9
        out = []
        for order in range(ORDER + 1):
            total = 0.0
            for i, c in enumerate(coeffs):
                p = 5 + i
                if p >= order:
                    total += c * math.perm(p, order) * s ** (p - order)
            out.append(a * total / T**order)
        out[0] += self.offset
        return tuple(out)
