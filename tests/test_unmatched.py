"""The unmatched-disturbance verdict of docs/paper-reproduction.md (i), pinned.

A torque tau_d = A_p sin(2 pi f_p t) at the pivot acts on the unactuated coordinate. No cart
law rejects it: every bound grows in proportion to A_p. The NSTSMC holds the cart closer
than the LQR and pays for it in force; at a small torque (0.05 N m) the linear SMC and the
twisting law hold the cart closer than the NSTSMC, the linear SMC with less force and a tighter
rod; at 0.1 N m the NSTSMC holds it closest of all four (sweeps/cart_pendulum_unmatched.toml).
"""

import numpy as np
import pytest

import orchestrator as orc

BAND = 1e-2  # [m, rad] the settling band of the sweep's metrics
STOP = 15.0  # [s]
LATE = 10.0  # [s] bounds are taken over [LATE, STOP]: 2.5 periods of the torque
FREQUENCY = 0.5  # [Hz]
KINDS = ("nstsmc", "lqr", "smc", "twisting")
LINEAR = (1.8, 2.2)  # the bound's ratio when A_p doubles from 0.05 to 0.1 N m (measured 1.99 in x, 2.15 in theta)


def late_bounds(kind, amplitude):
    """(max |x|, max |theta|, max |F|) over the last 5 s under the pivot torque of ``amplitude`` [N m]."""
    run = orc.simulate(f"cart_pendulum_{kind}", {"plant.pivot_disturbance_amplitude": amplitude,
                                                 "plant.pivot_disturbance_frequency": FREQUENCY},
                       ["plant.x", "plant.theta", "controller.F"], stop_time=STOP)
    late = run.time >= LATE
    return tuple(float(np.abs(run[name][late]).max()) for name in ("plant.x", "plant.theta", "controller.F"))


@pytest.fixture(scope="module")
def bounds():
    return {(kind, a): late_bounds(kind, a) for kind in KINDS for a in (0.05, 0.1)}


def test_the_nstsmc_does_not_reject_an_unmatched_torque(bounds):
    x, theta, _ = bounds["nstsmc", 0.05]
    assert x > BAND and theta > BAND  # a 0.05 N m torque (6 % of m g l) keeps both out of the band
    x2, theta2, _ = bounds["nstsmc", 0.1]
    assert LINEAR[0] < x2 / x < LINEAR[1] and LINEAR[0] < theta2 / theta < LINEAR[1]


def test_the_nstsmc_holds_the_cart_closer_than_the_lqr_with_more_force(bounds):
    for amplitude in (0.05, 0.1):
        (x, _, force), (x_lqr, _, force_lqr) = bounds["nstsmc", amplitude], bounds["lqr", amplitude]
        assert x < x_lqr and force > force_lqr


def test_at_a_small_torque_the_linear_smc_and_the_twisting_hold_the_cart_closer_than_the_nstsmc(bounds):
    x, theta, force = bounds["nstsmc", 0.05]
    x_smc, theta_smc, force_smc = bounds["smc", 0.05]
    assert x_smc < x and theta_smc < theta and force_smc < force  # closer, tighter, with less force
    assert bounds["twisting", 0.05][0] < x


def test_at_a_larger_torque_the_nstsmc_holds_the_cart_closest(bounds):
    x = bounds["nstsmc", 0.1][0]
    assert all(x < bounds[kind, 0.1][0] for kind in KINDS if kind != "nstsmc")
