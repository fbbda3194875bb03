"""Causal reference shaping: the y* for a reference that arrives sample by sample, with no preview.

:mod:`controllers.shaping` solves the rod's zero dynamics over the whole reference, before
and after t: the bounded y* is non-causal (the rod leans before the reference moves). A
reference that arrives at run time (an input, not a closed-form parameter) offers only its
present sample, so the exact solution is out of reach. What is left is the linearised shaping
y* - a^2 y*'' = x* (linearised, x = y - a^2 y''), whose bounded solution is non-causal too,
truncated to its causal first term:

    y* = x* + a^2 w,    w = G(s) x*'',    G(s) = 1 / (1 + tau s)^2.

On the linearisation, with y on y*, the cart runs x - x* = a^2 (G - 1) x*'' - a^4 G x*'''',
to first order in tau -2 tau a^2 x*''' - a^4 x*'''': for a sine of amplitude A and angular frequency Omega
about A a^2 Omega^2 sqrt(a^4 Omega^4 + 4 tau^2 Omega^2), against A a^2 Omega^2 unshaped (the
paper's mode) and about zero with preview. A law differentiates y* four times, so y*'''' needs
x*'''''' (x*'s sixth derivative), two more than a reference carries (:data:`~controllers.reference.ORDER`):
the second-order filter G makes them, from x*'''' (w'''' = G s^2 x*'''' is proper). It is
critically damped and discretised exactly for an input that moves linearly between samples
(first-order hold: with a zero-order hold, w'''' would jump by x*'''''' h / tau^2 at every
sample), so its only lag is 2 tau; tau > 0 also smooths a reference that is not as smooth as
the closed-form ones.

:class:`CausalShapedReference` has the interface of :class:`~controllers.reference.Reference`
(``derivatives(t)``), reading its base reference only at the times it is asked for, in
increasing order: the base stands for the input's samples (its jet, x* and four derivatives).
"""

from __future__ import annotations

import math
from typing import Protocol

from .errors import require

__all__ = ["Jet", "CausalShapedReference"]

DEFAULT_TAU = 5e-3  # [s] the filter G's time constant: 5 ms, 5 samples at the project's 1 ms step


class Jet(Protocol):
    """Anything with ``derivatives(t)``: a value and its four derivatives at t."""

    def derivatives(self, t: float) -> tuple[float, float, float, float, float]: ...


class CausalShapedReference:
    """y* = x* + a^2 G x*'' and its four derivatives, from x*'s samples up to t only.

    Args:
        base: the reference of the actuated coordinate as it arrives: read at each new t only.
        a2: a^2 of the linearised zero dynamics [s^2] (``ZeroDynamics.a2``; 4l/(3g) for the cart), > 0.
        tau: time constant of the filter G [s], > 0.

    Raises:
        GainError: a2 or tau not > 0 (named).
    """

    def __init__(self, base: Jet, a2: float, tau: float = DEFAULT_TAU) -> None:
        require("a^2 of the zero dynamics", a2, a2 > 0.0, "> 0 (shaping solves unstable zero dynamics: an upright rod)")
        require("tau", tau, math.isfinite(tau) and tau > 0.0, "> 0 and finite [s]")
        self.base, self.a2, self.tau = base, float(a2), float(tau)
        self._time: float | None = None  # time of the last sample
        self._held: tuple[float, ...] = ()  # the last sample's jet, where the next ramp starts
        self._state = (0.0, 0.0, 0.0, 0.0)  # (w, w') from x*'' and (w'', w''') from x*''''
        self._out: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def _advance(self, dt: float, jet: tuple[float, ...]) -> None:
        """The exact flow of tau^2 q'' + 2 tau q' + q = u over dt, u the ramp from the last sample to ``jet``."""
        r = dt / self.tau
        decay = math.exp(-r)
        p11, p12, p21, p22 = decay * (1.0 + r), decay * dt, -decay * r / self.tau, decay * (1.0 - r)
        state: list[float] = []
        for order, q, dq in ((2, *self._state[:2]), (4, *self._state[2:])):  # x*'' feeds (w, w'), x*'''' (w'', w''')
            u0, u1 = self._held[order], jet[order]
            slope = (u1 - u0) / dt
            # The ramp's particular solution is u0 + slope (t - 2 tau); the rest decays as the free flow.
            e, de = q - (u0 - 2.0 * self.tau * slope), dq - slope
            state += [u1 - 2.0 * self.tau * slope + p11 * e + p12 * de, slope + p21 * e + p22 * de]
        self._state = (state[0], state[1], state[2], state[3])

    def derivatives(self, t: float) -> tuple[float, float, float, float, float]:
        """y*(t) and its derivatives y*', y*'', y*''', y*'''', from the samples up to t.

        Raises:
            ValueError: t earlier than the last sample (a causal filter runs forward only).
        """
        if self._time is not None and t == self._time:
            return self._out
        jet = tuple(float(v) for v in self.base.derivatives(t))
        if self._time is None:  # at rest on the first sample: x*'' and x*'''' held since -infinity
            self._state = (jet[2], 0.0, jet[4], 0.0)
        elif t < self._time:
            raise ValueError(f"causal shaping: expected samples at increasing times, received t = {t!r} s "
                             f"after t = {self._time!r} s")
        else:
            self._advance(t - self._time, jet)
        self._time, self._held = t, jet
        w, dw, w2, dw2 = self._state
        w4 = (jet[4] - 2.0 * self.tau * dw2 - w2) / self.tau**2  # G s^2 x*'''': the new sample passes through
        a2 = self.a2
        self._out = (jet[0] + a2 * w, jet[1] + a2 * dw, jet[2] + a2 * w2, jet[3] + a2 * dw2, jet[4] + a2 * w4)
        return self._out
