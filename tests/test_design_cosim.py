"""The cart-pendulum through the designer gives the hand-written controller FMUs' force (issue 17).

Routes compared: the controller FMUs CartPendulumNSTSMC and CartPendulumSMC (the hand-written
laws of controllers/cart_pendulum/law.py, RBF off: the generated law puts the centrifugal terms in
Fbar_n, the hand-written one in U, so with the estimator on the two would estimate different
functions) closing the loop on the CartPendulum FMU through the orchestrator, against the
law the designer generates from controllers/design/examples/cart_pendulum.toml with the same
gains, evaluated on the recorded plant states. Under Gauss-Seidel (controller, plant) the
controller samples the state at t_k and its F is recorded in the row of t_(k+1), so F in row
k + 1 is compared with the generated law at (t_k, state of row k); every row is recorded.
Regulation from (0.5 m, 0.3 rad), and tracking from rest at the origin, where the whole force
is the reference's: a sine and a smooth step (controllers/reference.py).
"""

import numpy as np
import pytest

from controllers import Reference, Shape
from controllers.design import derive, import_generated, load, write_modules
from orchestrator.engine.simulator import Simulator
from orchestrator.system.loader import load_system
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples" / "cart_pendulum.toml"
AGREE = 1e-12  # max |F_generated - F_FMU| over a run, relative to max |F_FMU| (issue 17)
STEP = 1e-3  # [s], the systems' step; recorded at every step
STOP = 6.0  # [s]
STATE = ("plant.x", "plant.v", "plant.theta", "plant.omega")
CASES = {  # name -> (reference, initial x0, theta0)
    "regulation": (Reference(), (0.5, 0.3)),
    "sine 0.3 m, 5 s": (Reference(0.0, Shape.SINE, 0.3, 5.0), (0.0, 0.0)),
    "smooth step 1 m in 3 s": (Reference(0.0, Shape.SMOOTH_STEP, 1.0, 3.0, start=0.5), (0.0, 0.0)),
}


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    plant = load(EXAMPLE)
    _, law_path = write_modules(derive(plant), tmp_path_factory.mktemp("generated"))
    return plant, import_generated(law_path)


def generated_law(kind, plant, laws, reference):
    g, model = plant.gains, laws.CartPendulumModel()
    if kind == "nstsmc":
        return laws.nstsmc(model, reference, g.manifold, g.attractor, g.reaching)
    return laws.linear_smc(model, reference, g.smc.lambda1, g.smc.lambda2, g.smc.k, g.smc.q, g.smc.boundary)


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
            reference, (x0, theta0) = CASES[case]
            starts = {"plant.x0": x0, "plant.theta0": theta0, "controller.x_ref": reference.offset,
                      "controller.ref_shape": int(reference.shape), "controller.ref_amplitude": reference.amplitude,
                      "controller.ref_period": reference.period, "controller.ref_start": reference.start,
                      "controller.ref_target": 1}  # the generated law's y*: the paper's output, not shaped
            if kind == "nstsmc":
                starts["controller.rbf_on"] = False
            cache[kind, case] = simulators[kind].run(starts)
        return cache[kind, case]

    yield run
    for simulator in simulators.values():
        simulator.close()


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("kind", ["nstsmc", "smc"])
def test_generated_law_gives_the_fmus_force_along_a_cosimulated_run(generated, cosimulated, kind, case):
    plant, laws = generated
    reference = CASES[case][0]
    r = cosimulated(kind, case)
    states = np.column_stack([r[name] for name in STATE])
    law = generated_law(kind, plant, laws, reference)
    outputs = [law.step(float(t), tuple(s), STEP) for t, s in zip(r.time[:-1], states[:-1])]
    ours, theirs = np.array([o.u for o in outputs]), r["controller.F"][1:]
    worst = np.max(np.abs(ours - theirs)) / np.max(np.abs(theirs))
    print(f"{kind}, {case}: max |F_generated - F_FMU| / max |F_FMU| = {worst:.2e}")
    assert worst <= AGREE
    assert len(ours) == round(STOP / STEP)  # every step compared
    if reference.shape == Shape.CONSTANT:  # a converging loop, not a diverging one
        assert np.max(np.abs(states[-1, [0, 2]])) < 5e-2
    else:
        # From rest at y* = 0 the force is all the reference's; the cart follows it, and the
        # feed-forward error E of (49') is there: Phi != Phi_0 = g, so a feed-forward through Phi gives another F.
        jets = np.array([reference.derivatives(float(t)) for t in r.time])
        assert np.ptp(r["plant.x"]) >= 0.9 * np.ptp(jets[:, 0])
        assert max(abs(o.e) for o in outputs) > 1e-6
