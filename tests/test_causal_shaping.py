"""Causal reference shaping (controllers.causal_shaping): what a reference that arrives at run time gets.

- causal: its y* up to t does not change when the reference changes after t;
- on the linearisation (x = y - a^2 y''), riding y* puts the cart a^2 (G - 1) x*'' - a^4 G x*''''
  off x*: on a sine, the closed form of that error's amplitude;
- its four derivatives are those of its values (finite differences), across the samples;
- closed loop, in process (fmus.inprocess, what the FMUs run): the cart's error on the 0.3 m, 5 s
  sine is the linearised prediction, between the previewed shaping's and the unshaped paper mode's.
  The benchmark-marked study prints every law on the sine and the 1 m, 3 s step (docs/cart-pendulum-law.md,
  section 7).
"""

import math

import numpy as np
import pytest

from controllers import GainError, Reference, Shape
from controllers.cart_pendulum import CartPendulumModel
from controllers.cart_pendulum.params import cart_pendulum_law
from controllers.causal_shaping import DEFAULT_TAU, CausalShapedReference
from fmus.cart_pendulum.physics import CartPendulumParams, dynamics
from fmus.inprocess import simulate_closed_loop

MODEL = CartPendulumModel()
A2 = MODEL.k / MODEL.g  # [s^2]
H = 1e-3  # [s] the samples' spacing, the project's step
SINE = Reference(0.0, Shape.SINE, 0.3, 5.0)
STEP = Reference(0.0, Shape.SMOOTH_STEP, 1.0, 3.0, start=1.0)
PERIODIC_FROM = 2.0  # [s]: the sine's start transient (a jump in x*''') has decayed as exp(-t/tau) by then
LINEAR_RTOL = 5e-3  # the sampled filter against the closed-form G(i Omega): O(h/tau) of the a^2 term's small lag share
FD_RTOL = 1e-3  # central differences at h: O(h^2) of the next derivatives, against the derivative's peak
TOP_RTOL = 1e-2  # y*'''' against the differences of y*''': G's input is a ramp between samples, so this one to O(h / tau) only
# Closed loop against the linearisation: the plant's O(theta^2) terms, (3/2) theta^2 ~ 3e-3 of the
# unshaped 2.3 cm at the sine's 0.045 rad, 4 % of the prediction; the law's own error comes on top
# (its previewed-mode error: 1e-5 m for the linear SMC, 2.4e-4 m for the LQR).
NONLINEAR_SHARE = 0.05


def sampled(reference, times, tau=DEFAULT_TAU):
    causal = CausalShapedReference(reference, A2, tau)
    return np.array([causal.derivatives(float(t)) for t in times])


def sine_error_amplitude(amplitude, omega, tau):
    """|x - x*| on the linearisation riding y*: |a^2 (G - 1) (i w)^2 - a^4 G (i w)^4| A, G = 1/(1 + i w tau)^2."""
    s = 1j * omega
    g = 1.0 / (1.0 + tau * s) ** 2
    return abs(A2 * (g - 1.0) * s**2 - A2**2 * g * s**4) * amplitude


class Switched:
    """A reference that follows ``first`` up to ``switch`` and ``second`` after it."""

    def __init__(self, first, second, switch):
        self.first, self.second, self.switch = first, second, switch

    def derivatives(self, t):
        return (self.first if t <= self.switch else self.second).derivatives(t)


def test_the_shaped_reference_up_to_t_does_not_depend_on_the_reference_after_t():
    times = np.arange(0.0, 6.0, H)
    switch = 3.0
    other = Switched(SINE, Reference(0.0, Shape.SINE, 0.5, 2.0), switch)
    a, b = sampled(SINE, times), sampled(other, times)
    before = times <= switch
    assert np.array_equal(a[before], b[before])
    assert np.abs(a[~before] - b[~before]).max() > 0.1


def test_on_the_linearisation_the_cart_runs_off_by_the_truncations_error():
    times = np.arange(0.0, 10.0, H)
    omega = 2.0 * math.pi / SINE.period
    for tau in (1e-3, DEFAULT_TAU, 2e-2):
        y = sampled(SINE, times, tau)
        x = y[:, 0] - A2 * y[:, 2]
        target = np.array([SINE.derivatives(float(t))[0] for t in times])
        measured = np.abs(x - target)[times >= PERIODIC_FROM].max()
        predicted = sine_error_amplitude(SINE.amplitude, omega, tau)
        print(f"tau {tau * 1e3:g} ms: |x - x*| on the linearisation {measured:.4e} m, predicted {predicted:.4e} m, "
              f"unshaped {A2 * omega**2 * SINE.amplitude:.4e} m")
        assert measured == pytest.approx(predicted, rel=LINEAR_RTOL)


@pytest.mark.parametrize("reference", [SINE, STEP], ids=["sine", "step"])
def test_the_four_derivatives_are_those_of_the_values(reference):
    times = np.arange(0.0, 6.0, H)  # the step runs from 1 s to 4 s
    y = sampled(reference, times)
    judged = (times >= PERIODIC_FROM)[1:-1]  # past the sine's start
    for order in range(4):
        numeric = (y[2:, order] - y[:-2, order]) / (2.0 * H)
        scale = np.abs(y[:, order + 1]).max()
        assert np.abs(numeric - y[1:-1, order + 1])[judged].max() <= (TOP_RTOL if order == 3 else FD_RTOL) * scale, order


def test_refusals_name_the_value_and_samples_run_forward():
    with pytest.raises(GainError, match="tau"):
        CausalShapedReference(SINE, A2, 0.0)
    with pytest.raises(GainError, match="a\\^2"):
        CausalShapedReference(SINE, -A2)
    causal = CausalShapedReference(SINE, A2)
    causal.derivatives(1.0)
    assert causal.derivatives(1.0) == causal.derivatives(1.0)  # a law asking twice at one sample
    with pytest.raises(ValueError, match="increasing times, received t = 0.5 s after t = 1.0 s"):
        causal.derivatives(0.5)


def cart_error(kind, reference, mode, stop, judged_from):
    """max |x - x*| from ``judged_from`` on, in process, the law in ``mode``: preview, causal or paper."""
    law = cart_pendulum_law(kind, ref_target=0 if mode == "preview" else 1, ref_shape=int(reference.shape),
                            ref_amplitude=reference.amplitude, ref_period=reference.period, ref_start=reference.start)
    if mode == "causal":
        law.reference = CausalShapedReference(law.reference, A2)
    run = simulate_closed_loop(law.step, lambda o: o.F, dynamics, CartPendulumParams(), (0.0, 0.0, 0.0, 0.0),
                               step_size=H, n_steps=round(stop / H), max_substep=H)
    target = np.array([reference.derivatives(float(t))[0] for t in run.time])
    return float(np.abs(run.states[:, 0] - target)[run.time >= judged_from].max()), float(np.abs(run.inputs).max())


def test_closed_loop_the_cart_runs_off_the_sine_by_the_linearised_prediction():
    predicted = sine_error_amplitude(SINE.amplitude, 2.0 * math.pi / SINE.period, DEFAULT_TAU)
    causal, _ = cart_error("smc", SINE, "causal", 12.0, 10.0)
    assert causal == pytest.approx(predicted, rel=NONLINEAR_SHARE)


@pytest.mark.benchmark
def test_what_causal_shaping_costs_against_the_previewed_one():
    # The rows of docs/cart-pendulum-law.md, section 7: every law, the sine from 10 s, the step over the run.
    omega = 2.0 * math.pi / SINE.period
    predicted = sine_error_amplitude(SINE.amplitude, omega, DEFAULT_TAU)
    for kind in ("nstsmc", "twisting", "smc", "lqr"):
        row = {}
        for mode in ("preview", "causal", "paper"):
            row[mode] = (cart_error(kind, SINE, mode, 15.0, 10.0), cart_error(kind, STEP, mode, 8.0, 0.0))
        print(kind, "  ".join(f"{mode}: sine {s[0]:.2e} m (peak F {s[1]:.1f} N), step {st[0]:.2e} m"
                              for mode, (s, st) in row.items()))
        (preview, _), (causal, _), (paper, _) = (row[m][0] for m in ("preview", "causal", "paper"))
        assert preview < causal < paper / 10.0
        assert abs(causal - predicted) <= preview + NONLINEAR_SHARE * predicted
        assert row["causal"][1][0] < row["paper"][1][0]
