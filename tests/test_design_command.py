"""``orchestrate design PLANT.toml``: description file -> FMUs that close the loop (issue 17).

- The cart-pendulum through the command gives FMUs whose closed loop is the hand-written
  CartPendulum + CartPendulumNSTSMC's (RBF off: test_design_cosim.py says why), in regulation
  and tracking a sine, to the round-off the loop itself amplifies.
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
from orchestrator.engine.simulator import Simulator
from orchestrator.system.loader import load_system
from test_design_refusals import CASES, DERIVE_CASES

EXAMPLES = Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples"
STEP = 1e-3  # [s], the generated systems' step
CART_STOP = 6.0  # [s]
STATE = ("plant.x", "plant.v", "plant.theta", "plant.omega")
# The designed and the hand-written cart loops, compared signal by signal (max difference over
# the run relative to the signal's peak). Not 1e-12 as the law alone (test_design_cosim.py): the
# fixed-time terms |s|^eta (eta < 1) amplify round-off in closed loop; the hand-written loop
# against itself with x0 moved by 1e-15 m differs by about 7e-6 of the peak force (asserted
# below as ROUNDOFF_FLOOR), so the designed loop is asked to agree within ten times that.
AGREE = 1e-4
ROUNDOFF_FLOOR = 1e-6
SYMPY_IMPORT = re.compile(rb"^\s*(import|from) sympy\b", re.M)
SINE = {"controller.ref_shape": 1, "controller.ref_amplitude": 0.3, "controller.ref_period": 5.0}


def design(capsys, description, out=None):
    """Run ``orchestrate design``; (exit status, stdout, stderr)."""
    argv = ["design", str(description)] + ([] if out is None else ["--out", str(out)])
    status = cli.main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.fixture(scope="module")
def cart_design(tmp_path_factory):
    out = tmp_path_factory.mktemp("cart") / "design"
    status = cli.main(["design", str(EXAMPLES / "cart_pendulum.toml"), "--out", str(out)])
    assert status == 0
    return out


def relative_differences(a, b, names):
    return {name: float(np.max(np.abs(a[name] - b[name])) / np.max(np.abs(b[name]))) for name in names}


@pytest.mark.parametrize("case, starts", [("regulation from (0.5 m, 0.3 rad)", {"plant.x0": 0.5, "plant.theta0": 0.3}),
                                          ("sine 0.3 m, 5 s from rest", {"plant.x0": 0.0, "plant.theta0": 0.0, **SINE})])
def test_the_designed_cart_pendulum_fmus_close_the_loop_as_the_hand_written_ones(built, cart_design, case, starts):
    for name in ("CartPendulum", "CartPendulumNSTSMC"):
        built(name)
    record = [*STATE, "controller.F"]
    ours = load_system(str(cart_design / "cart_pendulum_nstsmc.toml")).with_settings(stop_time=CART_STOP,
                                                                                     output_interval=STEP)
    theirs = load_system("cart_pendulum_nstsmc").with_settings(stop_time=CART_STOP, output_interval=STEP)
    with Simulator(ours, record) as designed, Simulator(theirs, record) as hand_written:
        a = designed.run(starts)  # the designed NSTSMC has no [gains.rbf]: the nominal model
        paper = {"controller.rbf_on": False, "controller.ref_target": 1}  # the designed law's y*: not shaped
        b = hand_written.run({**starts, **paper})
        nudged = hand_written.run({**starts, "plant.x0": starts["plant.x0"] + 1e-15, **paper})
    worst = relative_differences(a, b, record)
    floor = relative_differences(nudged, b, ["controller.F"])["controller.F"]
    print(f"{case}: designed vs hand-written, max difference / peak: "
          + ", ".join(f"{k} {v:.2e}" for k, v in worst.items()) + f"; hand-written nudged by 1e-15 m: F {floor:.2e}")
    assert len(a.time) == round(CART_STOP / STEP) + 1
    assert max(worst.values()) <= AGREE
    assert floor >= ROUNDOFF_FLOOR  # the round-off amplification AGREE allows for is there
    if "controller.ref_shape" not in starts:
        assert np.max(np.abs([a["plant.x"][-1], a["plant.theta"][-1]])) < 5e-2  # converging
    else:
        assert np.ptp(a["plant.x"]) >= 0.9 * 2 * SINE["controller.ref_amplitude"]  # the cart follows y*


def run_nstsmc(folder, snake, starts, record):
    system = load_system(str(folder / f"{snake}_nstsmc.toml"))
    with Simulator(system, record) as simulator:
        return simulator.run(starts)


def test_the_crane_moves_its_load_by_a_metre_and_damps_the_sway(capsys, tmp_path, monkeypatch):
    # Default folder ./gantry_crane/; the check run is the description's: y* a smooth step of 1 m
    # in 4 s from t = 1 s, from a 0.2 rad sway.
    monkeypatch.chdir(tmp_path)
    status, out, err = design(capsys, EXAMPLES / "gantry_crane.toml")
    assert status == 0 and all(line.startswith("design: ") for line in err.splitlines())  # progress only
    assert "the description's gains stabilise GantryCrane" in out
    folder = tmp_path / "gantry_crane"
    assert sorted(p.name for p in folder.glob("*.fmu")) == ["GantryCrane.fmu", "GantryCraneLQR.fmu",
                                                            "GantryCraneNSTSMC.fmu", "GantryCraneSMC.fmu"]
    r = run_nstsmc(folder, "gantry_crane", {}, ["plant.x", "plant.theta", "controller.xi1"])
    assert r["plant.theta"][0] == 0.2
    tail = r.time >= 10.0
    assert np.max(np.abs(r["controller.xi1"][tail])) < 1e-6  # |y - y*| [m]
    assert np.max(np.abs(r["plant.x"][tail] - 1.0)) < 1e-6  # the cart, and the load under it, at 1 m
    assert np.max(np.abs(r["plant.theta"][tail])) < 1e-6  # no sway [rad]
    assert np.max(np.abs(r["plant.theta"])) < 0.5  # the move does not swing the load far


def test_the_tora_tracks_a_step_of_its_centre_of_mass_and_passes_the_check(capsys, tmp_path):
    # Its file's tuned gains bring x from 3 mm into the check's 1 % (30 um) within its 40 s run
    # (stop_time: the spring's slow mode does not settle that far in 15 s).
    status, out, err = design(capsys, EXAMPLES / "tora.toml", tmp_path / "tora")
    assert status == 0 and all(line.startswith("design: ") for line in err.splitlines())  # progress only
    assert "for 40 s from x = 0.003" in out and "the description's gains stabilise Tora" in out
    record = ["plant.x", "plant.theta", "controller.xi1", "controller.y"]
    step = {"controller.ref_shape": 2, "controller.ref_amplitude": 0.002, "controller.ref_period": 4.0,
            "controller.ref_start": 1.0}  # y* steps by 2 mm over 4 s: the rotor must hold asin(2 mm / c)
    moving = run_nstsmc(tmp_path / "tora", "tora", step, record)
    still = run_nstsmc(tmp_path / "tora", "tora", {}, record)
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
        run_nstsmc(tmp_path / "tora", "tora", sine, record)


def test_the_inertia_wheel_pendulum_stays_up_and_tracks_a_sine(capsys, tmp_path):
    status, out, err = design(capsys, EXAMPLES / "inertia_wheel_pendulum.toml", tmp_path / "iwp")
    assert status == 0 and "the description's gains stabilise InertiaWheelPendulum" in out
    sine = {"controller.ref_shape": 1, "controller.ref_amplitude": 0.02, "controller.ref_period": 10.0,
            "controller.ref_start": 1.0}
    r = run_nstsmc(tmp_path / "iwp", "inertia_wheel_pendulum", sine,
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
    script = EXAMPLES.parents[2] / "fmus" / "cart_pendulum" / "fmi2" / "CartPendulum.py"
    with pytest.raises(ValueError, match=r"overlay .*: fmus/slave.py would replace the project's own fmus/slave.py"):
        build_script(script, tmp_path / "dist", overlay=tmp_path / "overlay")


@pytest.mark.parametrize("start, message", [
    ({"plant.l": -1.0}, r"plant: parameter l: expected a value in \(0, inf\), received -1\.0"),
    ({"controller.alpha1": -1.0}, r"controller: alpha1 must be > 0, received -1\.0"),
    ({"controller.l_nom": 0.0}, r"controller: parameter l: expected a value in \(0, inf\), received 0\.0"),
])
def test_the_designed_fmus_refuse_a_bad_parameter_when_initialization_ends(cart_design, start, message):
    system = load_system(str(cart_design / "cart_pendulum_nstsmc.toml")).with_settings(stop_time=0.01)
    with Simulator(system, ["plant.x"]) as simulator, pytest.raises(SimulationError, match=message):
        simulator.run(start)
