"""SSP 1.0: orchestrate export-ssp writes a standard archive that fmpy runs and the orchestrator reads back.

fmpy's ``simulate_ssp`` is a Jacobi master that starts every connector at 0 and records, at
time t_k, the values after the step from t_k (so its row k is the orchestrator's row k+1):

- from a start where the plant's outputs are 0 (the cart at rest at x = 0, tracking
  x_ref = 0.5 m), its first controller sample equals the orchestrator's, and the two masters
  must agree bit for bit;
- from the built-in start (x0, theta0) = (0.5 m, 0.3 rad) its controller samples the zeros
  at t0 instead of the plant's state (F_0 = 0 instead of 60 N); that one step of another
  force is all that differs, within SSP_FIRST_SAMPLE_ATOL.
"""

import dataclasses
import hashlib
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssd, read_ssv

from orchestrator.cli import main
from orchestrator.engine.simulator import Simulator
from orchestrator.errors import ConfigError
from orchestrator.plan.sources import export_source
from orchestrator.system.ssp import export_ssp, read_ssp
from orchestrator.system.loader import load_system

SSP_ATOL = 0.0  # fmpy's master vs the orchestrator's Jacobi, same first sample: bit-identical (measured 0)
SSP_FIRST_SAMPLE_ATOL = 5e-3  # [m, rad] with fmpy's zero first sample (measured 2.2e-3 over the first 2 s)
STOP = 2.0  # [s]
STEP = 1e-3
SIGNALS = ("plant.x", "plant.v", "plant.theta", "plant.omega", "controller.F")
LIBCOSIM_ATOL = 1e-9  # [m, m/s, rad, rad/s, N] libcosim vs our Jacobi over 10 s (measured 2.2e-13, on F)

LIBCOSIM = textwrap.dedent("""
    import sys
    import numpy as np
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    archive, steps, step_ns, out, signals = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5:]
    execution = CosimExecution.from_ssp_file(ssp_path=archive, step_size=step_ns)
    series = CosimObserver.create_time_series(buffer_size=steps + 1)
    last = CosimObserver.create_last_value()
    execution.add_observer(series)
    execution.add_observer(last)
    slaves = {info.name.decode(): info.index for info in execution.slave_infos()}
    refs = {name: {v.name.decode(): v.reference for v in execution.slave_variables(index)}
            for name, index in slaves.items()}
    ends = [signal.split(".") for signal in signals]
    for instance, variable in ends:
        series.start_time_series(slave_index=slaves[instance], value_reference=refs[instance][variable],
                                 variable_type=CosimVariableType.REAL)
    assert execution.simulate_until(target_time=steps * step_ns)
    columns = []
    for instance, variable in ends:
        # libcosimpy drops the last sample it reads (it counts step 0 as unfilled): the last-value
        # observer has it.
        times, numbers, values = series.time_series_real_samples(
            slave_index=slaves[instance], value_reference=refs[instance][variable], from_step=0, sample_count=steps + 1)
        assert list(numbers) == list(range(steps)) and times[-1] == (steps - 1) * step_ns
        final = last.last_real_values(slave_index=slaves[instance], variable_references=[refs[instance][variable]])
        columns.append(list(values) + final)
    np.save(out, np.array(columns).T)
""")


def at_rest_tracking(system):
    """The plant at rest at the origin (its outputs are 0, as fmpy's connectors) and x_ref = 0.5 m."""
    starts = {"plant": {}, "controller": {"x_ref": 0.5}}
    return dataclasses.replace(system, components=tuple(dataclasses.replace(c, start=starts[c.name])
                                                        for c in system.components))


@pytest.fixture(scope="module")
def builtin(built):
    return load_system("cart_pendulum_nstsmc").with_settings(stop_time=STOP)


def fmpy_vs_orchestrator(archive):
    """(fmpy rows, orchestrator Jacobi rows after each step) of the exported archive."""
    parameters = read_ssv(str(archive), resource="resources/parameters.ssv")
    theirs = simulate_ssp(str(archive), stop_time=STOP, step_size=STEP, parameter_set=parameters)
    system = read_ssp(archive).with_settings(coupling="jacobi", output_interval=STEP)
    with Simulator(system) as simulator:
        ours = simulator.run()
    n = len(ours.time) - 1
    assert len(theirs) >= n  # fmpy accumulates time: it may take one step more
    return {s: theirs[s][:n] for s in SIGNALS}, {s: ours[s][1:] for s in SIGNALS}


def test_the_archive_is_standard_and_reads_back_as_the_system(builtin, tmp_path):
    archive = export_ssp(builtin, tmp_path / "loop.ssp")
    with zipfile.ZipFile(archive) as zf:
        names = set(zf.namelist())
        assert {"SystemStructure.ssd", "resources/parameters.ssv", "resources/CartPendulum.fmu",
                "resources/CartPendulumNSTSMC.fmu"} <= names
        for c in builtin.components:
            assert hashlib.sha256(zf.read(f"resources/{c.fmu.name}")).digest() == hashlib.sha256(c.fmu.read_bytes()).digest()
    ssd = read_ssd(str(archive))  # validates against the SSP 1.0 schema
    assert [e.name for e in ssd.system.elements] == ["plant", "controller"]
    back = load_system(archive)
    assert back.settings == builtin.settings and back.connections == builtin.connections
    assert [(c.name, dict(c.start)) for c in back.components] == [(c.name, dict(c.start)) for c in builtin.components]


def test_fmpy_runs_it_as_the_orchestrators_jacobi(builtin, tmp_path):
    theirs, ours = fmpy_vs_orchestrator(export_ssp(at_rest_tracking(builtin), tmp_path / "rest.ssp"))
    assert np.abs(ours["plant.x"]).max() > 0.3  # the cart moves towards x_ref
    for name in SIGNALS:
        np.testing.assert_allclose(theirs[name], ours[name], rtol=0, atol=SSP_ATOL, err_msg=name)


def test_fmpy_from_the_builtin_start_differs_only_by_its_zero_first_sample(builtin, tmp_path):
    theirs, ours = fmpy_vs_orchestrator(export_ssp(builtin, tmp_path / "loop.ssp"))
    assert theirs["controller.F"][0] == 0.0 and ours["controller.F"][0] > 50.0
    for name in ("plant.x", "plant.theta"):
        np.testing.assert_allclose(theirs[name], ours[name], rtol=0, atol=SSP_FIRST_SAMPLE_ATOL, err_msg=name)


def test_cli_exports_systems_and_sweeps(tmp_path, capsys):
    assert main(["export-ssp", "cart_pendulum_nstsmc", str(tmp_path / "builtin.ssp")]) == 0
    assert main(["run", str(tmp_path / "builtin.ssp"), "--stop-time", "0.05"]) == 0
    assert "cart_pendulum_nstsmc: t = 0.05 s" in capsys.readouterr().out
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(textwrap.dedent("""
        name = "theta0"
        system = "cart_pendulum_nstsmc"
        [parameters]
        "plant.x0" = 0.25
        [sweep.axes]
        "plant.theta0" = { values = [0.1, 0.2, 0.3] }
    """))
    assert main(["export-ssp", str(sweep), str(tmp_path / "sweep.ssp")]) == 0
    bound = {p.name: p.value for p in read_ssv(str(tmp_path / "sweep.ssp"), resource="resources/parameters.ssv").parameters}
    assert float(bound["plant.x0"]) == 0.25
    for run, theta0 in enumerate((0.1, 0.2, 0.3)):
        values = {p.name: float(p.value)
                  for p in read_ssv(str(tmp_path / "sweep.ssp"), resource=f"resources/runs/run_{run}.ssv").parameters}
        assert values == {"plant.x0": 0.25, "plant.theta0": theta0}


def test_errors_say_what_was_expected(builtin, tmp_path):
    with pytest.raises(ConfigError, match=r"expected a name ending in \.ssp, received 'loop\.zip'"):
        export_ssp(builtin, tmp_path / "loop.zip")
    (tmp_path / "text.ssp").write_text("not a zip")
    with pytest.raises(ConfigError, match=r"text\.ssp: expected an SSP archive with SystemStructure\.ssd"):
        load_system(tmp_path / "text.ssp")
    archive = export_ssp(builtin, tmp_path / "loop.ssp")
    nested = tmp_path / "nested.ssp"
    with zipfile.ZipFile(archive) as zin, zipfile.ZipFile(nested, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "SystemStructure.ssd":
                data = data.replace(b'startElement="plant" startConnector="x"', b'startConnector="x"')
            zout.writestr(info, data)
    with pytest.raises(ConfigError, match=r"a connection to the system's connectors is not supported; expected a flat"):
        load_system(nested)
    sweep = tmp_path / "two.toml"
    sweep.write_text('name = "two"\n[sweep.axes]\nsystem = { values = ["cart_pendulum_nstsmc", "cart_pendulum_smc"] }\n')
    with pytest.raises(ConfigError, match=r"expected a sweep over one system, received 2"):
        export_source(str(sweep), tmp_path / "two.ssp")
    assert main(["export-ssp", str(sweep), str(tmp_path / "two.ssp")]) == 2


def test_libcosim_runs_the_exported_loop_as_the_orchestrator(tmp_path):
    # libcosim's fixed-step master is Jacobi: export the loop with that coupling.
    system = load_system("cart_pendulum_nstsmc").with_settings(coupling="jacobi", output_interval=STEP)
    archive = export_ssp(system, tmp_path / "loop.ssp")
    steps = round(system.settings.stop_time / STEP)
    assert steps == 10_000  # 10 s
    child = subprocess.run([sys.executable, "-c", LIBCOSIM, str(archive), str(steps), str(round(STEP * 1e9)),
                            str(tmp_path / "libcosim.npy"), *SIGNALS], capture_output=True, text=True, timeout=300)
    assert child.returncode == 0, child.stderr[-3000:]
    theirs = np.load(tmp_path / "libcosim.npy")
    with Simulator(system) as simulator:
        ours = simulator.run()
    assert theirs.shape == (len(ours.time), len(SIGNALS))
    # libcosim applied the start values bound to each component (it ignores bindings on the system).
    assert (theirs[0, 0], theirs[0, 2]) == (0.5, 0.3)
    assert abs(ours["plant.theta"][-1]) < 1e-3  # the rod is up again
    for column, name in enumerate(SIGNALS):
        np.testing.assert_allclose(theirs[:, column], ours[name], rtol=0, atol=LIBCOSIM_ATOL, err_msg=name)
