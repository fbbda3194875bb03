"""The cart-pendulum through the designer gives the hand-written controller FMUs' force (issue 17).

Routes compared: the controller FMUs CartPendulumNSTSMC (RBF on, its default) and
CartPendulumSMC (the hand-written laws of controllers/cart_pendulum/law.py) closing the loop on
the CartPendulum FMU through the orchestrator, against the law the designer generates from
controllers/design/examples/cart_pendulum.toml with the same gains (its defaults, RBF on),
stepped along the recorded plant states, its estimator adapting as it goes. The generated law
puts the centrifugal terms in Fbar_n, the hand-written one in U; at rbf_gamma_g = 0 (the
default) the two inputs are the same, and under a force limit both hold the weights. Under Gauss-Seidel (controller, plant) the
controller samples the state at t_k and its F is recorded in the row of t_(k+1), so F in row
k + 1 is compared with the generated law at (t_k, state of row k); every row is recorded.
Regulation from (0.5 m, 0.3 rad), and tracking from rest at the origin, where the whole force
is the reference's: a sine and a smooth step (controllers/reference.py).
"""

from dataclasses import asdict

import numpy as np
import pytest

from controllers import Reference, Shape
from controllers.blocks import LinearGains
from controllers import regular_form as rf
from controllers.design import derive, import_generated, load, write_modules
from orchestrator.engine.simulator import Simulator
from orchestrator.system.loader import load_system
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples" / "cart_pendulum.toml"
AGREE = 1e-12  # max |F_generated - F_FMU| over a run, relative to max |F_FMU| (issue 17)
STEP = 1e-3  # [s], the systems' step; recorded at every step
STOP = 6.0  # [s]
STATE = ("plant.x", "plant.v", "plant.theta", "plant.omega")
CASES = {  # name -> (reference, initial x0, theta0, F_max)
    "regulation": (Reference(), (0.5, 0.3), 0.0),
    "sine 0.3 m, 5 s": (Reference(0.0, Shape.SINE, 0.3, 5.0), (0.0, 0.0), 0.0),
    "smooth step 1 m in 3 s": (Reference(0.0, Shape.SMOOTH_STEP, 1.0, 3.0, start=0.5), (0.0, 0.0), 0.0),
    "regulation, F_max 15 N": (Reference(), (0.5, 0.3), 15.0),
}


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    plant = load(EXAMPLE)
    _, law_path = write_modules(derive(plant), tmp_path_factory.mktemp("generated"))
    return plant, import_generated(law_path)


def generated_law(kind, plant, laws, reference, f_max):
    # The description's gains and RBF settings (the FMUs' defaults), on the test's reference itself.
    g, model = plant.gains, rf.model(laws)
    limit = rf.input_limit(laws, f_max)
    if kind == "nstsmc":
        return rf.nstsmc(laws, model, reference, g.manifold, g.attractor, g.reaching, limit, rbf=g.rbf)
    return rf.linear_smc(laws, model, reference, LinearGains(**asdict(g.smc)), limit)


@pytest.fixture(scope="module")
def cosimulated(built):
    """(kind, case) -> the recorded run of the hand-written controller FMU on the plant FMU."""
    simulators, cache = {}, {}

    def run(kind, case):
        if (kind, case) not in cache:
            if kind not in simulators:
                for name in ("CartPendulum", f"CartPendulum{kind.upper()}"):
                    built(name)
                system = load_system(f"cart_pendulum_{kind}").with_settings(stop_time=STOP, output_interval=STEP)
                simulators[kind] = Simulator(system, record=[*STATE, "controller.F"])
            reference, (x0, theta0), f_max = CASES[case]
            starts = {"plant.x0": x0, "plant.theta0": theta0, "controller.x_ref": reference.offset,
                      "controller.ref_shape": int(reference.shape), "controller.ref_amplitude": reference.amplitude,
                      "controller.ref_period": reference.period, "controller.ref_start": reference.start,
                      "controller.F_max": f_max,
                      "controller.ref_target": 1}  # the generated law's y*: the paper's output, not shaped
            cache[kind, case] = simulators[kind].run(starts)
        return cache[kind, case]

    yield run
    for simulator in simulators.values():
        simulator.close()


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("kind", ["nstsmc", "smc"])
def test_generated_law_gives_the_fmus_force_along_a_cosimulated_run(generated, cosimulated, kind, case):
    plant, laws = generated
    reference, _, f_max = CASES[case]
    r = cosimulated(kind, case)
    states = np.column_stack([r[name] for name in STATE])
    law = generated_law(kind, plant, laws, reference, f_max)
    outputs = [law.step(float(t), tuple(s), STEP) for t, s in zip(r.time[:-1], states[:-1])]
    ours, theirs = np.array([o.u for o in outputs]), r["controller.F"][1:]
    worst = np.max(np.abs(ours - theirs)) / np.max(np.abs(theirs))
    print(f"{kind}, {case}: max |F_generated - F_FMU| / max |F_FMU| = {worst:.2e}")
    assert worst <= AGREE
    assert len(ours) == round(STOP / STEP)  # every step compared
    if f_max:
        assert np.sum(np.abs(theirs) == f_max) >= 10  # the limit was active
    if reference.shape == Shape.CONSTANT:  # a converging loop, not a diverging one
        assert np.max(np.abs(states[-1, [0, 2]])) < 5e-2
    else:
        # From rest at y* = 0 the force is all the reference's; the cart follows it, and the
        # feed-forward error E of (49') is there: Phi != Phi_0 = g, so a feed-forward through Phi gives another F.
        jets = np.array([reference.derivatives(float(t)) for t in r.time])
        assert np.ptp(r["plant.x"]) >= 0.9 * np.ptp(jets[:, 0])
        assert max(abs(o.e) for o in outputs) > 1e-6
