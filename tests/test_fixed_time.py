"""The fixed-time building blocks (8)-(17) against analytic values and finite differences."""

import math

import pytest

from controllers import FixedTimeGains, GainError, ReachingGains, chi, chi_coefficients, exponents, phi, reaching_law

C1_TOL = 1e-9  # continuity of chi and chi' across |s| = rho (analytic: exact)
FD_STEP = 1e-6
FD_TOL = 1e-6  # central differences, error O(FD_STEP^2) times the third derivative

GAINS = FixedTimeGains(alpha=0.3, beta=0.7, mu=1.2, eta=0.6, rho=0.05, eps=1.5)


def test_exponents_switch_at_one():
    assert exponents(0.5, 1.2, 0.6) == (1.0, 0.6)
    assert exponents(2.0, 1.2, 0.6) == (1.2, 1.2)
    assert exponents(1.0, 1.2, 0.6) == pytest.approx((1.1, 0.9))


@pytest.mark.parametrize("rho, eta, eps", [(0.05, 0.6, 1.5), (0.2, 0.3, 1.9), (0.9, 0.9, 1.1)])
def test_chi_is_c1_at_rho(rho, eta, eps):
    chi_bar, varsigma = chi_coefficients(rho, eta, eps)
    inside = (chi_bar * math.sin(rho) + varsigma * rho**eps, chi_bar * math.cos(rho) + varsigma * eps * rho ** (eps - 1))
    outside = (rho**eta, eta * rho ** (eta - 1))
    assert inside == pytest.approx(outside, rel=C1_TOL)
    g = FixedTimeGains(1.0, 1.0, 1.5, eta, rho, eps)
    below, above = chi(rho * (1 - 1e-12), g), chi(rho, g)
    assert below.value == pytest.approx(above.value, rel=1e-9)
    assert below.d1 == pytest.approx(above.d1, rel=1e-9)


@pytest.mark.parametrize("s", [-3.0, -0.7, -0.03, 0.004, 0.3, 0.99, 1.5, 40.0])
def test_phi_derivatives_match_finite_differences(s):
    p = phi(s, GAINS)
    lo, hi = phi(s - FD_STEP, GAINS), phi(s + FD_STEP, GAINS)
    assert p.d1 == pytest.approx((hi.value - lo.value) / (2 * FD_STEP), rel=FD_TOL, abs=FD_TOL)
    assert p.d2 == pytest.approx((hi.d1 - lo.d1) / (2 * FD_STEP), rel=1e-4, abs=1e-4)


def test_phi_pieces_are_those_of_10():
    a, b = GAINS.alpha, GAINS.beta
    assert phi(2.0, GAINS).value == pytest.approx((a + b) * 2.0**1.2)
    assert phi(-0.5, GAINS).value == pytest.approx(-(a * 0.5 + b * 0.5**0.6))
    s = 0.01
    assert phi(s, GAINS).value == pytest.approx(a * s + b * (GAINS.chi_bar * math.sin(s) + GAINS.varsigma * s**1.5))


def test_phi_is_odd_and_finite_at_zero():
    assert phi(0.0, GAINS) == (0.0, pytest.approx(GAINS.alpha + GAINS.beta * GAINS.chi_bar), 0.0)
    for s in (1e-300, 1e-12, 0.2, 3.0):
        assert phi(-s, GAINS).value == -phi(s, GAINS).value
        assert all(math.isfinite(v) for v in phi(s, GAINS))


def test_reaching_law_pieces_of_24():
    g = ReachingGains(alpha=3.0, beta=2.0, mu=1.2, eta=0.6)
    assert reaching_law(4.0, g) == pytest.approx(-5.0 * 4.0**1.2)
    assert reaching_law(-0.25, g) == pytest.approx(3.0 * 0.25 + 2.0 * 0.25**0.6)
    assert reaching_law(0.0, g) == 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(mu=1.0), r"mu1 must be > 1, received 1\.0"),
        (dict(eta=1.2), r"eta1 must be in \(0, 1\), received 1\.2"),
        (dict(eps=2.0), r"eps1 must be in \(1, 2\), received 2\.0"),
        (dict(rho=0.0), r"rho1 must be in \(0, 1\)"),
        (dict(alpha=-1.0), r"alpha1 must be > 0"),
        (dict(beta=float("nan")), r"beta1 must be > 0, received nan"),
    ],
)
def test_gain_constraints_name_the_gain(kwargs, match):
    base = dict(alpha=1.0, beta=1.0, mu=1.2, eta=0.6, rho=0.05, eps=1.5, name="1")
    with pytest.raises(GainError, match=match):
        FixedTimeGains(**(base | kwargs))


def test_reaching_gain_constraints():
    with pytest.raises(ValueError, match="mu_bar must be > 1"):
        ReachingGains(1.0, 1.0, 0.9, 0.5)
