"""A reference that arrives as an FMU input (controllers.causal_shaping.InputShapedReference, ref_shape = 3).

Pure (no FMU): on the linearisation the cart runs off a sine by the closed form
|F (1 - a^4 s^4) - 1| A; the jet is the filter's closed form on a sine, to the share of the
kinks an x* linear between samples has (which order 8, or T = 5 samples, leaves dominant); a
ramp passes exactly once started (an offset of 100 m costs no digits), a parabola to the hold's
h^2 x*''/8; y* up to t does not depend on x* after t; a sine already moving at the first sample
is taken up without a pulse, a jump passes as one; refusals name the value. Through the FMUs
(orchestrate: a Signal FMU's sine into the controller's ref_input): the NSTSMC's and the LQR's
cart run off the sine by the linearised prediction, within what each law leaves with preview;
a reset reruns bit for bit; a non-finite input discards the step. The benchmark-marked study
prints the input route against the previewed parameter route and the unshaped paper mode
(docs/cart-pendulum-law.md, section 7).
"""

import math
import tomllib

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from controllers import GainError, Reference, Shape
from controllers.cart_pendulum import CartPendulumModel
from controllers.causal_shaping import (DEFAULT_INPUT_TAU, INPUT_ORDER, InputShapedReference, _lower_gamma,
                                        input_error_amplitude, input_filter)
from orchestrator.engine.simulator import Simulator
from orchestrator.system.builtin import builtin_file
from orchestrator.system.loader import load_system

MODEL = CartPendulumModel()
A2 = MODEL.k / MODEL.g  # [s^2]
H = 1e-3  # [s] the samples' spacing, the project's step
AMPLITUDE, PERIOD = 0.3, 5.0  # [m], [s]: the sine of issue 25
OMEGA = 2.0 * math.pi / PERIOD  # [rad/s]
PERIODIC_FROM = 5.0  # [s]: the start has decayed (as exp(-t / T) times a polynomial of degree 11) long before
# x* linear between samples: its interpolation error is h^2 Omega^2 / 8 = 2e-7 of A, and the
# kinks it puts at the samples reach y*'' at 4e-7 of its peak (T = 10 ms): 3e-5 of the cart's 1.8 mm error.
LINEAR_RTOL = 5e-4
# The jet against the filter's closed form on the sine, per derivative, relative to its peak: the
# interpolation error (2e-7) for y*..y*''; the kinks at the samples for y*''' (6.5e-5) and y*''''
# (1.4e-2 at T = 10 ms; the module docstring's reason for n = 12), measured, with a margin of 2 to 3.
JET_RTOL = (1e-6, 1e-6, 1e-6, 2e-4, 3e-2)
ROUND_OFF = 1e-12  # a ramp's y* once started, relative to its value (100 m offset)
SLOPE_NOISE = 1e-8  # [m/s] its y*': the same round-off in y*' (measured 7.2e-10 m/s at 100 m)
STARTED = 0.5  # [s] the start's polynomial fit has decayed, as exp(-t / T) times a polynomial
# x*'s round-off on a 100 m offset, ulp = 1.4e-14 m a sample, white, reaches F's sixth derivative
# as about ulp sqrt(h / T) C(n, 2) / T^6, times a^2 in y*'''': 1.5e-2 m/s^4 (measured 9.3e-3).
HIGHER_NOISE = 5e-2  # [m/s^2 .. m/s^4]
# The start's cubic, fitted to samples h apart, reads that round-off as a third derivative
# (measured: y* off by 2.8e-8 m at 100 m, 5e-12 m at 0 m); bounded here with a margin of 3.
START_ROUND_OFF = 1e-7  # [m]
# The sine fed from rest on: what is left of its start once the filter starts on the cubic
# through the first samples is x*'s fifth derivative A Omega^5, which reaches y*'''' through a^2 s F
# as about a^2 A Omega^5 / T; the bound is ten times that, where a start from rest gives 5.4e3 m/s^4.
START_FACTOR = 10.0
GAMMA_RTOL = 1e-13  # the series' and the complement's round-off, a few hundred ulp at most (measured 2.2e-14)
JUMP_RTOL = 0.2  # the pulse peak over a^2 / (2 T^2): F's impulse response, shaped by N, is not exactly that
# Closed loop against the linearisation (tests/test_causal_shaping.py): the plant's O(theta^2)
# terms, 4 % of the prediction; the law's own error with preview comes on top: on this sine
# 2.2e-4 m for the NSTSMC with RBF, 2.4e-4 m for the LQR (docs/cart-pendulum-law.md, section 7,
# measured again by the benchmark below), so at most PREVIEWED_OWN.
NONLINEAR_SHARE = 0.05
PREVIEWED_OWN = 2.5e-4  # [m]
STOP, JUDGED_FROM = 12.0, 10.0  # [s]
UNSHAPED = A2 * OMEGA**2 * AMPLITUDE  # [m] the paper mode's linearised error on the sine, 23 mm


def sine(t):
    return AMPLITUDE * math.sin(OMEGA * t)


def sampled(signal, times, a2=A2, tau=DEFAULT_INPUT_TAU, offset=0.0):
    reference = InputShapedReference(a2, tau, offset)
    rows = []
    for t in times:
        reference.sample(float(t), signal(float(t)))
        rows.append(reference.derivatives(float(t)))
    return np.array(rows)


@pytest.mark.parametrize("tau", [5e-3, DEFAULT_INPUT_TAU, 2e-2])
def test_on_the_linearisation_the_cart_runs_off_the_sine_by_the_closed_form(tau):
    times = np.arange(0.0, 8.0, H)
    y = sampled(sine, times, tau=tau)
    x = y[:, 0] - A2 * y[:, 2]
    measured = np.abs(x - AMPLITUDE * np.sin(OMEGA * times))[times >= PERIODIC_FROM].max()
    predicted = input_error_amplitude(AMPLITUDE, OMEGA, A2, tau)
    print(f"T {tau * 1e3:g} ms: |x - x*| on the linearisation {measured:.4e} m, predicted {predicted:.4e} m, "
          f"truncation alone a^4 Omega^4 A {A2**2 * OMEGA**4 * AMPLITUDE:.4e} m, unshaped {UNSHAPED:.4e} m")
    assert measured == pytest.approx(predicted, rel=LINEAR_RTOL)


def jet_errors(a2, tau=DEFAULT_INPUT_TAU, order=INPUT_ORDER):
    """Per derivative, max |y*^(k) - F's closed form| from PERIODIC_FROM on the sine, over its peak."""
    times = np.arange(0.0, 8.0, H)
    reference = InputShapedReference(a2, tau, order=order)
    y = []
    for t in times:
        reference.sample(float(t), sine(float(t)))
        y.append(reference.derivatives(float(t)))
    y = np.array(y)
    numerator, denominator = input_filter(tau, order)
    s = 1j * OMEGA
    response = (1.0 + a2 * s**2) * np.polyval(numerator, s) / np.polyval(denominator, s)
    judged = times >= PERIODIC_FROM
    errors = []
    for k in range(len(JET_RTOL)):
        exact = np.imag(AMPLITUDE * s**k * response * np.exp(1j * OMEGA * times))
        errors.append(np.abs(y[judged, k] - exact[judged]).max() / np.abs(exact).max())
    return errors


@pytest.mark.parametrize("a2", [A2, 0.0], ids=["cart", "output"])
def test_the_jet_is_the_filters_closed_form_on_a_sine(a2):
    errors = jet_errors(a2)
    print("of its peak, y* .. y*(4):", ", ".join(f"{e:.1e}" for e in errors))
    for order, (error, rtol) in enumerate(zip(errors, JET_RTOL)):
        assert error <= rtol, order


def test_the_kinks_at_the_samples_need_order_12_and_ten_samples_per_time_constant():
    # Why INPUT_ORDER = 12 and DEFAULT_INPUT_TAU = 10 h: y*(4) against F's closed form (module docstring).
    low_order, short = jet_errors(A2, order=8)[4], jet_errors(A2, tau=5e-3)[4]
    print(f"y*(4) off by {low_order:.1e} of its peak at order 8, T = 10 ms; {short:.1e} at order 12, T = 5 ms")
    assert min(low_order, short) > 1.0  # off by more than y*''''s peak: no jet at all (the default's bound is JET_RTOL)


def test_a_ramp_passes_exactly_and_a_parabola_to_the_holds_error():
    times = np.arange(0.0, 2.0, H)
    offset, slope, curvature = 100.0, 0.5, 0.4  # [m], [m/s], [m/s^2]
    ramp = sampled(lambda t: slope * t, times, offset=offset)
    flowing = times >= STARTED
    np.testing.assert_allclose(ramp[flowing, 0], offset + slope * times[flowing], rtol=ROUND_OFF, atol=0.0)
    assert np.abs(ramp[flowing, 1] - slope).max() <= SLOPE_NOISE
    assert np.abs(ramp[flowing, 2:]).max() <= HIGHER_NOISE
    assert np.abs(ramp[:, 0] - offset - slope * times).max() <= START_ROUND_OFF
    t_end = times[-1]
    parabola = sampled(lambda t: slope * t + 0.5 * curvature * t**2, times)[-1]
    hold = H**2 * curvature / 8.0  # [m] x*'s interpolation error between samples
    assert parabola[0] == pytest.approx(slope * t_end + 0.5 * curvature * t_end**2 + A2 * curvature, abs=hold)
    assert parabola[1] == pytest.approx(slope + curvature * t_end, rel=JET_RTOL[1])
    assert parabola[2] == pytest.approx(curvature, rel=JET_RTOL[2])
    constant = sampled(lambda t: 0.7, times[:100])
    assert np.array_equal(constant, np.tile((0.7, 0.0, 0.0, 0.0, 0.0), (100, 1)))


def test_the_shaped_reference_up_to_t_does_not_depend_on_the_input_after_t():
    times = np.arange(0.0, 3.0, H)
    switch = 2.0
    a = sampled(sine, times)
    b = sampled(lambda t: sine(t) if t <= switch else 0.5 * math.sin(3.0 * t), times)
    before = times <= switch
    assert np.array_equal(a[before], b[before])
    assert np.abs(a[~before] - b[~before]).max() > 0.1


def test_a_sine_fed_from_rest_on_is_taken_up_without_a_pulse():
    times = np.arange(0.0, 1.0, H)
    peak = np.abs(sampled(sine, times)[:, 4]).max()
    # The same sine to a filter already at rest on 0 (four samples before): its start is a kink.
    at_rest = np.abs(sampled(lambda t: sine(t) if t > 0.0 else 0.0, np.arange(-4.0 * H, 1.0, H))[:, 4]).max()
    bound = START_FACTOR * A2 * AMPLITUDE * OMEGA**5 / DEFAULT_INPUT_TAU
    print(f"max |y*''''| over the first second {peak:.3g} m/s^4 (bound {bound:.3g}); to a filter at rest {at_rest:.3g}")
    assert peak <= bound < at_rest


def test_a_jump_passes_as_a_pulse_of_about_a2_over_2_T2_times_its_height():
    times = np.arange(0.0, 0.6, H)
    y = sampled(lambda t: 1.0 if t >= 0.1 else 0.0, times)
    moved = np.abs(y[times >= 0.1, 0] - 1.0).max()
    print(f"a 1 m jump moves y* by up to {moved:.0f} m; a^2 / (2 T^2) = {A2 / (2.0 * DEFAULT_INPUT_TAU**2):.0f} m")
    assert moved == pytest.approx(A2 / (2.0 * DEFAULT_INPUT_TAU**2), rel=JUMP_RTOL)


def test_refusals_name_the_value_and_samples_run_forward():
    with pytest.raises(GainError, match=r"^ref_tau must be > 0, received 0\.0$"):
        InputShapedReference(A2, 0.0)
    with pytest.raises(GainError, match="a\\^2"):
        InputShapedReference(-A2)
    with pytest.raises(GainError, match="order must be >= 8"):
        InputShapedReference(A2, order=7)
    reference = InputShapedReference(A2)
    reference.sample(1.0, 0.2)
    reference.sample(1.0, 0.3)  # a second sample at one time changes nothing
    assert reference.derivatives(1.0) == (0.2, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="increasing times, received t = 0.5 s after t = 1.0 s"):
        reference.sample(0.5, 0.0)
    with pytest.raises(ValueError, match="known at the last sample's time only, t = 1.0 s; asked for t = 1.5 s"):
        reference.derivatives(1.5)


def input_system(controller, **simulation):
    """The built-in cart_pendulum_nstsmc_input (Signal -> controller.ref_input) with ``controller``."""
    with builtin_file("cart_pendulum_nstsmc_input") as path:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    table["components"]["controller"]["fmu"] = controller
    table["simulation"].update(simulation)
    return load_system(table)


def cart_error(run):
    """max |x - x*| from JUDGED_FROM on, and peak |F|."""
    target = AMPLITUDE * np.sin(OMEGA * run.time)
    return (float(np.abs(run["plant.x"] - target)[run.time >= JUDGED_FROM].max()),
            float(np.abs(run["controller.F"]).max()))


@pytest.mark.parametrize("controller", ["CartPendulumNSTSMC", "CartPendulumLQR"])
def test_through_the_fmus_the_cart_runs_off_the_input_sine_by_the_linearised_prediction(controller):
    predicted = input_error_amplitude(AMPLITUDE, OMEGA, A2, DEFAULT_INPUT_TAU)
    with Simulator(input_system(controller, stop_time=STOP)) as simulator:
        error, force = cart_error(simulator.run())
    print(f"{controller}: |x - x*| from {JUDGED_FROM:g} s {error:.4e} m (predicted {predicted:.4e} m), "
          f"peak |F| {force:.2f} N")
    assert abs(error - predicted) <= PREVIEWED_OWN + NONLINEAR_SHARE * predicted
    assert error < UNSHAPED / 10.0


def test_a_reset_reruns_the_input_route_bit_for_bit():
    with Simulator(input_system("CartPendulumNSTSMC", stop_time=0.5)) as simulator:
        first, second = simulator.run(), simulator.run()
    assert np.abs(first["controller.F"]).max() > 0.1  # the reference moved the cart
    for name in first.names:
        np.testing.assert_array_equal(second[name], first[name], err_msg=name)


@pytest.mark.benchmark
def test_what_the_input_route_costs_against_the_previewed_parameter_route():
    # The rows of docs/cart-pendulum-law.md, section 7: input route, parameter route (previewed), unshaped,
    # on the sine (from JUDGED_FROM) and on the 1 m, 3 s smooth step from 1 s (over the run); the sine under Jacobi.
    predicted = input_error_amplitude(AMPLITUDE, OMEGA, A2, DEFAULT_INPUT_TAU)
    sine_route = {"controller.ref_shape": 1, "controller.ref_amplitude": AMPLITUDE, "controller.ref_period": PERIOD}
    step = {"amplitude": 1.0, "period": 3.0, "start": 1.0}
    step_route = {"controller.ref_shape": 2, **{f"controller.ref_{k}": v for k, v in step.items()}}
    step_input = {"reference.shape": 2, **{f"reference.{k}": v for k, v in step.items()}}
    print(f"linearised prediction of the input route {predicted:.4e} m, of the unshaped paper mode {UNSHAPED:.4e} m")
    for controller in ("CartPendulumNSTSMC", "CartPendulumLQR"):
        with Simulator(input_system(controller, stop_time=STOP)) as simulator:
            row = {"input": cart_error(simulator.run()),
                   "previewed": cart_error(simulator.run(sine_route)),
                   "unshaped": cart_error(simulator.run({**sine_route, "controller.ref_target": 1}))}
            steps = {"input": step_error(simulator.run(step_input)),
                     "previewed": step_error(simulator.run(step_route)),
                     "unshaped": step_error(simulator.run({**step_route, "controller.ref_target": 1}))}
        print(controller, "sine:", "  ".join(f"{mode} |x - x*| {e:.2e} m, peak |F| {f:.1f} N"
                                             for mode, (e, f) in row.items()))
        print(controller, "step:", "  ".join(f"{mode} |x - x*| {e:.2e} m" for mode, e in steps.items()))
        (inputs, _), (previewed, _), (unshaped, _) = row.values()
        assert previewed < inputs < unshaped / 10.0
        assert abs(inputs - predicted) <= previewed + NONLINEAR_SHARE * predicted
        assert steps["previewed"] < steps["input"] < steps["unshaped"]
    with Simulator(input_system("CartPendulumNSTSMC", stop_time=STOP, coupling="jacobi")) as simulator:
        jacobi, force = cart_error(simulator.run())
    print(f"CartPendulumNSTSMC sine, Jacobi coupling: input |x - x*| {jacobi:.2e} m, peak |F| {force:.1f} N")


def step_error(run):
    """max |x - x*| over the run on the 1 m, 3 s smooth step from 1 s."""
    target = Reference(0.0, Shape.SMOOTH_STEP, 1.0, 3.0, start=1.0)
    return float(np.abs(run["plant.x"] - [target.derivatives(float(t))[0] for t in run.time]).max())


def test_a_non_finite_reference_input_discards_the_step_and_the_instance_stays_usable(built, tmp_path, capfd):
    path = str(built("CartPendulumNSTSMC"))
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path, unzipdir=str(tmp_path)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="ctrl")
    fmu.instantiate(loggingOn=True)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setInteger([vr["ref_shape"]], [3])
    fmu.exitInitializationMode()
    fmu.setReal([vr["ref_input"]], [math.nan])
    with pytest.raises(FMICallException, match="discard"):
        fmu.doStep(0.0, H)
    fmu.setReal([vr["ref_input"]], [0.1])
    fmu.doStep(0.0, H)  # the filter took nothing from the refused sample
    fmu.terminate()
    fmu.freeInstance()
    assert "ctrl: t = 0.0 s: ref_input = nan; expected a finite reference" in capfd.readouterr().out


def test_the_incomplete_gamma_function_of_the_flow_is_scipys():
    # Our own (the FMUs carry no scipy); scipy.special.gammainc is the second route to the same values.
    from scipy.special import gammainc

    for a in range(1, INPUT_ORDER + 2):
        for r in (1e-6, 1e-3, 0.1, 0.5, 1.0, 5.0, 12.9, 13.0, 50.0, 200.0):
            assert _lower_gamma(a, r) == pytest.approx(gammainc(a, r), rel=GAMMA_RTOL, abs=0.0), (a, r)
