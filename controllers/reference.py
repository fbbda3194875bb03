"""Reference trajectories with exact time derivatives, for tracking laws.

A law of relative degree r needs the reference and its first r derivatives; every
shape here returns derivatives up to order 4 in closed form. :mod:`controllers.shaping`
turns one of these, meant for the actuated coordinate, into the y* a law tracks.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from enum import IntEnum

from .errors import require
from .interval import POSITIVE, Interval, check_value, trusted

__all__ = ["SHAPES", "Shape", "Reference", "trusted_reference"]

ORDER = 4  # highest derivative any law of this package needs (the cart-pendulum's y*'''' in (52))
STEP_SMOOTHNESS = 6  # the smooth step's derivatives up to this order vanish at both ends (default)


@functools.cache
def _step_coefficients(n: int) -> tuple[float, ...]:
    """Monomial coefficients (u^0 .. u^(2n+1)) of u^(n+1) sum_j C(n+j, j) (1-u)^j, the C^n step."""
    c = [0] * (2 * n + 2)
    for j in range(n + 1):
        for i in range(j + 1):
            c[n + 1 + i] += math.comb(n + j, j) * math.comb(j, i) * (-1) ** i
    return tuple(float(v) for v in c)


class Shape(IntEnum):
    """Reference shapes; the integer is what an FMU parameter ``*_shape`` holds."""

    CONSTANT = 0
    SINE = 1
    SMOOTH_STEP = 2


SHAPES = Interval(0.0, float(max(Shape)), low_open=False, high_open=False)
"""The range of a :class:`Shape`'s integer (an FMU's ``ref_shape`` row: its integers are the shapes)."""


@dataclass(frozen=True)
class Reference:
    """A scalar reference r(t) = offset + amplitude * shape(t).

    Attributes:
        offset: value at t <= start [unit of the signal].
        shape: one of :class:`Shape`.
        amplitude: sine amplitude, or the height of the smooth step [unit of the signal].
        period: sine period, or the duration of the smooth step [s], > 0.
        start: time at which the sine or the step begins [s].
        smoothness: n of the smooth step, the degree-(2n + 1) polynomial whose derivatives up to
            order n vanish at both ends, >= 4 (what a law differentiates). The default, 6, is
            what shaping needs (see :meth:`_smooth_step`); the quadcopter's start-up ramp keeps 4.
    """

    offset: float = 0.0
    shape: Shape = Shape.CONSTANT
    amplitude: float = 0.0
    period: float = 1.0
    start: float = 0.0
    smoothness: int = STEP_SMOOTHNESS

    def __post_init__(self) -> None:
        # Built in Python; an FMU's reference comes from its checked ref_* rows (controllers.parameters.reference).
        require("shape", self.shape, self.shape in tuple(Shape), f"one of {[int(s) for s in Shape]}")
        check_value("period", self.period, POSITIVE)
        require("smoothness", self.smoothness, self.smoothness >= ORDER, f">= {ORDER}")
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
        # By default the degree-13 polynomial with zero derivatives up to order 6 at both ends (C6). A law
        # needs y*(4) continuous; a shaped y* (controllers.shaping) is a Fourier series whose
        # four derivatives converge fast only on a smoother x* than C4.
        T, a = self.period, self.amplitude
        if tau >= T:
            return (self.offset + a, 0.0, 0.0, 0.0, 0.0)
        s = tau / T
        out = []
        for order in range(ORDER + 1):
            total = 0.0
            for p, c in enumerate(_step_coefficients(self.smoothness)):
                if c and p >= order:
                    total += c * math.perm(p, order) * s ** (p - order)
            out.append(a * total / T**order)
        out[0] += self.offset
        return tuple(out)


def trusted_reference(offset: float, shape: int, amplitude: float, period: float, start: float = 0.0,
                      smoothness: int = STEP_SMOOTHNESS) -> Reference:
    """A :class:`Reference` from values checked already (an FMU's ``ref_*`` rows, another reference's own fields),
    not checked again; ``shape`` is one of :class:`Shape`'s integers."""
    return trusted(Reference, offset=offset, shape=Shape(shape), amplitude=amplitude, period=period, start=start,
                   smoothness=smoothness)
