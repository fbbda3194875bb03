"""Fixed-time study (settling times, bounds (25), (28)) against analytic values and each other."""

import math

import numpy as np
import pytest
from scipy.special import gamma

from controllers import ControllerError, FixedTimeGains, GainError, ReachingGains
from controllers.settling import (
    DEFAULT_BAND,
    ScalarLaw,
    corrected_bound,
    critical_band,
    least_upper_bound,
    plot_sweeps,
    printed_bound_25,
    printed_bound_28,
    scalar_law,
    settling_sweep,
    simulated_time_to_band,
    time_to_band,
    two_power_closed_form,
    two_power_law,
)

QUAD_TOL = 1e-10  # quadrature vs closed forms (asked 1e-12 per piece; measured ~1e-15)
CLOSED_FORM_TOL = 1e-8  # numeric least upper bound vs the Beta-function formula
SIM_VS_QUAD_TOL = 1e-7  # DOP853 at rtol 1e-10; the kinks at |s| = 1, rho cost up to 2.3e-8 (measured)
EXP_TAIL_TOL = 1e-4  # decade time in the rho band vs ln(10)/slope: higher order O(band^(eps-1))
SATURATION_FRACTION = 0.03  # last decade's spread / least upper bound; s^(1-mu) tail gives 0.022 at mu = 1.2

# The project's default NSTSMC gains (controllers/cart_pendulum/params.py): manifold and reaching law.
MANIFOLD = FixedTimeGains(alpha=0.3, beta=0.3, mu=1.2, eta=0.6, rho=0.05, eps=1.5, name="1")
REACHING = ReachingGains(alpha=3.0, beta=3.0, mu=1.2, eta=0.6)


def linear(a: float) -> ScalarLaw:
    return ScalarLaw(rate=lambda s: a * s, order_at_zero=1.0, order_at_infinity=1.0, name="linear")


def power(a: float, p: float) -> ScalarLaw:
    return ScalarLaw(rate=lambda s: a * s**p, order_at_zero=p, order_at_infinity=p, name="power")


@pytest.mark.parametrize("a, s0, band", [(1.0, 2.0, 1.0), (0.3, 1e6, 1e-3), (7.0, 1e-2, 1e-9)])
def test_linear_law_time_is_log_ratio(a, s0, band):
    expected = math.log(s0 / band) / a
    law = linear(a)
    assert time_to_band(law, s0, band) == pytest.approx(expected, rel=QUAD_TOL)
    assert simulated_time_to_band(law, s0, band) == pytest.approx(expected, rel=SIM_VS_QUAD_TOL)


def test_linear_law_reaches_neither_zero_nor_has_a_bound():
    law = linear(2.0)
    assert time_to_band(law, 1.0, 0.0) == math.inf
    assert least_upper_bound(law, 1e-3) == math.inf


@pytest.mark.parametrize("a, p", [(2.0, 0.5), (0.7, 1.5), (3.0, 2.5)])
def test_single_power_law_closed_form(a, p):
    law, s0, band = power(a, p), 1e4, 1e-2
    expected = (s0 ** (1 - p) - band ** (1 - p)) / (a * (1 - p))
    assert time_to_band(law, s0, band) == pytest.approx(expected, rel=QUAD_TOL)
    assert simulated_time_to_band(law, s0, band) == pytest.approx(expected, rel=SIM_VS_QUAD_TOL)
    if p < 1:
        assert time_to_band(law, s0, 0.0) == pytest.approx(s0 ** (1 - p) / (a * (1 - p)), rel=QUAD_TOL)
    else:
        assert least_upper_bound(law, band) == pytest.approx(band ** (1 - p) / (a * (p - 1)), rel=QUAD_TOL)


@pytest.mark.parametrize(
    "a, b, p, q",
    [(1.0, 1.0, 0.5, 2.0), (3.0, 3.0, 0.6, 1.2), (0.3, 7.0, 0.2, 1.05), (1e-3, 1e3, 0.9, 3.0), (5.0, 0.01, 0.0, 1.5)],
)
def test_two_power_least_upper_bound_matches_closed_form(a, b, p, q):
    numeric = least_upper_bound(two_power_law(a, b, p, q), 0.0)
    closed = two_power_closed_form(a, b, p, q)
    assert numeric == pytest.approx(closed, rel=CLOSED_FORM_TOL)
    m = (1 - p) / (q - p)  # the Gamma form of the docstring
    assert closed == pytest.approx(gamma(m) * gamma(1 - m) / ((q - p) * a ** (1 - m) * b**m), rel=1e-13)


def test_two_power_closed_form_known_value():
    # p = 0, q = 2: int_0^inf dz / (a + b z^2) = pi / (2 sqrt(ab))
    assert two_power_closed_form(2.0, 8.0, 0.0, 2.0) == pytest.approx(math.pi / 8.0, rel=1e-14)


@pytest.mark.parametrize("g", [REACHING, ReachingGains(1.0, 3.0, 1.2, 0.6), ReachingGains(4.0, 0.5, 1.7, 0.3)])
def test_reaching_law_least_upper_bound_is_corrected_25(g):
    assert least_upper_bound(scalar_law(g), 0.0) == pytest.approx(corrected_bound(g), rel=QUAD_TOL)


def test_printed_25_is_corrected_for_equal_gains_and_too_small_for_beta_above_alpha():
    assert printed_bound_25(REACHING) == pytest.approx(corrected_bound(REACHING), rel=1e-15)
    g = ReachingGains(1.0, 3.0, 1.2, 0.6)
    law = scalar_law(g)
    # 1/(4 * 0.2) + ln(4/3)/(3 * 0.4) as printed; the true sup is ln(4/3)/(1 * 0.4) in the second term
    assert printed_bound_25(g) == pytest.approx(1.25 + math.log(4 / 3) / 1.2, rel=1e-15)
    assert printed_bound_25(g) < least_upper_bound(law, 0.0)
    band = critical_band(law, printed_bound_25(g))
    assert band > 0.0
    assert least_upper_bound(law, band) == pytest.approx(printed_bound_25(g), rel=1e-9)


def test_printed_bounds_for_the_manifold_defaults():
    # (25): 1/(0.6 * 0.2) + ln 2 / (0.3 * 0.4); (28): alpha` = beta` = 0.3 sqrt 2, mu` = 1.1, eta` = 0.8
    assert printed_bound_25(MANIFOLD) == pytest.approx(1 / 0.12 + math.log(2) / 0.12, rel=1e-15)
    a = 0.3 * math.sqrt(2)
    assert printed_bound_28(MANIFOLD) == pytest.approx(1 / (2 * a * 0.1) + math.log(2) / (a * 0.2), rel=1e-15)


def test_manifold_above_rho_is_the_two_piece_integral():
    a, b, mu, eta, rho = MANIFOLD.alpha, MANIFOLD.beta, MANIFOLD.mu, MANIFOLD.eta, MANIFOLD.rho
    expected = 1 / ((a + b) * (mu - 1)) + math.log((a + b) / (a * rho ** (1 - eta) + b)) / (a * (1 - eta))
    lub_rho = least_upper_bound(scalar_law(MANIFOLD), rho)
    assert lub_rho == pytest.approx(expected, rel=QUAD_TOL)
    assert lub_rho < corrected_bound(MANIFOLD)


def test_manifold_converges_only_exponentially_inside_rho():
    law = scalar_law(MANIFOLD)
    assert time_to_band(law, 1.0, 0.0) == math.inf
    slope = MANIFOLD.alpha + MANIFOLD.beta * MANIFOLD.chi_bar  # phi'(0)
    decade = time_to_band(law, 1e-10, 1e-11)
    assert decade == pytest.approx(math.log(10) / slope, rel=EXP_TAIL_TOL)


def test_printed_25_fails_for_the_manifold_below_a_band_of_about_1e_3():
    law = scalar_law(MANIFOLD)
    bound = printed_bound_25(MANIFOLD)
    band = critical_band(law, bound)
    assert band == pytest.approx(1.1739e-3, rel=1e-4)
    assert least_upper_bound(law, band) == pytest.approx(bound, rel=1e-9)
    assert least_upper_bound(law, DEFAULT_BAND) > bound
    assert critical_band(scalar_law(REACHING), corrected_bound(REACHING)) == 0.0


@pytest.mark.parametrize("g", [MANIFOLD, REACHING])
@pytest.mark.parametrize("band", [DEFAULT_BAND, 1e-6])
def test_simulation_agrees_with_quadrature(g, band):
    law = scalar_law(g)
    for s0 in (2e-2, 0.049, 0.3, 1.0, 1.7, 1e3, 1e6):
        assert simulated_time_to_band(law, s0, band) == pytest.approx(time_to_band(law, s0, band), rel=SIM_VS_QUAD_TOL)


@pytest.fixture(scope="module")
def default_sweeps():
    return [settling_sweep(MANIFOLD), settling_sweep(REACHING)]


def test_default_sweeps_stay_below_the_least_upper_bound_and_saturate(default_sweeps):
    for g, sw in zip((MANIFOLD, REACHING), default_sweeps):
        lub = sw.bounds[f"least upper bound, band {DEFAULT_BAND:g}"]
        assert math.log10(sw.s0[-1] / sw.s0[0]) >= 6
        assert np.all(sw.t_quad <= lub) and np.all(sw.t_sim <= lub)
        assert np.all(np.diff(sw.t_quad) > 0) and np.all(np.diff(sw.t_sim) > 0)
        np.testing.assert_allclose(sw.t_sim, sw.t_quad, rtol=SIM_VS_QUAD_TOL)
        last_decade = sw.t_quad[sw.s0 >= sw.s0[-1] / 10]
        assert (last_decade[-1] - last_decade[0]) / lub < SATURATION_FRACTION
        # what is left to the sup is the far tail int_s0^inf ds / ((alpha+beta) s^mu)
        tail = sw.s0[-1] ** (1 - g.mu) / ((g.alpha + g.beta) * (g.mu - 1))
        assert lub - sw.t_quad[-1] == pytest.approx(tail, rel=1e-8)


def test_plot_writes_a_png(default_sweeps, tmp_path):
    pytest.importorskip("matplotlib", reason="plot_sweeps needs matplotlib (not yet in pyproject.toml)")
    out = plot_sweeps(default_sweeps, tmp_path / "settling.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_invalid_arguments_are_rejected():
    law = scalar_law(REACHING)
    with pytest.raises(GainError, match="band"):
        time_to_band(law, 1.0, -1e-3)
    with pytest.raises(GainError, match="band"):
        simulated_time_to_band(law, 1.0, 0.0)
    with pytest.raises(GainError, match="q"):
        two_power_law(1.0, 1.0, 0.5, 0.9)
    with pytest.raises(ControllerError, match="t_max"):
        simulated_time_to_band(law, 1e3, 1e-3, t_max=0.1)
