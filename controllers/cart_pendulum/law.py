"""Control laws for the cart-pendulum (paper section 4.1, eqs (42)-(52)) and its baselines.

Every sliding law here works on the regular form (43)-(44):

    y = x + (4l/3) ln|sec(theta) + tan(theta)|,   y'' = Fbar_1(theta, omega) tan(theta),
    theta'' = Fbar_2(theta) + Gbar_2(theta) U,     F = U - m l omega^2 sin(theta)

with Fbar_1 = g + (4/3) l omega^2 / cos(theta): the expression printed after (44) is this one,
because its bracket (4/3 - cos^2) m + (4/3) M equals rho(theta). Fbar_1 >= g > 0 for
|theta| < pi/2, so tan(theta) serves as the virtual input (48). The output the laws track is
y, the paper's y_1 (Remark 2), not the cart position x: x = y - (4l/3) artanh(sin theta), so
under acceleration the cart runs about (4l/3) y*''/g off y*. By default (params' ref_target = 0)
the y* a law gets is shaped (controllers.shaping, :meth:`CartPendulumModel.zero_dynamics`) so that
x follows the user's x* instead (docs/cart-pendulum-law.md, section 7); the laws are the same.

The virtual input with a moving reference, (48)-(49) derived again because the printed form
is wrong there. With xi = y - y* (45) and varpi_1 = xi' + phi_1(xi) (47), xi'' = Fbar_1
tan(theta) - y*'' (46). The error loop should not depend on the reference: the virtual input
is a feed-forward that produces y*'' plus feedback on varpi_1,

    Fbar_1 tan(theta) = y*'' - Fbar_1 varpi_1   =>   xi'' = -Fbar_1 varpi_1,

the regulation loop xi'' + Fbar_1 (xi' + phi_1(xi)) = 0 for every reference. (48) writes
tan(theta) - y*'' = -varpi_1, which is this only for y*'' = 0: it feeds y*'' forward as if it
were tan(theta), so the feed-forward is short by the factor Fbar_1 (about g), and a 0.3 m, 5 s
sine is not tracked at all. Solving for tan(theta) exactly would divide y*'' by
Fbar_1(theta, omega), whose derivative holds theta'' (d Fbar_1 / d omega != 0): Upsilon_1'
would contain U and the two-level design (50)-(52) would be lost. So the feed-forward uses
Fbar_1 at upright rest, Fbar_1(0, 0) = g (the model's g_nom):

    Upsilon_1   = tan(theta) - y*''/g + varpi_1                                      (49')
    Upsilon_1'  = sec^2(theta) omega - y*'''/g + varpi_1'
    Upsilon_1'' = 2 sec^2(theta) tan(theta) omega^2 + sec^2(theta) theta'' - y*''''/g + varpi_1''

and, exactly, xi'' = Fbar_1 (Upsilon_1 - varpi_1) + E with E = (Fbar_1/g - 1) y*'' =
(4l/3) omega^2 y*'' / (g cos(theta)) (:attr:`SurfaceTerms.feedforward_error`): once
Upsilon_1 = 0 the error obeys the regulation loop forced by E, which is zero for regulation and
second order in the tracking rates otherwise (omega ~ y*'''/g). Tests check the identity, and
bound E to a thousandth of y*'' along tracked sines.

Which terms U keeps: the paper's form (52). Differentiating Upsilon_1 twice gives theta''
with the coefficient

    B = sec^2(theta) + D,    D = (d Fbar_1 / d omega) tan(theta) = (8/3) l omega sin(theta) / cos^2(theta)

where D comes from xi_1''' inside varpi_1'' (see (46)). Solving the reaching law exactly for
theta'' divides by B, which vanishes on omega sin(theta) = -3/(8l); the closed loop reaches that
set within milliseconds from theta0 = 0.3 rad (docs/cart-pendulum-law.md). So the law divides by sec^2(theta) >= 1
only, as (52) does, and Upsilon_2 obeys the reaching law up to the known residual D theta''
(see :attr:`SlidingOutput.residual_gain`), whatever the reference; tests check exactly that.

The three sliding laws (NSTSMC, linear SMC with a boundary layer, twisting) share this
regular form and differ only in the manifold phi_1, the attractor phi_2 and the reaching law.
The LQR tracks the same output on the linearisation (:meth:`LQRController.state_reference`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from ..errors import require
from ..blocks import lqr_gain, saturate
from ..fixed_time import FixedTimeGains, PhiValue, ReachingGains, phi, reaching_law, sign
from ..interval import POSITIVE, check_value
from ..rbf import RBFEstimator, RBFSettings
from ..reference import Reference
from ..shaping import ZeroDynamics, regular_form

__all__ = [
    "NOMINAL_RANGES",
    "CartPendulumModel",
    "SurfaceTerms",
    "SlidingOutput",
    "SlidingLaw",
    "surface_terms",
    "nstsmc",
    "linear_smc",
    "twisting",
    "LQRController",
]

Manifold = Callable[[float], PhiValue]
Reaching = Callable[[float, float], float]  # (Upsilon_1, Upsilon_2) -> wanted Upsilon_2'


NOMINAL_RANGES = {"M": POSITIVE, "m": POSITIVE, "l": POSITIVE, "g": POSITIVE}
"""The valid range of each field of :class:`CartPendulumModel`, the FMU parameter ``<field>_nom``: the one
declaration, which the controllers' parameter tables and the model's own check read; ``cart_pendulum_law``
builds the model from resolve's checked values without checking again."""


@dataclass(frozen=True)
class CartPendulumModel:
    """The controller's own nominal model of (42), separate from the plant's true values.

    Attributes:
        M: cart mass [kg], > 0.
        m: rod mass [kg], > 0.
        l: rod half-length [m], > 0.
        g: gravitational acceleration [m/s^2], > 0.
    """

    M: float = 2.5
    m: float = 0.23
    l: float = 0.36
    g: float = 9.81

    def __post_init__(self) -> None:
        for name, valid in NOMINAL_RANGES.items():
            check_value(f"{name}_nom", getattr(self, name), valid)

    @property
    def k(self) -> float:
        """4l/3 [m], the length scale of the transformation (43)."""
        return 4.0 * self.l / 3.0

    def rho(self, theta: float) -> float:
        """rho(theta) = 4/3 (M + m) - m cos^2(theta) of (42) [kg]."""
        return 4.0 / 3.0 * (self.M + self.m) - self.m * math.cos(theta) ** 2

    def drift_and_gain(self, theta: float) -> tuple[float, float]:
        """Fbar_2(theta) and Gbar_2(theta) of (44) [1/s^2], [1/(kg m)]."""
        lr = self.l * self.rho(theta)
        return (self.M + self.m) * self.g * math.sin(theta) / lr, -math.cos(theta) / lr

    def centrifugal(self, theta: float, omega: float) -> float:
        """m l omega^2 sin(theta) [N]: U - F of (42)."""
        return self.m * self.l * omega**2 * math.sin(theta)

    def transformed_position(self, x: float, theta: float) -> float:
        """y of (43): x + (4l/3) ln|sec + tan| = x + (4l/3) artanh(sin theta) [m]."""
        return x + self.k * math.atanh(math.sin(theta))

    def zero_dynamics(self) -> ZeroDynamics:
        """The rod's motion while the cart is held on x*(t), from the regular form (43)-(44).

        psi(theta) = -k artanh(sin theta) ((43) is y = x - psi), y'' = Fbar_1 tan(theta) (44),
        Phi_0 = g; it reduces to the rod's row of (42) with x'' = x*'',
        k theta'' = g sin(theta) - x*'' cos(theta), and a^2 = k/g: unstable, the upright rod.
        """
        k, g = self.k, self.g
        return regular_form(psi=lambda theta: -k * np.arctanh(np.sin(theta)),
                            dpsi=lambda theta: -k / np.cos(theta),
                            ddpsi=lambda theta: -k * np.sin(theta) / np.cos(theta) ** 2,
                            fbar1=lambda theta, omega, x, v: (g + k * omega**2 / np.cos(theta)) * np.tan(theta),
                            phi0=g)


class SurfaceTerms(NamedTuple):
    """Everything a sliding law on (44) needs at one sample.

    Upsilon_1'' = a1 + (b + d) theta''; the laws cancel a1 and divide by b (see module doc).
    """

    y: float
    xi: float  # xi_1 = y - y* (45) [m]
    dxi: float  # xi_1' [m/s]
    varpi: float  # varpi_1 (47) [m/s]
    ups1: float  # Upsilon_1 (49'): tan(theta) - y*''/g + varpi_1 [-]
    dups1: float  # Upsilon_1' (49') [1/s]
    a1: float  # part of Upsilon_1'' free of theta'' [1/s^2]
    b: float  # sec^2(theta), the coefficient the law divides by [-]
    d: float  # D of the module doc, the coefficient the law leaves out [s]
    feedforward_error: float  # E of the module doc: xi'' = Fbar_1 (Upsilon_1 - varpi_1) + E [m/s^2]


def surface_terms(
    t: float,
    state: tuple[float, float, float, float],
    reference: Reference,
    model: CartPendulumModel,
    manifold: Manifold,
) -> SurfaceTerms:
    """Evaluate the regular form (43)-(46), the manifold (47) and Upsilon_1 (49') and its derivatives."""
    x, v, theta, omega = state
    r0, r1, r2, r3, r4 = reference.derivatives(t)
    k, g = model.k, model.g
    c, s = math.cos(theta), math.sin(theta)
    tan, sec2 = s / c, 1.0 / (c * c)

    y = model.transformed_position(x, theta)
    fbar1 = g + k * omega**2 / c
    dfbar1_dtheta = k * omega**2 * s * sec2
    dfbar1_domega = 2.0 * k * omega / c

    xi = y - r0
    dxi = v + k * omega / c - r1  # (43)
    ddxi = fbar1 * tan - r2  # (46)
    dddxi_known = (dfbar1_dtheta * tan + fbar1 * sec2) * omega - r3  # (46) without F11 theta''

    p1 = manifold(xi)
    varpi = dxi + p1.value  # (47)
    dvarpi = ddxi + p1.d1 * dxi  # (11)
    ddvarpi_known = dddxi_known + p1.d2 * dxi**2 + p1.d1 * ddxi

    ups1 = tan - r2 / g + varpi  # (49'): y*'' fed forward through Fbar_1(0, 0) = g, not as tan(theta)
    dups1 = sec2 * omega - r3 / g + dvarpi
    a1 = 2.0 * sec2 * tan * omega**2 - r4 / g + ddvarpi_known  # (52): d/dt sec^2 = 2 sec^2 tan omega
    return SurfaceTerms(y, xi, dxi, varpi, ups1, dups1, a1, sec2, dfbar1_domega * tan, (fbar1 / g - 1.0) * r2)


class SlidingOutput(NamedTuple):
    """One sample of a sliding law: the force and the signals worth plotting."""

    F: float  # force on the cart [N], after saturation
    U: float  # U = F + m l omega^2 sin(theta) of (42) [N]
    terms: SurfaceTerms
    ups2: float  # Upsilon_2 (50) [1/s]
    reaching: float  # the Upsilon_2' the law asks for (51) [1/s^2]
    f_hat: float  # estimate of Fbar_2 [1/s^2]
    g_hat: float  # estimate of Gbar_2 [1/(kg m)]

    @property
    def residual_gain(self) -> float:
        """D: on the nominal model, Upsilon_2' - reaching = D * theta'' exactly."""
        return self.terms.d


class SlidingLaw:
    """A two-level sliding law on the regular form (44), ending in U of (52).

    Upsilon_2 = Upsilon_1' + phi_2(Upsilon_1) (50) is driven by ``reaching`` (51); U makes that
    hold on the nominal model (or on the RBF estimate, when an estimator is given), up to
    the residual D theta'' of the module doc.
    """

    def __init__(
        self,
        model: CartPendulumModel,
        reference: Reference,
        manifold: Manifold,
        attractor: Manifold,
        reaching: Reaching,
        estimator: RBFEstimator | None = None,
        f_max: float = 0.0,
    ) -> None:
        require("F_max", f_max, f_max >= 0.0, ">= 0 (0: no saturation)")
        self.model = model
        self.reference = reference
        self.manifold = manifold
        self.attractor = attractor
        self.reaching = reaching
        self.estimator = estimator
        self.f_max = f_max

    def sliding_variables(
        self, t: float, state: tuple[float, float, float, float]
    ) -> tuple[SurfaceTerms, PhiValue, float]:
        """The surface terms, phi_2(Upsilon_1) and Upsilon_2 (50) at (t, state); no side effects."""
        terms = surface_terms(t, state, self.reference, self.model, self.manifold)
        p2 = self.attractor(terms.ups1)
        return terms, p2, terms.dups1 + p2.value

    def step(self, t: float, state: tuple[float, float, float, float], dt: float) -> SlidingOutput:
        """Sample the state at t, return the force held over [t, t + dt], adapt the estimator."""
        _, _, theta, omega = state
        terms, p2, ups2 = self.sliding_variables(t, state)
        wanted = self.reaching(terms.ups1, ups2)
        theta_dd = (wanted - terms.a1 - p2.d1 * terms.dups1) / terms.b  # (52) solved for theta''

        f_hat, g_hat = self.model.drift_and_gain(theta)
        if self.estimator is not None:
            h = self.estimator.features((theta, omega))
            f_hat, g_hat = self.estimator.estimate(h, f_hat, g_hat)
        centrifugal = self.model.centrifugal(theta, omega)
        asked = (theta_dd - f_hat) / g_hat - centrifugal
        F = saturate(asked, self.f_max)
        U = F + centrifugal
        if self.estimator is not None and F == asked:
            # (39) only while the law's own input is applied: under F_max, Upsilon_2 leaves the
            # reaching law because of the limit, not of a model error, and adapting on it winds
            # Fhat up (docs/paper-reproduction.md, saturation). Held weights: conditional integration.
            self.estimator.update(h, ups2, terms.b, U, dt)
        return SlidingOutput(F, U, terms, ups2, wanted, f_hat, g_hat)


def nstsmc(
    model: CartPendulumModel,
    reference: Reference,
    manifold: FixedTimeGains,
    attractor: FixedTimeGains,
    reaching: ReachingGains,
    rbf: RBFSettings | None = None,
    f_max: float = 0.0,
) -> SlidingLaw:
    """The paper's fixed-time NSTSMC (47)-(52), with the RBF estimator (29)-(39) if ``rbf``."""
    return SlidingLaw(
        model,
        reference,
        lambda s: phi(s, manifold),
        lambda s: phi(s, attractor),
        lambda _ups1, ups2: reaching_law(ups2, reaching),
        RBFEstimator(rbf) if rbf is not None else None,
        f_max,
    )


def linear_smc(
    model: CartPendulumModel,
    reference: Reference,
    lambda1: float,
    lambda2: float,
    k: float,
    q: float,
    boundary: float,
    f_max: float = 0.0,
) -> SlidingLaw:
    """Conventional SMC: linear surfaces on (44) and a saturated reaching law.

    varpi_1 = xi' + lambda1 xi, Upsilon_2 = Upsilon_1' + lambda2 Upsilon_1, and
    Upsilon_2' = -k sat(Upsilon_2 / boundary) - q Upsilon_2 (boundary layer of half-width ``boundary``).
    """
    for name, value in (("lambda1", lambda1), ("lambda2", lambda2), ("k", k), ("boundary", boundary)):
        require(name, value, value > 0.0, "> 0")
    require("q", q, q >= 0.0, ">= 0")
    return SlidingLaw(
        model,
        reference,
        lambda s: PhiValue(lambda1 * s, lambda1, 0.0),
        lambda s: PhiValue(lambda2 * s, lambda2, 0.0),
        lambda _ups1, ups2: -k * saturate(ups2 / boundary, 1.0) - q * ups2,
        None,
        f_max,
    )


def twisting(
    model: CartPendulumModel,
    reference: Reference,
    lambda1: float,
    r1: float,
    r2: float,
    f_max: float = 0.0,
) -> SlidingLaw:
    """Twisting second-order SMC on Upsilon_1 (representative of Riachy et al. [21]).

    varpi_1 = xi' + lambda1 xi; Upsilon_1 has relative degree 2 in U, and the twisting
    algorithm asks Upsilon_1'' = -r1 sign(Upsilon_1) - r2 sign(Upsilon_1'), r1 > r2 > 0.
    With phi_2 = 0, Upsilon_2 = Upsilon_1', so the shared law carries it out.
    """
    require("lambda1", lambda1, lambda1 > 0.0, "> 0")
    require("r2", r2, r2 > 0.0, "> 0")
    require("r1", r1, r1 > r2, f"> r2 = {r2}")
    return SlidingLaw(
        model,
        reference,
        lambda s: PhiValue(lambda1 * s, lambda1, 0.0),
        lambda _s: PhiValue(0.0, 0.0, 0.0),
        lambda ups1, ups2: -r1 * sign(ups1) - r2 * sign(ups2),
        None,
        f_max,
    )


class LQROutput(NamedTuple):
    """One sample of the LQR: the force and its tracking errors."""

    F: float
    x_error: float  # x - x*, x* of :meth:`LQRController.state_reference` [m]
    xi: float  # y - y* with y of (43), the error the sliding laws drive to zero (45) [m]


class LQRController:
    """LQR on the linearisation of (42) about the upright equilibrium, with reference feed-forward.

    F = F* - K (s - s*), s = (x, v, theta, omega), K for the weights Q = diag(q), R = r; s* and
    F* hold the linearised y = x + (4l/3) theta on y* (:meth:`state_reference`), so the LQR
    tracks the output the sliding laws track; for a constant reference F = -K (s - s*) alone.
    """

    def __init__(
        self,
        model: CartPendulumModel,
        reference: Reference,
        q: tuple[float, float, float, float],
        r: float,
        f_max: float = 0.0,
    ) -> None:
        for name, value in zip(("q_x", "q_v", "q_theta", "q_omega"), q):
            require(name, value, value >= 0.0, ">= 0")
        require("r_F", r, r > 0.0, "> 0")
        require("F_max", f_max, f_max >= 0.0, ">= 0 (0: no saturation)")
        self.model = model
        self.reference = reference
        self.f_max = f_max
        self.gain = tuple(float(k) for k in lqr_gain(*self.linearisation(model), np.diag(q), np.array([[r]]))[0])

    @staticmethod
    def linearisation(model: CartPendulumModel) -> tuple[np.ndarray, np.ndarray]:
        """A, B of (42) at theta = omega = 0, U = F (the centrifugal term is second order)."""
        M, m, l, g = model.M, model.m, model.l, model.g
        rho0 = model.rho(0.0)
        a = np.array([
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, -m * g / rho0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, (M + m) * g / (l * rho0), 0.0],
        ])
        b = np.array([[0.0], [4.0 / (3.0 * rho0)], [0.0], [-1.0 / (l * rho0)]])
        return a, b

    def state_reference(self, t: float) -> tuple[tuple[float, float, float, float], float]:
        """s*(t) and F*(t): the linearisation's motion on which y = x + (4l/3) theta equals y*.

        On the linearisation y'' = g theta (44), so theta* = y*''/g, x* = y* - (4l/3) y*''/g; the
        theta-row of A, B gives F* = (M + m) y*'' - l rho(0) y*''''/g, and the x-row then holds too.
        """
        r0, r1, r2, r3, r4 = self.reference.derivatives(t)
        model = self.model
        k, g = model.k, model.g
        state = (r0 - k * r2 / g, r1 - k * r3 / g, r2 / g, r3 / g)
        return state, (model.M + model.m) * r2 - model.l * model.rho(0.0) * r4 / g

    def step(self, t: float, state: tuple[float, float, float, float], dt: float) -> LQROutput:
        """Sample the state at t, return the force held over [t, t + dt]."""
        target, feedforward = self.state_reference(t)
        F = feedforward - sum(k * (s - s_ref) for k, s, s_ref in zip(self.gain, state, target))
        xi = self.model.transformed_position(state[0], state[2]) - self.reference.derivatives(t)[0]
        return LQROutput(saturate(F, self.f_max), state[0] - target[0], xi)
