"""The cart-pendulum laws as pure math, checked against the plant's pure function (42).

Derivatives along the closed-loop vector field are taken by central differences with the
force held, which is exact up to O(DELTA^2): these tests check the derivation itself.
"""

import math
import random

import numpy as np
import pytest

from controllers import GainError, Reference, Shape
from controllers.fixed_time import PhiValue
from controllers.blocks import lqr_gain
from controllers.cart_pendulum import CartPendulumModel, LQRController, surface_terms
from controllers.cart_pendulum.params import cart_pendulum_law
from fmus.cart_pendulum.physics import CartPendulumParams, dynamics

DELTA = 1e-6  # central-difference step [s]
FD_RTOL = 1e-6  # relative error allowed for an O(DELTA^2) central difference
FD_ATOL = 1e-6

MODEL = CartPendulumModel()
PLANT = CartPendulumParams()
TRACKING = Reference(offset=0.2, shape=Shape.SINE, amplitude=0.3, period=5.0)
STEP = Reference(offset=-0.1, shape=Shape.SMOOTH_STEP, amplitude=0.8, period=2.0, start=1.0)
NO_RBF = {"nstsmc": {"rbf_on": False}, "smc": {}, "twisting": {}}
REFERENCE_PARAMS = {  # ref_target = 1: the derivation is checked on y* itself (shaping: tests/test_shaping.py)
    Reference(): {},
    TRACKING: dict(x_ref=0.2, ref_shape=int(Shape.SINE), ref_amplitude=0.3, ref_period=5.0, ref_target=1),
    STEP: dict(x_ref=-0.1, ref_shape=int(Shape.SMOOTH_STEP), ref_amplitude=0.8, ref_period=2.0, ref_start=1.0,
               ref_target=1),
}


def random_states(n, seed=0):
    rnd = random.Random(seed)
    return [(rnd.uniform(-3, 3), rnd.uniform(-2, 2), rnd.uniform(-1.2, 1.2), rnd.uniform(-3, 3)) for _ in range(n)]


def along_flow(fn, t, state, force):
    """d/dt fn(t, state) along the plant with the force held, by central differences."""
    rate = dynamics(t, state, force, PLANT)
    ahead = tuple(s + DELTA * r for s, r in zip(state, rate))
    behind = tuple(s - DELTA * r for s, r in zip(state, rate))
    return (fn(t + DELTA, ahead) - fn(t - DELTA, behind)) / (2 * DELTA)


def close(a, b):
    return abs(a - b) <= FD_ATOL + FD_RTOL * max(abs(a), abs(b))


@pytest.mark.parametrize("state", random_states(20))
def test_regular_form_removes_the_input(state):
    # (43)-(44): y'' = Fbar_1 tan(theta), whatever the force.
    x, v, theta, omega = state
    for force in (-50.0, 0.0, 80.0):
        dy = lambda t, s: s[1] + MODEL.k * s[3] / math.cos(s[2])
        fbar1 = MODEL.g + MODEL.k * omega**2 / math.cos(theta)
        assert close(along_flow(dy, 0.0, state, force), fbar1 * math.tan(theta))


@pytest.mark.parametrize("state", random_states(20, seed=1))
@pytest.mark.parametrize("reference", [Reference(), TRACKING], ids=["regulation", "tracking"])
def test_chain_of_derivatives(state, reference):
    law = cart_pendulum_law("nstsmc", rbf_on=False, **REFERENCE_PARAMS[reference])
    terms = lambda t, s: surface_terms(t, s, reference, MODEL, law.manifold)
    t0, force = 1.3, 7.0
    now = terms(t0, state)
    assert close(along_flow(lambda t, s: terms(t, s).y, t0, state, force), now.dxi + reference.derivatives(t0)[1])
    assert close(along_flow(lambda t, s: terms(t, s).xi, t0, state, force), now.dxi)
    assert close(along_flow(lambda t, s: terms(t, s).ups1, t0, state, force), now.dups1)


@pytest.mark.parametrize("state", random_states(30, seed=2))
@pytest.mark.parametrize("kind", ["nstsmc", "smc", "twisting"])
@pytest.mark.parametrize("reference", [TRACKING, STEP], ids=["sine", "smooth-step"])
def test_upsilon2_obeys_the_reaching_law_up_to_the_dropped_term(state, kind, reference):
    # Paper's form (52): Upsilon_2' - reaching = D theta'' exactly on the nominal model, D known.
    law = cart_pendulum_law(kind, **NO_RBF[kind], **REFERENCE_PARAMS[reference])
    assert law.reference == reference
    t0 = 1.7
    out = law.step(t0, state, 1e-3)
    ups2 = lambda t, s: law.sliding_variables(t, s)[2]
    rate = along_flow(ups2, t0, state, out.F)
    theta_dd = dynamics(t0, state, out.F, PLANT)[3]
    assert close(rate - out.reaching, out.residual_gain * theta_dd)


@pytest.mark.parametrize("state", random_states(20, seed=3))
@pytest.mark.parametrize("reference", [Reference(), TRACKING, STEP], ids=["regulation", "sine", "smooth-step"])
def test_upsilon1_leaves_the_regulation_loop_plus_the_feedforward_error(state, reference):
    # Module doc, (49'): xi'' = Fbar_1 (Upsilon_1 - varpi_1) + E exactly, E = (4l/3) omega^2 y*'' / (g cos theta):
    # on Upsilon_1 = 0 the error obeys xi'' = -Fbar_1 varpi_1 whatever the reference, up to E.
    x, v, theta, omega = state
    law = cart_pendulum_law("nstsmc", rbf_on=False)
    terms = lambda t, s: surface_terms(t, s, reference, MODEL, law.manifold)
    t0 = 1.7  # inside the smooth step, where every derivative of it is non-zero
    now = terms(t0, state)
    fbar1 = MODEL.g + MODEL.k * omega**2 / math.cos(theta)
    r2 = reference.derivatives(t0)[2]
    assert now.feedforward_error == pytest.approx(MODEL.k * omega**2 * r2 / (MODEL.g * math.cos(theta)), rel=1e-12, abs=0.0)
    ddxi = along_flow(lambda t, s: terms(t, s).dxi, t0, state, 7.0)
    assert close(ddxi, fbar1 * (now.ups1 - now.varpi) + now.feedforward_error)


def test_lqr_state_reference_is_a_motion_of_the_linearisation():
    # d/dt s* = A s* + B F* along the reference, and the linearised y = x + (4l/3) theta equals y*.
    lqr = cart_pendulum_law("lqr", **REFERENCE_PARAMS[TRACKING])
    a, b = LQRController.linearisation(MODEL)
    for t in (0.4, 1.9, 3.3):
        s, f = lqr.state_reference(t)
        ahead, behind = np.array(lqr.state_reference(t + DELTA)[0]), np.array(lqr.state_reference(t - DELTA)[0])
        np.testing.assert_allclose((ahead - behind) / (2 * DELTA), a @ np.array(s) + b[:, 0] * f, rtol=FD_RTOL, atol=FD_ATOL)
        assert s[0] + MODEL.k * s[2] == pytest.approx(TRACKING.derivatives(t)[0], rel=1e-14)
    assert cart_pendulum_law("lqr").state_reference(2.0) == ((0.0, 0.0, 0.0, 0.0), 0.0)  # regulation: F = -K s


def test_the_dropped_term_is_what_makes_the_exact_law_singular():
    # B = sec^2 + D vanishes on omega sin(theta) = -3/(8 l) (docs/paper.md); sec^2 never does.
    theta = 0.3
    omega = -3.0 / (8.0 * MODEL.l * math.sin(theta))
    terms = surface_terms(0.0, (0.0, 0.0, theta, omega), Reference(), MODEL, lambda s: PhiValue(s, 1.0, 0.0))
    assert terms.b + terms.d == pytest.approx(0.0, abs=1e-12)
    assert terms.b >= 1.0


@pytest.mark.parametrize("kind", ["nstsmc", "smc", "twisting"])
def test_law_is_finite_at_xi_zero_exactly(kind):
    law = cart_pendulum_law(kind)
    for state in [(0.0, 0.0, 0.0, 0.0), (0.0, 0.4, 0.0, -0.3 * 3 / (4 * MODEL.l)), (0.0, 2.0, 0.0, 0.0)]:
        out = law.step(0.0, state, 1e-3)
        assert out.terms.xi == 0.0
        assert math.isfinite(out.F) and math.isfinite(out.ups2)


def test_lqr_gain_matches_scipy():
    from scipy.linalg import solve_continuous_are

    a, b = LQRController.linearisation(MODEL)
    q, r = np.diag([10.0, 1.0, 100.0, 1.0]), np.array([[0.1]])
    p = solve_continuous_are(a, b, q, r)
    np.testing.assert_allclose(lqr_gain(a, b, q, r), np.linalg.solve(r, b.T @ p), rtol=1e-9)


def test_linearisation_matches_the_plant():
    a, b = LQRController.linearisation(MODEL)
    eps = 1e-7
    zero = (0.0, 0.0, 0.0, 0.0)
    for j in range(4):
        e = [0.0] * 4
        e[j] = eps
        col = (np.array(dynamics(0, tuple(e), 0.0, PLANT)) - np.array(dynamics(0, tuple(-x for x in e), 0.0, PLANT))) / (2 * eps)
        np.testing.assert_allclose(a[:, j], col, atol=1e-6)
    col = (np.array(dynamics(0, zero, eps, PLANT)) - np.array(dynamics(0, zero, -eps, PLANT))) / (2 * eps)
    np.testing.assert_allclose(b[:, 0], col, atol=1e-6)


def test_unknown_parameter_lists_the_valid_ones():
    with pytest.raises(GainError, match=r"unknown parameter 'alpha_1' for nstsmc \(did you mean 'alpha1'"):
        cart_pendulum_law("nstsmc", alpha_1=1.0)
    with pytest.raises(GainError, match=r"unknown controller kind 'pid'; expected one of nstsmc, smc, twisting, lqr"):
        cart_pendulum_law("pid")


def test_nominal_model_is_validated():
    with pytest.raises(GainError, match=r"m_nom must be > 0, received -0\.1"):
        CartPendulumModel(m=-0.1)
