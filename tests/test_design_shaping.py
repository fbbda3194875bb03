"""Reference shaping for a designed plant (issue 25): the gantry crane's trolley follows x*, through its FMUs.

The crane's zero dynamics (the load's swing with the trolley held on x*(t),
L theta'' = -g sin(theta) - x*'' cos(theta)) are a centre, a^2 = -L/g: a sine is shaped by their
periodic solution (controllers/shaping.py), a step by the causal one (ForwardShapedReference: the
load at rest until the step starts, then the swing integrated forward; held on the step, the
trolley leaves the load that swing for good), and ref_target defaults to 1 for the crane, whose
description's reference is a step. Runs from the description's initial sway of 0.2 rad, at the
description's gains; the sine and the step start at the description's ref_start, 1 s.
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


def test_ref_target_defaults_to_1_for_the_crane_whose_step_leaves_the_load_swinging(crane):
    made, _ = crane
    for fmu in made.fmus[1:]:  # NSTSMC, SMC, LQR: one declaration, its range as the model description's min/max
        (v,) = [v for v in read_model_description(str(fmu)).modelVariables if v.name == "ref_target"]
        assert (v.type, v.causality, v.start, v.min, v.max) == ("Integer", "parameter", "1", "0", "1")
        assert "centre" in v.description and "swing" in v.description


# The description's own step, 1 m in 4 s from ref_start = 1 s; "after the step": from its end.
STEP = {"controller.ref_shape": 2, "controller.ref_amplitude": 1.0, "controller.ref_period": 4.0}
AFTER_STEP = 5.0  # [s]
STEP_STOP = 9.0  # [s]: two swing periods (1.8 s) after the step
SWING = 0.197  # [rad]: the load's swing after the step with the trolley held on it (docs/designer.md, solve_ivp)
SWING_AGREEMENT = 2e-3  # [rad]: that figure's printed digits, and the loop's tracking error (below)
GRID_ERROR = 1e-9  # [rad]: the forward z*'s RK4 grid against solve_ivp over 30 s (measured 3.8e-11)
JET_AGREEMENT = 1e-5  # of each derivative's peak: y*^(n+1) against a central difference of y*^(n)


def x_star(amplitude: float) -> Reference:
    return Reference(0.0, Shape.SMOOTH_STEP, amplitude, 4.0, start=1.0)


def after_step(result, amplitude: float) -> tuple[float, float, float]:
    """max |x - x*| [m], max |y - y*| [m] and max |theta| [rad] after the step."""
    tail = result.time >= AFTER_STEP
    target = np.array([x_star(amplitude).derivatives(float(t))[0] for t in result.time[tail]])
    return (float(np.max(np.abs(result["plant.x"][tail] - target))),
            float(np.max(np.abs(result["controller.xi1"][tail]))), float(np.max(np.abs(result["plant.theta"][tail]))))


@pytest.fixture(scope="module")
def stepped(crane):
    """The crane's NSTSMC loop to STEP_STOP: starts -> result."""
    made, _ = crane
    system = load_system(str(made.systems["nstsmc"])).with_settings(stop_time=STEP_STOP)
    with Simulator(system, RECORD) as simulator:
        yield simulator.run


def test_the_trolley_follows_a_step_and_the_load_keeps_its_swing(stepped):
    # ref_target 0 on a centre's step: the causal target. What is left of |x - x*| is the law's own
    # residual E = (Phi/Phi_0 - 1) y*'' + W (docs/designer.md, step 5: -L omega^2 y*''/(g cos theta) for the
    # crane), of third order in the step's height, not shaping's (which is linear in it): measured
    # 2.1e-4 m for 0.5 m and 1.95e-3 m for 1 m, a ratio of 9.1.
    run = stepped
    errors = {}
    for amplitude in (0.5, 1.0):
        result = run({**STEP, "controller.ref_amplitude": amplitude, "controller.ref_target": 0})
        errors[amplitude] = after_step(result, amplitude)
        print(f"{amplitude:g} m step, ref_target 0, after {AFTER_STEP:g} s: max |x - x*| {errors[amplitude][0]:.2e} m, "
              f"max |y - y*| {errors[amplitude][1]:.2e} m, load swing {errors[amplitude][2]:.4f} rad")
    assert errors[0.5][0] < TOLERANCE
    assert 6.0 < errors[1.0][0] / errors[0.5][0] < 10.0  # cubic (8), not linear (2): the law's E, not the target
    assert errors[1.0][2] == pytest.approx(SWING, abs=SWING_AGREEMENT)  # held on x*, the load swings for good


def test_paper_mode_follows_y_on_the_step_and_heavier_masses_stay_stable(stepped):
    run = stepped
    paper = after_step(run({**STEP, "controller.ref_target": 1}), 1.0)
    heavy = run({**STEP, "controller.ref_target": 0, "plant.M": 1.2, "plant.m": 0.6})
    print(f"1 m step after {AFTER_STEP:g} s: ref_target 1 max |y - y*| {paper[1]:.2e} m (|x - x*| {paper[0]:.2e} m, "
          f"swing {paper[2]:.2e} rad); 20 % heavier cart and load, ref_target 0: max |x - x*| "
          f"{after_step(heavy, 1.0)[0]:.2e} m")
    assert paper[1] < TOLERANCE
    assert heavy.complete and heavy.time[-1] == pytest.approx(STEP_STOP)  # no domain refusal, no divergence
    assert np.max(np.abs(heavy["plant.theta"])) < 1.2  # inside the description's range for theta


@pytest.fixture(scope="module")
def forward(crane):
    """The crane's forward-shaped y* on its step, from its generated laws (the FMUs' Python), and its dynamics."""
    from controllers import regular_form
    from controllers.design import import_generated
    from controllers.shaping import ForwardShapedReference, shape_reference

    made, _ = crane
    laws = import_generated(made.folder / "src" / "controllers" / "designed" / "gantry_crane" / "law.py")
    dynamics = regular_form.zero_dynamics(laws, regular_form.model(laws))
    shaped = shape_reference(x_star(1.0), dynamics)
    assert isinstance(shaped, ForwardShapedReference)
    return shaped, dynamics


def test_the_forward_target_is_rk4_to_solve_ivp_and_its_jet_is_its_derivatives(forward):
    from scipy.integrate import solve_ivp

    shaped, dynamics = forward
    step = x_star(1.0)
    sol = solve_ivp(lambda t, s: (s[1], float(dynamics.accel(s[0], s[1], *step.derivatives(t)[:3]))), (1.0, 31.0),
                    (0.0, 0.0), method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True)
    times = np.linspace(1.0, 31.0, 1501) + 1.23e-4  # off the grid: the partial step too
    grid = np.array([shaped.state(float(t)) for t in times])
    error = float(np.max(np.abs(grid[:, 0] - sol.sol(times)[0])))
    print(f"forward z* over 30 s: RK4 (D = {shaped.step:.3g} s) against solve_ivp: {error:.2e} rad")
    assert error < GRID_ERROR
    assert shaped.state(0.5) == (0.0, 0.0) and shaped.derivatives(0.5) == step.derivatives(0.5)  # at rest before
    again = shaped.state(7.3)  # a pure function of t: an earlier t restarts from the start, bit for bit
    shaped.state(20.0)
    assert shaped.state(7.3) == again
    h = 1e-4
    for t in (2.0, 3.7, 6.1, 12.4):
        low, high, mid = shaped.derivatives(t - h), shaped.derivatives(t + h), shaped.derivatives(t)
        for n in range(4):
            scale = max(abs(v) for v in (mid[n + 1], 1.0))
            assert (high[n] - low[n]) / (2 * h) == pytest.approx(mid[n + 1], abs=JET_AGREEMENT * scale), (t, n)


def test_a_centre_without_a_jet_refuses_a_step_by_name(forward):
    import dataclasses

    from controllers.errors import GainError
    from controllers.shaping import shape_reference

    _, dynamics = forward
    with pytest.raises(GainError, match=r"centre .* needs psi_1's time derivatives .*received ref_shape = 2"):
        shape_reference(x_star(1.0), dataclasses.replace(dynamics, jet=None))
