"""The quadcopter's flight reference: a path from rest, with its first four derivatives (paper section 4.2)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property, lru_cache
from typing import NamedTuple

from ..errors import require
from ..reference import Reference, Shape, trusted_reference

__all__ = ["Jet", "FlightShape", "FlightSample", "FlightReference", "check_reference"]

Jet = tuple[float, float, float, float, float]  # a signal and its derivatives up to order 4


class FlightShape(IntEnum):
    """Reference shapes; the integer is the FMU parameter ``ref_shape``."""

    HOVER = 0
    CIRCLE = 1
    FIGURE_EIGHT = 2
    HELIX = 3


class FlightSample(NamedTuple):
    """The reference at one instant: each entry is (r, r', r'', r''', r'''')."""

    x: Jet
    y: Jet
    z: Jet
    psi: Jet


def _product(e: Jet, f: Jet) -> Jet:
    """Derivatives of e f up to order 4 (Leibniz)."""
    return tuple(sum(math.comb(n, k) * e[k] * f[n - k] for k in range(n + 1)) for n in range(5))


@dataclass(frozen=True)
class FlightReference:
    """A flight path from rest at the origin: every coordinate is e(t) * shape(t).

    e is the C4 smooth step from 0 to 1 over ``ramp`` (:class:`~controllers.reference.Shape`),
    so the path and its first four derivatives start at zero, the quadcopter's initial
    state, and each shape is reached exactly at t = ramp.

    - HOVER: z = height, psi = yaw (a smooth step in z and psi).
    - CIRCLE: x = R sin(w t), y = R (1 - cos(w t)), z = height; w = 2 pi / period.
    - FIGURE_EIGHT: x = R sin(w t), y = (R/2) sin(2 w t), z = height.
    - HELIX: the circle with z = height + climb t.

    Attributes:
        shape: one of :class:`FlightShape`.
        height: altitude [m].
        radius: R [m], >= 0.
        period: time of one lap [s], > 0.
        climb: climb rate of the helix [m/s].
        yaw: heading psi reached at the end of the ramp [rad].
        ramp: duration of the smooth start [s], > 0.
    """

    shape: FlightShape = FlightShape.HELIX
    height: float = 1.0
    radius: float = 1.0
    period: float = 10.0
    climb: float = 0.1
    yaw: float = 0.5
    ramp: float = 3.0

    def __post_init__(self) -> None:
        require("ref_shape", self.shape, self.shape in tuple(FlightShape), f"one of {[int(s) for s in FlightShape]}")
        object.__setattr__(self, "shape", FlightShape(self.shape))
        for name in ("height", "climb", "yaw"):
            value = getattr(self, name)
            require(f"ref_{name}", value, math.isfinite(value), "finite")
        require("ref_radius", self.radius, 0.0 <= self.radius < math.inf, ">= 0 and finite")
        require("ref_period", self.period, 0.0 < self.period < math.inf, "> 0 and finite")
        require("ref_ramp", self.ramp, 0.0 < self.ramp < math.inf, "> 0 and finite")

    @cached_property
    def _parts(self) -> tuple[Reference, Reference, Reference]:
        """The envelope and the x, y sines as scalar references (of this one's checked values: not checked again)."""
        R, T, part = self.radius, self.period, trusted_reference
        envelope = part(0.0, Shape.SMOOTH_STEP, 1.0, self.ramp, smoothness=4)  # C4: nothing shapes it
        if self.shape is FlightShape.FIGURE_EIGHT:
            return envelope, part(0.0, Shape.SINE, R, T), part(0.0, Shape.SINE, 0.5 * R, 0.5 * T)
        # R (1 - cos(w t)) = R - R sin(w (t + T/4)): a sine started a quarter period early.
        return envelope, part(0.0, Shape.SINE, R, T), part(R, Shape.SINE, -R, T, -0.25 * T)

    def sample(self, t: float) -> FlightSample:
        """The reference and its derivatives at t >= 0."""
        envelope, sine_x, sine_y = self._parts
        e = envelope.derivatives(t)
        zero: Jet = (0.0, 0.0, 0.0, 0.0, 0.0)
        if self.shape is FlightShape.HELIX:
            z = _product(e, (self.height + self.climb * t, self.climb, 0.0, 0.0, 0.0))
        else:
            z = _product(e, (self.height, 0.0, 0.0, 0.0, 0.0))
        psi = _product(e, (self.yaw, 0.0, 0.0, 0.0, 0.0))
        if self.shape is FlightShape.HOVER:
            return FlightSample(zero, zero, z, psi)
        return FlightSample(_product(e, sine_x.derivatives(t)), _product(e, sine_y.derivatives(t)), z, psi)


@lru_cache(maxsize=64)
def _accelerations(reference: FlightReference, points: int) -> tuple[float, float]:
    """min z*'' and max(|x*''|, |y*''|) sampled over the ramp and one lap.

    Cached: 801 samples take about 40 ms, which every law built from the same reference
    (every run of a sweep, every reset of an FMU) would pay again.
    """
    span = reference.ramp + reference.period
    samples = [reference.sample(span * i / (points - 1)) for i in range(points)]
    return min(s.z[2] for s in samples), max(max(abs(s.x[2]), abs(s.y[2])) for s in samples)


def check_reference(reference: FlightReference, g: float, a_max: float, points: int = 801) -> None:
    """Check that the laws can follow ``reference`` exactly (sampled over the ramp and one lap).

    Raises:
        GainError: g + z*'' drops below g/2 (the x, y laws divide by it), or |x*''|, |y*''|
            exceed a_max/2, the linear zone of the clamp (the clamp would bend the path).
    """
    lowest_z, largest = _accelerations(reference, points)
    lowest = g + lowest_z
    require("ref_ramp", reference.ramp, lowest >= 0.5 * g,
            f"long enough that g + z*'' >= g/2 (lowest g + z*'' = {lowest:.3g} m/s^2)")
    require("a_max", a_max, largest <= 0.5 * a_max,
            f">= 2 max|x*''|, |y*''| = {2.0 * largest:.3g} m/s^2 (the reference's acceleration "
            f"must stay in the clamp's linear zone)")
