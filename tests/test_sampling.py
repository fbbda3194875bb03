"""Sampling time through the FMUs: the controllers' ``sample_period``, and the verdicts of
docs/paper-reproduction.md, sampling time.

The host steps at 1 ms throughout; a controller with sample_period T_s samples every T_s and
holds its outputs (its reference outputs follow the reference) in between.
"""

import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq

from controllers.cart_pendulum import CartPendulumModel, LQRController
from controllers.cart_pendulum.params import cart_pendulum_law
from controllers.quadcopter import FlightReference
from orchestrator.engine.simulator import Simulator
from orchestrator.engine.result import SimulationError
from orchestrator.errors import ConfigError
from orchestrator.plan.metrics import effort_metrics, tracking_metrics
from orchestrator.system.loader import load_system
from settling import settling_time

H = 1e-3  # [s], the host's step
CART_STOP = 12.0  # [s]
SETTLED_BY = 11.0  # [s]: "settles" = inside the band from then on, the run's last second at least
START = {"plant.x0": 0.5, "plant.theta0": 0.3}
NSTSMC_TV_GROWTH = 1.5  # NSTSMC's total variation of F at 50 ms over that at 1 ms, at most
LQR_MARGIN_FACTORS = (0.8, 1.25)  # simulated at these multiples of the analytic sample-time margin
LOST, HELD = 1.0, 0.1  # [m]: peak |x - x*| of a lost helix is above LOST, of a held one below HELD
REF_RTOL = 1e-12  # a reference output vs the reference at the recorded time: round-off only


@pytest.fixture(scope="module")
def cart(built):
    """kind -> run(sample_period): a run of cart_pendulum_<kind> from START, recorded every step."""
    simulators = {}

    def run(kind, period):
        if kind not in simulators:
            system = load_system(f"cart_pendulum_{kind}").with_settings(stop_time=CART_STOP, output_interval=H)
            simulators[kind] = Simulator(system)
        return simulators[kind].run(START | {"controller.sample_period": period})

    yield run
    for simulator in simulators.values():
        simulator.close()


def test_the_force_is_held_between_samples_and_one_step_is_every_step(cart):
    every, held = cart("nstsmc", 0.0), cart("nstsmc", 0.005)
    assert np.array_equal(cart("nstsmc", H)["plant.x"], every["plant.x"])
    changes = np.nonzero(np.diff(held["controller.F"][1:]))[0] + 1  # row k + 1 holds the sample of t_k
    assert len(changes) > 100 and (changes % 5 == 0).all()


def test_a_sample_period_that_is_not_a_whole_number_of_steps_is_refused(cart):
    with pytest.raises(SimulationError, match=r"sample_period = 0\.0025 s is not a whole number of communication "
                                              r"steps h = 0\.001 s; expected a multiple of h"):
        cart("lqr", 0.0025)
    with pytest.raises(ConfigError, match=r"controller\.sample_period \(Real\): expected a value in \[0\.0, inf\) "
                                          r"\(its declared min and max\), received -0\.01"):
        cart("lqr", -0.01)  # refused before the run, from the FMU's declared range


# A diverging loop is stopped by the controller's domain check when theta leaves (-pi/2, pi/2).
DIVERGED = (r"controller: theta = -?\d[0-9.e+-]* at t = [0-9.]+ s is outside the controller's domain "
            r"\(-1\.5708, 1\.5708\)")


def test_nstsmc_settles_and_stays_smooth_up_to_50_ms_and_diverges_at_100_ms(cart):
    fast, slow = cart("nstsmc", 0.001), cart("nstsmc", 0.05)
    assert settling_time(slow) <= settling_time(fast)
    tv = lambda r: effort_metrics(r.time, r["controller.F"])["total_variation"]  # as the sweep's summary
    assert tv(slow) <= NSTSMC_TV_GROWTH * tv(fast)
    with pytest.raises(SimulationError, match=DIVERGED):  # the rod swings past horizontal: refused there
        cart("nstsmc", 0.1)


def test_twisting_stops_settling_at_10_ms_and_the_linear_smc_at_50_ms(cart):
    assert settling_time(cart("twisting", 0.005)) <= SETTLED_BY
    assert settling_time(cart("twisting", 0.01)) > SETTLED_BY
    assert settling_time(cart("twisting", 0.02)) == math.inf
    assert settling_time(cart("smc", 0.02)) <= SETTLED_BY
    assert settling_time(cart("smc", 0.05)) > SETTLED_BY


def lqr_margin():
    """The sample time at which the sampled LQR loop on the linearisation loses stability [s]."""
    model = CartPendulumModel()
    a, b = LQRController.linearisation(model)
    k = np.array(cart_pendulum_law("lqr").gain)[None, :]

    def spectral_radius(period):
        zoh = expm(np.block([[a, b], [np.zeros((1, 5))]]) * period)  # exact ZOH discretisation
        return max(abs(np.linalg.eigvals(zoh[:4, :4] - zoh[:4, 4:] @ k)))

    return brentq(lambda period: spectral_radius(period) - 1.0, 0.1, 0.5, xtol=1e-6)


def test_lqr_loses_stability_where_its_sampled_linearisation_does(cart):
    # Two routes: the eigenvalues of the ZOH-discretised linear loop, and the FMUs on the plant.
    margin = lqr_margin()
    print(f"LQR sample-time margin of the linearisation: {margin * 1e3:.1f} ms")
    below, above = (round(f * margin / H) * H for f in LQR_MARGIN_FACTORS)
    assert settling_time(cart("lqr", below)) <= SETTLED_BY
    with pytest.raises(SimulationError, match=DIVERGED):
        cart("lqr", above)


@pytest.mark.benchmark  # a slow study (the suite's 15-minute budget): python -m pytest -m benchmark
def test_quadcopter_nstsmc_leads_at_20_ms_and_loses_the_helix_at_50_ms(built):
    peak, variation = {}, {}
    for kind in ("nstsmc", "fosmc"):
        with Simulator(load_system(f"quadcopter_{kind}", {"stop_time": 20.0, "output_interval": H})) as simulator:
            for period in (0.02, 0.05):
                r = simulator.run({"controller.sample_period": period})
                ref = FlightReference()
                for j in (3, 250, 1621, len(r.time) - 1):  # at and between samples: the reference output is r(t)
                    assert r["controller.x_ref"][j] == pytest.approx(ref.sample(float(r.time[j])).x[0], rel=REF_RTOL)
                peak[kind, period] = tracking_metrics(r.time, r["plant.x"], r["controller.x_ref"], band=1e-2)["overshoot"]
                variation[kind, period] = effort_metrics(r.time, r["controller.w1"])["total_variation"]
    print(f"peak |x - x*| [m]: {peak}; total variation of w1 [rad/s]: {variation}")
    assert peak["nstsmc", 0.02] < peak["fosmc", 0.02]
    assert variation["nstsmc", 0.02] > variation["fosmc", 0.02]  # the price: the rotors chatter more
    assert peak["nstsmc", 0.05] > LOST > HELD > peak["fosmc", 0.05]
