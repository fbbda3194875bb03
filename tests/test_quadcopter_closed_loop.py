"""Quadcopter flights through the FMUs with the engine: built-in systems quadcopter_nstsmc, quadcopter_fosmc.

Each run is shared by several assertions (module-scoped simulators, runs cached). Errors are
measured against the pure reference at the recorded times, which the controller's x_ref..psi_ref
outputs equal: after do_step(t_k, h) they are the reference at t_k + h, the recorded time.
"""

import numpy as np
import pytest

from controllers.fixed_time import reaching_law
from controllers.quadcopter import FlightReference, FlightShape
from controllers.quadcopter.params import parameters, quadcopter_law
from fmus.inprocess import simulate_closed_loop
from fmus.quadcopter.physics import QuadcopterParams, dynamics
from orchestrator.engine.simulator import Simulator
from orchestrator.plan.metrics import tracking_metrics
from orchestrator.engine.result import SimulationError
from orchestrator.errors import ConfigError
from orchestrator.system.loader import load_system

STOP = 12.0  # [s]
SETTLE = 10.0  # errors are judged after this time (issue: below 1 cm after 10 s)
TRACK_TOL = 0.01  # [m] NSTSMC position error after SETTLE, every case (the test prints the measured ones)
FOSMC_TOL = 0.01  # [m] FOSMC position error after SETTLE, nominal and disturbed
YAW_TOL = 0.01  # [rad] yaw error after SETTLE
TILT_BOUND = 0.3  # [rad] |phi|, |theta| over every run
AGREE_TOL = 1e-9  # FMU route vs in-process integration of the same pure functions (measured: 0)
TRAJ_TOL = 0.05  # sampled trajectory: forward difference vs reaching law + left out, relative to 1 + |value|
TRAJ_WINDOW = 20  # steps: skip samples this close to a zero of a manifold's argument (chi'' ~ |s|^(eps-2))
H = 1e-3
NOMINAL_IAE_RATIO = 1e-3  # NSTSMC over FOSMC, IAE x and y, nominal helix: "orders of magnitude"
DISTURBED_IAE_RATIO = 0.5  # NSTSMC over FOSMC, IAE z and psi, disturbed helix: "rejects it" (a quarter on the page)
REF_RTOL = 1e-12  # t_k + h in the controller vs t0 + (k + 1) h of the engine: round-off only
STATES = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")

DISTURBANCE = {f"plant.K_{c}": 1.0 for c in ("z", "phi", "theta", "psi")}  # the matched channels
MISMATCH_UP = {"plant.m": 0.78, "plant.Ix": 9e-3, "plant.Iy": 9e-3, "plant.Iz": 9e-3}  # +20 %
MISMATCH_DOWN = {"plant.m": 0.52, "plant.Ix": 6e-3, "plant.Iy": 6e-3, "plant.Iz": 6e-3}  # -20 %
STEP = {"controller.ref_shape": int(FlightShape.HOVER), "controller.ref_height": 1.0, "controller.ref_yaw": 1.0,
        "controller.ref_ramp": 2.0}
CASES = {
    "helix": {},
    "helix disturbed": DISTURBANCE,
    "helix mismatch": MISMATCH_UP,
    "step": STEP,
    "step disturbed": {**STEP, **DISTURBANCE},
    "step mismatch": {**STEP, **MISMATCH_DOWN},
    "figure eight": {"controller.ref_shape": int(FlightShape.FIGURE_EIGHT)},
}


def flight_reference(overrides):
    """The pure reference the controller builds from its parameters in ``overrides``."""
    table = parameters("nstsmc")
    p = {n: overrides.get(f"controller.ref_{n}", table[f"ref_{n}"].default)
         for n in ("shape", "height", "radius", "period", "climb", "yaw", "ramp")}
    return FlightReference(**p)


def errors(result, overrides):
    """Position error norm [m] and yaw error [rad] on the recorded grid."""
    ref = flight_reference(overrides)
    samples = [ref.sample(float(t)) for t in result.time]
    e = np.column_stack([result[f"plant.{a}"] - [getattr(s, a)[0] for s in samples] for a in ("x", "y", "z", "psi")])
    return np.sqrt((e[:, :3] ** 2).sum(axis=1)), np.abs(e[:, 3])


@pytest.fixture(scope="module")
def flights():
    """kind -> run(case): the cached Result of that case (one Simulator per kind)."""
    simulators, cache = {}, {}

    def run(kind, case, overrides=None):
        if (kind, case) not in cache:
            if kind not in simulators:
                simulators[kind] = Simulator(load_system(f"quadcopter_{kind}", {"stop_time": STOP}))
            cache[kind, case] = simulators[kind].run(CASES[case] if overrides is None else overrides)
        return cache[kind, case]

    yield run
    for simulator in simulators.values():
        simulator.close()


@pytest.mark.parametrize("case", list(CASES))
def test_nstsmc_tracks_below_a_centimetre_after_ten_seconds(flights, case):
    result = flights("nstsmc", case)
    pos, yaw = errors(result, CASES[case])
    late = result.time >= SETTLE
    print(f"NSTSMC {case}: position error after {SETTLE} s {pos[late].max():.2e} m (peak {pos.max():.2e}), "
          f"yaw {yaw[late].max():.2e} rad")
    assert pos[late].max() < TRACK_TOL
    assert yaw[late].max() < YAW_TOL
    # attitude bounded, rotor speeds inside their limits at every step
    assert max(np.abs(result["plant.phi"]).max(), np.abs(result["plant.theta"]).max()) < TILT_BOUND
    assert result["controller.limit_steps"][-1] == 0
    w = np.column_stack([result[f"controller.w{i}"] for i in range(1, 5)])[1:]
    assert w.min() > 0.0 and w.max() < parameters("nstsmc")["w_max"].default


def test_rbf_removes_the_mismatch_offset(flights):
    # The nominal law balances a constant thrust deficit with a standing error; the estimator removes it.
    plain = flights("nstsmc", "helix mismatch, no rbf", {**MISMATCH_UP, "controller.rbf_on": False})
    adaptive = flights("nstsmc", "helix mismatch")
    late = plain.time >= SETTLE
    e_plain, e_rbf = errors(plain, MISMATCH_UP)[0][late].max(), errors(adaptive, MISMATCH_UP)[0][late].max()
    print(f"mismatch +20 %: error after {SETTLE} s without RBF {e_plain:.2e} m, with RBF {e_rbf:.2e} m")
    assert e_rbf < 0.1 * e_plain
    assert adaptive["controller.g_hat_z"][-1] == pytest.approx(0.65 / 0.78, rel=0.05)  # b/m: true over nominal


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_reference_outputs_are_the_reference_at_the_recorded_time(flights, coupling):
    # Same instant as the plant's outputs in the row, whatever the coupling: metrics compare rows.
    if coupling == "gauss-seidel":
        result = flights("nstsmc", "helix")
    else:
        with Simulator(load_system("quadcopter_nstsmc", {"stop_time": 1.0, "coupling": coupling})) as simulator:
            result = simulator.run()
    ref = flight_reference({})
    for j in range(1, len(result.time)):
        sample = ref.sample(float(result.time[j]))
        for name in ("x", "y", "z", "psi"):
            assert result[f"controller.{name}_ref"][j] == pytest.approx(getattr(sample, name)[0], rel=REF_RTOL, abs=REF_RTOL)


def test_fmu_route_agrees_with_an_in_process_integration(flights):
    result = flights("nstsmc", "helix")
    every = 10  # the recording interval in steps
    run = simulate_closed_loop(quadcopter_law("nstsmc").step, lambda o: o.w, dynamics, QuadcopterParams(), (0.0,) * 12,
                               step_size=H, n_steps=3000, max_substep=1e-3)  # the first 3 s
    rows = len(run.time[::every])
    recorded = np.column_stack([result[f"plant.{v}"][:rows] for v in STATES])
    assert np.abs(recorded - run.states[::every]).max() <= AGREE_TOL
    for i in range(4):
        assert np.abs(result[f"controller.w{i + 1}"][1:rows] - run.inputs[every - 1::every, i][:rows - 1]).max() <= AGREE_TOL


def test_fosmc_tracks_and_restarts_its_memory_on_reset(flights):
    for case in ("helix", "helix disturbed", "figure eight"):
        result = flights("fosmc", case)
        pos, yaw = errors(result, CASES[case])
        late = result.time >= SETTLE
        print(f"FOSMC {case}: position error after {SETTLE} s {pos[late].max():.2e} m (peak {pos.max():.2e})")
        assert pos[late].max() < FOSMC_TOL and yaw[late].max() < YAW_TOL
        assert result["controller.limit_steps"][-1] == 0
    again = flights("fosmc", "helix again", {})  # the same simulator, reset after the disturbed run
    first = flights("fosmc", "helix")
    for name in ("plant.x", "plant.z", "controller.s_x", "controller.w1"):
        assert np.array_equal(again[name], first[name])


def test_sliding_variables_follow_the_derivation_along_a_cosimulated_trajectory():
    # From an offset start (so that the sliding variables are far from zero), every step
    # recorded, nominal plant, no RBF. With the inputs held over [t_k, t_k + h], the forward
    # difference of Upsilon is its rate at t_k (reaching law + left out, as derived) up to
    # O(h Upsilon''), hence TRAJ_TOL; Upsilon'' holds chi''' ~ |s|^(eps-3) near a zero of a
    # manifold's argument, so samples within TRAJ_WINDOW steps of one are skipped.
    start = {"controller.rbf_on": False, "plant.x0": 0.2, "plant.y0": -0.1, "plant.z0": 0.05, "plant.psi0": 0.1}
    system = load_system("quadcopter_nstsmc", {"stop_time": 3.0, "output_interval": H})
    with Simulator(system) as simulator:
        result = simulator.run(start)
    law, plant = quadcopter_law("nstsmc", rbf_on=False), QuadcopterParams()
    reaching = (law.vertical.reaching, law.yaw.reaching, law.horizontal.x.reaching, law.horizontal.y.reaching)
    states = np.column_stack([result[f"plant.{v}"] for v in STATES])
    sliding = np.column_stack([result[f"controller.{v}"] for v in ("s_z", "s_psi", "ups2_x", "ups2_y")])
    speeds = np.column_stack([result[f"controller.w{i}"] for i in range(1, 5)])
    limited = result["controller.n_limited"]

    def terms(k):  # row k + 1 holds what the controller computed from row k's state
        t, s = float(result.time[k]), tuple(float(v) for v in states[k])
        ref, dz, dpsi, hor = law.demands(t, s, H)
        tx, ty = hor.terms
        return ref, s, (dz.sliding, dpsi.sliding, tx.ups2, ty.ups2), (
            (s[2] - ref.z[0],), (s[8] - ref.psi[0],), (tx.xi, tx.ups1), (ty.xi, ty.ups1)), hor

    checked, worst = [0] * 4, [0.0] * 4
    for k in range(0, len(result.time) - 2):
        if limited[k + 1] or limited[k + 2]:
            continue  # a rotor at its limit: the law's input was not applied
        ref, s, pure, args, hor = terms(k)
        assert np.array_equal(pure, sliding[k + 1])  # the FMU computes the same pure functions
        if k % 5:
            continue
        args_next = terms(k + 1)[3]
        rate = dynamics(float(result.time[k]), s, tuple(float(w) for w in speeds[k + 1]), plant)
        scale = (rate[5] - ref.z[2]) / (rate[5] + plant.g)
        left_out = (0.0, 0.0, hor.terms[0].residual_gain * rate[3] * scale, hor.terms[1].residual_gain * rate[4] * scale)
        fd = (sliding[k + 2] - sliding[k + 1]) / H
        for i in range(4):
            if any(abs(a) < TRAJ_WINDOW * abs(b - a) for a, b in zip(args[i], args_next[i])):
                continue
            want = reaching_law(pure[i], reaching[i]) + left_out[i]
            worst[i] = max(worst[i], abs(fd[i] - want) / (1.0 + abs(want)))
            checked[i] += 1
    print(f"trajectory check: samples {checked}, worst relative error {[f'{w:.1e}' for w in worst]}")
    assert min(checked) > 300
    assert max(worst) < TRAJ_TOL


def test_a_bad_gain_is_named_at_initialization():
    system = load_system("quadcopter_nstsmc", {"stop_time": 0.01})
    with Simulator(system) as simulator:
        # Before the run, from the model description's min (the declared range alpha_bar_x > 0).
        with pytest.raises(ConfigError, match=r"controller\.alpha_bar_x \(Real\): expected a value in \(0\.0, inf\) "
                                              r".*received -2\.0"):
            simulator.run({"controller.alpha_bar_x": -2.0})


def test_the_comparison_verdicts(flights):
    # docs/paper-reproduction.md (b), errors against the reference outputs (same instant):
    # nominal, the NSTSMC's horizontal IAE is orders of magnitude below the FOSMC's; under the
    # disturbance it wins on z and psi and loses on x and y.
    def iae(kind, case, axis):
        r = flights(kind, case)
        return tracking_metrics(r.time, r[f"plant.{axis}"], r[f"controller.{axis}_ref"], band=1e-2)["iae"]

    for axis in ("x", "y"):
        assert iae("nstsmc", "helix", axis) < NOMINAL_IAE_RATIO * iae("fosmc", "helix", axis)
        assert iae("nstsmc", "helix disturbed", axis) > iae("fosmc", "helix disturbed", axis)
    for axis in ("z", "psi"):
        assert iae("nstsmc", "helix disturbed", axis) < DISTURBED_IAE_RATIO * iae("fosmc", "helix disturbed", axis)
