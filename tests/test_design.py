"""controllers.design on the cart-pendulum: the description file gives back the hand-derived model and laws.

Routes compared: the designer's symbolic (3) against the paper's (42); the generated plant
against fmus/cart_pendulum/physics.py (friction included); psi against (4l/3) artanh(sin theta);
the generated NSTSMC, linear SMC and LQR against controllers/cart_pendulum/law.py along one
closed-loop run; and, for tracking, the derivation property of the generated chain
(Upsilon_2' - reaching = d z'', xi'' = Phi (Upsilon_1 - varpi) + E on the nominal model).
"""

import math
import random

import numpy as np
import pytest
import sympy as sp

from controllers import Reference, Shape
from controllers.cart_pendulum import CartPendulumModel, LQRController
from controllers.cart_pendulum.params import cart_pendulum_law
from controllers.design import derive, import_generated, load, write_modules
from controllers.design.derivation import R
from controllers import regular_form as rf
from fmus.inprocess import simulate_closed_loop
from fmus.cart_pendulum.physics import CartPendulumParams, dynamics
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples" / "cart_pendulum.toml"
AGREE = 1e-12  # max |F_generated - F_hand| over a run, relative to max |F_hand|
PLANT_RTOL = 1e-12
DELTA = 1e-6  # central-difference step along the flow [s]
FD_RTOL = 1e-6  # an O(DELTA^2) central difference
FD_ATOL = 1e-6
STEP = 1e-3
TRACKING = Reference(offset=0.2, shape=Shape.SINE, amplitude=0.3, period=5.0)


@pytest.fixture(scope="module")
def design(tmp_path_factory):
    plant = load(EXAMPLE)
    der = derive(plant)
    plant_path, law_path = write_modules(der, tmp_path_factory.mktemp("generated"))
    return plant, der, import_generated(plant_path), import_generated(law_path)


def plant_params(laws, *values, **named):
    """The generated plant's parameters: its declarations (PARAMETERS) made a checked dataclass by the runtime."""
    return rf.parameter_type("Params", laws.PARAMETERS)(*values, **named)


def random_states(n, seed):
    rnd = random.Random(seed)
    return [(rnd.uniform(-3, 3), rnd.uniform(-2, 2), rnd.uniform(-1.2, 1.2), rnd.uniform(-3, 3)) for _ in range(n)]


def test_form_3_is_the_papers_42(design):
    # (42) with U = F + m l omega^2 sin(theta), no friction: x'' and theta'' exactly as printed.
    plant, der, _, _ = design
    s = {p.name: p.symbol for p in plant.parameters}
    M, m, l, g = s["M"], s["m"], s["l"], s["g"]
    theta, omega = der.q[1], der.qd[1]
    U = der.u + m * l * omega**2 * sp.sin(theta)
    rho = sp.Rational(4, 3) * (M + m) - m * sp.cos(theta) ** 2
    paper = (-(m * g * sp.cos(theta) * sp.sin(theta) - sp.Rational(4, 3) * U) / rho,
             ((M + m) * g * sp.sin(theta) - sp.cos(theta) * U) / (l * rho))
    frictionless = {s["friction_cart"]: 0, s["friction_pivot"]: 0}
    for f, gi, expected in zip(der.F, der.G, paper):
        assert sp.simplify((f + gi * der.u).subs(frictionless) - expected) == 0


@pytest.mark.parametrize("state", random_states(25, seed=3))
def test_generated_plant_is_the_hand_written_one_with_friction(design, state):
    _, _, plant, laws = design
    ours = plant_params(laws, friction_cart=0.7, friction_pivot=0.05)
    theirs = CartPendulumParams(friction_cart=0.7, friction_pivot=0.05)
    for force in (-40.0, 0.0, 25.0):
        np.testing.assert_allclose(plant.dynamics(0.0, state, force, ours), dynamics(0.0, state, force, theirs),
                                   rtol=PLANT_RTOL, atol=1e-13)


def test_psi_is_four_thirds_l_artanh_sin_theta(design):
    # y = x - psi(theta) = x + (4l/3) artanh(sin theta) of (43), up to a constant (zero: psi(0) = 0).
    plant, der, _, _ = design
    theta = der.q[1]
    l = next(p.symbol for p in plant.parameters if p.name == "l")
    assert sp.simplify(der.psi.closed + sp.Rational(4, 3) * l * sp.atanh(sp.sin(theta))) == 0


def test_regular_form_is_44(design):
    # Fbar_1 = (g + (4/3) l omega^2 / cos theta) tan theta, Gbar_2 = -cos theta / (l rho), and the split
    # into the virtual input v = tan theta with the positive gain Phi of (48).
    plant, der, _, _ = design
    s = {p.name: p.symbol for p in plant.parameters}
    M, m, l, g = s["M"], s["m"], s["l"], s["g"]
    theta, omega = der.q[1], der.qd[1]
    frictionless = {s["friction_cart"]: 0, s["friction_pivot"]: 0}
    fbar1 = (g + sp.Rational(4, 3) * l * omega**2 / sp.cos(theta)) * sp.tan(theta)
    rho = sp.Rational(4, 3) * (M + m) - m * sp.cos(theta) ** 2
    assert sp.simplify(der.fbar1.subs(frictionless) - fbar1) == 0
    assert sp.simplify(der.gbarn + sp.cos(theta) / (l * rho)) == 0
    assert sp.simplify(der.v - sp.tan(theta)) == 0
    assert sp.simplify(der.phi_gain - (g + sp.Rational(4, 3) * l * omega**2 / sp.cos(theta))) == 0
    assert sp.simplify(der.w.subs(frictionless)) == 0


def run_hand(kind, reference=Reference(), n_steps=8000):
    extra = {"rbf_on": False} if kind == "nstsmc" else {}
    law = cart_pendulum_law(kind, **extra)
    return simulate_closed_loop(law.step, lambda o: o.F, dynamics, CartPendulumParams(), (0.5, 0.0, 0.3, 0.0),
                                step_size=STEP, n_steps=n_steps, max_substep=STEP)


@pytest.mark.parametrize("kind", ["nstsmc", "smc", "lqr"])
def test_generated_law_gives_the_hand_written_force_along_a_run(design, kind):
    plant, _, _, laws = design
    model = rf.model(laws)
    g = plant.gains
    law = {
        "nstsmc": lambda: rf.nstsmc(laws, model, plant.reference, g.manifold, g.attractor, g.reaching),
        "smc": lambda: rf.linear_smc(laws, model, plant.reference, g.smc.lambda1, g.smc.lambda2, g.smc.k, g.smc.q,
                                     g.smc.boundary),
        "lqr": lambda: rf.LQRController(laws, model, plant.reference, g.lqr.q, g.lqr.r),
    }[kind]()
    run = run_hand(kind)
    ours = np.array([law.step(t, s, STEP).u for t, s in zip(run.time[:-1], run.states[:-1])])
    assert np.max(np.abs(ours - run.inputs)) <= AGREE * np.max(np.abs(run.inputs))
    # the run itself settles: the agreement is on a converging closed loop, not a diverging one
    assert np.max(np.abs(run.states[-1, [0, 2]])) < 1e-2


def test_lqr_linearisation_is_the_hand_written_one(design):
    _, _, _, laws = design
    a, b, u_eq = laws.linearisation(rf.model(laws))
    a_hand, b_hand = LQRController.linearisation(CartPendulumModel())
    np.testing.assert_allclose(np.reshape(a, (4, 4)), a_hand, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(np.reshape(b, (4, 1)), b_hand, rtol=1e-14, atol=1e-15)
    assert u_eq == 0.0


def flow_derivative(fn, t, state, u, plant, params):
    rate = plant.dynamics(t, state, u, params)
    ahead = tuple(s + DELTA * r for s, r in zip(state, rate))
    behind = tuple(s - DELTA * r for s, r in zip(state, rate))
    return (fn(t + DELTA, ahead) - fn(t - DELTA, behind)) / (2 * DELTA)


def close(a, b):
    return abs(a - b) <= FD_ATOL + FD_RTOL * max(abs(a), abs(b))


@pytest.mark.parametrize("friction", [(0.0, 0.0), (0.7, 0.05)], ids=["frictionless", "friction"])
@pytest.mark.parametrize("form", ["paper", "smc"])
def test_tracking_chain_leaves_exactly_the_documented_terms(design, friction, form):
    # Along a closed-loop run tracking a sine y*, on the nominal model (law model = plant):
    # Upsilon_1' = dups1 (no input in it), xi'' = Phi (Upsilon_1 - varpi) + E with
    # E = (Phi/Phi_0 - 1) y*'' + W, and Upsilon_2' - reaching = d z''.
    plant, der, gen_plant, laws = design
    params = plant_params(laws, *plant_values(plant, friction))
    model = rf.model(laws, **dict(zip(laws.PARAMETERS, plant_values(plant, friction))))
    values = {p.symbol: v for p, v in zip(plant.parameters, plant_values(plant, friction))}
    gain = sp.lambdify(der.state, der.phi_gain.subs(values))  # Phi(q, q'), from sympy: a second route
    g = plant.gains
    if form == "paper":
        law = rf.nstsmc(laws, model, TRACKING, g.manifold, g.attractor, g.reaching)
    else:
        law = rf.linear_smc(laws, model, TRACKING, g.smc.lambda1, g.smc.lambda2, g.smc.k, g.smc.q, g.smc.boundary)
    run = simulate_closed_loop(law.step, lambda o: o.u, gen_plant.dynamics, params, (0.5, 0.0, 0.3, 0.0),
                               step_size=STEP, n_steps=3000, max_substep=STEP)
    assert np.max(np.abs(run.states[:, 2])) < 1.2  # the checks run inside the operating region
    for k in range(150, 3000, 150):  # t > 0: the sine starts at t = 0, where y*'' jumps
        t, state = run.time[k], tuple(run.states[k])
        out = run.outputs[k]
        zdd = gen_plant.dynamics(t, state, out.u, params)[3]
        at = lambda name: (lambda t_, s_: getattr(law.step(t_, s_, STEP), name))
        assert close(flow_derivative(at("ups1"), t, state, out.u, gen_plant, params), out.dups1)
        assert close(flow_derivative(at("dxi"), t, state, out.u, gen_plant, params),
                     gain(*state) * (out.ups1 - out.varpi) + out.e)
        assert close(flow_derivative(at("ups2"), t, state, out.u, gen_plant, params) - out.reaching, out.d * zdd)
    assert any(abs(o.d) > 1e-3 for o in run.outputs)  # the neglected terms are really there
    assert any(abs(o.e) > 1e-4 for o in run.outputs)


def test_feedforward_error_is_the_hand_written_one(design):
    # E of the designer, symbolically, is the hand-derived (4l/3) omega^2 y*'' / (g cos theta) plus
    # the pivot friction's W; Phi_0 = g, so Upsilon_1 is (49').
    plant, der, _, _ = design
    s = {p.name: p.symbol for p in plant.parameters}
    theta, omega = der.q[1], der.qd[1]
    assert der.phi_rest == s["g"]
    hand = sp.Rational(4, 3) * s["l"] * omega**2 * R[2] / (s["g"] * sp.cos(theta))
    assert sp.simplify(der.sliding.e - hand - der.w) == 0
    assert sp.simplify(der.sliding.ups1 - (sp.tan(theta) - R[2] / s["g"] + der.sliding.varpi)) == 0


def plant_values(plant, friction):
    values = {p.name: p.default for p in plant.parameters}
    values["friction_cart"], values["friction_pivot"] = friction
    return [values[p.name] for p in plant.parameters]


def test_tracking_closes_the_loop(design):
    plant, _, gen_plant, laws = design
    g = plant.gains
    law = rf.nstsmc(laws, rf.model(laws), TRACKING, g.manifold, g.attractor, g.reaching)
    run = simulate_closed_loop(law.step, lambda o: o.u, gen_plant.dynamics, plant_params(laws),
                               (0.5, 0.0, 0.3, 0.0), step_size=STEP, n_steps=20000, max_substep=STEP)
    tail = slice(15000, None)
    assert np.max(np.abs([o.xi for o in run.outputs[tail]])) < 1e-2  # |y - y*| after 15 s
    assert np.max(np.abs(run.states[tail, 2])) < 0.1


def test_exact_form_is_singular_where_the_notes_say(design):
    # Regulation, no friction: b + d = 0 on omega sin(theta) = -3/(8 l) (docs/paper.md); b = sec^2 >= 1 never is.
    plant, der, _, laws = design
    assert len(der.singular_set) == 1
    theta = 0.3
    omega = -3.0 / (8.0 * 0.36 * math.sin(theta))
    l = next(p.symbol for p in plant.parameters if p.name == "l")
    assert float(der.singular_set[0].subs({der.q[1]: theta, l: 0.36})) == pytest.approx(omega, rel=1e-12)
    g = plant.gains
    out = rf.nstsmc(laws, rf.model(laws), Reference(), g.manifold, g.attractor, g.reaching).step(
        0.0, (0.0, 0.0, theta, omega), STEP)
    assert out.b + out.d == pytest.approx(0.0, abs=1e-12)
    assert out.b >= 1.0


def test_report_states_the_derivation_in_the_papers_terms(design):
    # The neglected term of the paper's form, in regulation without friction, is docs/paper.md's
    # D = (8/3) l omega sin(theta)/cos^2(theta); the report prints it and the virtual input tan(theta).
    from controllers.design.report import regulation, report

    plant, der, _, _ = design
    l = next(p.symbol for p in plant.parameters if p.name == "l")
    theta, omega = der.q[1], der.qd[1]
    assert sp.simplify(regulation(der, der.sliding.d) - sp.Rational(8, 3) * l * omega * sp.sin(theta) / sp.cos(theta) ** 2) == 0
    text = report(der)
    for heading in ("## 2. Equations of motion in the form (3)", "## 3. Class checks", "## 4. The transformation (4)",
                    "## 5. Regular form (4)-(5)", "## 6. The virtual input (48)", "## 7. The NSTSMC chain (6)-(17)",
                    "## 8. Baselines"):
        assert heading in text
    assert r"$$v = \tan{\left(\theta \right)}$$" in text
    assert r"d = \frac{8 l \dot{\theta} \sin{\left(\theta \right)}}{3 \cos^{2}{\left(\theta \right)}}" in text


def test_build_writes_modules_that_run_without_sympy(tmp_path, monkeypatch):
    import sys

    from controllers.design import build

    paths = build(str(EXAMPLE), str(tmp_path / "out"))
    assert [p.name for p in paths] == ["cart_pendulum_plant.py", "cart_pendulum_laws.py", "cart_pendulum_derivation.md"]
    monkeypatch.setitem(sys.modules, "sympy", None)  # any import of sympy now raises ImportError
    plant, laws = (import_generated(p) for p in paths[:2])
    out = rf.nstsmc(laws, rf.model(laws), Reference(), *(lambda g: (g.manifold, g.attractor, g.reaching))(
        load(EXAMPLE).gains)).step(0.0, (0.5, 0.0, 0.3, 0.0), STEP)
    assert math.isfinite(out.u) and len(plant.dynamics(0.0, (0.5, 0.0, 0.3, 0.0), out.u, plant_params(laws))) == 4


def test_a_refused_description_writes_nothing(tmp_path):
    from controllers.design import ClassError, build

    bad = tmp_path / "bad.toml"
    bad.write_text(EXAMPLE.read_text().replace("range = [-1.2, 1.2]", "range = [-2.0, 2.0]"))
    with pytest.raises(ClassError, match="Assumption 1 fails on the operating region"):
        build(str(bad), str(tmp_path / "out"))
    assert not (tmp_path / "out").exists()


QUADRATURE_PLANT = EXAMPLE.read_text()[:EXAMPLE.read_text().index("[dynamics]")] + '''[dynamics]
form = "direct"
F = { x = "0", theta = "g/l*sin(theta)" }
G = { x = "1/(M*sqrt(1 + cos(theta)^2/4))", theta = "-1/(M*l)" }
'''


def test_psi_without_closed_form_is_a_quadrature_within_its_bound(tmp_path):
    # psi' = -l / sqrt(1 + cos^2/4) is elliptic: sympy finds no antiderivative, the designer
    # integrates numerically and states a bound; scipy's adaptive quadrature is the second route.
    from scipy.integrate import quad

    from controllers.design import loads

    der = derive(loads(QUADRATURE_PLANT, "quadrature.toml"))
    assert der.psi.closed is None and der.psi.panels >= 1
    assert der.psi.error_bound <= 1e-12 * max(1.0, 0.36 * 1.2)
    _, law_path = write_modules(der, tmp_path)
    laws = import_generated(law_path)
    model = rf.model(laws)
    for theta in (-1.2, -0.7, -1e-3, 0.0, 0.4, 1.2):
        exact, quad_error = quad(lambda s: -0.36 / math.sqrt(1 + math.cos(s) ** 2 / 4), 0.0, theta, epsabs=1e-15)
        assert abs(laws.psi(theta, model) - exact) <= der.psi.error_bound + quad_error + 1e-15


def rbf_run(laws, gen_plant, plant, rbf, params):
    g = plant.gains
    law = rf.nstsmc(laws, rf.model(laws), plant.reference, g.manifold, g.attractor, g.reaching, rbf=rbf)
    return simulate_closed_loop(law.step, lambda o: o.u, gen_plant.dynamics, params, plant.initial,
                                step_size=STEP, n_steps=10000, max_substep=STEP)


def test_rbf_estimator_that_does_not_adapt_is_the_nominal_law(design):
    import dataclasses

    from controllers.design.description import loads

    plant, _, gen_plant, laws = design
    rbf = loads(EXAMPLE.read_text().replace("[gains.rbf]\n", "[gains.rbf]\ngamma_f = 0.0\ngamma_g = 0.0\n"),
                "x.toml").gains.rbf
    assert dataclasses.replace(rbf, gamma_f=20.0) == load(EXAMPLE).gains.rbf
    params = plant_params(laws)
    with_rbf = rbf_run(laws, gen_plant, plant, rbf, params)
    without = rbf_run(laws, gen_plant, plant, None, params)
    np.testing.assert_array_equal(with_rbf.inputs, without.inputs)


def test_rbf_estimator_cuts_the_error_under_mass_mismatch(design):
    # Both masses 20 % above the controller's nominal model; the estimator (defaults of the
    # cart-pendulum's rbf_* parameters, gamma_f = 20) lowers the IAE of theta at the same peak force.
    plant, _, gen_plant, laws = design
    rbf = load(EXAMPLE).gains.rbf
    heavy = plant_params(laws, M=2.5 * 1.2, m=0.23 * 1.2)
    runs = {name: rbf_run(laws, gen_plant, plant, r, heavy) for name, r in (("rbf", rbf), ("nominal", None))}
    iae = {name: np.sum(np.abs(run.states[:, 2])) * STEP for name, run in runs.items()}
    peak = {name: np.max(np.abs(run.inputs)) for name, run in runs.items()}
    assert iae["rbf"] < 0.95 * iae["nominal"]  # measured 0.145 against 0.160 rad s
    assert peak["rbf"] <= 1.01 * peak["nominal"]
    assert np.max(np.abs(runs["rbf"].states[-1000:, [0, 2]])) < 1e-3  # settled in the last second


SATURATION_CASES = {"regulation": Reference(), "sine 0.3 m, 5 s": Reference(0.0, Shape.SINE, 0.3, 5.0)}


@pytest.mark.parametrize("case", list(SATURATION_CASES))
@pytest.mark.parametrize("f_max", [12.0, 15.0, 20.0])
def test_generated_nstsmc_with_rbf_gives_the_hand_written_force_under_saturation(design, f_max, case):
    # Issue 25: with the force limited the old generated estimator adapted during saturation and
    # wound up (the rod past pi/2 at F_max = 12 and 15 N). The runtime holds the weights while
    # the input saturates, as the hand-written law does; both laws, RBF on at the cart's defaults,
    # are stepped along the hand-written closed loop and must give its force to 1e-12 of the peak.
    plant, _, _, laws = design
    reference = SATURATION_CASES[case]
    ref = {"x_ref": reference.offset, "ref_shape": int(reference.shape), "ref_amplitude": reference.amplitude,
           "ref_period": reference.period}
    hand = cart_pendulum_law("nstsmc", F_max=f_max, ref_target=1, **ref)  # the paper's y*, as the designed law's
    run = simulate_closed_loop(hand.step, lambda o: o.F, dynamics, CartPendulumParams(), (0.5, 0.0, 0.3, 0.0),
                               step_size=STEP, n_steps=8000, max_substep=STEP)
    ours = rf.law(laws, "nstsmc", F_max=f_max, ref_target=1,
                  **{("y_ref" if k == "x_ref" else k): v for k, v in ref.items()})
    assert ours.estimator is not None  # the designed cart's default: RBF on, as the hand-written one's
    outputs = [ours.step(t, s, STEP) for t, s in zip(run.time[:-1], run.states[:-1])]
    forces = np.array([o.u for o in outputs])
    worst = np.max(np.abs(forces - run.inputs)) / np.max(np.abs(run.inputs))
    print(f"F_max {f_max} N, {case}: max |F_generated - F_hand| / max |F_hand| = {worst:.2e}")
    assert worst <= AGREE
    saturated = np.abs(run.inputs) == f_max
    assert saturated.sum() >= 10  # the limit is active, where the weights are held
    assert np.max(np.abs(run.states[:, 2])) < 1.2  # the rod stays in the operating region
    np.testing.assert_allclose(ours.estimator.w_f, hand.estimator.w_f, rtol=AGREE, atol=AGREE)  # adapted alike, held alike
    if reference.shape == Shape.CONSTANT:
        assert np.max(np.abs(run.states[-1, [0, 2]])) < 1e-2  # settled


ZERO_DYNAMICS_RTOL = 1e-14  # of the peak: the generated and the hand-written zero dynamics, the same formula rounded apart


def test_a_designed_fmus_values_are_checked_once_on_the_way_to_the_law(design, monkeypatch):
    # Issue 27: resolve checks each; the nominal model, the gains and the RBF settings built from them do not again.
    from collections import Counter

    from controllers import fixed_time, interval, parameters, rbf

    laws = design[3]
    seen = Counter()

    def counting(name, value, valid, error=None):
        seen[name] += 1
        interval.check_value(name, value, valid, error)

    for module in (parameters, fixed_time, rbf, rf):
        monkeypatch.setattr(module, "check_value", counting)
    rf.law(laws, "nstsmc", rbf_on=True, ref_target=1)
    declared = [name for name, par in rf.parameters(laws, "nstsmc").items() if not isinstance(par.default, bool)]
    assert seen == dict.fromkeys(declared, 1)


def test_the_generated_zero_dynamics_are_the_hand_written_carts(design):
    # Issue 25: the designer's zero dynamics (q_1 held on x*), from its own psi_1 and Fbar_1, against
    # the hand-written cart's (controllers/cart_pendulum/law.py), at 64 seeded states and x*''; a^2 = 4l/(3g).
    _, der, _, laws = design
    assert laws.ZERO_DYNAMICS == "saddle" and laws.SHAPING_REFUSAL == "" and der.zero.kind == "saddle"
    ours, theirs = rf.zero_dynamics(laws, rf.model(laws)), CartPendulumModel().zero_dynamics()
    rng = np.random.default_rng(5)
    z, dz, x, dx, ddx = (rng.uniform(-lim, lim, 64) for lim in (1.2, 3.0, 2.0, 2.0, 5.0))
    want = theirs.accel(z, dz, x, dx, ddx)
    assert np.max(np.abs(ours.accel(z, dz, x, dx, ddx) - want)) <= ZERO_DYNAMICS_RTOL * np.max(np.abs(want))
    np.testing.assert_allclose(ours.psi(z), theirs.psi(z), rtol=0, atol=ZERO_DYNAMICS_RTOL)
    assert ours.a2 == pytest.approx(theirs.a2, rel=1e-15) and theirs.a2 == pytest.approx(4 * 0.36 / (3 * 9.81))
