"""Engine, system loading and CLI, on the tiny test FMUs of tests/fmus/.

The loop x' = -k x is closed by Gain (y = -k u, sampled in do_step) and Integrator
(x += h u, exact for u held): Gauss-Seidel(gain, integ) is x_{k+1} = (1 - h k) x_k and
Jacobi adds one step of delay, x_{k+1} = x_k - h k x_{k-1}.
"""

from __future__ import annotations

import gc
import math
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmus.build import build_script
from orchestrator import (
    Component,
    ConfigError,
    Connection,
    MasterSettings,
    SimulationError,
    Simulator,
    System,
    builtin_systems,
    load_system,
    simulate,
)
from orchestrator.cli import main

RTOL = 1e-12  # the engine does the same floating-point operations as the recurrences
K, H, X0 = 2.0, 1e-3, 1.0
SOURCES = Path(__file__).parent / "fmus"


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    dest = tmp_path_factory.mktemp("fmus")
    for name in ("Integrator", "Gain", "Probe"):
        build_script(SOURCES / f"{name}.py", dest)
    return dest


def loop(fmu_dir: Path, coupling: str = "gauss-seidel", stop: float = 1.0, every: int = 10,
         order: tuple[str, ...] = ("gain", "integ"), start: float = 0.0) -> System:
    return System(
        (Component("gain", fmu_dir / "Gain.fmu", {"k": K}),
         Component("integ", fmu_dir / "Integrator.fmu", {"x0": X0})),
        (Connection("integ.x", "gain.u"), Connection("gain.y", "integ.u")),
        MasterSettings(start_time=start, stop_time=stop, step_size=H, output_interval=every * H,
                       coupling=coupling, order=order),
    )


def probe(fmu_dir: Path, **start: object) -> System:
    return System((Component("probe", fmu_dir / "Probe.fmu", start),), (),
                  MasterSettings(stop_time=0.1, step_size=H, output_interval=10 * H))


# -- coupling semantics -------------------------------------------------------------------

def test_gauss_seidel_is_the_delay_free_loop(fmu_dir: Path) -> None:
    result = simulate(loop(fmu_dir, "gauss-seidel"))
    steps = np.arange(len(result.time)) * 10
    np.testing.assert_allclose(result["integ.x"], (1 - H * K) ** steps * X0, rtol=RTOL, atol=0)
    assert result["integ.x"][-1] == pytest.approx((1 - H * K) ** 1000 * X0, rel=RTOL)
    # y is the gain's output after its step from t_k: -k x_k, one step behind the recorded x.
    np.testing.assert_allclose(result["gain.y"][1:], -K * (1 - H * K) ** (steps[1:] - 1) * X0, rtol=RTOL)


def test_jacobi_adds_one_step_of_delay(fmu_dir: Path) -> None:
    result = simulate(loop(fmu_dir, "jacobi", every=1))
    n = len(result.time) - 1
    x = [X0, X0]  # y(t0) = 0: the gain has not stepped yet, so x_1 = x_0
    for _ in range(1, n):
        x.append(x[-1] - H * K * x[-2])
    np.testing.assert_allclose(result["integ.x"], x, rtol=RTOL, atol=0)
    gauss_seidel = simulate(loop(fmu_dir, "gauss-seidel", every=1))["integ.x"]
    assert result["integ.x"][1] == X0 != gauss_seidel[1] == pytest.approx((1 - H * K) * X0, rel=RTOL)


def test_order_integrator_first_loses_the_first_step_only(fmu_dir: Path) -> None:
    # Gauss-Seidel(integ, gain): the integrator's first step sees y(t0) = 0; from then on the gain
    # has already sampled x_(k+1) when the integrator steps from t_(k+1), so x_k = (1 - h k)^(k-1) x0.
    result = simulate(loop(fmu_dir, "gauss-seidel", every=1, stop=0.1, order=("integ", "gain")))
    steps = np.arange(len(result.time))
    np.testing.assert_allclose(result["integ.x"][1:], (1 - H * K) ** (steps[1:] - 1) * X0, rtol=RTOL, atol=0)


# -- grid, record, reset, overrides --------------------------------------------------------

@pytest.mark.parametrize(("start", "stop", "every", "rows"), [
    (0.0, 1.0, 10, 101),
    (0.5, 0.5 + 0.077, 7, 12),  # 77 steps: 11 intervals of 7
    (0.1, 0.1 + 0.075, 7, 11),  # 75 steps: the run ends on the last grid point, step 70
])
def test_output_grid(fmu_dir: Path, start: float, stop: float, every: int, rows: int) -> None:
    result = simulate(loop(fmu_dir, stop=stop, every=every, start=start))
    assert len(result.time) == rows
    assert result.time.tolist() == [start + (j * every) * H for j in range(rows)]  # exact, not approx
    np.testing.assert_allclose(result["integ.x"][-1], (1 - H * K) ** ((rows - 1) * every) * X0, rtol=RTOL)


def test_reset_gives_bit_identical_reruns_and_overrides_last_one_run(fmu_dir: Path) -> None:
    with Simulator(loop(fmu_dir)) as simulator:
        first = simulator.run()
        doubled = simulator.run({"integ.x0": 2 * X0, "gain.k": "2.0"})  # strings as from the CLI
        again = simulator.run()
    for name in first.names:
        np.testing.assert_array_equal(first[name], again[name])
    np.testing.assert_array_equal(doubled["integ.x"], 2 * first["integ.x"])  # linear loop, exact
    assert first.complete and again.complete


def test_record_default_narrow_and_extend(fmu_dir: Path) -> None:
    system = loop(fmu_dir)
    assert simulate(system).names == ("gain.y", "integ.x")
    narrow = simulate(system, record=["integ.u", "gain.k"])
    assert narrow.names == ("integ.u", "gain.k")
    np.testing.assert_array_equal(narrow["gain.k"], np.full(len(narrow.time), K))
    assert narrow["integ.u"][0] == 0.0  # the start value: nothing propagates during initialization
    extended = simulate(system, {"integ.x0": 3.0}, record=["*", "integ.x0"])
    assert extended.names == ("gain.y", "integ.x", "integ.x0")
    assert extended["integ.x0"][-1] == 3.0


def test_fmu_resources_do_not_shadow_the_hosts_packages(fmu_dir: Path) -> None:
    before = list(sys.path)
    with Simulator(loop(fmu_dir)) as simulator:
        # pythonfmu put each FMU's resources folder first; the engine moved it behind the host's.
        assert sys.path[: len(before)] == before
        assert all(entry.endswith("resources") for entry in sys.path[len(before):])
        assert len(sys.path) == len(before) + 2  # one per extracted FMU file
        simulator.run()
    assert sys.path == before


def test_typed_start_values_and_records(fmu_dir: Path) -> None:
    with Simulator(probe(fmu_dir, enabled=False, label="p1"), record=["probe.*", "probe.mode", "probe.j"]) as sim:
        off = sim.run({"probe.u": 0.25, "probe.j": 2})
        on = sim.run({"probe.enabled": "true", "probe.mode": 0.0})
    assert off["probe.count"].dtype == np.int32 and off["probe.ok"].dtype == np.bool_
    assert off["probe.count"][-1] == 0 and on["probe.count"][-1] == 100
    assert off["probe.y"][-1] == 2.25 and off["probe.j"][-1] == 2 and on["probe.j"][-1] == 0
    assert off["probe.ok"].all()


# -- failures -------------------------------------------------------------------------------

def test_step_error_carries_partial_result_instance_time_and_log(fmu_dir: Path, engine: str) -> None:
    with Simulator(probe(fmu_dir, mode=1, fail_time=0.0255)) as simulator:
        with pytest.raises(SimulationError, match=r"probe at t = 0\.026.*fmi2DoStep.*failing at t=0\.026") as info:
            simulator.run()
        error = info.value
        assert error.instance == "probe" and error.time == 26 * H
        assert not error.result.complete
        assert error.result.time.tolist() == [0.0, 10 * H, 20 * H]  # the rows before the failure
        assert error.result["probe.count"].tolist() == [0, 10, 20]
        assert any("failing at t=0.026" in m.message and m.status == "error" for m in error.log)
        recovered = simulator.run({"probe.mode": 0})  # reset recovers the instance
    assert recovered.complete and recovered["probe.count"][-1] == 100


def test_log_reaches_its_simulator_after_another_one_closed(fmu_dir: Path, engine: str) -> None:
    # fmpy's logger proxy keeps one static logger per process: a Simulator's messages must not
    # go to (or crash in) the logger of another Simulator that is gone.
    with Simulator(probe(fmu_dir, mode=1, fail_time=0.0055, label="first")) as first:
        with Simulator(probe(fmu_dir, label="second")) as second:
            second.run()
        gc.collect()
        with pytest.raises(SimulationError, match=r"FMU log: first: failing at t=0\.006") as info:
            first.run()
    assert [m.message for m in info.value.log] == ["first: failing at t=0.006"]


@pytest.mark.parametrize(("fail_time", "bad_time", "rows"), [
    (0.0385, 40 * H, 5),  # NaN appears at t = 0.04, a grid point: that row is kept
    (0.0305, 32 * H, 4),  # NaN appears at t = 0.032, between grid points
])
def test_nan_output_names_variable_and_time(fmu_dir: Path, fail_time: float, bad_time: float, rows: int,
                                           engine: str) -> None:
    with pytest.raises(SimulationError, match=r"probe at t = .*non-finite value probe\.y = nan") as info:
        simulate(probe(fmu_dir, mode=2, fail_time=fail_time))
    error = info.value
    assert error.time == bad_time and error.instance == "probe"
    assert len(error.result.time) == rows
    assert math.isnan(error.result["probe.y"][-1]) == (rows == 5)


def test_initialization_error_reports_t0_and_the_log_and_is_recovered(fmu_dir: Path, engine: str) -> None:
    with Simulator(probe(fmu_dir)) as simulator:
        for _ in range(4):  # reset after a guarded exception (fmi2Error): no crash, no drift
            with pytest.raises(SimulationError, match=r"probe at t = 0\.0: fmi2ExitInitializationMode returned "
                                                      r"error during initialization.*mode 3 rejects") as info:
                simulator.run({"probe.mode": 3})
            assert info.value.time == 0.0 and len(info.value.result.time) == 0
            assert simulator.run()["probe.count"][-1] == 100


def test_nan_in_connected_output_is_caught_at_the_step(fmu_dir: Path, engine: str) -> None:
    system = System(
        (Component("probe", fmu_dir / "Probe.fmu", {"mode": 2, "fail_time": 0.0105}),
         Component("integ", fmu_dir / "Integrator.fmu")),
        (Connection("probe.y", "integ.u"),),
        MasterSettings(stop_time=0.1, step_size=H, output_interval=10 * H),
    )
    with pytest.raises(SimulationError, match=r"probe at t = 0\.012.*probe\.y = nan, integ\.x = nan"):
        simulate(system, record=["integ.x"])


# -- configuration errors -------------------------------------------------------------------

def test_settings_errors() -> None:
    with pytest.raises(ConfigError, match=r"integer multiple of step_size = 0\.001, received 0\.0015"):
        MasterSettings(stop_time=1.0, step_size=1e-3, output_interval=1.5e-3)
    with pytest.raises(ConfigError, match=r"stop_time must be > start_time = 1\.0, received 1\.0"):
        MasterSettings(start_time=1.0, stop_time=1.0, step_size=1e-3)
    with pytest.raises(ConfigError, match=r"step_size must be > 0, received 0\.0"):
        MasterSettings(stop_time=1.0, step_size=0.0)
    with pytest.raises(ConfigError, match=r"step_size: expected a number, received 'big' \(str\)"):
        MasterSettings(stop_time=1.0, step_size="big")
    with pytest.raises(ConfigError, match=r"unknown coupling 'jacoby'; did you mean 'jacobi'"):
        MasterSettings(stop_time=1.0, step_size=1e-3, coupling="jacoby")
    # A recording that could not be allocated is refused before anything runs (issue 29): 1e12 s every 10 ms.
    with pytest.raises(ConfigError, match=r"^stop_time: a run of 100,000,000,000,001 recorded rows \(from 0\.0 to "
                                          r"1000000000000\.0 s every 0\.01 s\); expected at most 10,000,000"):
        MasterSettings(stop_time=1e12, step_size=1e-3, output_interval=1e-2)
    assert MasterSettings(stop_time=1e12, step_size=1e-3, output_interval=1e6).n_outputs == 1_000_001


def test_structure_errors(fmu_dir: Path) -> None:
    gain, integ = Component("gain", fmu_dir / "Gain.fmu"), Component("integ", fmu_dir / "Integrator.fmu")
    settings = MasterSettings(stop_time=1.0, step_size=1e-3)
    with pytest.raises(ConfigError,
                       match=r"unknown instance 'gian' in connection integ\.x -> gian\.u; did you mean 'gain'"):
        System((gain, integ), (Connection("integ.x", "gian.u"),), settings)
    with pytest.raises(ConfigError, match=r"input gain\.u is connected twice, from integ\.x and from gain\.y"):
        System((gain, integ), (Connection("integ.x", "gain.u"), Connection("gain.y", "gain.u")), settings)
    with pytest.raises(ConfigError, match=r"'instance\.variable', received 'integx'"):
        Connection("integx", "gain.u")
    with pytest.raises(ConfigError, match=r"name 'gain' is used twice"):
        System((gain, gain), (), settings)
    with pytest.raises(ConfigError, match=r"order \['gain'\] misses \['integ'\]"):
        System((gain, integ), (), MasterSettings(stop_time=1.0, step_size=1e-3, order=("gain",)))
    with pytest.raises(ConfigError, match=r"instance name must be an identifier.*received 'a\.b'"):
        Component("a.b", fmu_dir / "Gain.fmu")


def test_model_errors(fmu_dir: Path) -> None:
    def system(connections: tuple[Connection, ...], **start: object) -> System:
        return System((Component("gain", fmu_dir / "Gain.fmu", start), Component("integ", fmu_dir / "Integrator.fmu"),
                       Component("probe", fmu_dir / "Probe.fmu")),
                      connections, MasterSettings(stop_time=1.0, step_size=1e-3))

    with pytest.raises(ConfigError, match=r"unknown variable of integ \(Integrator\.fmu\) 'xx'.*did you mean 'x'"):
        Simulator(system((Connection("integ.xx", "gain.u"),)))
    with pytest.raises(ConfigError, match=r"the source must have causality 'output', received 'input'"):
        Simulator(system((Connection("gain.u", "integ.u"),)))
    with pytest.raises(ConfigError, match=r"the target must have causality 'input', received 'output'"):
        Simulator(system((Connection("gain.y", "integ.x"),)))
    with pytest.raises(ConfigError, match=r"type mismatch.*received Real -> Integer"):
        Simulator(system((Connection("integ.x", "probe.j"),)))
    with pytest.raises(ConfigError,
                       match=r"start value of gain\.k \(Real\): expected a number, received 'two' \(str\)"):
        Simulator(system((), k="two"))
    with pytest.raises(ConfigError, match=r"gain\.y cannot be given a start value.*received causality='output'"):
        Simulator(system((), y=1.0))
    with pytest.raises(ConfigError, match=r"unknown variable of gain \(Gain\.fmu\) 'kk' in the overrides"):
        simulate(system(()), {"gain.kk": 1.0})
    with pytest.raises(ConfigError, match=r"unknown instance 'gian' in record; did you mean 'gain'"):
        Simulator(system(()), record=["gian.y"])
    with pytest.raises(ConfigError, match=r"cannot record probe\.label of type String"):
        Simulator(system(()), record=["probe.label"])


def test_fmu_file_errors(tmp_path: Path) -> None:
    settings = MasterSettings(stop_time=1.0, step_size=1e-3)
    not_zip = tmp_path / "text.fmu"
    not_zip.write_text("not an FMU")
    no_description = tmp_path / "empty.fmu"
    with zipfile.ZipFile(no_description, "w") as archive:
        archive.writestr("resources/readme.txt", "nothing")
    fmi1 = tmp_path / "fmi1.fmu"
    with zipfile.ZipFile(fmi1, "w") as archive:
        archive.writestr("modelDescription.xml", '<fmiModelDescription fmiVersion="1.0" modelName="m"/>')
    cases = [
        (tmp_path / "missing.fmu", r"missing\.fmu \(FMU of component 'c'\) does not exist"),
        (not_zip, r"text\.fmu \(FMU of component 'c'\) is not an FMU: expected a zip archive"),
        (no_description, r"empty\.fmu .* expected modelDescription\.xml at the root"),
        (fmi1, r"fmi1\.fmu .* is an FMI 1\.0 FMU; expected FMI 2\.0 or 3\.0"),
    ]
    for path, message in cases:
        with pytest.raises(ConfigError, match=message):
            Simulator(System((Component("c", path),), (), settings))


# -- TOML files -----------------------------------------------------------------------------

def write_system(tmp_path: Path, fmu_dir: Path, simulation: str = "stop_time = 0.5\nstep_size = 1e-3\n",
                 extra: str = "") -> Path:
    path = tmp_path / "loop.toml"
    path.write_text(f"""
[simulation]
{simulation}
output_interval = 0.01
coupling = "gauss-seidel"
order = ["gain", "integ"]

[components.gain]
fmu = "{fmu_dir / 'Gain.fmu'}"
[components.gain.start]
k = {K}

[components.integ]
fmu = "{fmu_dir / 'Integrator.fmu'}"
{extra}
[[connections]]
from = "integ.x"
to = "gain.u"

[[connections]]
from = "gain.y"
to = "integ.u"
""")
    return path


def test_load_system_from_toml(tmp_path: Path, fmu_dir: Path) -> None:
    system = load_system(write_system(tmp_path, fmu_dir))
    assert system.name == "loop" and system.order == ("gain", "integ")
    assert system.settings.output_every == 10 and system.settings.n_steps == 500
    assert system.component("gain").start["k"] == K
    assert simulate(system)["integ.x"][-1] == pytest.approx((1 - H * K) ** 500 * X0, rel=RTOL)
    # Settings from the caller complete a file without them, or override it.
    bare = load_system(write_system(tmp_path, fmu_dir, simulation=""), {"stop_time": 0.2, "step_size": 1e-3})
    assert bare.settings.n_steps == 200
    assert bare.with_settings(stop_time=0.3).settings.n_steps == 300


def test_toml_errors(tmp_path: Path, fmu_dir: Path) -> None:
    with pytest.raises(ConfigError, match=r"unknown key 'stop_tme' in \[simulation\].*did you mean 'stop_time'"):
        load_system(write_system(tmp_path, fmu_dir, simulation="stop_tme = 1.0\nstep_size = 1e-3"))
    with pytest.raises(ConfigError, match=r"unknown key 'fmus' in \[components\.integ\].*valid keys: fmu, start"):
        load_system(write_system(tmp_path, fmu_dir, extra="fmus = 'x'"))
    with pytest.raises(ConfigError, match=r"stop_time is missing: expected it in \[simulation\] or from the caller"):
        load_system(write_system(tmp_path, fmu_dir, simulation="step_size = 1e-3"))
    with pytest.raises(ConfigError, match=r"loop\.toml: unknown variable of integ .*'x1'.*did you mean .*'x0'"):
        load_system(write_system(tmp_path, fmu_dir, extra="start = { x1 = 2.0 }"))
    with pytest.raises(ConfigError, match=r"unknown built-in system 'cart_pendulum_open_lop'.*did you mean"):
        load_system("cart_pendulum_open_lop")
    broken = tmp_path / "broken.toml"
    broken.write_text("[simulation\n")
    with pytest.raises(ConfigError, match=r"broken\.toml: invalid TOML"):
        load_system(broken)


def test_builtin_open_loop_system_lets_the_rod_fall() -> None:
    assert "cart_pendulum_open_loop" in builtin_systems()
    result = simulate(load_system("cart_pendulum_open_loop"))
    theta = result["plant.theta"]
    assert theta[0] == 0.3 and result.time[-1] == pytest.approx(2.0, abs=1e-12)
    first_half_second = theta[result.time <= 0.5]
    assert np.all(np.diff(first_half_second) > 0)  # F = 0: the rod falls away from the upright
    assert theta.max() > math.pi / 2


# -- CLI ------------------------------------------------------------------------------------

def test_cli_run_writes_csv_and_summary(tmp_path: Path, fmu_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run.csv"
    status = main(["run", str(write_system(tmp_path, fmu_dir)), "--stop-time", "0.2", "--set", "integ.x0=2",
                   "--out", str(out)])
    assert status == 0
    expected = 2 * (1 - H * K) ** 200
    assert f"integ.x={expected:.6g}" in capsys.readouterr().out
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert out.read_text().splitlines()[0] == "time,gain.y,integ.x"
    assert table.shape == (21, 3) and table[-1, 2] == pytest.approx(expected, rel=RTOL)


def test_cli_errors(tmp_path: Path, fmu_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    system = str(write_system(tmp_path, fmu_dir))
    assert main(["run", system, "--set", "integ.xo=2"]) == 2
    assert "'xo' in the overrides; did you mean 'x' or 'x0'?" in capsys.readouterr().err
    assert main(["run", system, "--set", "x0"]) == 2
    assert main(["run", system, "--step-size", "3e-3"]) == 2
    assert "--step-size 0.003: the system's output_interval = 0.01 s is not a whole number of steps" in \
        capsys.readouterr().err  # the option is to blame, not the file (tests/test_newcomer.py)
    assert main(["sweep.toml"]) == 2
    assert main(["build", "CartPendulm"]) == 2
    assert "unknown project FMU 'CartPendulm'; did you mean 'CartPendulum'" in capsys.readouterr().err


def test_cli_failed_run_still_writes_the_partial_result(tmp_path: Path, fmu_dir: Path,
                                                        capsys: pytest.CaptureFixture[str], engine: str) -> None:
    path = tmp_path / "probe.toml"
    path.write_text(f"""
[simulation]
stop_time = 0.1
step_size = 1e-3
output_interval = 1e-2
[components.probe]
fmu = "{fmu_dir / 'Probe.fmu'}"
start = {{ mode = 1, fail_time = 0.0255 }}
""")
    out = tmp_path / "partial.csv"
    assert main(["run", str(path), "--out", str(out)]) == 1
    assert "probe at t = 0.026" in capsys.readouterr().err
    assert np.loadtxt(out, delimiter=",", skiprows=1).shape == (3, 4)


def test_the_project_fmus_run_their_own_code_in_a_process_that_has_the_project_imported(built) -> None:
    import fmus.slave  # the installed package, imported by this process

    system = load_system("cart_pendulum_nstsmc").with_settings(stop_time=0.01)
    with Simulator(system) as simulator:
        simulator.run()
        for component in system.components:
            with zipfile.ZipFile(component.fmu) as archive:
                module = archive.read("resources/slavemodule.txt").decode()
            namespace = f"_nstsmc_{module.rsplit('_', 1)[1]}"
            slave = sys.modules[f"{namespace}.fmus.slave"]
            # From an extracted copy of this FMU (the first this process extracted), not the project.
            assert slave is not fmus.slave
            assert Path(slave.__file__).parts[-4:] == ("resources", namespace, "fmus", "slave.py")
            assert not Path(slave.__file__).is_relative_to(Path(fmus.slave.__file__).parents[1])
