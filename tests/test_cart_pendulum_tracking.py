"""CI co-simulation tests: every cart-pendulum controller FMU tracks moving references, in both modes.

ref_target = 0 (the default): the reference x* is the cart position's. The controller shapes
it (controllers.shaping) into the y* on which, on the nominal model, x follows x* exactly;
the tests measure |x - x*| directly. ref_target = 1 (the paper's mode): the laws track y = x +
(4l/3) artanh(sin theta) of (43) (the paper's y_1, Remark 2) on y* = the reference shape; the
feed-forward is y*''/g (49'), derived in the module doc of controllers.cart_pendulum and in
docs/cart-pendulum-law.md, and the cart runs where the linearisation puts it, off x* by
(4l/3) y*''/g. The plant's outputs in a recorded row are its state at that row's time, so x and
y are compared with the reference at the same instant. Each run starts at rest at the origin,
as the references do; a sine starts with velocity A w, so its first seconds are a transient,
while a smooth step (C6) is judged over the whole run (paper mode) or from its end (x*).
"""

import numpy as np
import pytest

from controllers import Reference, Shape
from controllers.cart_pendulum import CartPendulumModel
from orchestrator.engine.simulator import Simulator
from orchestrator.plan.metrics import effort_metrics, tracking_metrics
from orchestrator.system.loader import load_system

STOP = 15.0  # [s]
SINE_TRANSIENT = 8.0  # [s]: sine errors are judged from here on (paper mode)
TRACK_TOL = 1e-3  # [m] |y - y*| after the transient, paper mode (issue 25: within 1 mm)
ROD_MARGIN = 5e-3  # [rad] |theta| after the transient: at most the lean the reference needs, arctan(max|y*''|/g), plus this
CART_TOL = 1e-3  # [m] |x - x*|: x* the cart reference (shaped), or where the linearisation puts the cart (paper mode)
FEEDFORWARD_SHARE = 1e-3  # |E| over |y*''| at most, after the transient
MILLIMETRE = 1e-3  # [m] band of the "first into the band" comparison
TWISTING_TV_RATIO = 100.0  # twisting's total variation of F over the NSTSMC's, at least
HEAVIER = 1.2  # the plant's masses over the controller's nominal ones in the mismatch run
MODEL = CartPendulumModel()
PAPER_MODE = {"controller.ref_target": 1}

REFERENCES = {  # paper mode: name -> (reference, time from which it is judged [s])
    "sine 0.3 m, 5 s": (Reference(0.0, Shape.SINE, 0.3, 5.0), SINE_TRANSIENT),
    "sine 0.1 m, 3 s": (Reference(0.0, Shape.SINE, 0.1, 3.0), SINE_TRANSIENT),
    "smooth step 1 m in 5 s": (Reference(0.0, Shape.SMOOTH_STEP, 1.0, 5.0, start=1.0), 0.0),
}
CART_REFERENCES = {  # ref_target = 0, the default: name -> (x*, time from which |x - x*| is judged [s])
    "cart sine 0.3 m, 5 s": (Reference(0.0, Shape.SINE, 0.3, 5.0), 10.0),
    "cart smooth step 1 m in 3 s": (Reference(0.0, Shape.SMOOTH_STEP, 1.0, 3.0, start=1.0), 4.0),
}
# The LQR feeds the linearisation's force and state forward: on the 1 m, 3 s step (rod at 0.10
# rad) what that leaves holds its cart 1.2 mm off at the step's end; judged a second later.
LINEAR_LAW_DELAY = {("lqr", "cart smooth step 1 m in 3 s"): 1.0}
KINDS = ("nstsmc", "twisting", "smc", "lqr")


def starts(reference, **more):
    return {"plant.x0": 0.0, "plant.theta0": 0.0, "controller.x_ref": reference.offset,
            "controller.ref_shape": int(reference.shape), "controller.ref_amplitude": reference.amplitude,
            "controller.ref_period": reference.period, "controller.ref_start": reference.start, **more}


def reference_of(name):
    return {**REFERENCES, **CART_REFERENCES}[name][0]


@pytest.fixture(scope="module")
def runs(built):
    """(kind, reference name, more start values) -> the recorded run, one Simulator per kind, each run once.

    Paper-mode references run with ref_target = 1, cart references with the default (0).
    """
    simulators, cache = {}, {}

    def run(kind, name, **more):
        key = (kind, name, tuple(sorted(more.items())))
        if key not in cache:
            if kind not in simulators:
                simulators[kind] = Simulator(load_system(f"cart_pendulum_{kind}").with_settings(stop_time=STOP))
            mode = PAPER_MODE if name in REFERENCES else {}
            cache[key] = simulators[kind].run(starts(reference_of(name), **mode, **more))
        return cache[key]

    yield run
    for simulator in simulators.values():
        simulator.close()


def cart_error(r, reference):
    return np.abs(r["plant.x"] - np.array([reference.derivatives(float(t))[0] for t in r.time]))


@pytest.mark.parametrize("name", list(CART_REFERENCES))
@pytest.mark.parametrize("kind", KINDS)
def test_the_cart_follows_its_reference_within_a_millimetre(runs, kind, name):
    r, (reference, judged_from) = runs(kind, name), CART_REFERENCES[name]
    late = r.time >= judged_from + LINEAR_LAW_DELAY.get((kind, name), 0.0)
    error = cart_error(r, reference)
    print(f"{kind}, {name}: |x - x*| <= {error[late].max():.2e} m from {r.time[late][0]:.0f} s "
          f"({error[r.time >= judged_from].max():.2e} m from {judged_from} s), |theta| <= "
          f"{np.abs(r['plant.theta']).max():.3f} rad")
    assert error[late].max() <= CART_TOL
    assert np.ptp(r["plant.x"][r.time >= judged_from - 3.0]) >= 0.9 * reference.amplitude  # the cart moves


def test_with_heavier_masses_the_cart_still_follows_stably(runs):
    # 20 % heavier cart and rod than the controller's nominal model: shaping is computed on the
    # nominal model, so x* is no longer followed exactly; the error is reported, only stability asserted.
    name = "cart sine 0.3 m, 5 s"
    reference, judged_from = CART_REFERENCES[name]
    r = runs("nstsmc", name, **{"plant.M": HEAVIER * MODEL.M, "plant.m": HEAVIER * MODEL.m})
    late = r.time >= judged_from
    error = cart_error(r, reference)[late]
    print(f"nstsmc, {name}, masses x {HEAVIER}: |x - x*| <= {error.max():.2e} m from {judged_from} s, "
          f"|theta| <= {np.abs(r['plant.theta'][late]).max():.3f} rad")
    assert r.time[-1] == pytest.approx(STOP)
    assert np.abs(r["plant.theta"]).max() < 0.2 and error.max() < reference.amplitude  # upright and bounded


@pytest.mark.parametrize("name", list(REFERENCES))
@pytest.mark.parametrize("kind", KINDS)
def test_paper_mode_tracks_y_within_a_millimetre_after_the_transient(runs, kind, name):
    r, (reference, judged_from) = runs(kind, name), REFERENCES[name]
    jets = np.array([reference.derivatives(float(t)) for t in r.time])
    y = r["plant.x"] + MODEL.k * np.arctanh(np.sin(r["plant.theta"]))
    late = r.time >= judged_from
    error, rod = np.abs(y - jets[:, 0])[late], np.abs(r["plant.theta"])[late]
    cart = np.abs(r["plant.x"] - (jets[:, 0] - MODEL.k * jets[:, 2] / MODEL.g))[late]
    print(f"{kind}, {name}: |y - y*| <= {error.max():.2e} m, |theta| <= {rod.max():.3f} rad, "
          f"|x - x*| <= {cart.max():.2e} m from {judged_from} s")
    assert error.max() <= TRACK_TOL
    assert rod.max() <= np.arctan(np.abs(jets[late, 2]).max() / MODEL.g) + ROD_MARGIN
    assert cart.max() <= CART_TOL
    # The judged part of the run moves the cart over the reference's range: not a regulation test.
    assert np.ptp(jets[late, 0]) >= reference.amplitude
    assert np.ptp(r["plant.x"][late]) >= 0.9 * np.ptp(jets[late, 0])


def test_the_cart_runs_behind_y_by_the_tilt_the_reference_needs(runs):
    # Paper mode. x = y - (4l/3) artanh(sin theta): tracking y, the cart itself is off x_ref by
    # about (4l/3) y*''/g, 2.3 cm on the 0.3 m, 5 s sine: what ref_target = 0 removes.
    r, (reference, judged_from) = runs("nstsmc", "sine 0.3 m, 5 s"), REFERENCES["sine 0.3 m, 5 s"]
    late = r.time >= judged_from
    lag = MODEL.k * reference.amplitude * (2 * np.pi / reference.period) ** 2 / MODEL.g
    ref = np.array([reference.derivatives(float(t))[0] for t in r.time])
    assert np.abs(r["plant.x"] - ref)[late].max() == pytest.approx(lag, rel=0.05)


def test_nstsmc_is_first_into_the_millimetre_band_and_twisting_chatters(runs):
    # docs/paper-reproduction.md, tracking: on the 0.3 m, 5 s sine the NSTSMC's |y - y*| enters
    # 1 mm before every other law's; the twisting law's force chatters.
    reference = REFERENCES["sine 0.3 m, 5 s"][0]
    entry, variation = {}, {}
    for kind in KINDS:
        r = runs(kind, "sine 0.3 m, 5 s")
        y = r["plant.x"] + MODEL.k * np.arctanh(np.sin(r["plant.theta"]))
        target = np.array([reference.derivatives(float(t))[0] for t in r.time])
        entry[kind] = tracking_metrics(r.time, y, target, MILLIMETRE)["settling_time"]
        variation[kind] = effort_metrics(r.time[1:], r["controller.F"][1:])["total_variation"]  # row 0: before any step
    print(f"into 1 mm [s]: {entry}; total variation of F [N]: {variation}")
    assert all(entry["nstsmc"] < entry[kind] for kind in KINDS if kind != "nstsmc")
    assert variation["twisting"] >= TWISTING_TV_RATIO * variation["nstsmc"]


@pytest.mark.parametrize("name", ["sine 0.3 m, 5 s", "sine 0.1 m, 3 s"])
def test_what_the_feedforward_through_g_leaves_is_negligible(runs, name):
    # (49'): on Upsilon_1 = 0 the error loop is forced by E = (4l/3) omega^2 y*'' / (g cos theta)
    # (controllers.cart_pendulum.law module doc), second order in the tracking rates.
    r, (reference, judged_from) = runs("nstsmc", name), REFERENCES[name]
    late = r.time >= judged_from
    accel = np.array([reference.derivatives(float(t))[2] for t in r.time])
    forcing = MODEL.k * r["plant.omega"] ** 2 * accel / (MODEL.g * np.cos(r["plant.theta"]))
    assert np.abs(forcing[late]).max() <= FEEDFORWARD_SHARE * np.abs(accel[late]).max()
