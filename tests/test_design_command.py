"""``orchestrate design PLANT.toml``: description file -> FMUs that close the loop (issue 17).

- The cart-pendulum through the command gives FMUs whose closed loop is the hand-written
  CartPendulum + CartPendulumNSTSMC's, both at their defaults (RBF on), in regulation and
  tracking a sine, to the round-off the loop itself amplifies.
- The crane, the TORA and the inertia-wheel pendulum each close the loop through their
  generated FMUs from their files' initial states, and track a moving y*.
- A refused description exits 2 with one message and writes nothing.
- The design folder's sweep and tune files load and check against its FMUs unchanged.
"""

import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

from controllers import Reference, Shape
from fmus.build import build_script
from orchestrator import cli
from orchestrator.api import read_sweep, read_tune
from orchestrator.engine.result import SimulationError
from orchestrator.errors import ConfigError
from orchestrator.engine.simulator import Simulator
from orchestrator.system.loader import load_system
from test_design_refusals import CASES, DERIVE_CASES

EXAMPLES = Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples"
STEP = 1e-3  # [s], the generated systems' step
CART_STOP = 6.0  # [s]
STATE = ("plant.x", "plant.v", "plant.theta", "plant.omega")
# The designed and the hand-written cart loops, compared signal by signal (max difference over
# the run relative to the signal's peak), asked to agree within ten times what the hand-written
# loop gives against itself with x0 moved by 1e-15 m (the closed loop's own amplification of
# round-off, measured in the same run), and never looser than AGREE. With the RBF estimator on
# (both defaults) the loop amplifies little: measured 5.5e-15 for F in regulation, the nudged
# loop 3.2e-15. (RBF off, the fixed-time terms |s|^eta, eta < 1, amplified it to about 7e-6.)
AGREE = 1e-12
SYMPY_IMPORT = re.compile(rb"^\s*(import|from) sympy\b", re.M)
SINE = {"controller.ref_shape": 1, "controller.ref_amplitude": 0.3, "controller.ref_period": 5.0}


def design(capsys, description, out=None):
    """Run ``orchestrate design``; (exit status, stdout, stderr)."""
    argv = ["design", str(description)] + ([] if out is None else ["--out", str(out)])
    status = cli.main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.fixture(scope="module")
def cart_design(designed):
    made = designed("cart_pendulum")  # through the command with --out, once per session (tests/shared_designs.py)
    assert made.status == 0, made.err
    return made.folder


def relative_differences(a, b, names):
    return {name: float(np.max(np.abs(a[name] - b[name])) / np.max(np.abs(b[name]))) for name in names}


PAPER = {"controller.ref_target": 1}  # the paper's y* (4): unshaped
# ref_target = 0 (both defaults): y* is shaped on each side by controllers/shaping.py, from zero dynamics that
# are equal but rounded differently (generated, and by hand); y*'''' is a Fourier series, whose round-off its
# fourth derivative multiplies by omega^4 (the two y*'''' differ by 1.5e-8 of 0.17 on this sine). Measured: F
# 2.4e-10 of its peak, inside what the tracking loop makes of a 1e-15 m nudge of x0 by itself (2.2e-9; in paper
# mode 1.9e-9, designed vs hand-written 1.1e-13).


@pytest.mark.parametrize("case, starts", [
    ("regulation from (0.5 m, 0.3 rad)", {"plant.x0": 0.5, "plant.theta0": 0.3}),
    ("sine 0.3 m, 5 s from rest, paper mode", {"plant.x0": 0.0, "plant.theta0": 0.0, **SINE, **PAPER}),
    ("sine 0.3 m, 5 s from rest, shaped", {"plant.x0": 0.0, "plant.theta0": 0.0, **SINE})])
def test_the_designed_cart_pendulum_fmus_close_the_loop_as_the_hand_written_ones(built, cart_design, case, starts):
    for name in ("CartPendulum", "CartPendulumNSTSMC"):
        built(name)
    record = [*STATE, "controller.F"]
    ours = load_system(str(cart_design / "cart_pendulum_nstsmc.toml")).with_settings(stop_time=CART_STOP,
                                                                                     output_interval=STEP)
    theirs = load_system("cart_pendulum_nstsmc").with_settings(stop_time=CART_STOP, output_interval=STEP)
    with Simulator(ours, record) as designed, Simulator(theirs, record) as hand_written:
        a = designed.run(starts)  # both at their defaults but the reference: the RBF estimator on
        b = hand_written.run(starts)
        nudged = hand_written.run({**starts, "plant.x0": starts["plant.x0"] + 1e-15})
    worst = relative_differences(a, b, record)
    floor = relative_differences(nudged, b, ["controller.F"])["controller.F"]
    print(f"{case}: designed vs hand-written, max difference / peak: "
          + ", ".join(f"{k} {v:.2e}" for k, v in worst.items()) + f"; hand-written nudged by 1e-15 m: F {floor:.2e}")
    assert len(a.time) == round(CART_STOP / STEP) + 1
    assert max(worst.values()) <= max(AGREE, 10 * floor)
    if "controller.ref_shape" not in starts:
        assert np.max(np.abs([a["plant.x"][-1], a["plant.theta"][-1]])) < 5e-2  # converging
    else:
        assert np.ptp(a["plant.x"]) >= 0.9 * 2 * SINE["controller.ref_amplitude"]  # the cart follows y*


def run_nstsmc(folder, snake, starts, record):
    system = load_system(str(folder / f"{snake}_nstsmc.toml"))
    with Simulator(system, record) as simulator:
        return simulator.run(starts)


def test_the_crane_moves_its_load_by_a_metre_and_damps_the_sway(designed):
    # Default folder ./gantry_crane/ (tests/shared_designs.py designs it without --out, once per
    # session); the check run is the description's: y* a smooth step of 1 m in 4 s from t = 1 s,
    # from a 0.2 rad sway.
    made = designed("gantry_crane")
    status, out, err = made.status, made.out, made.err
    assert status == 0 and all(line.startswith("design: ") for line in err.splitlines())  # progress only
    assert "the description's gains stabilise GantryCrane" in out
    folder = made.folder
    assert folder.name == "gantry_crane" and f"designed GantryCrane: {Path('gantry_crane') / 'gantry_crane_derivation.md'}" \
        in out.splitlines()  # the command's own paths: relative, in the folder it was run from
    assert sorted(p.name for p in folder.glob("*.fmu")) == ["GantryCrane.fmu", "GantryCraneLQR.fmu",
                                                            "GantryCraneNSTSMC.fmu", "GantryCraneSMC.fmu"]
    r = run_nstsmc(folder, "gantry_crane", {}, ["plant.x", "plant.theta", "controller.xi1"])
    assert r["plant.theta"][0] == 0.2
    tail = r.time >= 10.0
    assert np.max(np.abs(r["controller.xi1"][tail])) < 1e-6  # |y - y*| [m]
    assert np.max(np.abs(r["plant.x"][tail] - 1.0)) < 1e-6  # the cart, and the load under it, at 1 m
    assert np.max(np.abs(r["plant.theta"][tail])) < 1e-6  # no sway [rad]
    assert np.max(np.abs(r["plant.theta"])) < 0.5  # the move does not swing the load far


def test_the_tora_tracks_a_step_of_its_centre_of_mass_and_passes_the_check(designed):
    # Its file's tuned gains bring x from 3 mm into the check's 1 % (30 um) within its 40 s run
    # (stop_time: the spring's slow mode does not settle that far in 15 s).
    made = designed("tora")  # through the command with --out, once per session (tests/shared_designs.py)
    status, out, err, folder = made.status, made.out, made.err, made.folder
    assert status == 0 and all(line.startswith("design: ") for line in err.splitlines())  # progress only
    assert "for 40 s from x = 0.003" in out and "the description's gains stabilise Tora" in out
    record = ["plant.x", "plant.theta", "controller.xi1", "controller.y"]
    step = {"controller.ref_shape": 2, "controller.ref_amplitude": 0.002, "controller.ref_period": 4.0,
            "controller.ref_start": 1.0}  # y* steps by 2 mm over 4 s: the rotor must hold asin(2 mm / c)
    moving = run_nstsmc(folder, "tora", step, record)
    still = run_nstsmc(folder, "tora", {}, record)
    # E = 0 for the TORA (constant Phi): the tracking error does not see y* at all (to the
    # round-off the loop amplifies, 1e-6 of the 3 mm as for the cart above) ...
    np.testing.assert_allclose(moving["controller.xi1"], still["controller.xi1"], rtol=0, atol=1e-8)
    # ... and decays from the initial 3 mm (y = x at theta = 0; the controller's outputs are 0
    # before its first step) while y moves by the step.
    assert moving["controller.xi1"][1] == pytest.approx(0.003, rel=0.01)
    assert abs(moving["controller.xi1"][-1]) < 3e-5  # [m], after 40 s: inside the check's band
    assert moving["controller.y"][-1] == pytest.approx(0.002, abs=1e-4)
    c = 0.096 * 0.0592 / (1.3608 + 0.096)  # m e / (M + m) [m]: y = x + c sin(theta)
    assert moving["plant.theta"][-1] == pytest.approx(np.arcsin(0.002 / c), abs=0.05)  # the spring at rest, x ~ 0
    assert np.max(np.abs(moving["plant.theta"])) < 1.2  # inside the operating range, where G_n != 0
    # A sine of 2 cm, five times c = 3.9 mm (the most c sin(theta) can hold at rest, where the
    # spring keeps x at 0), swings the rotor out of the description's range |theta| <= 1.4 rad
    # (where G_n was checked): the controller discards that step, naming theta, its value, the
    # range and the time, before its powers overflow (they did, at a later step, before the
    # domain check), and does not die.
    sine = {"controller.ref_shape": 1, "controller.ref_amplitude": 0.02, "controller.ref_period": 4.0}
    with pytest.raises(SimulationError, match=r"controller at t = 0\.\d+: fmi2DoStep returned discard; FMU log: "
                                              r"controller: theta = 1\.4\d* at t = 0\.\d+ s is outside the "
                                              r"controller's domain \[-1\.4, 1\.4\]"):
        run_nstsmc(folder, "tora", sine, record)
    # ref_target 0 (the cart x follows x*) is refused for the TORA, naming why: the spring on x moves the rotor's
    # rest point with x* (controllers/design/zero_dynamics.py); its default is 1, the paper's y.
    with pytest.raises(SimulationError, match=r"ref_target = 0 \(the reference is x's\): Fbar_1 of the regular form "
                                              r"depends on x itself"):
        run_nstsmc(folder, "tora", {"controller.ref_target": 0}, record)


def test_the_inertia_wheel_pendulum_stays_up_and_tracks_a_sine(designed):
    made = designed("inertia_wheel_pendulum")  # through the command with --out, once per session
    assert made.status == 0 and "the description's gains stabilise InertiaWheelPendulum" in made.out
    sine = {"controller.ref_shape": 1, "controller.ref_amplitude": 0.02, "controller.ref_period": 10.0,
            "controller.ref_start": 1.0}
    r = run_nstsmc(made.folder, "inertia_wheel_pendulum", sine,
                   ["plant.theta", "plant.phi", "controller.xi1", "controller.y"])
    assert r["plant.theta"][0] == 0.2
    tail = r.time >= 10.0
    assert np.max(np.abs(r["controller.xi1"][tail])) < 1e-6  # |y - y*| [rad], as the law sees it
    # and from the plant's own state: y = theta - psi_1(phi) = theta + c phi (test_design_plants.py)
    c = 1.0e-4 / (2.0e-3 + 1.0e-4)
    target = np.array([Reference(0.0, Shape.SINE, 0.02, 10.0, start=1.0).derivatives(t)[0] for t in r.time])
    assert np.ptp(target[tail]) > 0.03  # y* moves over the tail [rad]
    assert np.max(np.abs(r["plant.theta"][tail] + c * r["plant.phi"][tail] - target[tail])) < 1e-6
    assert np.max(np.abs(r["plant.theta"])) <= 0.2 + 1e-9  # the pendulum never falls further than it started


@pytest.mark.parametrize("text, message", [(t, m) for t, _, m in CASES.values()] + list(DERIVE_CASES.values()),
                         ids=[*CASES, *DERIVE_CASES])
def test_a_refused_description_exits_2_with_one_message_and_writes_nothing(capsys, tmp_path, text, message):
    (tmp_path / "plant.toml").write_text(text)
    status, out, err = design(capsys, tmp_path / "plant.toml", tmp_path / "out")
    assert status == 2 and out == ""
    message_lines = [line for line in err.splitlines() if not line.startswith("design: ")]  # not the progress
    assert len(message_lines) == 1 and message_lines[0].startswith("orchestrate: error: ")
    assert re.search(message, message_lines[0])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plant.toml"]


def test_a_file_where_the_folder_should_be_exits_2(capsys, tmp_path):
    (tmp_path / "taken").write_text("")
    status, out, err = design(capsys, EXAMPLES / "gantry_crane.toml", tmp_path / "taken")
    assert status == 2 and f"--out {tmp_path / 'taken'} is a file; expected a folder (remove the file or give --out " \
                           f"DIR)" in err, err


def test_the_sweep_and_tune_files_check_against_the_designed_fmus(cart_design, tmp_path):
    sweep = read_sweep(cart_design / "sweep.toml", tmp_path / "sweep").plan
    assert len(sweep.runs) == 9  # three controllers x three initial x0
    assert {run.system for run in sweep.runs} == {f"cart_pendulum_{k}.toml" for k in ("nstsmc", "smc", "lqr")}
    tune = read_tune(cart_design / "tune.toml", tmp_path / "tune").plan
    assert sorted(tune.defaults) == [f"controller.{g}" for g in ("alpha1", "alpha2", "alpha_bar", "beta1", "beta2",
                                                                 "beta_bar")]
    assert not (tmp_path / "sweep").exists() and not (tmp_path / "tune").exists()  # prepared, nothing written


def test_no_fmu_carries_sympy_or_the_designer(cart_design):
    for fmu in cart_design.glob("*.fmu"):
        with zipfile.ZipFile(fmu) as archive:
            carried = [n for n in archive.namelist() if n.endswith(".py")]
            assert [n for n in carried if "/controllers/design/" in n or n.endswith("/fmus/design.py")] == []
            assert not any(SYMPY_IMPORT.search(archive.read(n)) for n in carried), fmu.name
            assert any(n.endswith("/fmus/designed/cart_pendulum/physics.py") for n in carried)


def test_an_overlay_may_not_replace_a_project_file(tmp_path):
    (tmp_path / "overlay" / "fmus").mkdir(parents=True)
    (tmp_path / "overlay" / "fmus" / "slave.py").write_text("")
    script = EXAMPLES.parents[2] / "fmus" / "templates" / "fmu.py"  # a working FMU script
    with pytest.raises(ValueError, match=r"overlay .*: fmus/slave.py would replace the project's own fmus/slave.py"):
        build_script(script, tmp_path / "dist", overlay=tmp_path / "overlay")


DESIGNED_REFUSALS = [  # (system, start value, the declared range as the orchestrator shows it)
    ("nstsmc", {"plant.l": -1.0}, r"\(0\.0, inf\)"),
    ("nstsmc", {"plant.m": -1.0}, r"\(0\.0, inf\)"),
    ("nstsmc", {"plant.friction_cart": -0.1}, r"\[0\.0, inf\)"),
    ("nstsmc", {"controller.alpha1": -1.0}, r"\(0\.0, inf\)"),
    ("nstsmc", {"controller.eta2": 1.0}, r"\(0\.0, 1\.0\)"),
    ("nstsmc", {"controller.l_nom": 0.0}, r"\(0\.0, inf\)"),
    ("nstsmc", {"controller.F_max": -1.0}, r"\[0\.0, inf\)"),
    ("nstsmc", {"controller.ref_shape": 3}, r"\[0, 2\]"),
    ("nstsmc", {"controller.ref_period": 0.0}, r"\(0\.0, inf\)"),
    ("nstsmc", {"controller.rbf_nodes": 0}, r"\[1, 16\]"),
    ("nstsmc", {"controller.rbf_nodes": 17}, r"\[1, 16\]"),  # the twins' RBF storage, declared for both
    ("nstsmc", {"controller.rbf_g_low": 1.5}, r"\(0\.0, 1\.0\]"),
    ("smc", {"controller.boundary": 0.0}, r"\(0\.0, inf\)"),
    ("lqr", {"controller.r_F": 0.0}, r"\(0\.0, inf\)"),
    ("lqr", {"controller.q_theta": -1.0}, r"\[0\.0, inf\)"),
]


@pytest.mark.parametrize("kind, start, shown", DESIGNED_REFUSALS)
def test_the_orchestrator_refuses_a_designed_fmus_bad_parameter_before_the_first_step(cart_design, kind, start, shown):
    # The range declared once (the description's parameters, controllers.regular_form's tables)
    # is the model description's min/max, which the orchestrator checks before it instantiates.
    (name, value), = start.items()
    system = load_system(str(cart_design / f"cart_pendulum_{kind}.toml")).with_settings(stop_time=0.01)
    with Simulator(system, ["plant.x"]) as simulator, pytest.raises(
            ConfigError, match=rf"start value of {re.escape(name)} \((Real|Integer)\): expected a value in {shown} "
                               rf"\(its declared min and max\), received {re.escape(repr(value))}"):
        simulator.run(start)


@pytest.mark.parametrize("fmu, name, value, message", [
    ("CartPendulum", "l", -1.0, r"l must be > 0, received -1\.0"),
    ("CartPendulumNSTSMC", "alpha1", -1.0, r"alpha1 must be > 0, received -1\.0"),
    ("CartPendulumNSTSMC", "l_nom", 0.0, r"l_nom must be > 0, received 0\.0"),
    ("CartPendulumNSTSMC", "F_max", -1.0, r"F_max must be >= 0, received -1\.0"),
    ("CartPendulumLQR", "r_F", 0.0, r"r_F must be > 0, received 0\.0"),
])
def test_the_designed_fmus_refuse_a_bad_parameter_themselves(cart_design, fmu, name, value, message):
    # A host that ignores min/max: the FMU's own check when initialization ends names the
    # parameter as the user sets it (F_max, not u_max; r_F, not "LQR weights").
    from fmpy import calloc, extract, free, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    path = cart_design / f"{fmu}.fmu"
    md = read_model_description(path)
    messages = []
    logger = fmi2CallbackLoggerTYPE(lambda env, instance, status, category, text: messages.append(text.decode()))
    callbacks = fmi2CallbackFunctions(logger=logger, allocateMemory=fmi2CallbackAllocateMemoryTYPE(calloc),
                                      freeMemory=fmi2CallbackFreeMemoryTYPE(free))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="it")
    slave.instantiate(callbacks=callbacks)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave.setReal([vr[name]], [value])
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    with pytest.raises(FMICallException) as failed:
        slave.exitInitializationMode()
    assert failed.value.status == 3  # fmi2Error
    assert len(messages) == 1 and re.fullmatch(f"it: {message}", messages[0]), messages
    slave.freeInstance()
