"""The Monte-Carlo verdict of docs/paper-reproduction.md (h), pinned on the corners of its box.

sweeps/cart_pendulum_monte_carlo.toml draws 30 plants (each run with five paired arms); this checks the verdict where it is
hardest: the four corners of masses +-30 % and half-length +-20 % that change the rod's
dynamics most, at the box's largest friction and disturbance (2 N at 0.5 Hz). There the
NSTSMC settles with its RBF estimator and not without it, nor does the LQR.
"""

import numpy as np
import pytest

import orchestrator as orc
from settling import settling_time

BAND = 1e-2  # [m, rad] the Monte-Carlo's settling band, |x| and |theta|
SETTLE_BY = 10.0  # [s] settled: inside the band from this time on, at the latest (the run lasts 12 s)
STOP = 12.0  # [s]
LQR_X_SWING = 0.03  # [m] the LQR's |x| in the last 4 s exceeds this at every corner (measured 0.041-0.078)
CORNERS = [(3.25, 0.299, 0.288), (1.75, 0.161, 0.432), (3.25, 0.161, 0.432), (1.75, 0.299, 0.288)]  # M [kg], m [kg], l [m]
WORST = {"plant.friction_cart": 1.0, "plant.friction_pivot": 0.01,
         "plant.disturbance_amplitude": 2.0, "plant.disturbance_frequency": 0.5}


def run(kind, corner, **more):
    M, m, l = corner
    return orc.simulate(f"cart_pendulum_{kind}", {"plant.M": M, "plant.m": m, "plant.l": l, **WORST, **more},
                        ["plant.x", "plant.theta"], stop_time=STOP, output_interval=1e-3)


@pytest.mark.parametrize("corner", CORNERS, ids=lambda c: "M=%g,m=%g,l=%g" % c)
def test_the_nstsmc_settles_at_every_corner_and_without_its_estimator_or_as_the_lqr_it_does_not(corner):
    nstsmc, lqr = run("nstsmc", corner), run("lqr", corner)
    assert settling_time(nstsmc, BAND) <= SETTLE_BY
    # Without the estimator the nominal law leaves |x| at 12-14 mm late in the run (measured).
    assert settling_time(run("nstsmc", corner, **{"controller.rbf_on": False}), BAND) > SETTLE_BY
    assert settling_time(lqr, BAND) > SETTLE_BY
    assert np.abs(lqr["plant.x"][lqr.time >= STOP - 4.0]).max() > LQR_X_SWING
