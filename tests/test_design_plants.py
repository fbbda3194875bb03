"""Three new plants from description files: they pass the class checks, and the generated
plant and NSTSMC close the loop in-process from each file's non-trivial initial state."""

import functools
from pathlib import Path

import numpy as np
import pytest

from controllers import regular_form as rf
from controllers.design import derive, import_generated, load, write_modules
from fmus.inprocess import simulate_closed_loop

EXAMPLES = Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples"
STEP = 1e-3


@functools.cache
def derived(name):
    """(description, derivation) of a shipped example, derived once for this file's tests (seconds of sympy each);
    read, never changed."""
    plant = load(EXAMPLES / f"{name}.toml")
    return plant, derive(plant)


def closed_loop(name, seconds, tmp_path):
    plant, der = derived(name)
    plant_path, law_path = write_modules(der, tmp_path)
    gen_plant, laws = import_generated(plant_path), import_generated(law_path)
    g = plant.gains
    law = rf.nstsmc(laws, rf.model(laws), plant.reference, g.manifold, g.attractor, g.reaching)
    run = simulate_closed_loop(law.step, lambda o: o.u, gen_plant.dynamics, rf.parameter_type("P", laws.PARAMETERS)(),
                               plant.initial, step_size=STEP, n_steps=round(seconds / STEP), max_substep=STEP)
    tail = slice(round(seconds / STEP * 2 / 3), None)  # the last third of the run
    return plant, der, run, np.array([o.xi for o in run.outputs]), tail


def test_gantry_crane_moves_the_load_and_damps_the_sway(tmp_path):
    # y* steps by 1 m over 4 s from t = 1 s; from a 0.2 rad sway the load arrives and hangs still.
    plant, der, run, xi, tail = closed_loop("gantry_crane", 10.0, tmp_path)
    assert plant.initial[2] == 0.2
    assert np.max(np.abs(xi[tail])) < 1e-6  # |y - y*| [m] after 6.7 s
    assert np.max(np.abs(run.states[tail, 0] - 1.0)) < 1e-6  # the cart (and the load) at 1 m
    assert np.max(np.abs(run.states[tail, 2])) < 1e-6  # no sway [rad]


def test_tora_damps_the_oscillator(tmp_path):
    # From x0 = 3 mm (the cart alone would oscillate at sqrt(k/(M+m)) = 11.3 rad/s for ever),
    # over its file's 40 s (stop_time): the spring's mode is slow to settle.
    plant, der, run, xi, tail = closed_loop("tora", 40.0, tmp_path)
    assert (plant.initial[0], plant.stop_time) == (0.003, 40.0)
    assert np.max(np.abs(run.states[:, 2])) < 1.2  # the rotor stays where b = cos(theta) > 0.36
    assert np.max(np.abs(run.states[tail, 0])) < 3e-5  # |x| [m] after 26.7 s: 1 % of the 3 mm, the check's band
    assert np.max(np.abs(run.states[tail, 2])) < 0.014  # rotor angle [rad], the check's band


def test_inertia_wheel_pendulum_is_balanced_and_the_wheel_stopped(tmp_path):
    plant, der, run, xi, tail = closed_loop("inertia_wheel_pendulum", 15.0, tmp_path)
    assert plant.initial[0] == 0.2
    assert np.max(np.abs(run.states[tail, 0])) < 1e-6  # pendulum upright [rad] after 10 s
    assert np.max(np.abs(run.states[tail, 2])) < 1e-4  # wheel angle back at 0 [rad]
    assert np.max(np.abs(run.states[tail, 3])) < 1e-4  # wheel at rest [rad/s]


CRANE_L, TORA_C, WHEEL_C = 0.8, 0.096 * 0.0592 / (1.3608 + 0.096), 1.0e-4 / (2.0e-3 + 1.0e-4)


@pytest.mark.parametrize("name, psi", [
    ("gantry_crane", lambda theta: -CRANE_L * np.arctanh(np.sin(theta))),
    ("tora", lambda theta: -TORA_C * np.sin(theta)),
    ("inertia_wheel_pendulum", lambda phi: -WHEEL_C * phi),
])
def test_class_checks_pass_with_the_expected_transformation(name, psi):
    # psi_1 in closed form: the crane's is the cart-pendulum's with 4l/3 -> L, the TORA's puts
    # y at the centre of mass, the wheel pendulum's is linear (constant inertia matrix).
    import sympy as sp

    plant, der = derived(name)
    assert der.psi.closed is not None
    f = sp.lambdify([der.q[-1]], der.psi.closed.subs(plant.parameter_defaults()), "numpy")
    grid = np.linspace(-1.2, 1.2, 13)
    np.testing.assert_allclose(f(grid), psi(grid), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("name", ["gantry_crane", "tora", "inertia_wheel_pendulum"])
def test_tracking_feedforward_divides_by_phi_at_rest(name):
    # Upsilon_1 = v - y*''/Phi_0 + varpi, Phi_0 = Phi at rest = |s0| > 0, and what it leaves in
    # xi'' is E = (Phi/Phi_0 - 1) y*'' + W: the crane's Phi depends on the swing rate, the TORA's
    # and the wheel pendulum's are constant (E = 0, exact feed-forward).
    import sympy as sp

    from controllers.design.derivation import R

    plant, der = derived(name)
    s = der.sliding
    assert sp.simplify(der.phi_rest - abs(der.s0)) == 0
    assert float(der.phi_rest.subs(plant.parameter_defaults())) > 0.0
    assert sp.simplify(s.ups1 - (der.v - R[2] / der.phi_rest + s.varpi)) == 0
    assert sp.simplify(s.e - ((der.phi_gain / der.phi_rest - 1) * R[2] + der.w)) == 0
    if name == "gantry_crane":
        p = {x.name: x.symbol for x in plant.parameters}
        theta, omega = der.q[1], der.qd[1]
        assert sp.simplify(s.e + p["L"] * omega**2 * R[2] / (p["g"] * sp.cos(theta))) == 0
    else:
        assert s.e == 0
