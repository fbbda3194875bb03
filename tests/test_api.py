"""The Python API (orchestrator.api) runs the CLI's code: the same files, numbers and exceptions.

Each test does one thing both ways, through ``import orchestrator as orc`` and through
``orchestrate`` (in this process), and compares the results bit for bit (but ``wall_time``, a
measurement), then checks the physics where there is some.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
import scipy.io

import orchestrator as orc
import orchestrator.results.folder as results_folder
from fmus.build import build_script
from orchestrator import ConfigError, SimulationError
from orchestrator.cli import main
from orchestrator.errors import OutputError

SOURCES = Path(__file__).parent / "fmus"
POLL = 0.01  # s between looks at a running sweep's folder
PATIENCE = 120.0  # s before a test gives up waiting for a sweep
SETTLED = 0.02  # rad: |theta| bound from 3 s on, from theta0 = 0.5 rad (measured max 0.0138 at 3 s)
CART = """
name = "api-cart"
system = "cart_pendulum_nstsmc"
record = ["plant.x", "plant.theta", "controller.F"]
[simulation]
stop_time = 1.0
[parameters]
"plant.theta0" = 0.3
[sweep.axes]
"plant.x0" = { values = [0.5, 1.0] }
"controller.alpha1" = { values = [0.3, 0.45] }
[metrics]
"plant.theta" = { band = 1e-2 }
"controller.F" = { effort = true }
"""
TUNE = """
name = "api-q"
[system.simulation]
stop_time = 0.01
step_size = 0.01
[system.components.q]
fmu = "Quadratic.fmu"
[metrics]
"q.y" = { effort = true }
[executor]
workers = 1
[tune]
seed = 1
popsize = 5
[tune.parameters]
"q.a" = { low = -1.0, high = 1.0 }
"q.b" = { low = 1e-4, high = 1.0, scale = "log" }
[tune.objective]
"q.y.peak" = 1.0
[tune.budget]
evaluations = 20
"""


def orchestrate(*args: str, cwd: Path, check: int = 0) -> str:
    """Run the CLI in this process; assert its exit status; return stdout."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(list(args))
    assert status == check, err.getvalue()
    return out.getvalue()


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with the sweep and tune files and the Quadratic test FMU."""
    folder = tmp_path_factory.mktemp("api")
    (folder / "cart.toml").write_text(CART, encoding="utf-8")
    (folder / "q.toml").write_text(TUNE, encoding="utf-8")
    build_script(SOURCES / "Quadratic.py", folder)
    return folder


@pytest.fixture(scope="module")
def swept(work: Path) -> orc.Results:
    """The cart sweep run through the API, one worker, no progress."""
    sweep = orc.read_sweep(work / "cart.toml", out=work / "api")
    assert len(sweep) == 4 and sweep.out == work / "api" and not sweep.out.exists()  # nothing written yet
    return sweep.run(workers=1, progress=False)


@pytest.fixture(scope="module")
def cli(work: Path) -> Path:
    """The cart sweep run through the CLI, one worker: its results folder."""
    orchestrate("cart.toml", "--workers", "1", "--out", "cli", cwd=work)
    return work / "cli"


# -- sweeps --------------------------------------------------------------------------------------

def test_a_sweep_through_the_api_writes_the_cli_results(swept: orc.Results, cli: Path) -> None:
    theirs = pd.read_parquet(cli / "summary.parquet")
    pd.testing.assert_frame_equal(swept.summary.drop(columns="wall_time"), theirs.drop(columns="wall_time"),
                                  check_exact=True)
    for run in range(4):
        name = f"runs/run-{run:06d}.parquet"
        assert pq.read_table(swept.folder / name).equals(pq.read_table(cli / name))
    assert json.loads((swept.folder / "manifest.json").read_text())["fingerprint"] == \
        json.loads((cli / "manifest.json").read_text())["fingerprint"]
    assert repr(swept) == f"Results({str(swept.folder)!r}): sweep 'api-cart', 4 runs: 4 ok, 0 failed, 0 missing " \
                          f"(complete)"


def test_summary_and_run_are_the_files_as_dataframes(swept: orc.Results) -> None:
    summary = swept.summary
    assert list(summary.columns[:4]) == ["run", "plant.x0", "controller.alpha1", "status"]
    assert list(summary["plant.x0"]) == [0.5, 0.5, 1.0, 1.0] and set(summary["status"]) == {"ok"}
    series = swept.run(2)
    pd.testing.assert_frame_equal(series, pd.read_parquet(swept.folder / "runs" / "run-000002.parquet"))
    assert list(series.columns) == ["time", "plant.x", "plant.theta", "controller.F"]
    assert len(series) == 101 and series["plant.x"].iloc[0] == 1.0 and series["plant.theta"].iloc[0] == 0.3
    assert swept.run(np.int64(2)).equals(series)  # a run id straight out of the summary
    peak = series["controller.F"].abs().max()
    assert summary.loc[2, "controller.F.peak"] == peak  # the metric is the series' own


def test_report_returns_every_figure_of_the_page(swept: orc.Results) -> None:
    figures = swept.report()
    page = (swept.folder / "report.html").read_text(encoding="utf-8")
    assert figures and all(f'src="plots/{figure.name}"' in page for figure in figures)
    assert sorted(figures) == sorted((swept.folder / "plots").glob("*.png"))
    assert all(figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for figure in figures)
    theta = swept.report(signals="plant.theta")  # one signal, given as a string
    assert [f.name for f in theta if f.name.startswith("time_")] == ["time_plant.theta.png"]
    printed = orchestrate("report", str(swept.folder), "--signal", "plant.theta", cwd=swept.folder.parent)
    assert printed == f"{swept.folder / 'report.html'}\n"  # the CLI on the API's folder: the same page
    assert (swept.folder / "report.html").read_text(encoding="utf-8").count("<img") == len(theta)


def test_export_mat_is_the_cli_export(swept: orc.Results, cli: Path) -> None:
    written = orc.read_results(cli).export_mat()  # the API on the CLI's folder, the CLI on the API's
    assert [p.name for p in written] == [f"run-00000{i}.mat" for i in range(4)] + ["summary.mat"]
    ours = [scipy.io.loadmat(path, simplify_cells=True) for path in written]
    orchestrate("export", str(swept.folder), cwd=cli.parent)
    theirs = [scipy.io.loadmat(swept.folder / "mat" / path.name, simplify_cells=True) for path in written]
    for mine, cli in zip(ours, theirs, strict=True):
        assert mine.keys() == cli.keys()
        for key in mine.keys() - {"__header__", "summary"}:  # the header holds the time of writing
            np.testing.assert_equal(mine[key], cli[key])
    assert ours[3]["parameters"]["plant"]["x0"] == 1.0 and ours[3]["parameters"]["controller"]["alpha1"] == 0.45


def test_an_existing_folder_opens_with_read_results(swept: orc.Results) -> None:
    again = orc.read_results(swept.folder)
    pd.testing.assert_frame_equal(again.summary, swept.summary)
    assert again.name == "api-cart" and not again.is_tuning and again.manifest["status"] == "complete"


def test_a_finished_sweep_runs_nothing_again_and_fresh_runs_all(swept: orc.Results, work: Path,
                                                                 capfd: pytest.CaptureFixture) -> None:
    sweep = orc.read_sweep(work / "cart.toml", out=swept.folder)
    before = swept.summary
    sweep.run(workers=1)  # progress on: one line per run, none here
    assert capfd.readouterr().err == ""
    assert json.loads((swept.folder / "manifest.json").read_text())["sessions"][-1]["finished"]
    pd.testing.assert_frame_equal(swept.summary, before)
    sweep.run(workers=1, fresh=True)
    lines = [line for line in capfd.readouterr().err.splitlines() if line.startswith("api-cart: [")]
    assert len(lines) == 4 and lines[-1].startswith("api-cart: [4/4]")
    pd.testing.assert_frame_equal(swept.summary.drop(columns="wall_time"), before.drop(columns="wall_time"),
                                  check_exact=True)


def test_sweep_errors_are_the_cli_errors(swept: orc.Results, work: Path, tmp_path: Path) -> None:
    (tmp_path / "typo.toml").write_text(CART.replace('"plant.x0"', '"plant.x00"'), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"unknown variable .*'x00'.*did you mean 'x0'"):
        orc.read_sweep(tmp_path / "typo.toml", out=tmp_path / "typo")
    assert not (tmp_path / "typo").exists()
    cli = io.StringIO()
    with contextlib.redirect_stderr(cli):
        assert main([str(tmp_path / "typo.toml"), "--out", str(tmp_path / "typo")]) == 2
    with pytest.raises(ConfigError) as raised:
        orc.read_sweep(tmp_path / "typo.toml")
    assert cli.getvalue() == f"orchestrate: error: {raised.value}\n"
    with pytest.raises(ConfigError, match=r"workers: expected at least 1 worker process, received 0"):
        orc.read_sweep(work / "cart.toml", out=swept.folder).run(workers=0)
    with pytest.raises(ConfigError, match=r"no run 4; expected a run id from 0 to 3"):
        swept.run(4)
    with pytest.raises(ConfigError, match=r"expected an integer run id, received '2'"):
        swept.run("2")
    with pytest.raises(ConfigError, match=r"holds the sweep 'api-cart'; expected a tuning's results folder"):
        swept.candidates
    with pytest.raises(ConfigError, match=r"unknown signal 'plant.thetta'.*did you mean 'plant.theta'"):
        swept.report(["plant.thetta"])
    with pytest.raises(ConfigError, match=r"no readable manifest.json .*expected a sweep's results folder"):
        orc.read_results(tmp_path)


def test_an_unfinished_run_is_refused_by_name(swept: orc.Results, tmp_path: Path) -> None:
    partial = tmp_path / "partial"
    orc.read_sweep(swept.folder.parent / "cart.toml", out=partial).run(workers=1, progress=False)
    (partial / "runs" / "run-000003.json").unlink()  # as a killed sweep leaves it
    (partial / "summary.parquet").unlink()
    results = orc.read_results(partial)
    with pytest.raises(ConfigError, match=r"run 3 has not finished; expected a finished run"):
        results.run(3)
    with pytest.raises(ConfigError, match=r"no summary.parquet yet; expected a finished sweep"):
        results.summary
    assert len(results.run(2)) == 101


def faulty(modes: list[int], name: str, stop: float = 1.0) -> str:
    """A sweep of the Faulty test FMU (tests/fmus/Faulty.py): run i has mode modes[i]."""
    return f"""
name = "{name}"
[system.simulation]
stop_time = {stop}
step_size = 1e-3
output_interval = 1e-2
[system.components.f]
fmu = "Faulty.fmu"
[sweep.axes]
"f.mode" = {{ values = {modes} }}
[metrics]
"f.x" = {{ band = 0.5 }}
"""


def records(folder: Path) -> int:
    """Finished runs of a results folder: their records."""
    return len(list((folder / "runs").glob("run-*.json")))


def test_failed_runs_are_rows_not_exceptions(tmp_path: Path) -> None:
    build_script(SOURCES / "Faulty.py", tmp_path)
    (tmp_path / "faults.toml").write_text(faulty([0, 1], "faults"), encoding="utf-8")
    results = orc.read_sweep(tmp_path / "faults.toml", out=tmp_path / "faults").run(workers=1, progress=False)
    summary = results.summary
    assert list(summary["status"]) == ["ok", "failed"] and summary.loc[0, "error"] == ""
    assert summary.loc[1, "error"].startswith("f at t = 0.05: fmi2DoStep returned discard")
    assert math.isnan(summary.loc[1, "f.x.iae"]) and summary.loc[0, "f.x.iae"] > 0
    before = results.run(1)  # the rows recorded before the failure: x' = -x from 1
    assert before["time"].iloc[-1] == pytest.approx(0.05)
    np.testing.assert_allclose(before["f.x"], np.exp(-before["time"]), rtol=1e-3)
    assert repr(results).endswith("2 runs: 1 ok, 1 failed, 0 missing (complete)")


def test_interrupted_keeps_every_finished_run_and_run_again_finishes(tmp_path: Path) -> None:
    build_script(SOURCES / "Faulty.py", tmp_path)
    # Runs of 10 s simulated take long enough that a poller starved by the sweep still interrupts it midway.
    (tmp_path / "ctrl-c.toml").write_text(faulty([0] * 40, "ctrl-c", stop=10.0), encoding="utf-8")
    script = "import orchestrator as orc; orc.read_sweep('ctrl-c.toml', out='ctrl-c').run(workers=2, progress=False)"
    # As from a terminal: a shell's background job (CI, ``pytest &``) would hand the sweep an ignored SIGINT.
    sweep = subprocess.Popen([sys.executable, "-c", script], cwd=tmp_path, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + PATIENCE
    while records(tmp_path / "ctrl-c") < 3:
        assert sweep.poll() is None and time.monotonic() < deadline
        time.sleep(POLL)
    sweep.send_signal(signal.SIGINT)
    _, err = sweep.communicate(timeout=PATIENCE)
    assert err.rstrip().endswith("KeyboardInterrupt"), err
    assert orc.read_results(tmp_path / "ctrl-c").manifest["status"] == "interrupted"
    kept = {path: path.stat().st_mtime_ns for path in (tmp_path / "ctrl-c" / "runs").glob("run-*.json")}
    assert 3 <= len(kept) < 40
    results = orc.read_sweep(tmp_path / "ctrl-c.toml", out=tmp_path / "ctrl-c").run(workers=2, progress=False)
    assert len(results.summary) == 40 and set(results.summary["status"]) == {"ok"}
    assert records(tmp_path / "ctrl-c") == 40 and len(results.manifest["sessions"]) == 2
    assert {path: path.stat().st_mtime_ns for path in kept} == kept  # the finished runs were not run again


def test_a_folder_that_cannot_be_written_raises_output_error_and_keeps_the_runs(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    build_script(SOURCES / "Faulty.py", tmp_path)
    (tmp_path / "locked.toml").write_text(faulty([0] * 4, "locked"), encoding="utf-8")
    runs = tmp_path / "locked" / "runs"
    add = results_folder.ResultsFolder.add
    locked: list[Path] = []

    def add_then_lock(self: results_folder.ResultsFolder, outcome: object) -> dict:
        record = add(self, outcome)
        if len(self.records) == 2 and not locked:  # runs/ refuses new files, also for root
            if os.geteuid() == 0:
                if subprocess.run(["chattr", "+i", str(runs)], capture_output=True).returncode:
                    pytest.skip("running as root where chattr +i is not available: no folder can be made read-only")
            else:
                runs.chmod(0o555)
            locked.append(runs)
        return record

    monkeypatch.setattr(results_folder.ResultsFolder, "add", add_then_lock)
    sweep = orc.read_sweep(tmp_path / "locked.toml", out=tmp_path / "locked")
    try:
        with pytest.raises(OutputError, match=r"run \d could not be recorded: cannot write .*locked/runs/"):
            sweep.run(workers=1, progress=False)
    finally:
        if locked and os.geteuid() == 0:
            subprocess.run(["chattr", "-i", str(runs)], check=True)
        elif locked:
            runs.chmod(0o755)
    monkeypatch.undo()
    assert records(tmp_path / "locked") == 2
    assert len(sweep.run(workers=1, progress=False).summary) == 4  # writable again: the rest is run


# -- tunings -------------------------------------------------------------------------------------

def test_a_tuning_through_the_api_is_the_cli_tuning(work: Path) -> None:
    tuning = orc.read_tune(work / "q.toml", out=work / "q-api")
    assert tuning.defaults == {"q.a": 0.0, "q.b": 1.0}  # the FMU's start values
    results = tuning.run(progress=False)
    orchestrate("tune", "q.toml", "--out", "q-cli", cwd=work)
    assert results.tune == json.loads((work / "q-cli" / "tune.json").read_text())
    pd.testing.assert_frame_equal(results.candidates, pd.read_parquet(work / "q-cli" / "candidates.parquet"),
                                  check_exact=True)
    best = results.tune["best"]
    assert best["objective"] == results.candidates["objective"].min() and results.is_tuning
    # y = 1 + (a - 0.3)^2 + (log10 b + 2)^2 (tests/fmus/Quadratic.py): the best candidate's objective is its y
    a, b = best["values"]["q.a"], best["values"]["q.b"]
    assert best["objective"] == pytest.approx(1 + (a - 0.3) ** 2 + (math.log10(b) + 2) ** 2, rel=1e-12)
    run = int(results.summary.set_index("candidate").loc[best["candidate"], "run"])
    mat = scipy.io.loadmat(results.export_mat()[run], simplify_cells=True)
    assert mat["parameters"]["q"] == {"a": a, "b": b}  # the tuned values, as run


# -- one run -------------------------------------------------------------------------------------

def test_simulate_is_orchestrate_run(tmp_path: Path) -> None:
    result = orc.simulate("cart_pendulum_nstsmc", start_values={"plant.theta0": 0.5}, stop_time=5.0)
    orchestrate("run", "cart_pendulum_nstsmc", "--set", "plant.theta0=0.5", "--stop-time", "5", "--out", "run.csv",
                cwd=tmp_path)
    frame = result.to_frame()
    pd.testing.assert_frame_equal(frame, pd.read_csv(tmp_path / "run.csv"), check_exact=True)
    result.to_csv(tmp_path / "api.csv")
    assert (tmp_path / "api.csv").read_bytes() == (tmp_path / "run.csv").read_bytes()
    assert list(frame.columns[:3]) == ["time", "plant.x", "plant.v"] and frame["time"].iloc[-1] == 5.0
    assert frame["plant.theta"].iloc[0] == 0.5
    assert frame.loc[frame["time"] >= 3.0, "plant.theta"].abs().max() < SETTLED  # the loop has caught the rod


def test_simulate_takes_a_system_and_overrides_its_settings() -> None:
    system = orc.load_system("cart_pendulum_nstsmc")
    by_name = orc.simulate("cart_pendulum_nstsmc", {"plant.x0": 0.2}, ["plant.x"], stop_time=0.5, output_interval=0.1)
    by_object = orc.simulate(system, {"plant.x0": 0.2}, "plant.x", stop_time=0.5, output_interval=0.1)
    assert by_object.names == ("plant.x",) and len(by_object.time) == 6
    np.testing.assert_array_equal(by_object["plant.x"], by_name["plant.x"])
    assert system.settings.stop_time == 10.0  # the System given is left as it was


def test_simulate_takes_numpy_scalars_as_python_numbers() -> None:
    # Start values taken from an array or a DataFrame are numpy scalars, not int/float/bool.
    kwargs = {"record": ["controller.F"], "stop_time": 0.2}
    plain = orc.simulate("cart_pendulum_nstsmc", {"controller.ref_shape": 1, "controller.rbf_nodes": 5,
                                                  "controller.rbf_on": False, "plant.theta0": 0.25}, **kwargs)
    numpy = orc.simulate("cart_pendulum_nstsmc", {"controller.ref_shape": np.int64(1), "controller.rbf_nodes": np.int32(5),
                                                  "controller.rbf_on": np.False_, "plant.theta0": np.float32(0.25)},
                         **kwargs)
    np.testing.assert_array_equal(numpy["controller.F"], plain["controller.F"])
    with pytest.raises(ConfigError, match=r"controller.rbf_nodes \(Integer\): expected an integer, received np.float64\(5.5\)"):
        orc.simulate("cart_pendulum_nstsmc", {"controller.rbf_nodes": np.float64(5.5)}, **kwargs)


def test_simulate_errors_are_the_cli_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"unknown variable of plant .*'theta00'.*did you mean 'theta0'"):
        orc.simulate("cart_pendulum_nstsmc", start_values={"plant.theta00": 0.5}, stop_time=0.1)
    with pytest.raises(ConfigError, match=r"unknown built-in system 'cart_pendulum_nstmc'.*did you mean"):
        orc.simulate("cart_pendulum_nstmc")
    with pytest.raises(ConfigError, match=r"step_size"):
        orc.simulate("cart_pendulum_nstsmc", step_size=-1.0)
    build_script(SOURCES / "Faulty.py", tmp_path)
    (tmp_path / "faulty.toml").write_text('[simulation]\nstop_time = 1.0\nstep_size = 1e-3\noutput_interval = 1e-2\n'
                                          '[components.f]\nfmu = "Faulty.fmu"\n', encoding="utf-8")
    with pytest.raises(SimulationError, match=r"f at t = 0.05: fmi2DoStep returned discard") as raised:
        orc.simulate(tmp_path / "faulty.toml", start_values={"f.mode": 1})
    partial = raised.value.result
    assert raised.value.instance == "f" and raised.value.time == pytest.approx(0.05)
    assert not partial.complete and partial.time[-1] == pytest.approx(0.05)
    np.testing.assert_allclose(partial["f.x"], np.exp(-partial.time), rtol=1e-3)  # x' = -x until the failure


def test_worker_processes_do_not_load_the_api() -> None:
    probe = ("import sys, orchestrator, orchestrator.execution.worker; "
             "print(sorted({'pandas', 'pyarrow', 'orchestrator.api'} & sys.modules.keys()), "
             "{'read_sweep', 'simulate'} <= set(dir(orchestrator)))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert done.stdout == "[] True\n"  # the package imports orchestrator.api on first use, but lists it
