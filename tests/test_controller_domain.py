"""A controller outside its domain refuses the step and says which input left which range, and when.

The domain is declared beside each law's parameters (controllers.domain) and checked in the one
controller adapter (fmus/controller_adapter.py), before the law computes anything from the sample.
"""

from __future__ import annotations

import math

import pytest

from controllers.cart_pendulum.params import domain as cart_domain
from controllers.domain import FINITE, Interval, domain_message, outside
from controllers.quadcopter.law import ENVELOPE
from controllers.quadcopter.params import domain as quad_domain
from orchestrator.cli import main

NAMES = ("x", "v", "theta", "omega")


def test_inside_every_range_nothing_is_reported() -> None:
    assert outside(cart_domain("nstsmc"), NAMES, (5.0, -1.0, 1.5, 30.0)) is None
    assert outside({}, NAMES, (1e308, 1e308, 0.0, 0.0)) is None  # the sum overflows; each value is finite


@pytest.mark.parametrize(("values", "name"), [
    ((0.0, 0.0, math.pi / 2, 0.0), "theta"),          # G_2 = -cos(theta)/(l rho) is 0 there: open bound
    ((0.0, 0.0, -1.58, 0.0), "theta"),
    ((0.0, math.nan, 0.3, 0.0), "v"),                 # undeclared inputs must still be finite
    ((math.inf, 0.0, 0.3, -math.inf), "x"),           # the first one outside is named
])
def test_the_first_input_outside_is_named(values: tuple[float, ...], name: str) -> None:
    left = outside(cart_domain("smc"), NAMES, values)
    assert left is not None and left[0] == name and left[1] is values[NAMES.index(name)]


def test_a_closed_interval_holds_its_ends_and_the_message_names_everything() -> None:
    crane = {"theta": Interval(-1.2, 1.2, low_open=False, high_open=False)}
    assert outside(crane, NAMES, (0.0, 0.0, 1.2, 0.0)) is None
    name, value, where = outside(crane, NAMES, (0.0, 0.0, 1.2000001, 0.0))
    assert domain_message("controller", name, value, where, 2.5) == \
        "controller: theta = 1.2000001 at t = 2.5 s is outside the controller's domain [-1.2, 1.2]"
    assert str(FINITE) == "(-inf, inf)"


def test_the_quadcopter_domain_is_its_flight_envelope() -> None:
    state = [0.0] * 12
    state[6] = ENVELOPE  # phi at 80 deg: outside (open bound), as the law itself refuses it
    assert outside(quad_domain("fosmc"), ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r"),
                   state)[0] == "phi"


def test_cart_started_past_horizontal_is_refused_by_the_controller_before_any_force(
        capsys: pytest.CaptureFixture) -> None:
    """Before the domain check the NSTSMC's force ran to -1.2e21 N and the plant was blamed (F = inf)."""
    status = main(["run", "cart_pendulum_nstsmc", "--set", "plant.theta0=1.58"])
    err = capsys.readouterr().err
    assert status == 1
    assert "controller at t = 0.0: fmi2DoStep returned discard" in err
    assert "controller: theta = 1.58 at t = 0.0 s is outside the controller's domain (-1.5708, 1.5708)" in err
    assert "F = inf" not in err


def test_cart_leaving_the_domain_mid_run_names_the_time(capsys: pytest.CaptureFixture) -> None:
    """Started at 1.5 rad with the saturated force of 5 N, the rod falls past pi/2: refused at that sample."""
    status = main(["run", "cart_pendulum_nstsmc", "--set", "plant.theta0=1.5", "--set", "controller.F_max=5",
                   "--stop-time", "3"])
    err = capsys.readouterr().err
    assert status == 1
    message = err[err.index("controller: theta = "):]
    value = float(message.split(" = ")[1].split()[0])
    t = float(message.split("at t = ")[1].split()[0])
    assert value >= math.pi / 2 and 0.0 < t < 3.0
