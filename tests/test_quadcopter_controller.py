"""The quadcopter flight laws as pure math, checked against the plant's pure function (53).

Derivatives along the closed-loop vector field are central differences with the rotor
speeds held, exact up to O(DELTA^2): these tests check the derivation itself, channel by
channel, including exactly what each law leaves out (controllers/quadcopter/).
"""

import math
import random

import numpy as np
import pytest

from controllers import GainError
from controllers.errors import ControllerError
from controllers.fixed_time import reaching_law
from controllers.fractional import GrunwaldLetnikov, gl_coefficients
from controllers.quadcopter import (ENVELOPE, FlightReference, FlightShape, QuadcopterModel, RotorLimits,
                                    inverse_mixing, mixing, soft_clamp, tilt_jet)
from controllers.quadcopter.params import parameters, quadcopter_law
from fmus.quadcopter import physics as plant
from fmus.quadcopter.physics import QuadcopterParams, dynamics

DELTA = 1e-6  # central-difference step [s]
FD_RTOL = 1e-6  # relative error allowed for an O(DELTA^2) central difference (measured worst: 7e-8)
FD_ATOL = 1e-6
MIXING_RTOL = 1e-12  # inverse mixing: exact up to round-off
GL_RTOL = 2e-3  # Grunwald-Letnikov vs Gamma formula at h = 1e-3: first order in h (measured <= 1.3e-3)

PLANT = QuadcopterParams()
H = 1e-3
FIGURE_EIGHT = dict(ref_shape=int(FlightShape.FIGURE_EIGHT), ref_radius=0.8, ref_period=8.0, ref_yaw=0.3)


def random_states(n, seed, tilt=0.6):
    """States around a flight: metres off the path, up to ``tilt`` rad of roll and pitch."""
    rnd = random.Random(seed)
    return [tuple([rnd.uniform(-1, 1) for _ in range(3)] + [rnd.uniform(-1, 1) for _ in range(3)]
                  + [rnd.uniform(-tilt, tilt) for _ in range(2)] + [rnd.uniform(-math.pi, math.pi)]
                  + [rnd.uniform(-1, 1) for _ in range(3)]) for _ in range(n)]


def close(a, b):
    return abs(a - b) <= FD_ATOL + FD_RTOL * max(abs(a), abs(b))


def along_flow(fn, t, state, w, params=PLANT):
    """d/dt fn(t, state) along the plant with the rotor speeds w held, by central differences."""
    rate = dynamics(t, state, w, params)
    ahead = tuple(s + DELTA * r for s, r in zip(state, rate))
    behind = tuple(s - DELTA * r for s, r in zip(state, rate))
    return (fn(t + DELTA, ahead) - fn(t - DELTA, behind)) / (2 * DELTA)


# -- rotor convention -------------------------------------------------------------------


def test_inverse_mixing_is_the_exact_inverse_of_the_plants_mixing():
    rnd = random.Random(3)
    for _ in range(100):
        w = tuple(rnd.uniform(0.0, 600.0) for _ in range(4))
        U = plant.mixing(*w)
        assert mixing(w) == U
        squares = inverse_mixing(U)
        assert squares == pytest.approx(tuple(wi * wi for wi in w), rel=MIXING_RTOL, abs=MIXING_RTOL * max(U))
        assert squares == pytest.approx(plant.inverse_mixing(*U), rel=MIXING_RTOL)


def test_model_constants_follow_the_plants_convention():
    model = QuadcopterModel(m=0.7, Ix=7e-3, Iy=8e-3, Iz=1.3e-2, b=3e-5, l=0.25, d=8e-7, Jr=6e-5, g=9.8)
    params = QuadcopterParams(m=0.7, Ix=7e-3, Iy=8e-3, Iz=1.3e-2, b=3e-5, l=0.25, d=8e-7, Jr=6e-5, g=9.8)
    names = ("Jx1", "Jx2", "Jx3", "Jy1", "Jy2", "Jy3", "Jz2", "Jz3")
    assert model.J == pytest.approx(tuple(getattr(params, n) for n in names), rel=1e-15)
    assert model.bm == params.bm


def test_rotor_limits_clip_and_count():
    limits = RotorLimits(w_min=100.0, w_max=300.0)
    w, n = limits.speeds(plant.mixing(50.0, 200.0, 350.0, 250.0))
    assert w == pytest.approx((100.0, 200.0, 300.0, 250.0)) and n == 2
    w, n = limits.speeds(plant.mixing(150.0, 200.0, 250.0, 290.0))
    assert w == pytest.approx((150.0, 200.0, 250.0, 290.0), rel=1e-12) and n == 0
    w, n = limits.speeds((1e5, 0.0, 0.0, 1.2e5))  # asks for w1^2 = w3^2 < 0
    assert w == pytest.approx((100.0, math.sqrt(5.5e4), 100.0, math.sqrt(5.5e4))) and n == 2
    with pytest.raises(GainError, match=r"w_max must be > w_min = 300.0, received 200.0"):
        RotorLimits(300.0, 200.0)


# -- reference, clamp, virtual inputs ------------------------------------------------------


@pytest.mark.parametrize("shape", list(FlightShape))
def test_reference_starts_at_rest_and_has_exact_derivatives(shape):
    ref = FlightReference(shape=shape, height=1.5, radius=0.8, period=6.0, climb=0.2, yaw=0.7, ramp=2.0)
    assert ref.sample(0.0) == ((0.0,) * 5,) * 4
    for t in (0.7, 1.9, 2.5, 7.3):
        now, lo, hi = ref.sample(t), ref.sample(t - 1e-5), ref.sample(t + 1e-5)
        for axis in range(4):
            for order in range(4):
                fd = (hi[axis][order] - lo[axis][order]) / 2e-5
                assert now[axis][order + 1] == pytest.approx(fd, rel=1e-6, abs=1e-6)


def test_reference_shapes_after_the_ramp():
    t, w = 5.0, 2 * math.pi / 6.0
    circle = FlightReference(FlightShape.CIRCLE, 1.5, 0.8, 6.0, 0.2, 0.7, 2.0).sample(t)
    assert (circle.x[0], circle.y[0], circle.z[0], circle.psi[0]) == pytest.approx(
        (0.8 * math.sin(w * t), 0.8 * (1 - math.cos(w * t)), 1.5, 0.7))
    helix = FlightReference(FlightShape.HELIX, 1.5, 0.8, 6.0, 0.2, 0.7, 2.0).sample(t)
    assert helix.z[:2] == pytest.approx((1.5 + 0.2 * t, 0.2)) and helix.x == circle.x
    eight = FlightReference(FlightShape.FIGURE_EIGHT, 1.5, 0.8, 6.0, 0.2, 0.7, 2.0).sample(t)
    assert (eight.x[0], eight.y[0]) == pytest.approx((0.8 * math.sin(w * t), 0.4 * math.sin(2 * w * t)))
    hover = FlightReference(FlightShape.HOVER, 1.5, 0.8, 6.0, 0.2, 0.7, 2.0).sample(t)
    assert hover == ((0.0,) * 5, (0.0,) * 5, (1.5, 0.0, 0.0, 0.0, 0.0), (0.7, 0.0, 0.0, 0.0, 0.0))


def test_soft_clamp_is_c2_bounded_and_identity_inside():
    a_max = 4.0
    assert soft_clamp(1.3, a_max) == (1.3, 1.0, 0.0)
    below, above = soft_clamp(2.0, a_max), soft_clamp(2.0 + 1e-9, a_max)
    assert above == pytest.approx(below, abs=1e-8)
    for a in (-30.0, -2.5, 2.2, 3.9, 100.0):
        s, lo, hi = soft_clamp(a, a_max), soft_clamp(a - 1e-6, a_max), soft_clamp(a + 1e-6, a_max)
        assert abs(s.value) <= a_max and s.value * a > 0  # = a_max once tanh rounds to 1
        assert s.d1 == pytest.approx((hi.value - lo.value) / 2e-6, rel=1e-6, abs=1e-9)
        assert s.d2 == pytest.approx((hi.d1 - lo.d1) / 2e-6, rel=1e-5, abs=1e-8)


@pytest.mark.parametrize("state", random_states(20, seed=4, tilt=1.2))
def test_tilt_jet_is_lx_over_lz_and_its_derivatives(state):
    # Angular accelerations from the plant; psi'' of the jet is the plant's too.
    w = (230.0, 210.0, 250.0, 190.0)
    rate = dynamics(0.0, state, w, PLANT)
    phi, theta = state[6:8]
    jet = lambda s: tilt_jet(*s[6:], rate[11])
    now = jet(state)
    assert now.lv == pytest.approx(rate[3] / (rate[5] + PLANT.g), rel=1e-12)  # x'' / (z'' + g) of (53)
    assert now.lr == pytest.approx(rate[4] / (rate[5] + PLANT.g), rel=1e-12)
    assert close(along_flow(lambda t, s: jet(s).lv, 0.0, state, w), now.dlv)
    assert close(along_flow(lambda t, s: jet(s).lr, 0.0, state, w), now.dlr)
    j00, j01, j10, j11 = now.jacobian
    assert close(along_flow(lambda t, s: jet(s).dlv, 0.0, state, w), j00 * rate[10] + j01 * rate[9] + now.rest_v)
    assert close(along_flow(lambda t, s: jet(s).dlr, 0.0, state, w), j10 * rate[10] + j11 * rate[9] + now.rest_r)
    # The 2 x 2 system the x and y laws solve is never singular: det = -sec^2(phi) sec^3(theta).
    assert j00 * j11 - j01 * j10 == pytest.approx(-1.0 / (math.cos(phi) ** 2 * math.cos(theta) ** 3), rel=1e-12)


# -- the derivation, channel by channel ----------------------------------------------------


def derivation_law(reference):
    # a_max = 3 (the least the default helix allows) so that many states reach the clamp's
    # nonlinear zone; w_max high so that only feasibility (w_i^2 >= 0) limits the states.
    return quadcopter_law("nstsmc", rbf_on=False, a_max=3.0, w_max=1e4, **reference)


def feasible_states(reference, n, t0):
    """The first n random states whose demanded inputs need no rotor limit (the plant can realise them)."""
    law = derivation_law(reference)
    return [s for s in random_states(4 * n, seed=5) if law.step(t0, s, H).n_limited == 0][:n]


def outermost(law):
    """(Upsilon_z, Upsilon_psi, Upsilon_2x, Upsilon_2y) as functions of (t, state); no side effects."""
    def fn(t, s):
        _, dz, dpsi, hor = law.demands(t, s, H)
        return dz.sliding, dpsi.sliding, hor.terms[0].ups2, hor.terms[1].ups2
    return fn


T0 = 2.1  # inside the ramp: the reference's every derivative is non-zero
CASES = [(ref, s) for ref in ({}, FIGURE_EIGHT) for s in feasible_states(ref, 25, T0)]


@pytest.mark.parametrize("reference, state", CASES, ids=[f"{'eight' if r else 'helix'}-{i % 25}"
                                                         for i, (r, _) in enumerate(CASES)])
def test_each_sliding_variable_obeys_its_reaching_law_up_to_what_the_law_leaves_out(reference, state):
    # z, psi: nothing left out on the nominal model. x, y: residual_gain * delta with
    # delta = x'' - (g + z*'') L_v = x'' (z'' - z*'') / (z'' + g), from the plant alone.
    law = derivation_law(reference)
    law._omega_bar = 5.0  # a previous sample's value: the fixed point must still converge
    out = law.step(T0, state, H)
    assert out.n_limited == 0
    rate = dynamics(T0, state, out.w, PLANT)
    fn = outermost(law)
    fd = [along_flow(lambda t, s, i=i: fn(t, s)[i], T0, state, out.w) for i in range(4)]
    ref, dz, dpsi, hor = law.demands(T0, state, H)
    tx, ty = hor.terms
    scale = (rate[5] - ref.z[2]) / (rate[5] + PLANT.g)
    expected = (
        reaching_law(dz.sliding, law.vertical.reaching),
        reaching_law(dpsi.sliding, law.yaw.reaching),
        reaching_law(tx.ups2, law.horizontal.x.reaching) + tx.residual_gain * rate[3] * scale,
        reaching_law(ty.ups2, law.horizontal.y.reaching) + ty.residual_gain * rate[4] * scale,
    )
    for channel, got, want in zip(("z", "psi", "x", "y"), fd, expected):
        assert close(got, want), f"{channel}: d/dt sliding = {got!r}, reaching law + left out = {want!r}"


def test_the_derivation_test_covers_the_clamp():
    # Some of its states ask for more than a_max/2 = 1.5 m/s^2, where S' < 1 and S'' != 0.
    demands = [abs(t.accel) for ref, s in CASES for t in derivation_law(ref).demands(T0, s, H)[3].terms]
    assert sum(a > 1.5 for a in demands) >= 10 and sum(a <= 1.5 for a in demands) >= 10


def test_omega_bar_fixed_point_gives_self_consistent_rotor_speeds():
    law = quadcopter_law("nstsmc", rbf_on=False)
    ref = law.reference.sample(1.0)
    state = (ref.x[0] + 0.02, ref.y[0] - 0.03, ref.z[0] + 0.01, ref.x[1], ref.y[1], ref.z[1] - 0.02,
             0.05, -0.04, ref.psi[0], 0.3, -0.4, 0.2)
    out = law.step(1.0, state, H)
    assert out.n_limited == 0
    w = out.w
    rate = dynamics(1.0, state, w, PLANT)
    # theta'' of the plant with these speeds is what the law asked for (no Omega_bar lag).
    hor = law.demands(1.0, state, H)[3]
    assert rate[10] == pytest.approx(hor.theta_dd, rel=1e-12, abs=1e-12)
    assert rate[9] == pytest.approx(hor.phi_dd, rel=1e-12, abs=1e-12)


def test_outside_the_envelope_the_law_refuses():
    law = quadcopter_law("nstsmc")
    state = [0.0] * 12
    state[7] = ENVELOPE + 1e-3
    with pytest.raises(ControllerError, match="outside the flight envelope"):
        law.step(0.0, tuple(state), H)


def test_hover_at_the_start_on_the_nominal_model():
    law = quadcopter_law("nstsmc")
    out = law.step(0.0, (0.0,) * 12, H)
    assert out.w == pytest.approx((PLANT.hover_speed,) * 4, rel=1e-12)
    assert out.n_limited == 0 and out.U[1:] == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)


# -- parameters ------------------------------------------------------------------------------


@pytest.mark.parametrize("kind, name, value, message", [
    ("nstsmc", "alpha_z", -1.0, r"alpha_z must be > 0, received -1.0"),
    ("nstsmc", "eta_x2", 1.5, r"eta_x2 must be in \(0, 1\), received 1.5"),
    ("nstsmc", "mu_bar_y", 0.5, r"mu_bar_y must be > 1, received 0.5"),
    ("nstsmc", "rbf_span_rate", 0.0, r"rbf_span_rate must be > 0, received 0.0"),
    ("nstsmc", "m_nom", 0.0, r"m_nom must be > 0, received 0.0"),
    ("nstsmc", "a_max", 0.5, r"a_max must be >= 2 max\|x\*''\|"),
    ("nstsmc", "ref_ramp", 0.1, r"ref_ramp must be long enough that g \+ z\*'' >= g/2"),
    ("fosmc", "lambda_theta", 0.0, r"lambda_theta must be > 0, received 0.0"),
    ("fosmc", "fo_alpha", 1.0, r"fo_alpha must be in \(0, 1\), received 1.0"),
    ("fosmc", "fo_memory", 0, r"fo_memory must be >= 1, received 0"),
    ("fosmc", "w_min", -1.0, r"w_min must be >= 0, received -1.0"),
])
def test_bad_values_are_named(kind, name, value, message):
    with pytest.raises(GainError, match=message):
        quadcopter_law(kind, **{name: value})


def test_unknown_parameter_suggests_the_closest():
    with pytest.raises(GainError, match=r"unknown parameter 'alpha_zz' for nstsmc \(did you mean 'alpha_z'"):
        quadcopter_law("nstsmc", alpha_zz=1.0)


def test_every_parameter_has_a_unit_and_a_description():
    for kind in ("nstsmc", "fosmc"):
        for name, par in parameters(kind).items():
            assert par.description, name
            assert par.unit or isinstance(par.default, bool), name


# -- Grunwald-Letnikov -----------------------------------------------------------------------


@pytest.mark.parametrize("order", [-0.3, 0.5, 0.7, 1.0, 2.0])
def test_gl_recursion_is_minus_one_to_the_j_binomial(order):
    c = gl_coefficients(order, 8)
    exact = [(-1) ** j * math.prod(order - i for i in range(j)) / math.factorial(j) for j in range(8)]
    assert c == pytest.approx(exact, rel=1e-14, abs=1e-15)


@pytest.mark.parametrize("alpha", [0.3, 0.7])
@pytest.mark.parametrize("k", [1, 2, 3])
def test_gl_matches_the_fractional_derivative_of_a_power(alpha, k):
    # Orders alpha - 1 (the FOSMC surface) and alpha (its derivative) of t^k on [0, 1].
    gl = GrunwaldLetnikov((alpha - 1.0, alpha), memory=1001)
    for i in range(1001):
        got = gl.step((i * H) ** k, H)
    for order, value in zip((alpha - 1.0, alpha), got):
        exact = math.gamma(k + 1) / math.gamma(k + 1 - order)  # times t^(k - order) at t = 1
        assert value == pytest.approx(exact, rel=GL_RTOL)


def test_gl_memory_is_a_sliding_window_and_needs_a_constant_step():
    short, full = GrunwaldLetnikov((0.5,), 10), GrunwaldLetnikov((0.5,), 100)
    values = np.sin(np.arange(50) * 0.1)
    for v in values:
        a, = short.step(v, 0.1)
        b, = full.step(v, 0.1)
    window = values[::-1][:10]
    assert a == pytest.approx(float(gl_coefficients(0.5, 10) @ window) * 0.1**-0.5, rel=1e-14)
    assert a != b
    with pytest.raises(ControllerError, match=r"constant step: expected 0.1 s, received 0.2 s"):
        short.step(0.0, 0.2)


def test_fosmc_memory_starts_empty_in_a_new_law():
    law, fresh = quadcopter_law("fosmc"), quadcopter_law("fosmc")
    state = (0.05, -0.02, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    first = law.step(0.0, state, H)
    for k in range(1, 20):
        later = law.step(k * H, state, H)
    assert later.w != first.w  # the memory moved on
    assert fresh.step(0.0, state, H) == first
