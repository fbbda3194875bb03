"""Actuator saturation through the FMUs: the verdicts of docs/paper-reproduction.md, saturation.

Cart-pendulum from (x0, theta0) = (0.5 m, 0.3 rad) under |F| <= F_max; quadcopter helix under
the rotor limit w_max. The RBF estimators hold their weights while the input is limited
(controllers.cart_pendulum, controllers.quadcopter), so nothing in the laws winds up.
"""

import numpy as np
import pytest

from orchestrator.engine.result import SimulationError
from orchestrator.engine.simulator import Simulator
from orchestrator.plan.metrics import tracking_metrics
from orchestrator.system.loader import load_system
from settling import settling_time

CART_STOP = 12.0  # [s]
SETTLE_TIME = 10.0  # [s]: settled within this, as unlimited
TIGHT = 12.0  # [N]: the tightest limit every law but the twisting one survives
TOO_TIGHT = 10.0  # [N]: the NSTSMC (and the LQR, the twisting law) drop the rod; the linear SMC does not
START = {"plant.x0": 0.5, "plant.theta0": 0.3}
QUAD_STOP = 20.0  # [s], the page's helix
ROTOR_LIMIT = 237.0  # [rad/s]: limit active in part of the helix (the unlimited flight needs 237.0..243)
RECOVERED = 1e-3  # [m]: |x - x*| at the end of the limited flight: no lasting offset


@pytest.fixture(scope="module")
def cart(built):
    """kind -> run(overrides): a run of cart_pendulum_<kind> from START."""
    simulators = {}

    def run(kind, **overrides):
        if kind not in simulators:
            simulators[kind] = Simulator(load_system(f"cart_pendulum_{kind}").with_settings(stop_time=CART_STOP))
        return simulators[kind].run(START | {f"controller.{k}": v for k, v in overrides.items()})

    yield run
    for simulator in simulators.values():
        simulator.close()


def test_nstsmc_settles_against_a_tight_limit_and_its_estimator_does_not_wind_up(cart):
    free, limited = cart("nstsmc"), cart("nstsmc", F_max=TIGHT)
    assert np.abs(limited["controller.F"]).max() == TIGHT  # the limit does bite
    assert settling_time(limited) <= SETTLE_TIME
    # No windup: the RBF estimate strays no further under the limit than without it, and the
    # limited law with its estimator settles no later than without the estimator.
    assert np.abs(limited["controller.f_hat"]).max() <= np.abs(free["controller.f_hat"]).max()
    assert settling_time(limited) <= settling_time(cart("nstsmc", F_max=TIGHT, rbf_on=False))


@pytest.mark.parametrize("kind", ["smc", "lqr"])
def test_smooth_baselines_settle_against_the_tight_limit(cart, kind):
    assert settling_time(cart(kind, F_max=TIGHT)) <= SETTLE_TIME


def test_below_the_tight_limit_the_nstsmc_drops_the_rod_and_the_linear_smc_does_not(cart):
    # The rod falls past horizontal, out of the law's domain: the controller ends the run there,
    # naming theta (tests/test_controller_domain.py), and the partial result shows the fall.
    with pytest.raises(SimulationError, match=r"controller: theta = -?1\.57\d* at t = [0-9.]+ s is outside the "
                                              r"controller's domain \(-1\.5708, 1\.5708\)") as fallen:
        cart("nstsmc", F_max=TOO_TIGHT)
    assert np.abs(fallen.value.result["plant.theta"]).max() > 1.5
    assert settling_time(cart("smc", F_max=TOO_TIGHT)) <= SETTLE_TIME


@pytest.mark.benchmark  # a slow study (the suite's 15-minute budget): python -m pytest -m benchmark
def test_rotor_limit_hurts_the_nstsmc_more_than_the_fosmc_and_both_recover(built):
    peak, final = {}, {}
    for kind in ("nstsmc", "fosmc"):
        with Simulator(load_system(f"quadcopter_{kind}", {"stop_time": QUAD_STOP})) as simulator:
            r = simulator.run({"controller.w_max": ROTOR_LIMIT})
        assert r["controller.limit_steps"][-1] > 0  # the limit does bite
        m = tracking_metrics(r.time, r["plant.x"], r["controller.x_ref"], band=1e-2)
        peak[kind], final[kind] = m["overshoot"], m["final_error"]
    print(f"w_max = {ROTOR_LIMIT} rad/s: peak |x - x*| {peak}, final {final}")
    assert peak["nstsmc"] > peak["fosmc"]
    assert max(abs(e) for e in final.values()) <= RECOVERED
