"""Reference shaping (controllers.shaping): the y* on which the cart follows x*, checked by other routes.

- scipy's solve_bvp (not available inside the FMUs, which carry numpy only) solves the same
  two-point problem for the rod's zero dynamics: the two bounded solutions agree;
- in the small-amplitude limit y* is the linearised shaping: a sine's gain 1/(1 + a^2 Omega^2),
  a step's convolution of x* with exp(-|t|/a)/(2a);
- y*'s four derivatives are those of its values (finite differences);
- its zero dynamics, derived from psi and Fbar_1 (44), are the plant's rod row (42) at x'' = x*'';
- along y*, the rod angle the jet implies (y'' = Fbar_1 tan theta) and x = y - k artanh(sin theta)
  give back x*.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from controllers import GainError, Reference, Shape
from controllers.cart_pendulum import CartPendulumModel
from controllers.cart_pendulum.params import cart_pendulum_law
from controllers.reference import STEP_SMOOTHNESS, _step_coefficients
from controllers.shaping import ShapedReference, ZeroDynamics, shape_reference
from fmus.cart_pendulum.physics import CartPendulumParams, dynamics

MODEL = CartPendulumModel()
ZERO = MODEL.zero_dynamics()
PLANT = CartPendulumParams()
A = math.sqrt(MODEL.k / MODEL.g)  # [s], the zero dynamics' time constant
SINE = Reference(0.2, Shape.SINE, 0.3, 5.0, start=0.5)
STEP = Reference(-0.1, Shape.SMOOTH_STEP, 1.0, 3.0, start=1.0)
BVP_TOL = 1e-6  # [m]: y* from solve_bvp (tol 1e-8 on theta) against ours
RESIDUAL_TOL = 1e-8  # [rad/s^2]: zero-dynamics residual between the collocation points
FD_STEP, FD_RTOL, FD_ATOL = 1e-4, 1e-6, 1e-5  # central differences: O(FD_STEP^2) of the next derivatives
LINEAR_RTOL = 1e-3  # a 1 mm reference: the nonlinear terms are O(theta^2) ~ 1e-7 of it
CONVOLUTION_TOL = 1e-9  # [m] on a 1 mm step (y* - x* peaks at 2.3e-6 m): the Riemann sum, O(h^2/a^2) of it
CONSISTENCY_TOL = 1e-9  # [m]


def rod_angle(reference, shaped, t):
    """theta from the shaped jet: y'' = (g + k omega^2/cos theta) tan theta (44), y' = x' + k omega/cos theta (43)."""
    _, y1, y2, _, _ = shaped.derivatives(t)
    x1 = reference.derivatives(t)[1]
    theta = omega = 0.0
    for _ in range(100):  # a contraction: omega^2 k/g ~ 1e-3
        theta = math.atan(y2 / (MODEL.g + MODEL.k * omega**2 / math.cos(theta)))
        omega = (y1 - x1) * math.cos(theta) / MODEL.k
    return theta


def test_the_regular_form_gives_the_rods_row_of_the_plant():
    # Holding x'' = a (the force that does it, solved from the plant (42)), the plant's theta''
    # is the zero dynamics that shaping derives from psi and Fbar_1 (44).
    rng = np.random.default_rng(3)
    for theta, omega, a in zip(rng.uniform(-1.2, 1.2, 20), rng.uniform(-3, 3, 20), rng.uniform(-20, 20, 20)):
        state = (0.3, 0.1, theta, omega)
        x_dd = lambda force: dynamics(0.0, state, force, PLANT)[1]
        force = (a - x_dd(0.0)) / (x_dd(1.0) - x_dd(0.0))  # x'' is affine in F
        plant = dynamics(0.0, state, force, PLANT)[3]
        ours = ZERO.accel(np.float64(theta), np.float64(omega), 0.3, 0.1, np.float64(a))
        assert ours == pytest.approx(plant, rel=1e-10, abs=1e-10)
    assert ZERO.a2 == pytest.approx(MODEL.k / MODEL.g, rel=1e-15)


@pytest.mark.parametrize("reference", [SINE, STEP], ids=["sine", "smooth-step"])
def test_the_zero_dynamics_hold_between_the_collocation_points(reference):
    shaped = shape_reference(reference, ZERO)
    print(f"{reference.shape.name}: {shaped.points} points, max |theta*| = {shaped.tilt:.4f} rad, "
          f"residual {shaped.residual:.1e} rad/s^2")
    assert shaped.residual <= RESIDUAL_TOL
    assert 0.02 < shaped.tilt < 0.2  # the rod leans: this is not a trivial reference


def test_the_step_agrees_with_scipy_solve_bvp():
    shaped = shape_reference(STEP, ZERO)
    margin = 25 * A
    t = np.linspace(STEP.start - margin, STEP.start + STEP.period + margin, 4001)
    acc = lambda tt: np.array([STEP.derivatives(float(s))[2] for s in np.atleast_1d(tt)])

    def rhs(tt, u):
        return np.vstack([u[1], (MODEL.g * np.sin(u[0]) - acc(tt) * np.cos(u[0])) / MODEL.k])

    sol = solve_bvp(rhs, lambda ua, ub: np.array([ua[0], ub[0]]), t, np.zeros((2, t.size)), tol=1e-8, max_nodes=200000)
    assert sol.success
    probe = np.linspace(STEP.start - 1.0, STEP.start + STEP.period + 1.0, 301)
    y_bvp = np.array([STEP.derivatives(float(s))[0] for s in probe]) + MODEL.k * np.arctanh(np.sin(sol.sol(probe)[0]))
    y_ours = np.array([shaped.derivatives(float(s))[0] for s in probe])
    print(f"max |y*_ours - y*_solve_bvp| = {np.abs(y_ours - y_bvp).max():.1e} m")
    assert np.abs(y_ours - y_bvp).max() <= BVP_TOL


def test_a_small_sine_is_the_linearised_gain():
    omega = 2 * math.pi / SINE.period
    small = Reference(0.0, Shape.SINE, 1e-3, SINE.period)
    shaped = shape_reference(small, ZERO)
    t = np.linspace(0.01, SINE.period, 500)
    y = np.array([shaped.derivatives(float(s))[0] for s in t])
    assert np.abs(y).max() == pytest.approx(1e-3 / (1 + A**2 * omega**2), rel=LINEAR_RTOL)


def test_a_small_step_is_the_linearised_convolution():
    small = Reference(0.0, Shape.SMOOTH_STEP, 1e-3, STEP.period, start=STEP.start)
    shaped = shape_reference(small, ZERO)
    h = 1e-3
    n = int(30 * A / h)  # the kernel to e^-30: a truncation at 12 a would leave e^-12 of the step
    kernel = np.exp(-np.abs(h * np.arange(-n, n + 1)) / A)
    kernel /= kernel.sum()  # the discrete kernel's mass is 1, as the continuous one's
    t = np.arange(-8.0, 14.0, h)
    x = np.array([small.derivatives(float(s))[0] for s in t])
    y_linear = np.convolve(x, kernel, mode="valid")
    y = np.array([shaped.derivatives(float(s))[0] for s in t[n:-n]])
    print(f"max |y* - linearised y*| = {np.abs(y - y_linear).max():.1e} m on a 1 mm step")
    assert np.abs(y - y_linear).max() <= CONVOLUTION_TOL


@pytest.mark.parametrize("reference", [SINE, STEP], ids=["sine", "smooth-step"])
@pytest.mark.parametrize("t", [1.3, 2.6, 3.7])
def test_the_four_derivatives_are_those_of_the_values(reference, t):
    shaped = shape_reference(reference, ZERO)
    d, lo, hi = shaped.derivatives(t), shaped.derivatives(t - FD_STEP), shaped.derivatives(t + FD_STEP)
    for order in range(4):
        fd = (hi[order] - lo[order]) / (2 * FD_STEP)
        assert d[order + 1] == pytest.approx(fd, rel=FD_RTOL, abs=FD_ATOL)


@pytest.mark.parametrize("reference", [SINE, STEP], ids=["sine", "smooth-step"])
def test_the_cart_position_of_the_shaped_output_is_the_reference(reference):
    # x = y - k artanh(sin theta) with theta from the jet: the cart of the shaped motion is on x*.
    shaped = shape_reference(reference, ZERO)
    for t in np.linspace(reference.start + 0.05, reference.start + reference.period, 13):
        x = shaped.derivatives(float(t))[0] - MODEL.k * math.atanh(math.sin(rod_angle(reference, shaped, float(t))))
        assert x == pytest.approx(reference.derivatives(float(t))[0], abs=CONSISTENCY_TOL)


def test_the_law_shapes_by_default_and_tracks_y_itself_in_paper_mode():
    params = dict(ref_shape=int(Shape.SINE), ref_amplitude=0.3, ref_period=5.0)
    assert isinstance(cart_pendulum_law("nstsmc", **params).reference, ShapedReference)
    assert cart_pendulum_law("nstsmc", ref_target=1, **params).reference == Reference(0.0, Shape.SINE, 0.3, 5.0)
    assert cart_pendulum_law("lqr", x_ref=0.4).reference == Reference(0.4, period=10.0)  # a constant is its own y*
    # Its declared range (controllers/cart_pendulum/params.py), checked before the law is built.
    with pytest.raises(GainError, match=r"ref_target must be in \[0, 1\], received 2"):
        cart_pendulum_law("smc", ref_target=2)


def test_a_reference_that_asks_for_a_large_lean_is_refused_by_name():
    # 3 m in 1 s: the chord iteration diverges near a lean of 0.8 rad (1 m in 0.5 s still shapes: 0.51 rad).
    with pytest.raises(GainError, match=r"reference shaping found no bounded motion .* near max \|z\| = 0.8.*"
                                        r"received ref_amplitude = 3.0, ref_period = 1.0"):
        cart_pendulum_law("nstsmc", ref_shape=int(Shape.SMOOTH_STEP), ref_amplitude=3.0, ref_period=1.0)


# A centre, linear: the hanging load of a crane with rope length L held on x*, L z'' = -g z - x*'' and
# y = x + L z (psi = -L z), a^2 = -L/g < 0.
CRANE_L, CRANE_G = 0.8, 9.81
CENTRE = ZeroDynamics(psi=lambda z: -CRANE_L * z, accel=lambda z, dz, x, dx, ddx: -(CRANE_G * z + ddx) / CRANE_L,
                      a2=-CRANE_L / CRANE_G)


def test_a_centre_shapes_a_sine_by_its_periodic_solution():
    # Linear, so exact at any amplitude: y* = x*/(1 + a^2 Omega^2), a gain above 1 below resonance.
    omega = 2 * math.pi / SINE.period
    shaped = shape_reference(Reference(0.0, Shape.SINE, 0.3, SINE.period), CENTRE)
    t = np.linspace(0.01, 2 * SINE.period, 400)
    y = np.array([shaped.derivatives(float(s))[0] for s in t])
    gain = 1 / (1 + CENTRE.a2 * omega**2)
    assert gain > 1.0
    np.testing.assert_allclose(y, gain * 0.3 * np.sin(omega * t), rtol=0, atol=1e-12)


def test_a_centre_refuses_a_step_and_a_resonant_sine_by_name():
    with pytest.raises(GainError, match=r"the zero dynamics are a centre .* received ref_shape = 2"):
        ShapedReference(STEP, CENTRE)
    resonant = Reference(0.0, Shape.SINE, 0.1, 2 * math.pi * math.sqrt(CRANE_L / CRANE_G))
    with pytest.raises(GainError, match=r"the sine resonates with the zero dynamics .* expected another ref_period"):
        ShapedReference(resonant, CENTRE)


# The same load with a damper on its swing, c z' (c [m/s]): a damped centre. After the step the forward target's
# swing is the free response from the state the step leaves, exp(-sigma tau) (z cos(w tau) + (z' + sigma z)/w
# sin(w tau)), sigma = c/(2L), w^2 = g/L - sigma^2: it decays.
DAMPING = 0.4  # [m/s]
FREE_RESPONSE_TOL = 1e-10  # [rad]: the RK4 grid (D = sqrt(L/g)/256) over 15 s (measured 1.2e-12)


def test_a_damped_centres_step_target_is_the_free_response_after_it_and_decays():
    damped = ZeroDynamics(psi=CENTRE.psi, accel=lambda z, dz, x, dx, ddx: -(CRANE_G * z + DAMPING * dz + ddx) / CRANE_L,
                          a2=CENTRE.a2, jet=lambda z, dz, *x: (0.0,) * 5)  # the jet: not what this test reads
    step = Reference(0.0, Shape.SMOOTH_STEP, 1.0, 4.0, start=1.0)
    shaped = shape_reference(step, damped)
    end = step.start + step.period
    z0, dz0 = shaped.state(end)
    sigma = DAMPING / (2 * CRANE_L)
    w = math.sqrt(CRANE_G / CRANE_L - sigma**2)
    tau = np.linspace(0.0, 15.0, 301)[1:]
    free = np.exp(-sigma * tau) * (z0 * np.cos(w * tau) + (dz0 + sigma * z0) / w * np.sin(w * tau))
    ours = np.array([shaped.state(end + float(s))[0] for s in tau])
    print(f"damped centre: forward z* against the free response over 15 s: {np.max(np.abs(ours - free)):.1e} rad")
    assert abs(z0) > 0.05  # the step left a swing
    assert np.max(np.abs(ours - free)) < FREE_RESPONSE_TOL
    amplitude = math.hypot(z0, (dz0 + sigma * z0) / w)
    assert np.max(np.abs(ours[-20:])) < 0.05 * amplitude  # ... which decays: exp(-sigma 14 s) = 0.03 of it



def test_zero_dynamics_without_a_linear_part_are_refused_by_name():

    with pytest.raises(GainError, match=r"a\^2 of the zero dynamics must be finite and != 0, received inf"):
        ShapedReference(SINE, ZeroDynamics(ZERO.psi, ZERO.accel, math.inf))


def test_the_smooth_step_is_c6():
    p = np.polynomial.Polynomial(_step_coefficients(STEP_SMOOTHNESS))
    assert p(0.0) == 0.0 and p(1.0) == pytest.approx(1.0, abs=1e-12)
    for order in range(1, STEP_SMOOTHNESS + 1):
        assert p.deriv(order)(0.0) == 0.0
        assert p.deriv(order)(1.0) == pytest.approx(0.0, abs=1e-6 * math.perm(13, order))
    assert abs(p.deriv(STEP_SMOOTHNESS + 1)(0.0)) > 1.0  # and no smoother: the degree is the least
    # The C4 step (the quadcopter's start-up ramp) is the degree-9 one it was.
    assert _step_coefficients(4)[5:] == (126.0, -420.0, 540.0, -315.0, 70.0)
