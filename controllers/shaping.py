"""Reference shaping: the y* on which the actuated coordinate follows its own reference x*.

A law on the regular form (4)-(5) tracks y = q1 - psi(z), not the actuated coordinate q1
(the cart position, the trolley position). Holding q1 on a moving x*(t) needs the
unactuated coordinate on the motion z*(t) its zero dynamics impose,

    z'' = accel(z, z', x*, x*', x*'')        (for the cart: k theta'' = g sin(theta) - x*'' cos(theta)),

and then y* = x* - psi(z*) is the output reference on which the nominal plant's q1 is x*
exactly (y determines the whole state, so y = y* puts q1 on x*). Where the zero dynamics are
unstable (the upright rod: a^2 > 0 below) the only bounded z* is non-causal: the rod leans
before the reference moves. The built-in references are closed-form and known in advance, so
z* is computed once, when the law is built, as the bounded solution of that two-point
boundary-value problem:

- a sine: its periodic solution, on one period;
- a smooth step: the solution that decays at both ends, on a window of the step plus
  ``MARGIN`` time constants a on each side (it decays like exp(-|t|/a) there, so the window's
  ends hold it at e^-25 ~ 1e-11 of its peak), treated as periodic too.

Both are solved by Fourier collocation with a chord iteration (Newton with the Jacobian of the
linearisation, z'' - z/a^2, which Fourier diagonalises): z <- L^-1 [accel(z) - z/a^2]. Its
first iterate from z = 0 is the linearised solution (the convolution of x*'' with
exp(-|t|/a)/(2a), up to the factor of accel); it contracts by about (3/2) max|z*|^2 per
iteration for the cart. numpy only (the controller FMUs carry no scipy): an FFT does each
iteration. The grid is refined until the top half of the spectrum is below ``TAIL`` of its
peak, and the zero-dynamics residual off the grid (:attr:`ShapedReference.residual`) is kept
for the docs. y* and its four derivatives are then the closed-form x* jet plus the Fourier
series of -psi(z*): the law gets y*'''' as smooth as x* allows.

A sine starts at ``start`` with a jump in velocity; its shaped y* is the periodic solution from
there on, so the first seconds are a transient, as they are for y* itself.

Stable zero dynamics (a^2 < 0, a centre: the gantry crane's hanging load, damped or not) are
solved the same way for a sine, whose periodic solution is unique off resonance (L's symbol
omega^2 - 1/|a^2| vanishes there: refused). A step has no bounded z* at rest on both sides of
it (held on x*, the actuated coordinate leaves the swing the move excites), but it has a causal
one (:class:`ForwardShapedReference`): z* at rest until the step starts, then the initial-value
problem z'' = accel integrated forward by classical RK4 on the absolute grid
t_j = start + j D, D = sqrt(|a^2|) / ``STEPS_PER_CONSTANT``. q1 then follows x* exactly and z
swings after it (the swing decays where the centre is damped). Its y*^(n) = x*^(n) - psi^(n)
come from the plant's ``jet`` (psi and its four total derivatives along the zero dynamics,
controllers/design/zero_dynamics.py); without one, a centre's step is refused (:func:`refusal`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .errors import GainError, require
from .reference import ORDER, Reference, Shape

__all__ = ["STEPS_PER_CONSTANT", "Jet", "ZeroDynamics", "regular_form", "refusal", "ShapedReference",
           "ForwardShapedReference", "shape_reference"]

MARGIN = 25.0  # window margin on each side of a step, in time constants a = sqrt(a^2)
TAIL = 1e-13  # refine the grid until the upper half of the spectrum of z* is below this share of its peak
TOLERANCE = 1e-14  # chord iteration: stop when the update is below this (absolute, in z's unit) ...
MAX_ITERATIONS = 200
RESONANCE = 1e-6  # a centre's harmonic this close (relative, in omega^2) to its frequency is refused
KEEP = 1e-17  # modes of -psi(z*) below this share of the largest are dropped: below round-off
MAX_POINTS = 2**16
POINTS_PER_CONSTANT = 16  # initial grid: a/16 and T/64 at least
STEPS_PER_CONSTANT = 256  # a centre's step: RK4 steps per sqrt(|a^2|) (crane, 30 s: 3.8e-11 rad, tests/test_design_shaping.py)


Jet = Callable[[float, float, float, float, float, float, float], tuple[float, float, float, float, float]]
"""(z, z', x*, x*', x*'', x*''', x*'''') -> (psi, psi', psi'', psi''', psi'''') of psi(z(t)) along the zero dynamics."""


@dataclass(frozen=True)
class ZeroDynamics:
    """What shaping needs of a plant of class (3) with one unactuated coordinate z.

    Attributes:
        psi: psi(z) of (4), vectorised: y = q1 - psi(z) [unit of q1].
        accel: z'' = accel(z, z', x, x', x'') while q1 moves on x(t), vectorised [unit of z / s^2].
        a2: a^2 = -psi'(0) / Phi_0 [s^2], Phi_0 = d Fbar_1 / d z at rest: on the linearisation
            q1 = y - a^2 y''. > 0: a saddle (unstable zero dynamics, a non-minimum-phase q1: the
            upright rod), every reference shape; < 0: a centre (the hanging load): a sine's
            periodic z*, a step's causal one (:class:`ForwardShapedReference`, which needs ``jet``).
        jet: psi(z(t)) and its four time derivatives along the zero dynamics (:data:`Jet`), or None:
            then a centre's step is refused.
    """

    psi: Callable[[np.ndarray], np.ndarray]
    accel: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
    a2: float
    jet: Jet | None = None


Array = np.ndarray


def regular_form(psi: Callable[[Array], Array], dpsi: Callable[[Array], Array], ddpsi: Callable[[Array], Array],
                 fbar1: Callable[[Array, Array, Array, Array], Array], phi0: float) -> ZeroDynamics:
    """The zero dynamics of q1 from a plant's regular form (4)-(5), which the designer derives for any plant.

    With y = q1 - psi(z) and y'' = Fbar_1(z, z', q1, q1'), holding q1 on x(t) asks
    x'' - psi'(z) z'' - psi''(z) z'^2 = Fbar_1, so z'' = (x'' - psi''(z) z'^2 - Fbar_1) / psi'(z).

    Args:
        psi, dpsi, ddpsi: psi(z) of (4) and its first two derivatives, vectorised.
        fbar1: Fbar_1(z, z', q1, q1'), the right side of y'' in (5), vectorised.
        phi0: Phi_0 = d Fbar_1 / d z at rest [unit of q1 / (unit of z s^2)], != 0.
    """
    require("Phi_0", phi0, phi0 != 0.0, "!= 0 (the unactuated coordinate must move y at rest)")

    def accel(z: Array, dz: Array, x: Array, dx: Array, ddx: Array) -> Array:
        return (ddx - ddpsi(z) * dz**2 - fbar1(z, dz, x, dx)) / dpsi(z)

    return ZeroDynamics(psi=psi, accel=accel, a2=-float(dpsi(np.float64(0.0))) / phi0)


def refusal(dynamics: ZeroDynamics, reference: Reference) -> str:
    """Why ``reference`` cannot be shaped on ``dynamics`` ("" where it can).

    a^2 = 0 or non-finite has no linear part to solve with. A centre's step (a^2 < 0) is shaped
    forward in time (:class:`ForwardShapedReference`), which needs the plant's psi jet; a sine
    that resonates with a centre is refused where it is solved (:class:`ShapedReference`, naming
    its ref_period).
    """
    a2 = dynamics.a2
    if not (math.isfinite(a2) and a2 != 0.0):
        return f"a^2 of the zero dynamics must be finite and != 0, received {a2!r}"
    if _forward(dynamics, reference) and dynamics.jet is None:
        return ("the zero dynamics are a centre (a^2 < 0: a swing), whose target on a step is integrated forward "
                "from rest and needs psi_1's time derivatives along it, which this plant does not give (psi_1 has "
                "no closed form); expected ref_shape 0 or 1 (a sine) with ref_target = 0, or ref_target = 1, "
                f"received ref_shape = {int(reference.shape)}")
    return ""


def _forward(dynamics: ZeroDynamics, reference: Reference) -> bool:
    """Whether ``reference`` is shaped forward in time: a centre's moving reference that is not a sine."""
    return dynamics.a2 < 0.0 and reference.shape not in (Shape.SINE, Shape.CONSTANT) and reference.amplitude != 0.0


class ShapedReference:
    """y*(t) with its four derivatives, shaped so that q1 follows ``base`` (x*) on the nominal model.

    The same interface as :class:`~controllers.reference.Reference` (``derivatives``), so every
    law takes either. Build it with :func:`shape_reference`.

    Attributes:
        base: the reference of the actuated coordinate, x*.
        tilt: max |z*| along the reference [unit of z].
        residual: max |z*'' - accel(z*, ...)| between the collocation points [unit of z / s^2].
        points: collocation points of the final grid.
    """

    def __init__(self, base: Reference, dynamics: ZeroDynamics) -> None:
        why = refusal(dynamics, base) or ("a centre's step has no bounded target at rest on both sides of it; "
                                          "its causal one is ForwardShapedReference's" if _forward(dynamics, base) else "")
        if why:
            raise GainError(f"reference shaping: {why}")
        self.base = base
        a = math.sqrt(abs(dynamics.a2))
        if base.shape is Shape.SINE:
            self._first, self._length, self._periodic = base.start, base.period, True
        else:
            margin = MARGIN * a
            self._first, self._length, self._periodic = base.start - margin, base.period + 2.0 * margin, False
        points = 2 ** math.ceil(math.log2(max(64.0, POINTS_PER_CONSTANT * self._length / min(a, base.period / 4.0))))
        while True:
            z_hat, grid_origin = self._solve(dynamics, points)
            spectrum = np.abs(z_hat)
            if spectrum[points // 4:].max() <= TAIL * max(spectrum.max(), 1e-300):
                break
            if points >= MAX_POINTS:
                raise GainError(f"reference shaping: z* is not resolved on {MAX_POINTS} points; expected a "
                                f"smoother reference (longer ref_period), received ref_period = {base.period!r}")
            points *= 2
        self.points = points
        self._origin = grid_origin
        self._omega = 2.0 * np.pi * np.fft.rfftfreq(points, self._length / points)
        z = np.fft.irfft(z_hat, points)
        self.tilt = float(np.abs(z).max())
        self.residual = self._residual(dynamics, z_hat, points)
        w_hat = np.fft.rfft(-dynamics.psi(z)) / points
        w_hat[-1] = 0.0  # the Nyquist mode: resolved to zero by the tail test, and not differentiable
        w_hat[1:] *= 2.0  # a real series: c_0 + 2 Re sum_m c_m e^{i omega_m t}
        # Only the modes that count: the tail holds subnormal numbers, which are slow to multiply.
        modes = int(np.nonzero(np.abs(w_hat) > KEEP * np.abs(w_hat).max())[0].max()) + 1
        self._omega = self._omega[:modes]
        self._coefficients = np.array([w_hat[:modes] * (1j * self._omega) ** n for n in range(ORDER + 1)])

    def _grid(self, points: int, shift: float) -> np.ndarray:
        return self._first + self._length * (np.arange(points) + shift) / points

    def _jets(self, times: np.ndarray) -> np.ndarray:
        return np.array([self.base.derivatives(float(t))[:3] for t in times]).T

    def _solve(self, dynamics: ZeroDynamics, points: int) -> tuple[np.ndarray, float]:
        """Fourier coefficients of the bounded z* on ``points`` collocation points, and the grid's origin."""
        # Grid on the half-points: the sine's jump at its start falls between two of them.
        times = self._grid(points, 0.5)
        x, dx, ddx = self._jets(times)
        omega = 2.0 * np.pi * np.fft.rfftfreq(points, self._length / points)
        symbol = omega**2 + 1.0 / dynamics.a2  # -L of L = d^2/dt^2 - 1/a^2; a centre: 0 at resonance
        if np.min(np.abs(symbol)) <= RESONANCE / abs(dynamics.a2):
            raise GainError(f"reference shaping: the sine resonates with the zero dynamics (a harmonic of "
                            f"ref_period = {self.base.period!r} s at their frequency {1.0 / math.sqrt(-dynamics.a2):.6g} "
                            f"rad/s); expected another ref_period")
        inverse = -1.0 / symbol
        z_hat = np.zeros(omega.size, complex)
        z = np.zeros(points)
        previous = math.inf
        for _ in range(MAX_ITERATIONS):
            dz = np.fft.irfft(1j * omega * z_hat, points)
            rhs = dynamics.accel(z, dz, x, dx, ddx) - z / dynamics.a2
            z_hat = np.fft.rfft(rhs) * inverse
            new = np.fft.irfft(z_hat, points)
            if not np.all(np.isfinite(new)):
                break
            change = float(np.abs(new - z).max())
            z = new
            if change <= TOLERANCE * max(1.0, float(np.abs(z).max())):
                return z_hat, times[0]
            if change > previous:  # the chord iteration diverges: no small bounded z* here
                break
            previous = change
        raise GainError(f"reference shaping found no bounded motion of the unactuated coordinate that holds the "
                        f"actuated one on this reference (the chord iteration diverges near max |z| = "
                        f"{np.abs(z).max():.3g}: a large lean); expected a gentler reference, received "
                        f"ref_amplitude = {self.base.amplitude!r}, ref_period = {self.base.period!r}")

    def _residual(self, dynamics: ZeroDynamics, z_hat: np.ndarray, points: int) -> float:
        """max |z'' - accel| at the midpoints between collocation points (the Fourier interpolant there)."""
        omega = 2.0 * np.pi * np.fft.rfftfreq(points, self._length / points)
        shifted = z_hat * np.exp(1j * omega * self._length / (2 * points))
        z, dz, ddz = (np.fft.irfft(shifted * (1j * omega) ** n, points) for n in range(3))
        x, dx, ddx = self._jets(self._grid(points, 1.0))
        return float(np.abs(ddz - dynamics.accel(z, dz, x, dx, ddx)).max())

    def derivatives(self, t: float) -> tuple[float, float, float, float, float]:
        """y*(t) and its derivatives y*', y*'', y*''', y*''''."""
        jet = self.base.derivatives(t)
        phase = t - self._origin
        if self._periodic:
            if t <= self.base.start:
                return jet
        elif not 0.0 <= t - self._first < self._length:
            return jet
        # einsum, not @: a BLAS matrix-vector product may wake its threads for this small sum,
        # milliseconds on a busy machine.
        correction = np.einsum("nm,m->n", self._coefficients, np.exp(1j * self._omega * phase)).real
        return tuple(float(r + c) for r, c in zip(jet, correction))


class ForwardShapedReference:
    """A centre's causal y*: z* at rest until ``base.start``, then z'' = accel integrated forward (module doc).

    y*^(n)(t) = x*^(n) - psi^(n)(t), from the dynamics' ``jet`` at (z*(t), z*'(t)) and the x* jet.
    z*(t) is a pure function of t: RK4 on the absolute grid t_j = start + j D up to
    j = floor((t - start) / D), then one partial step of length t - t_j. A memo of the last grid
    state only saves the work (a t before it restarts from start), so any t, in any order, gives
    the same numbers bit for bit: a reset or an FMU state set back needs nothing.

    Attributes:
        base: the reference of the actuated coordinate, x*.
        step: the grid's D = sqrt(|a^2|) / :data:`STEPS_PER_CONSTANT` [s].
    """

    def __init__(self, base: Reference, dynamics: ZeroDynamics) -> None:
        why = refusal(dynamics, base) or ("" if _forward(dynamics, base) else
                                          "only a centre's (a^2 < 0) step is shaped forward in time")
        if why:
            raise GainError(f"reference shaping: {why}")
        self.base = base
        self.step = math.sqrt(-dynamics.a2) / STEPS_PER_CONSTANT
        self._accel, self._jet = dynamics.accel, dynamics.jet
        self._memo = (0, 0.0, 0.0)  # (j, z*(t_j), z*'(t_j))

    def _rk4(self, t: float, z: float, dz: float, h: float) -> tuple[float, float]:
        """One classical RK4 step of (z, z') from t over h; x* from its closed-form jet at t, t + h/2, t + h."""
        def rate(at: tuple[float, ...], z: float, dz: float) -> float:
            return float(self._accel(z, dz, at[0], at[1], at[2]))

        begin, middle, end = (self.base.derivatives(t + f * h) for f in (0.0, 0.5, 1.0))
        a1 = rate(begin, z, dz)
        v2 = dz + 0.5 * h * a1
        a2 = rate(middle, z + 0.5 * h * dz, v2)
        v3 = dz + 0.5 * h * a2
        a3 = rate(middle, z + 0.5 * h * v2, v3)
        v4 = dz + h * a3
        a4 = rate(end, z + h * v3, v4)
        return z + h / 6.0 * (dz + 2.0 * v2 + 2.0 * v3 + v4), dz + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)

    def state(self, t: float) -> tuple[float, float]:
        """(z*(t), z*'(t)) [unit of z, unit of z / s]: (0, 0) up to the start."""
        start, h = self.base.start, self.step
        if t <= start:
            return 0.0, 0.0
        j = math.floor((t - start) / h)
        k, z, dz = self._memo
        if j < k:
            k, z, dz = 0, 0.0, 0.0
        while k < j:
            z, dz = self._rk4(start + k * h, z, dz, h)
            k += 1
        self._memo = (k, z, dz)
        grid = start + j * h
        return self._rk4(grid, z, dz, t - grid) if t > grid else (z, dz)

    def derivatives(self, t: float) -> tuple[float, float, float, float, float]:
        """y*(t) and its derivatives y*', y*'', y*''', y*''''."""
        jet = self.base.derivatives(t)
        if t <= self.base.start:
            return jet
        z, dz = self.state(t)
        return tuple(float(r - p) for r, p in zip(jet, self._jet(z, dz, *jet)))


def shape_reference(reference: Reference, dynamics: ZeroDynamics) -> Reference | ShapedReference | ForwardShapedReference:
    """The y* on which the actuated coordinate follows ``reference`` (x*); a constant is its own y*.

    A centre's step is shaped forward in time (:class:`ForwardShapedReference`), everything else
    by its bounded solution (:class:`ShapedReference`).

    Raises:
        GainError: :func:`refusal` refuses (named), the chord iteration finds no bounded motion of
            z (a reference that asks for a large lean; the message names the reference's
            parameters), or a sine resonates with a centre (its ref_period named).
    """
    if reference.shape is Shape.CONSTANT or reference.amplitude == 0.0:
        return reference
    if _forward(dynamics, reference):
        return ForwardShapedReference(reference, dynamics)
    return ShapedReference(reference, dynamics)
