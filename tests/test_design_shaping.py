"""Reference shaping for a designed plant (issue 25): the gantry crane's trolley follows x*, through its FMUs.

The crane's zero dynamics (the load's swing with the trolley held on x*(t),
L theta'' = -g sin(theta) - x*'' cos(theta)) are a centre, a^2 = -L/g: a sine is shaped by their
periodic solution (controllers/shaping.py), a step is refused with ref_target = 0 (held on the
step, the trolley would leave the load its swing for good), and ref_target defaults to 1 for the
crane, whose description's reference is a step. Runs from the description's initial sway of
0.2 rad, at the description's gains; the sine starts at the description's ref_start, 1 s.
"""

from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from controllers import Reference, Shape
from fmus import design as designer
from orchestrator.engine.result import SimulationError
from orchestrator.engine.simulator import Simulator
from orchestrator.system.loader import load_system

EXAMPLE = Path(designer.__file__).resolve().parents[1] / "controllers" / "design" / "examples" / "gantry_crane.toml"
SINE = {"controller.ref_shape": 1, "controller.ref_amplitude": 0.3, "controller.ref_period": 5.0}
X_STAR = Reference(0.0, Shape.SINE, 0.3, 5.0, start=1.0)  # the trolley's x* [m]
SETTLED = 10.0  # [s]: judged from here on
STOP = 15.0  # [s]: three periods of the sine after SETTLED
TOLERANCE = 1e-3  # [m]: |x - x*|, |y - y*| after SETTLED (measured 6.0e-7 and 6.2e-7 m)
RECORD = ["plant.x", "plant.theta", "controller.xi1"]


@pytest.fixture(scope="module")
def crane(tmp_path_factory):
    """The crane's NSTSMC loop (its pythonfmu FMUs, no native twins), and a function: starts -> result."""
    made = designer.design(EXAMPLE, tmp_path_factory.mktemp("crane"), native=False)
    system = load_system(str(made.systems["nstsmc"])).with_settings(stop_time=STOP)
    with Simulator(system, RECORD) as simulator:
        yield made, simulator.run


def trolley_error(result):
    """max |x - x*| after SETTLED [m]."""
    tail = result.time >= SETTLED
    x_star = np.array([X_STAR.derivatives(float(t))[0] for t in result.time[tail]])
    return float(np.max(np.abs(result["plant.x"][tail] - x_star)))


def test_the_trolley_follows_a_sine_and_paper_mode_follows_y(crane):
    _, run = crane
    shaped, paper = run({**SINE, "controller.ref_target": 0}), run({**SINE, "controller.ref_target": 1})
    tail = shaped.time >= SETTLED
    errors = {"shaped": trolley_error(shaped), "paper": trolley_error(paper)}
    print(f"max |x - x*| after {SETTLED:g} s: ref_target 0 {errors['shaped']:.2e} m, ref_target 1 {errors['paper']:.2e} m"
          f"; max |y - y*| there, ref_target 1: {np.max(np.abs(paper['controller.xi1'][tail])):.2e} m")
    assert errors["shaped"] < TOLERANCE
    assert np.max(np.abs(shaped["controller.xi1"][tail])) < TOLERANCE  # the law tracks its shaped y*
    assert np.max(np.abs(paper["controller.xi1"][tail])) < TOLERANCE  # paper mode: |y - y*|
    # What shaping removes: tracking y* itself, the trolley misses x* by L theta, centimetres (measured 3.9 cm).
    assert errors["paper"] > 10 * TOLERANCE


def test_with_heavier_masses_the_shaped_loop_stays_stable(crane):
    # Cart and load 20 % heavier than the controller's nominal model: the error is reported, only
    # stability is asserted (the zero dynamics of the crane do not depend on the masses; the
    # tracking of y* does). Measured: max |x - x*| after 10 s 8.6e-5 m.
    _, run = crane
    result = run({**SINE, "controller.ref_target": 0, "plant.M": 1.2, "plant.m": 0.6})
    print(f"20 % heavier cart and load: max |x - x*| after {SETTLED:g} s {trolley_error(result):.2e} m")
    assert result.complete and result.time[-1] == pytest.approx(STOP)  # no domain refusal, no divergence
    assert np.max(np.abs(result["plant.theta"])) < 1.2  # inside the description's range for theta


def test_ref_target_defaults_to_1_for_the_crane_and_0_refuses_its_step_by_name(crane):
    made, run = crane
    for fmu in made.fmus[1:]:  # NSTSMC, SMC, LQR: one declaration, its range as the model description's min/max
        (v,) = [v for v in read_model_description(str(fmu)).modelVariables if v.name == "ref_target"]
        assert (v.type, v.causality, v.start, v.min, v.max) == ("Integer", "parameter", "1", "0", "1")
        assert "centre" in v.description
    with pytest.raises(SimulationError, match=r"the zero dynamics are a centre .*received ref_shape = 2"):
        run({"controller.ref_target": 0})  # the description's reference: a smooth step of 1 m in 4 s
