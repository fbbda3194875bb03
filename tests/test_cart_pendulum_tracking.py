"""CI co-simulation tests: every cart-pendulum controller FMU tracks moving references.

The laws track y = x + (4l/3) artanh(sin theta) of (43) (the paper's y_1, Remark 2) on
y* = x_ref + the reference shape; the feed-forward is y*''/g (49'), derived in the module doc
of controllers.cart_pendulum and in docs/cart-pendulum-law.md. The plant's outputs in a
recorded row are its state at that row's time, so y is compared with y* at the same instant.
Each run starts at rest at the origin, as the references do; the sine starts with velocity
A w, so its first seconds are a transient, while the smooth step (C4) is judged over the whole
run, the motion included.
"""

import numpy as np
import pytest

from controllers import Reference, Shape
from controllers.cart_pendulum import CartPendulumModel
from orchestrator.engine.simulator import Simulator
from orchestrator.study.metrics import effort_metrics, tracking_metrics
from orchestrator.system.loader import load_system

STOP = 15.0  # [s]
SINE_TRANSIENT = 8.0  # [s]: sine errors are judged from here on
TRACK_TOL = 0.01  # [m] |y - y*| after the transient (issue 18: within 1 cm)
ROD_TOL = 0.05  # [rad] |theta| after the transient (issue 18: the rod within 0.05 rad)
CART_TOL = 1e-3  # [m] |x - x*|, x* = y* - (4l/3) y*''/g: where the cart runs (docs/cart-pendulum-law.md)
FEEDFORWARD_SHARE = 1e-3  # |E| over |y*''| at most, after the transient
MILLIMETRE = 1e-3  # [m] band of the "first into the band" comparison
TWISTING_TV_RATIO = 100.0  # twisting's total variation of F over the NSTSMC's, at least
MODEL = CartPendulumModel()

REFERENCES = {  # name -> (reference, time from which it is judged [s])
    "sine 0.3 m, 5 s": (Reference(0.0, Shape.SINE, 0.3, 5.0), SINE_TRANSIENT),
    "sine 0.1 m, 3 s": (Reference(0.0, Shape.SINE, 0.1, 3.0), SINE_TRANSIENT),
    "smooth step 1 m in 5 s": (Reference(0.0, Shape.SMOOTH_STEP, 1.0, 5.0, start=1.0), 0.0),
}
KINDS = ("nstsmc", "twisting", "smc", "lqr")


def starts(reference):
    return {"plant.x0": 0.0, "plant.theta0": 0.0, "controller.x_ref": reference.offset,
            "controller.ref_shape": int(reference.shape), "controller.ref_amplitude": reference.amplitude,
            "controller.ref_period": reference.period, "controller.ref_start": reference.start}


@pytest.fixture(scope="module")
def runs(built):
    """(kind, reference name) -> the recorded run, one Simulator per kind, each run once."""
    simulators, cache = {}, {}

    def run(kind, name):
        if (kind, name) not in cache:
            if kind not in simulators:
                simulators[kind] = Simulator(load_system(f"cart_pendulum_{kind}").with_settings(stop_time=STOP))
            cache[kind, name] = simulators[kind].run(starts(REFERENCES[name][0]))
        return cache[kind, name]

    yield run
    for simulator in simulators.values():
        simulator.close()


@pytest.mark.parametrize("name", list(REFERENCES))
@pytest.mark.parametrize("kind", KINDS)
def test_tracks_within_a_centimetre_after_the_transient(runs, kind, name):
    r, (reference, judged_from) = runs(kind, name), REFERENCES[name]
    jets = np.array([reference.derivatives(float(t)) for t in r.time])
    y = r["plant.x"] + MODEL.k * np.arctanh(np.sin(r["plant.theta"]))
    late = r.time >= judged_from
    error, rod = np.abs(y - jets[:, 0])[late], np.abs(r["plant.theta"])[late]
    cart = np.abs(r["plant.x"] - (jets[:, 0] - MODEL.k * jets[:, 2] / MODEL.g))[late]
    print(f"{kind}, {name}: |y - y*| <= {error.max():.2e} m, |theta| <= {rod.max():.3f} rad, "
          f"|x - x*| <= {cart.max():.2e} m from {judged_from} s")
    assert error.max() <= TRACK_TOL
    assert rod.max() <= ROD_TOL
    assert cart.max() <= CART_TOL
    # The judged part of the run moves the cart over the reference's range: not a regulation test.
    assert np.ptp(jets[late, 0]) >= reference.amplitude
    assert np.ptp(r["plant.x"][late]) >= 0.9 * np.ptp(jets[late, 0])


def test_the_cart_runs_behind_y_by_the_tilt_the_reference_needs(runs):
    # x = y - (4l/3) artanh(sin theta): tracking y, the cart itself is off x_ref by about
    # (4l/3) y*''/g, 2.3 cm on the 0.3 m, 5 s sine; a centimetre criterion on x would fail.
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
