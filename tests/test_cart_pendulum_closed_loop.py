"""CI co-simulation tests: the cart-pendulum controller FMUs close the loop with CartPendulum.fmu.

Each module-scoped fixture runs a co-simulation once; several tests read it. Recorded rows:
with Gauss-Seidel (controller, plant) the controller's outputs in row k+1 were computed from
the plant's state in row k and held over [t_k, t_(k+1)] (orchestrator.engine.simulator docstring).
"""

import math

import numpy as np
import pytest

from controllers.cart_pendulum.params import cart_pendulum_law, parameters
from controllers.fixed_time import FixedTimeGains, phi
from fmus.inprocess import simulate_closed_loop
from fmus.cart_pendulum.physics import CartPendulumParams, dynamics
from orchestrator.engine.simulator import Simulator
from orchestrator.engine.result import SimulationError
from orchestrator.errors import ConfigError
from orchestrator.system.loader import load_system
from settling import settling_time

SETTLE_TIME = 10.0  # [s], from (x0, theta0) = (0.5 m, 0.3 rad)
SETTLE_TIME_FAR = 12.0  # [s], from the far initial states
DISTURBED_BAND = 1e-2  # ultimate bound of |x|, |theta| under a 2 N, 1 Hz matched disturbance
PEAK_FORCE = 100.0  # [N], default run
NSTSMC_TV = 300.0  # [N], total variation of F over the default 12 s run: no chattering
TWISTING_TV_RATIO = 20.0  # twisting's total variation over NSTSMC's, at least
ROUTES_RTOL = 1e-12  # FMU route vs in-process route: the same arithmetic, only round-off may differ
DERIVATION_STEP = 1e-4  # [s], communication step of the derivation run
DERIVATION_TOL = 2e-3  # forward difference over one step vs the analytic rate: O(h) error, normalised
RBF_GAIN = 0.05  # RBF must cut the IAE of theta under 20 % mass mismatch by at least 5 %
RBF_PEAK_RATIO = 1.1  # ... with at most 10 % more peak |F| than the nominal law
GHAT_PEAK_RATIO = 1.5  # adapting Ghat (rbf_gamma_g = 0.1) raises the default run's peak |F| by at least this

DERIVATION_REFERENCES = {  # controller start values of the derivation runs
    "regulation": {},
    "sine": {"controller.ref_shape": 1, "controller.ref_amplitude": 0.3, "controller.ref_period": 3.0,
             "controller.ref_start": -0.3},  # running at t = 0: its start is a kink in y*', y*'''
    "smooth-step": {"controller.ref_shape": 2, "controller.ref_amplitude": -0.5, "controller.ref_period": 3.0,
                    "controller.ref_start": -0.3},
}
FIXED_TIME_BOUND = 10.0  # [s] where the x0 sweep's settling time levels off (9.07 s at 50 m)
FAR_STATES = [(-3.0, -0.8), (0.0, 1.0), (5.0, 0.0), (2.0, 0.5)]
HEAVY = {"plant.M": 3.0, "plant.m": 0.276}  # plant 20 % heavier than the controller's model
LIGHT = {"plant.M": 2.0, "plant.m": 0.184}  # plant 20 % lighter
STATE_NAMES = ("x", "v", "theta", "omega")


def states(result):
    return np.column_stack([result[f"plant.{n}"] for n in STATE_NAMES])


def total_variation(result):
    return float(np.abs(np.diff(result["controller.F"][1:])).sum())


def peak_force(result):
    return float(np.abs(result["controller.F"]).max())


def iae(result, name):
    return float(np.trapezoid(np.abs(result[name]), result.time))


@pytest.fixture(scope="module")
def nstsmc(built):
    system = load_system("cart_pendulum_nstsmc").with_settings(stop_time=12.0)
    with Simulator(system) as simulator:
        yield simulator


@pytest.fixture(scope="module")
def default_run(nstsmc):
    return nstsmc.run()


def test_default_gains_settle_within_10s(default_run):
    r = default_run
    assert r["plant.x"][0] == 0.5 and r["plant.theta"][0] == 0.3  # the built-in system's start
    assert settling_time(r) <= SETTLE_TIME
    assert peak_force(r) <= PEAK_FORCE
    assert np.isfinite(states(r)).all()


def test_no_chattering_and_twisting_chatters_more(default_run, built):
    nstsmc_tv = total_variation(default_run)
    assert nstsmc_tv <= NSTSMC_TV
    system = load_system("cart_pendulum_twisting").with_settings(stop_time=12.0)
    with Simulator(system) as simulator:
        twisting = simulator.run()
    assert settling_time(twisting) <= SETTLE_TIME  # it stabilises too: the comparison is fair
    assert total_variation(twisting) >= TWISTING_TV_RATIO * nstsmc_tv


@pytest.mark.parametrize("x0, theta0", FAR_STATES)
def test_converges_from_far_initial_states(nstsmc, x0, theta0):
    r = nstsmc.run({"plant.x0": x0, "plant.theta0": theta0})
    assert settling_time(r) <= SETTLE_TIME_FAR


def test_bounded_settling_holds_to_200_m_and_fails_by_500_m(nstsmc):
    # docs/paper-reproduction.md (c): the fixed-time claim over the range tested. From 200 m the
    # default NSTSMC settles within the 10 s it levels off at (9.70 s measured, 138 kN); from
    # 500 m the rod passes pi/2 within milliseconds, where the controller's domain check stops the run.
    far = nstsmc.run({"plant.x0": 200.0, "plant.theta0": 0.0})
    assert settling_time(far) <= FIXED_TIME_BOUND
    assert peak_force(far) > 1e4  # bounded time, not force (138 kN at every step; this run samples F every 10 ms)
    with pytest.raises(SimulationError, match=r"controller: theta = \S+ at t = 0\.00\d s is outside the controller's domain"):
        nstsmc.run({"plant.x0": 500.0, "plant.theta0": 0.0})


@pytest.mark.parametrize("mismatch", [HEAVY, LIGHT], ids=["heavier", "lighter"])
def test_converges_with_20_percent_mass_mismatch(nstsmc, mismatch):
    assert settling_time(nstsmc.run(mismatch)) <= SETTLE_TIME


def test_matched_disturbance_is_attenuated_to_a_band(nstsmc):
    # A continuous law cannot reject a persistent disturbance exactly: the reaching law holds
    # Upsilon_2 where beta_bar |Upsilon_2|^eta_bar balances it. The state stays in a band.
    r = nstsmc.run({"plant.disturbance_amplitude": 2.0, "plant.disturbance_frequency": 1.0})
    tail = r.time >= SETTLE_TIME
    assert np.abs(r["plant.x"][tail]).max() <= DISTURBED_BAND
    assert np.abs(r["plant.theta"][tail]).max() <= DISTURBED_BAND


def test_rbf_estimator_reduces_error_under_mismatch(nstsmc):
    on = nstsmc.run(HEAVY)
    off = nstsmc.run(HEAVY | {"controller.rbf_on": False})
    assert iae(on, "plant.theta") <= (1 - RBF_GAIN) * iae(off, "plant.theta")
    assert peak_force(on) <= RBF_PEAK_RATIO * peak_force(off)


def test_adapting_ghat_raises_the_peak_force(nstsmc, default_run):
    # Why rbf_gamma_g defaults to 0 (controllers/cart_pendulum/params.py).
    assert peak_force(nstsmc.run({"controller.rbf_gamma_g": 0.1})) >= GHAT_PEAK_RATIO * peak_force(default_run)


@pytest.mark.parametrize("kind", ["smc", "lqr"])
def test_baselines_settle_without_chattering(built, kind):
    system = load_system(f"cart_pendulum_{kind}").with_settings(stop_time=12.0)
    with Simulator(system) as simulator:
        r = simulator.run()
    assert settling_time(r) <= SETTLE_TIME
    assert total_variation(r) <= NSTSMC_TV


def test_twisting_gains_are_the_ones_that_recover_from_one_radian(built):
    system = load_system("cart_pendulum_twisting").with_settings(stop_time=SETTLE_TIME_FAR)
    with Simulator(system) as simulator:
        for x0, theta0 in [(0.0, 1.0), (5.0, 0.0)]:
            assert settling_time(simulator.run({"plant.x0": x0, "plant.theta0": theta0})) <= SETTLE_TIME_FAR
        weaker = simulator.run({"plant.x0": 0.0, "plant.theta0": 1.0, "controller.r1": 5.0, "controller.r2": 2.0})
        assert settling_time(weaker) == math.inf


@pytest.mark.parametrize("kind", ["nstsmc", "twisting", "smc", "lqr"])
def test_fmu_route_matches_in_process_route(built, kind):
    system = load_system(f"cart_pendulum_{kind}").with_settings(stop_time=3.0, output_interval=1e-3)
    with Simulator(system) as simulator:
        r = simulator.run()
    law = cart_pendulum_law(kind)
    run = simulate_closed_loop(law.step, lambda o: o.F, dynamics, CartPendulumParams(), (0.5, 0.0, 0.3, 0.0),
                               step_size=1e-3, n_steps=3000, max_substep=1e-3)
    scale = ROUTES_RTOL * (1.0 + np.abs(run.states))
    assert (np.abs(states(r) - run.states) <= scale).all()
    np.testing.assert_allclose(r["controller.F"][1:], run.inputs, rtol=ROUTES_RTOL, atol=ROUTES_RTOL)


@pytest.mark.parametrize("reference", list(DERIVATION_REFERENCES))
def test_derivation_along_the_cosimulation(built, reference):
    """Upsilon_2' - reaching law = D theta'' (the term (52) drops), and the lower levels obey (50), (47).

    Along a regulation run and along moving references fast enough that their part of
    Upsilon_2', y*''''/g (controllers.cart_pendulum.law module doc), is far above the tolerance.
    """
    h = DERIVATION_STEP
    starts = DERIVATION_REFERENCES[reference]
    system = load_system("cart_pendulum_nstsmc").with_settings(stop_time=1.0, step_size=h, output_interval=h)
    with Simulator(system) as simulator:
        r = simulator.run({"controller.rbf_on": False, **starts})
    law = cart_pendulum_law("nstsmc", **{name.removeprefix("controller."): v for name, v in starts.items()})
    reference_part = np.array([law.reference.derivatives(t)[4] / law.model.g for t in r.time])
    assert reference == "regulation" or np.abs(reference_part).max() >= 100 * DERIVATION_TOL
    x = states(r)[:-2]  # state at t_k
    sampled = {n: r[f"controller.{n}"][1:] for n in ("F", "ups2", "ups1", "xi1", "varpi1", "reaching", "residual_gain")}
    force = sampled["F"][:-1]
    theta_dd = np.array([dynamics(0.0, s, f, CartPendulumParams())[3] for s, f in zip(x, force)])

    def check(name, expected):
        rate = np.diff(sampled[name]) / h
        error = np.abs(rate - expected) / (1.0 + np.abs(expected))
        print(f"{reference} {name}: worst normalised error {error.max():.3g}")
        assert error.max() <= DERIVATION_TOL, f"{name}: worst normalised error {error.max():.3g}"

    residual = sampled["residual_gain"][:-1] * theta_dd
    check("ups2", sampled["reaching"][:-1] + residual)
    # The test has teeth: the dropped term is far larger than the tolerance.
    assert np.abs(residual).max() >= 100 * DERIVATION_TOL

    table = parameters("nstsmc")
    level = lambda n: FixedTimeGains(*(table[f"{g}{n}"].default for g in ("alpha", "beta", "mu", "eta", "rho", "eps")))
    phi2 = np.array([phi(u, level("2")).value for u in sampled["ups1"][:-1]])
    check("ups1", sampled["ups2"][:-1] - phi2)  # (50): Upsilon_1' = Upsilon_2 - phi_2(Upsilon_1)
    phi1 = np.array([phi(e, level("1")).value for e in sampled["xi1"][:-1]])
    check("xi1", sampled["varpi1"][:-1] - phi1)  # (47): xi_1' = varpi_1 - phi_1(xi_1)


def test_bad_gain_is_refused_with_its_name(nstsmc):
    # Before the run, from the model description's min (the declared range mu1 > 1; tests/test_parameter_ranges.py).
    with pytest.raises(ConfigError, match=r"controller\.mu1 \(Real\): expected a value in \(1\.0, inf\) .*received 0\.9"):
        nstsmc.run({"controller.mu1": 0.9})
    assert settling_time(nstsmc.run()) <= SETTLE_TIME  # the simulator recovers for the next run
