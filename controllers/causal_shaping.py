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

:class:`InputShapedReference` is what an FMU input gets, which carries x* alone (no jet): a
filter F makes x*'s jet as well, and the shaping is the same linearised one, on F x*,

    y* = (1 + a^2 s^2) F x*,    F(s) = N(T s) / (1 + T s)^n,    n = 12,
    N(p) = 1 + 12 p + 66 p^2 (the first three terms of (1 + p)^12),

so F(s) = 1 - 220 (T s)^3 + ...: an x* polynomial of degree 2 (a ramp, a parabola) comes
through with no lag and no error once the start has decayed, where a plain (1 + T s)^-n would
lag it by n T (120 ms at the default T = 10 ms: 45 mm on the 0.3 m, 5 s sine, worse than no
shaping). y*'''' = s^4 (1 + a^2 s^2) F x* has degree 8 over n: the filter makes it from x*'s
samples alone, discretised exactly for an x* linear between samples. n = 8 would make y*''''
proper; n = 12 because an x* linear between samples has kinks at the samples, which reach
y*'''' through F's sixth derivative (on the 0.3 m, 5 s sine at T = 10 ms: 7.8e4 times its peak
at n = 8, 1.4e-2 at n = 12; tests/test_input_reference.py prints both). On the linearisation
the cart then runs x - x* = (F (1 - a^4 s^4) - 1) x*, for the sine |F(i Omega) (1 - a^4 Omega^4)
- 1| A (:func:`input_error_amplitude`): the jet route's truncation -a^4 x*'''' plus F's own
error, about 220 T^3 x*'''. With a^2 = 0 (the reference is for the law's output itself)
y* = F x*. A jump or a kink of x* after the start passes F as a pulse of width about T in every
derivative (y* moves by about a^2 / (2 T^2) times a jump): feed a reference as smooth as the rod
can follow, or raise T.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from .errors import require
from .reference import ORDER

__all__ = ["Jet", "CausalShapedReference", "InputShapedReference", "input_filter", "input_error_amplitude"]

DEFAULT_TAU = 5e-3  # [s] the filter G's time constant: 5 ms, 5 samples at the project's 1 ms step
INPUT_ORDER = 12  # n of F: proper from 8 on; 12 for the kinks of an x* linear between samples (module docstring)
INPUT_EXACT = 2  # deg N: F = 1 + O(s^3), a parabola passes unchanged
DEFAULT_INPUT_TAU = 1e-2  # [s] F's T: 10 samples at the 1 ms step, and a / 22 for the cart (a = 0.22 s)
START_DEGREE = 3  # the filter starts on the polynomial through the first samples, of degree up to this
DT_RTOL = 1e-9  # samples spaced as the last ones up to round-off reuse their discretisation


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


def _lower_gamma(a: int, r: float) -> float:
    """P(a, r) = int_0^r e^-s s^(a-1) ds / (a-1)!, the regularised lower incomplete gamma function, integer a >= 1.

    Our own, as the FMUs carry numpy and no scipy: for r < a the series e^-r sum_(j >= a) r^j / j!
    (positive terms, no cancellation where P is small), else 1 - e^-r sum_(j < a) r^j / j! (P >= 1/2).
    """
    if r >= a:
        term, total = math.exp(-r), 0.0
        for j in range(a):
            total += term
            term *= r / (j + 1)
        return 1.0 - total
    term = math.exp(-r) * r**a / math.factorial(a)
    total = 0.0
    j = a
    while term > 1e-17 * total or total == 0.0:
        total += term
        j += 1
        term *= r / j
    return total


def input_filter(tau: float, order: int = INPUT_ORDER) -> tuple[np.ndarray, np.ndarray]:
    """F(s) = N(tau s) / (1 + tau s)^n, n = ``order``, as polynomials in s, highest power first (numpy's order)."""
    n = order
    numerator = [math.comb(n, j) * tau**j for j in range(INPUT_EXACT + 1)]
    denominator = [math.comb(n, j) * tau**j for j in range(n + 1)]
    return np.array(numerator[::-1]), np.array(denominator[::-1])


def input_error_amplitude(amplitude: float, omega: float, a2: float, tau: float) -> float:
    """|x - x*| on the linearisation riding :class:`InputShapedReference`'s y* on a sine.

    |F (1 - a^4 s^4) - 1| A at s = i omega (a2 = 0: |F - 1| A, y's error riding y* = F x*).
    """
    numerator, denominator = input_filter(tau)
    s = 1j * omega
    f = np.polyval(numerator, s) / np.polyval(denominator, s)
    return float(abs(f * (1.0 - a2**2 * s**4) - 1.0) * amplitude)


class InputShapedReference:
    """y* = (1 + a^2 s^2) F x* and its four derivatives, from x*'s samples alone (an FMU input).

    The adapter gives each sample (:meth:`sample`), then the law asks for y*'s jet at that
    sample's time (:meth:`derivatives`). The denominator of F is a cascade of n first-order lags
    c_i' = (c_(i-1) - c_i) / T, c_0 = x*, z = c_n; z's derivatives are the cascade's differences,
    z^(k) = sum_j (-1)^j C(k, j) c_(n-k+j) / T^k, and F x* = N(T s) z. The state is kept as the
    deviations d_i = c_i - x*_k from the last sample, so that x*'s own size (an offset of metres)
    costs no digits and a constant x* keeps d = 0 exactly. Between samples x* is linear
    (first-order hold) and d moves by the exact flow, in closed form:
    d_(k+1) = Phi d_k + g (x*_(k+1) - x*_k), Phi_ij = e^-r r^(i-j) / (i-j)!,
    g_i = P(i, r) - (i / r) P(i + 1, r) - 1, r = dt / T, P the regularised lower incomplete gamma
    function (:func:`_lower_gamma`: accurate where 1 - e^-r sum_j r^j / j! would cancel).

    Args:
        a2: a^2 of the linearised zero dynamics [s^2] (4l/(3g) for the cart), >= 0; 0: y* = F x*
            (the reference is for the law's output itself).
        tau: F's time constant T [s], > 0.
        offset: added to every sample (the FMU's constant part of the reference) [unit of x*].
        order: n, at least 8 (y*'''' proper); the FMUs use :data:`INPUT_ORDER`, other orders are for studies.

    Raises:
        GainError: a2 < 0, tau not > 0 or order < 8 (named).
    """

    def __init__(self, a2: float, tau: float = DEFAULT_INPUT_TAU, offset: float = 0.0,
                 order: int = INPUT_ORDER) -> None:
        require("a^2 of the zero dynamics", a2, math.isfinite(a2) and a2 >= 0.0, ">= 0 (0: no shaping)")
        require("ref_tau", tau, math.isfinite(tau) and tau > 0.0, "> 0 and finite [s]")
        lowest = ORDER + 2 + INPUT_EXACT
        require("order", order, order >= lowest, f">= {lowest} (the highest derivative y*'''' proper)")
        self.a2, self.tau, self.offset, self.order = float(a2), float(tau), float(offset), int(order)
        n = self.order
        # z^(k) = e[k] . d (plus x*_k for k = 0: the differences of a constant vanish), d = (d_1 .. d_n), d_0 = 0.
        e = np.zeros((n + 1, n))
        for k in range(n + 1):
            for j in range(k + 1):
                if n - k + j >= 1:
                    e[k, n - k + j - 1] += (-1) ** j * math.comb(k, j) / tau**k
        # F x* and its derivatives up to the 6th, x_f^(k) = sum_i C(n, i) T^i z^(k+i); y*^(k) = x_f^(k) + a^2 x_f^(k+2).
        xf = np.array([sum(math.comb(n, i) * tau**i * e[k + i] for i in range(INPUT_EXACT + 1))
                       for k in range(ORDER + 3)])
        self._jet = xf[:ORDER + 1] + self.a2 * xf[2:]
        self._step: tuple[float, np.ndarray, np.ndarray] | None = None  # dt, [Phi; J Phi], [g; J g] of the last spacing
        self._time: float | None = None
        self._first: list[tuple[float, float]] = []  # the first samples, up to START_DEGREE + 1
        self._value = 0.0
        self._d = np.zeros(n)
        self._out: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def _flow(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Phi and g of the class docstring for samples dt apart (the last ones' again if dt is theirs to round-off),
        each stacked over the jet they make (J, y*'s jet from d), so that one product gives the new d and its jet."""
        if self._step is None or abs(dt - self._step[0]) > DT_RTOL * self._step[0]:
            n, r = self.order, dt / self.tau
            powers = [math.exp(-r) * r**j / math.factorial(j) for j in range(n)]
            phi = np.zeros((n, n))
            for j in range(n):
                phi[j:, j] = powers[:n - j]
            g = np.array([_lower_gamma(i, r) - i / r * _lower_gamma(i + 1, r) - 1.0 for i in range(1, n + 1)])
            self._step = (dt, np.vstack([phi, self._jet @ phi]), np.concatenate([g, self._jet @ g]))
        return self._step[1], self._step[2]

    def _rest_on(self, points: list[tuple[float, float]]) -> np.ndarray:
        """d in the steady state of the polynomial p through ``points``, at the last one's time t_k.

        (1 + T s)^-i p = sum_k C(i + k - 1, k) (-T)^k p^(k): stage i's deviation from p(t_k).
        """
        degree = len(points) - 1
        d = np.zeros(self.order)
        if degree == 0:
            return d
        t_last = points[-1][0]
        scale = t_last - points[-2][0]
        times = np.array([(t - t_last) / scale for t, _ in points])
        coefficients = np.linalg.solve(np.vander(times, degree + 1, increasing=True), [v for _, v in points])
        stages = np.arange(1, self.order + 1)
        for k in range(1, degree + 1):
            derivative = math.factorial(k) * coefficients[k] / scale**k  # p^(k)(t_k)
            d += np.array([math.comb(i + k - 1, k) for i in stages]) * (-self.tau) ** k * derivative
        return d

    def sample(self, t: float, value: float) -> None:
        """Take x*'s sample at t (plus the offset).

        Each of the first samples (up to START_DEGREE + 1) starts the filter anew, in the steady
        state of the polynomial through them (at rest on the first, on the ramp through two, ...):
        a reference already moving at the start (a sine starts with its velocity and its third
        derivative) is taken up with steps in y*', y*'', y*''' over the first samples, as the law
        takes an initial error, and not as a kink of x*, which every derivative would see as a
        pulse of width T (the 0.3 m, 5 s sine fed to the filter at rest: y*'''' to 5.4e7 m/s^4).

        Raises:
            ValueError: t earlier than the last sample (a causal filter runs forward only).
        """
        value = float(value) + self.offset
        if self._time is not None:
            if t < self._time:
                raise ValueError(f"reference input: expected samples at increasing times, received t = {t!r} s "
                                 f"after t = {self._time!r} s")
            if t == self._time:
                return
        if len(self._first) <= START_DEGREE:
            self._first.append((t, value))
            self._d = self._rest_on(self._first)
            jet = (self._jet @ self._d).tolist()
        else:
            flow, ramp = self._flow(t - self._time)
            out = flow @ self._d + ramp * (value - self._value)
            self._d, jet = out[:self.order], out[self.order:].tolist()
        self._time, self._value = t, value
        self._out = (value + jet[0], jet[1], jet[2], jet[3], jet[4])

    def derivatives(self, t: float) -> tuple[float, float, float, float, float]:
        """y*(t) and its derivatives y*', y*'', y*''', y*'''' at the last sample's time t.

        Raises:
            ValueError: t is not the last sample's time (an input is known at its samples only).
        """
        if t != self._time:
            raise ValueError(f"reference input: y* is known at the last sample's time only, t = {self._time!r} s; "
                             f"asked for t = {t!r} s")
        return self._out
