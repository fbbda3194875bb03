"""The two-link arms (pendubot, acrobot) through the designer, and its guards (issue 24).

- The generated plants follow the textbook's closed-form equations (Spong's M(q), Coriolis and
  gravity terms, written out here independently of the Lagrangian in the description) to
  1e-12 at random states, and the plant FMUs follow a solve_ivp of those equations.
- The designed NSTSMC FMUs hold each arm from its file's initial state, nominal and with
  20 % heavier links.
- A sign the derivation cannot prove is refused (exit 2, one line, nothing written); a failed
  numerical check of the derivation is an internal error and nothing is written.
- The derivation is deterministic: two runs generate byte-identical modules; progress lines
  go to stderr unless --quiet.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers import regular_form as rf
from controllers.design import DerivationCheckError, DescriptionError, derive, import_generated, load, loads
from controllers.design import derivation as derivation_module
from controllers.design import law_module, plant_module
from orchestrator import cli
from orchestrator.engine.simulator import Simulator
from orchestrator.system.loader import load_system
from test_design_refusals import EXAMPLE

EXAMPLES = Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples"
AGREE = 1e-12  # generated plant vs the textbook's equations, relative to the acceleration's size
FMU_AGREE = 1e-9  # plant FMU vs solve_ivp at rtol 1e-11, per 1 ms step, relative to the peak (measured 4.9e-12)
STEP = 1e-3  # [s], the generated systems' step: every step recorded, so the held input is known
HEAVIER = 1.2  # links 20 % heavier than the controller's nominal model
SETTLED = 1e-2  # [rad] |q1| and |q2| over the run's last second


def pendubot_textbook(state, tau, p):
    """Spong and Block's pendubot in lumped parameters (angles from the upright): D q'' + h + phi = (tau, 0)."""
    q1, w1, q2, w2 = state
    t1, t2, t3, t4, t5, g = p["theta1"], p["theta2"], p["theta3"], p["theta4"], p["theta5"], p["g"]
    D = np.array([[t1 + t2 + 2 * t3 * math.cos(q2), t2 + t3 * math.cos(q2)], [t2 + t3 * math.cos(q2), t2]])
    h = np.array([-t3 * math.sin(q2) * (2 * w1 * w2 + w2**2), t3 * math.sin(q2) * w1**2])
    phi = np.array([-t4 * g * math.sin(q1) - t5 * g * math.sin(q1 + q2), -t5 * g * math.sin(q1 + q2)])
    return np.linalg.solve(D, np.array([tau, 0.0]) - h - phi)


def acrobot_textbook(state, tau, p):
    """Spong's acrobot in physical parameters (angles from the upright): D q'' + h + phi = (0, tau)."""
    q1, w1, q2, w2 = state
    m1, m2, l1, lc1, lc2, I1, I2, g = (p[k] for k in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g"))
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * math.cos(q2)) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * math.cos(q2)) + I2
    d22 = m2 * lc2**2 + I2
    h1 = -m2 * l1 * lc2 * math.sin(q2) * w2**2 - 2 * m2 * l1 * lc2 * math.sin(q2) * w2 * w1
    h2 = m2 * l1 * lc2 * math.sin(q2) * w1**2
    phi1 = -(m1 * lc1 + m2 * l1) * g * math.sin(q1) - m2 * lc2 * g * math.sin(q1 + q2)
    phi2 = -m2 * lc2 * g * math.sin(q1 + q2)
    return np.linalg.solve(np.array([[d11, d12], [d12, d22]]), np.array([0.0, tau]) - np.array([h1 + phi1, h2 + phi2]))


ARMS = {"pendubot": (pendubot_textbook, "Pendubot", ("theta1", "theta2", "theta3", "theta4", "theta5")),
        "acrobot": (acrobot_textbook, "Acrobot", ("m1", "m2", "I1", "I2"))}


@pytest.fixture(scope="module", params=list(ARMS))
def arm(request, designs):
    """(name, description, design folder) of one arm, designed once per session (conftest: test_native shares it)."""
    name = request.param
    return name, load(EXAMPLES / f"{name}.toml"), designs[name].folder


def test_the_generated_plant_is_the_textbooks(arm):
    name, plant, out = arm
    textbook = ARMS[name][0]
    physics = import_generated(out / "src" / "fmus" / "designed" / name / "physics.py")
    laws = import_generated(out / "src" / "controllers" / "designed" / name / "law.py")
    params = rf.parameter_type(f"{laws.NAME}Params", laws.PARAMETERS)()  # the plant FMU's own parameter type
    values = {x.name: x.default for x in plant.parameters}
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(200):
        state = (rng.uniform(-1, 1), rng.uniform(-2, 2), rng.uniform(-1.5, 1.5), rng.uniform(-2, 2))
        tau = rng.uniform(-1, 1)
        got = np.asarray(physics.dynamics(0.0, state, tau, params), dtype=float)
        want = textbook(state, tau, values)
        assert np.allclose(got[[0, 2]], [state[1], state[3]], rtol=0, atol=0)
        worst = max(worst, float(np.max(np.abs(got[[1, 3]] - want)) / max(1.0, float(np.max(np.abs(want))))))
    print(f"{name}: generated plant vs textbook, max relative difference {worst:.2e}")
    assert worst <= AGREE


def test_the_plant_fmu_follows_the_textbook_equations(arm):
    # The NSTSMC system with its controller's input recorded: the plant FMU's trajectory against
    # solve_ivp of the textbook equations driven by the same (zero-order-held) input.
    name, plant, out = arm
    textbook = ARMS[name][0]
    values = {x.name: x.default for x in plant.parameters}
    system = load_system(str(out / f"{name}_nstsmc.toml")).with_settings(stop_time=1.0, output_interval=STEP)
    record = ["plant.q1", "plant.w1", "plant.q2", "plant.w2", "controller.tau"]
    with Simulator(system, record) as sim:
        run = sim.run()
    t, u = run.time, run["controller.tau"]
    state = np.array([run["plant.q1"][0], run["plant.w1"][0], run["plant.q2"][0], run["plant.w2"][0]])
    ours = np.array([run[k] for k in record[:4]])
    worst = 0.0
    for k in range(len(t) - 1):  # u of row k + 1 was computed from row k and held over [t_k, t_k+1]
        def f(_, x):
            a1, a2 = textbook(x, float(u[k + 1]), values)
            return [x[1], a1, x[3], a2]
        state = solve_ivp(f, (t[k], t[k + 1]), state, rtol=1e-11, atol=1e-13, method="DOP853").y[:, -1]
        worst = max(worst, float(np.max(np.abs(state - ours[:, k + 1]) / np.maximum(np.max(np.abs(ours), axis=1), 1e-3))))
        state = ours[:, k + 1]  # restart from the FMU's state: the comparison is per step
    print(f"{name}: plant FMU vs solve_ivp of the textbook, max difference per step / peak {worst:.2e}")
    assert worst <= FMU_AGREE


@pytest.mark.parametrize("scale", [1.0, HEAVIER], ids=["nominal", "20 % heavier links"])
def test_the_designed_nstsmc_holds_the_arm(arm, scale):
    name, plant, out = arm
    heavier = {f"plant.{p}": dict((x.name, x.default) for x in plant.parameters)[p] * scale for p in ARMS[name][2]}
    system = load_system(str(out / f"{name}_nstsmc.toml"))
    with Simulator(system, ["plant.q1", "plant.q2", "controller.tau"]) as sim:
        run = sim.run(heavier)
    tail = run.time >= run.time[-1] - 1.0
    q1, q2 = float(np.max(np.abs(run["plant.q1"][tail]))), float(np.max(np.abs(run["plant.q2"][tail])))
    print(f"{name} x{scale}: over the last second max |q1| = {q1:.2e}, |q2| = {q2:.2e} rad; "
          f"peak |tau| = {float(np.max(np.abs(run['controller.tau']))):.3g} N m")
    assert q1 <= SETTLED and q2 <= SETTLED


# ---- guards of the derivation ---------------------------------------------------------------

def touching_gn() -> str:
    """The cart-pendulum with G_theta = (theta - 0.3141)^2/(M l): 0 at one point inside the range,
    positive everywhere else, so no grid sees a sign change and no interval proves a sign there."""
    start, end = EXAMPLE.index("[dynamics]"), EXAMPLE.index("[equilibrium]")
    return (EXAMPLE[:start] + '[dynamics]\nform = "direct"\nF = { x = "0", theta = "0" }\n'
            'G = { x = "1/M", theta = "(theta - 0.3141)^2/(M*l)" }\n\n' + EXAMPLE[end:])


def test_an_undecidable_sign_is_refused_naming_the_expression_and_the_range():
    with pytest.raises(DescriptionError, match=r"Assumption 1 cannot be decided on the operating region \(theta in "
                                               r"\[-1\.2, 1\.2\]\): the sign of G_n = .* is not proved near theta in "
                                               r"\[0\.31.*narrow the coordinates' range"):
        derive(loads(touching_gn(), "touching.toml"))


def test_the_refusal_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys):
    description = tmp_path / "touching.toml"
    description.write_text(touching_gn())
    out = tmp_path / "design"
    assert cli.main(["design", str(description), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "cannot be decided" in err, err
    assert not out.exists()


def test_a_failed_numerical_check_is_an_internal_error_and_writes_nothing(tmp_path, monkeypatch):
    # Phi made wrong by a small term: the check of Phi v + W against Fbar_1 must see it.
    real = derivation_module._virtual_input

    def wrong(*args):
        f0, s0, v, phi, w = real(*args)
        return f0, s0, v, phi + 1e-6 * args[1][0], w

    monkeypatch.setattr(derivation_module, "_virtual_input", wrong)
    out = tmp_path / "design"
    with pytest.raises(DerivationCheckError, match=r"internal error: the derivation's numerical check failed: Fbar_1 "
                                                   r"and Phi v \+ W differ by .* nothing was written"):
        cli.main(["design", str(EXAMPLES / "cart_pendulum.toml"), "--out", str(out), "--quiet"])
    assert not out.exists()


def test_a_closed_form_psi_on_a_complex_branch_is_not_taken(designs):
    # sympy's antiderivative of the pendubot's G_1/G_n is complex for theta2 > theta3 (logs of
    # complex numbers where the real form is an atan); the designer takes the quadrature. The
    # derivation is the one `orchestrate design` made of the shipped file (conftest's designs).
    der = designs["pendubot"].derived.der
    assert der.psi.closed is None and der.psi.error_bound <= 1e-12 * max(1.0, 1.5 * 1.2)


def test_two_derivations_generate_byte_identical_modules(designed):
    # The first derivation is the one `orchestrate design` made (its modules in the session's design
    # folder, tests/shared_designs.py; under xdist possibly in another process), the second this one.
    for name in ("cart_pendulum", "acrobot"):
        folder = designed(name).folder / "src"
        second = derive(load(EXAMPLES / f"{name}.toml"))
        assert (folder / "fmus" / "designed" / name / "physics.py").read_text(encoding="utf-8") == plant_module(second)
        assert (folder / "controllers" / "designed" / name / "law.py").read_text(encoding="utf-8") == law_module(second)


def test_progress_lines_on_stderr_unless_quiet(tmp_path, capsys):
    description = EXAMPLES / "inertia_wheel_pendulum.toml"
    from controllers.design.progress import Progress
    import io

    stream = io.StringIO()
    progress = Progress(stream)
    derive(load(description), progress)
    lines = stream.getvalue().splitlines()
    assert [what for what, _ in progress.steps][:3] == [
        "lumped parameters of the inertia matrix and the potential", "(3): F and G from the Lagrangian",
        "class checks: Assumption 1 (sign of G_n proved on the range), G_1/G_n of q_n alone"]
    assert all(line.startswith("design: ") and line.endswith(" s") for line in lines), lines
    assert len(lines) == len(progress.steps)
    quiet = Progress(io.StringIO(), enabled=False)
    derive(load(description), quiet)
    assert quiet.stream.getvalue() == "" and len(quiet.steps) == len(progress.steps)
