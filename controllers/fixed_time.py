"""Fixed-time building blocks of the NSTSMC (paper section 3.1, eqs (8)-(17), (24)-(28)).

One shape serves every level of the design: the manifold (8) is ``s' + phi(s)``, the
second attractor (15) is ``Upsilon_1' + phi_2(Upsilon_1)``, with

    phi(s) = alpha |s|^kappa sign(s) + beta chi(s)                      (8), (9)

and the reaching law (17) is ``-alpha_bar |s|^kappa_bar sign(s) - beta_bar |s|^gamma_bar sign(s)``.
All functions take and return Python floats: they run once per controller step, where
numpy's per-call overhead on scalars would dominate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

from .interval import AT_LEAST_ONE, POSITIVE, Interval, check_value

__all__ = [
    "FIXED_TIME_RANGES",
    "REACHING_RANGES",
    "FixedTimeGains",
    "ReachingGains",
    "PhiValue",
    "sign",
    "exponents",
    "chi_coefficients",
    "chi",
    "phi",
    "reaching_law",
]


def sign(s: float) -> float:
    """sign(s) as a float, 0 at 0 (the convention of the paper's sign function)."""
    return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)


def exponents(abs_s: float, mu: float, eta: float) -> tuple[float, float]:
    """The switching exponents kappa and gamma (after (9)): (1, eta) inside |s| < 1, (mu, mu) outside.

    At |s| = 1 exactly, sign(0) = 0 gives the mean of the two, as printed; every power of
    |s| = 1 is 1, so the value of phi does not depend on it.
    """
    # Branches rather than the printed 0.5(mu+1) + 0.5(mu-1) sign(|s|-1), which rounds 1 to
    # 1 + 2e-16 for some mu and would turn the linear piece of (10) into a power.
    if abs_s < 1.0:
        return 1.0, eta
    if abs_s > 1.0:
        return mu, mu
    return 0.5 * (mu + 1.0), 0.5 * (mu + eta)


def chi_coefficients(rho: float, eta: float, eps: float) -> tuple[float, float]:
    """chi_bar and varsigma (after (9)): make chi C1 at |s| = rho.

    They solve chi_bar sin(rho) + varsigma rho^eps = rho^eta and
    chi_bar cos(rho) + varsigma eps rho^(eps-1) = eta rho^(eta-1).
    """
    chi_bar = (eta * rho**eta - eps * rho**eta) / (rho * math.cos(rho) - eps * math.sin(rho))
    varsigma = (eta * rho ** (eta - 1.0) - chi_bar * math.cos(rho)) / (eps * rho ** (eps - 1.0))
    return chi_bar, varsigma


_ABOVE_ONE, _UNIT = Interval(low=1.0), Interval(0.0, 1.0)
FIXED_TIME_RANGES = {"alpha": POSITIVE, "beta": POSITIVE, "mu": _ABOVE_ONE, "eta": _UNIT, "rho": _UNIT,
                     "eps": Interval(1.0, 2.0)}
"""The valid range of each field of :class:`FixedTimeGains`, in field order: the one declaration, which
the parameter tables (``controllers.parameters.fixed_time_parameters``) and the gains' own check read."""
REACHING_RANGES = {"alpha": POSITIVE, "beta": POSITIVE, "mu": _ABOVE_ONE, "eta": _UNIT}
"""The valid range of each field of :class:`ReachingGains`, in field order (``reaching_parameters``)."""


@dataclass(frozen=True)
class FixedTimeGains:
    """Gains of one fixed-time manifold or attractor, phi(s) of (8)/(15).

    Attributes:
        alpha: gain of the |s|^kappa term [-], > 0.
        beta: gain of the chi term [-], > 0.
        mu: exponent far from the origin (|s| > 1) [-], > 1.
        eta: exponent near the origin (rho <= |s| <= 1) [-], in (0, 1).
        rho: half-width of the band where chi is made non-singular [-], in (0, 1).
        eps: exponent of chi inside the band [-], in (1, 2).
        name: suffix used in error messages (e.g. ``"alpha1"`` for ``name="1"``).

    Built directly (the laws' Python API: the designer's description, the settling study, the
    tests), it checks each field against :data:`FIXED_TIME_RANGES`. Inside an FMU the values were
    checked by ``controllers.parameters.resolve`` against the same rows, and
    ``parameters.fixed_time_gains`` builds the gains from them with :func:`~controllers.interval.trusted`:
    every value is checked once, on either path.
    """

    alpha: float
    beta: float
    mu: float
    eta: float
    rho: float
    eps: float
    name: str = ""

    def __post_init__(self) -> None:
        for field, valid in FIXED_TIME_RANGES.items():
            check_value(f"{field}{self.name}", getattr(self, field), valid)

    @cached_property
    def chi_bar(self) -> float:
        """chi_bar of (9)."""
        return chi_coefficients(self.rho, self.eta, self.eps)[0]

    @cached_property
    def varsigma(self) -> float:
        """varsigma of (9)."""
        return chi_coefficients(self.rho, self.eta, self.eps)[1]


@dataclass(frozen=True)
class ReachingGains:
    """Gains of the reaching law (17), exponents switching as in (24).

    Attributes:
        alpha: alpha_bar [-], > 0.
        beta: beta_bar [-], > 0.
        mu: mu_bar, exponent for |s| > 1 [-], > 1.
        eta: eta_bar, exponent for |s| <= 1 [-], in (0, 1).
        name: suffix used in error messages (e.g. ``"alpha_bar_z"`` for ``name="_z"``).

    Checked against :data:`REACHING_RANGES` when built directly; ``parameters.reaching_gains``
    builds it from an FMU's checked values unchecked, as :class:`FixedTimeGains`.
    """

    alpha: float
    beta: float
    mu: float
    eta: float
    name: str = ""

    def __post_init__(self) -> None:
        for field, valid in REACHING_RANGES.items():
            check_value(f"{field}_bar{self.name}", getattr(self, field), valid)


class PhiValue(NamedTuple):
    """phi(s) with its first and second derivative in s."""

    value: float
    d1: float
    d2: float


def chi(s: float, g: FixedTimeGains) -> PhiValue:
    """chi(s) of (9) with d chi/ds (12) and d^2 chi/ds^2.

    The second derivative inside the band holds |s|^(eps-2), unbounded as s -> 0 for
    eps < 2; at s = 0 exactly it is taken as 0, the value of the odd function sign(s)|s|^(eps-2)
    by symmetry, so the law stays finite there.
    """
    a = abs(s)
    sg = sign(s)
    if a >= g.rho:
        _, gamma = exponents(a, g.mu, g.eta)
        return PhiValue(
            a**gamma * sg,
            gamma * a ** (gamma - 1.0),
            gamma * (gamma - 1.0) * a ** (gamma - 2.0) * sg if a > 0.0 else 0.0,
        )
    chi_bar, varsigma, eps = g.chi_bar, g.varsigma, g.eps
    d2_power = varsigma * eps * (eps - 1.0) * a ** (eps - 2.0) * sg if a > 0.0 else 0.0
    return PhiValue(
        chi_bar * math.sin(s) + varsigma * a**eps * sg,
        chi_bar * math.cos(s) + varsigma * eps * a ** (eps - 1.0),
        -chi_bar * math.sin(s) + d2_power,
    )


def phi(s: float, g: FixedTimeGains) -> PhiValue:
    """phi(s) = alpha |s|^kappa sign(s) + beta chi(s) of (8), with its derivatives (11)."""
    a = abs(s)
    sg = sign(s)
    kappa, _ = exponents(a, g.mu, g.eta)
    c = chi(s, g)
    if kappa == 1.0:
        power = PhiValue(s, 1.0, 0.0)
    else:
        power = PhiValue(
            a**kappa * sg,
            kappa * a ** (kappa - 1.0),
            kappa * (kappa - 1.0) * a ** (kappa - 2.0) * sg,
        )
    return PhiValue(
        g.alpha * power.value + g.beta * c.value,
        g.alpha * power.d1 + g.beta * c.d1,
        g.alpha * power.d2 + g.beta * c.d2,
    )


def reaching_law(s: float, g: ReachingGains) -> float:
    """Right-hand side of the reaching law (17) with the exponents of (24)."""
    a = abs(s)
    kappa, gamma = exponents(a, g.mu, g.eta)
    sg = sign(s)
    return -g.alpha * a**kappa * sg - g.beta * a**gamma * sg
