"""Sweeps end to end through the CLI: local and Dask results identical, faults, kills, resume, lock.

Summaries are compared bit for bit (``check_exact``) on every column but ``wall_time``, a
measurement; time series are compared as Arrow tables.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd
import psutil
import pyarrow.parquet as pq
import pytest
import scipy.io

from fmus.build import build_script
from orchestrator.cli import main
from orchestrator.results.schema import read_manifest
from orchestrator.execution.sweep import run_sweep
from orchestrator.plan.sweep import load_sweep, prepare

SOURCES = Path(__file__).parent / "fmus"
ORCHESTRATE = [sys.executable, "-m", "orchestrator.cli"]  # for sweeps that a test kills
POLL = 0.01  # s between looks at a running sweep's folder
PATIENCE = 120.0  # s before a test gives up waiting for a sweep
# Runs of the Ctrl-C test's sweep: its 2 workers had finished 3 or 4 when the interrupt landed (40 runs of the test on
# a loaded machine), so 20 still leave the resume most of the sweep; 40 only lengthened the resume.
INTERRUPTED_RUNS = 20

CART = """
name = "cart"
record = ["plant.x", "plant.theta", "controller.F"]
[simulation]
stop_time = 1.0
[parameters]
"plant.theta0" = 0.3
[sweep.axes]
system = { values = ["cart_pendulum_nstsmc", "cart_pendulum_lqr"] }
"plant.x0" = { values = [0.5, 1.0] }
[metrics]
"plant.theta" = { band = 1e-2 }
"plant.x" = { band = 1e-2 }
"controller.F" = { effort = true }
"""


def faulty(modes: list[int], stop: float = 1.0, extra: str = "", name: str = "faulty") -> str:
    """A sweep of the Faulty test FMU: run i has mode modes[i] and rate 1 + i/10."""
    rates = [1.0 + i / 10 for i in range(len(modes))]
    return f"""
name = "{name}"
[system.simulation]
stop_time = {stop}
step_size = 1e-3
output_interval = 1e-2
[system.components.f]
fmu = "Faulty.fmu"
[sweep]
mode = "zip"
[sweep.axes]
"f.mode" = {{ values = {modes} }}
"f.rate" = {{ values = {rates} }}
[metrics]
"f.x" = {{ band = 0.5 }}
{extra}
"""


class Done(NamedTuple):
    """What a CLI call printed."""

    stdout: str
    stderr: str


def orchestrate(*args: str, cwd: Path, check: int = 0) -> Done:
    """Run the CLI in this process (paths relative to ``cwd``); assert its exit status."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(list(args))
    assert status == check, err.getvalue()
    return Done(out.getvalue(), err.getvalue())


def summary(folder: Path) -> pd.DataFrame:
    return pd.read_parquet(folder / "summary.parquet")


def assert_same_results(folder: Path, reference: Path) -> None:
    """Same summary bit for bit (but wall_time) and the same time series, run by run."""
    ours, theirs = summary(folder), summary(reference)
    pd.testing.assert_frame_equal(ours.drop(columns="wall_time"), theirs.drop(columns="wall_time"), check_exact=True)
    for run in ours["run"]:
        name = f"runs/run-{run:06d}.parquet"
        assert pq.read_table(folder / name).equals(pq.read_table(reference / name))


def records(folder: Path) -> int:
    return len(list((folder / "runs").glob("run-*.json"))) if (folder / "runs").is_dir() else 0


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with the Faulty test FMU."""
    folder = tmp_path_factory.mktemp("sweeps")
    build_script(SOURCES / "Faulty.py", folder)
    return folder


@pytest.fixture(scope="module")
def cart_reference(work: Path) -> Path:
    """The small cart-pendulum sweep, one local worker."""
    (work / "cart.toml").write_text(CART)
    done = orchestrate("cart.toml", "--workers", "1", "--out", "cart-1", cwd=work)
    assert "cart: 4 runs, 4 ok, 0 failed" in done.stdout
    return work / "cart-1"


# -- local and Dask ----------------------------------------------------------------------------

def test_cart_sweep_summary_and_progress(cart_reference: Path, work: Path) -> None:
    table = summary(cart_reference)
    assert list(table.columns[:6]) == ["run", "system", "plant.x0", "status", "error", "wall_time"]
    assert list(table["system"]) == ["cart_pendulum_nstsmc", "cart_pendulum_nstsmc", "cart_pendulum_lqr",
                                     "cart_pendulum_lqr"]
    assert list(table["plant.x0"]) == [0.5, 1.0, 0.5, 1.0] and set(table["status"]) == {"ok"}
    assert table["plant.theta.iae"].gt(0).all() and table["controller.F.peak"].gt(0).all()
    series = pd.read_parquet(cart_reference / "runs" / "run-000001.parquet")
    assert list(series.columns) == ["time", "plant.x", "plant.theta", "controller.F"]
    assert len(series) == 101 and series["plant.x"].iloc[0] == 1.0
    pd.testing.assert_frame_equal(pd.read_csv(cart_reference / "summary.csv", keep_default_na=False,
                                              na_values=["NaN", ""]).drop(columns="error"),
                                  table.drop(columns="error"), check_dtype=False)
    manifest = read_manifest(cart_reference)
    assert manifest["status"] == "complete" and manifest["counts"] == {"ok": 4, "failed": 0, "missing": 0}
    assert len(manifest["table"]) == 4 and manifest["sweep_text"] == CART
    assert all(len(sha) == 64 for sha in manifest["fmus"].values()) and "numpy" in manifest["versions"]
    again = orchestrate("cart.toml", "--workers", "1", "--out", "cart-1", cwd=work)  # finished: nothing to do
    assert "(0 runs now" in again.stdout


def test_two_workers_give_the_same_results(cart_reference: Path, work: Path) -> None:
    done = orchestrate("cart.toml", "--workers", "2", "--out", "cart-2", cwd=work)
    assert_same_results(work / "cart-2", cart_reference)
    lines = [line for line in done.stderr.splitlines() if line.startswith("cart: [")]
    assert len(lines) == 4 and re.fullmatch(r"cart: \[4/4\] run \d ok \| 0 failed, 0 remaining, .* runs/s, ETA .*",
                                            lines[-1])


def test_dask_local_cluster_gives_the_same_results(cart_reference: Path, work: Path) -> None:
    (work / "cart-dask.toml").write_text(CART + '\n[executor]\nkind = "dask"\nworkers = 2\n')
    orchestrate("cart-dask.toml", "--out", "cart-dask", cwd=work)
    assert_same_results(work / "cart-dask", cart_reference)
    assert read_manifest(work / "cart-dask")["sessions"][-1]["executor"]["kind"] == "dask"


def test_report_and_mat_export(cart_reference: Path, work: Path) -> None:
    orchestrate("report", str(cart_reference), cwd=work)
    page = (cart_reference / "report.html").read_text()
    plots = sorted(p.name for p in (cart_reference / "plots").glob("*.png"))
    assert plots == ["metrics_by_system.png", "metrics_vs_plant.x0.png", "time_controller.F.png",
                     "time_plant.theta.png", "time_plant.x.png"]
    assert all((cart_reference / "plots" / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in plots)
    runs = page.split("<h2>Summary</h2>")[1].split("<details>")[0]
    assert all(f'src="plots/{p}"' in page for p in plots) and runs.count("</tr>") == 5  # header + 4 runs
    orchestrate("export", str(cart_reference), "--mat", cwd=work)
    run = scipy.io.loadmat(cart_reference / "mat" / "run-000002.mat", simplify_cells=True)
    series = pd.read_parquet(cart_reference / "runs" / "run-000002.parquet")
    np.testing.assert_array_equal(run["signals"]["plant"]["theta"], series["plant.theta"])
    np.testing.assert_array_equal(run["time"], series["time"])
    assert run["system"] == "cart_pendulum_lqr" and run["parameters"]["plant"]["x0"] == 0.5
    table = scipy.io.loadmat(cart_reference / "mat" / "summary.mat", simplify_cells=True)
    np.testing.assert_array_equal(table["summary"]["plant_theta_iae"], summary(cart_reference)["plant.theta.iae"])
    assert list(table["columns"])[:3] == ["run", "system", "plant.x0"]


# -- faults ----------------------------------------------------------------------------------

MODES = [0, 1, 0, 2, 0, 3, 0, 4, 0]
REASONS = {
    1: r"f at t = 0.05: fmi2DoStep returned discard; FMU log: faulty: failing at t=0.05",
    2: r"f at t = 0.051000000000000004: non-finite value f.x = nan",
    3: r"exceeded the time limit of 1.5 s per run; the worker process was killed",
    4: r"the worker process died \(exited with status 7\)",
}


def test_faulty_runs_are_recorded_and_the_others_unchanged(work: Path, engine: str) -> None:
    (work / "faults.toml").write_text(faulty(MODES, extra="[executor]\nworkers = 2\ntimeout = 1.5"))
    (work / "clean.toml").write_text(faulty([0] * len(MODES), extra="[executor]\nworkers = 1"))
    faults, clean_out = f"faults-{engine}", f"clean-{engine}"
    done = orchestrate("faults.toml", "--out", faults, cwd=work, check=1)
    assert "faulty: 9 runs, 5 ok, 4 failed" in done.stdout
    assert "failed runs: 1, 3, 5, 7 (reasons in the 'error' column of summary.csv)" in done.stderr
    orchestrate("clean.toml", "--out", clean_out, cwd=work)
    table, clean = summary(work / faults), summary(work / clean_out)
    for run, mode in enumerate(MODES):
        row = table.iloc[run]
        if mode:
            assert row["status"] == "failed" and re.fullmatch(REASONS[mode], row["error"]), row["error"]
            assert np.isnan(row["f.x.iae"])
        else:
            assert row["status"] == "ok" and row["error"] == ""
            # Same numbers as in a sweep without faults, although a fresh worker process may have run it.
            same = ["f.rate", *(c for c in table.columns if c.startswith("f.x."))]
            pd.testing.assert_series_equal(row[same], clean.iloc[run][same], check_exact=True, check_names=False)
    partial = pd.read_parquet(work / faults / "runs" / "run-000003.parquet")  # NaN after the step from 0.05
    assert partial["time"].iloc[-1] == 0.05 and np.isfinite(partial["f.x"]).all()  # the rows before it are kept


def test_a_killed_dask_worker_loses_and_duplicates_nothing(work: Path) -> None:
    from dask.distributed import Client, LocalCluster

    modes = [0] * 15 + [4]  # and a run that kills its worker process, inside a Dask worker
    (work / "dask-kill.toml").write_text(faulty(modes, stop=3.0, extra="[executor]\nworkers = 1"))
    orchestrate("dask-kill.toml", "--out", "dask-kill-local", cwd=work, check=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        (work / "dask-kill-remote.toml").write_text(faulty(
            modes, stop=3.0, extra=f'[executor]\nkind = "dask"\naddress = "{cluster.scheduler_address}"'))
        victim = random.choice(list(client.run(os.getpid).values()))
        sweep = subprocess.Popen([*ORCHESTRATE, "dask-kill-remote.toml", "--out", "dask-kill"], cwd=work,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + PATIENCE
        while records(work / "dask-kill") < 3 and time.monotonic() < deadline:
            time.sleep(POLL)
        os.kill(victim, signal.SIGKILL)
        killed_at = records(work / "dask-kill")
        out, err = sweep.communicate(timeout=PATIENCE)
    assert killed_at < len(modes) and sweep.returncode == 1, err
    assert "16 runs, 15 ok, 1 failed" in out
    assert_same_results(work / "dask-kill", work / "dask-kill-local")
    assert records(work / "dask-kill") == 16


# -- interruption, resume, lock ------------------------------------------------------------------

def test_sigkill_then_rerun_gives_every_run_once_and_the_same_summary(work: Path) -> None:
    (work / "kill.toml").write_text(faulty([0] * 16, stop=2.0, extra="[executor]\nworkers = 2"))
    orchestrate("kill.toml", "--out", "kill-reference", cwd=work)
    stop_after = random.randint(1, 12)
    sweep = subprocess.Popen([*ORCHESTRATE, "kill.toml", "--out", "kill"], cwd=work,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + PATIENCE
    while records(work / "kill") < stop_after and sweep.poll() is None and time.monotonic() < deadline:
        time.sleep(POLL)
    sweep.send_signal(signal.SIGKILL)
    sweep.wait()
    assert not (work / "kill" / "summary.parquet").exists(), f"killed after {stop_after} runs"
    done = orchestrate("kill.toml", "--out", "kill", cwd=work)
    finished = int(re.search(r"\((\d+) runs? now", done.stdout).group(1))
    assert 0 < finished <= 16 - stop_after + 2  # the runs in flight at the kill are redone, no others
    assert_same_results(work / "kill", work / "kill-reference")
    assert sorted(summary(work / "kill")["run"]) == list(range(16)) and records(work / "kill") == 16
    assert not [p for p in (work / "kill").rglob(".*") if p.name != ".lock"]  # no temporary file left
    manifest = read_manifest(work / "kill")
    assert len(manifest["sessions"]) == 2 and manifest["status"] == "complete"


def worker_processes(parent: int) -> set[psutil.Process]:
    """The worker processes among ``parent``'s children now (not, say, the ``uname`` that platform runs)."""
    found = set()
    for child in psutil.Process(parent).children():
        with contextlib.suppress(psutil.Error):  # exited meanwhile, or not yet exec'd into a worker
            if "orchestrator.execution.worker" in " ".join(child.cmdline()):
                found.add(child)
    return found


def interrupt_and_resume(work: Path, out: str) -> None:
    """Ctrl-C a sweep of INTERRUPTED_RUNS runs after its third record; check what is kept, then finish it."""
    # Runs of 10 s simulated take long enough that a poller starved by the sweep still interrupts it midway.
    n = INTERRUPTED_RUNS
    (work / f"{out}.toml").write_text(faulty([0] * n, stop=10.0, extra="[executor]\nworkers = 2"))
    # As from a terminal: a shell's background job (``pytest &``) would hand the sweep an ignored SIGINT.
    sweep = subprocess.Popen([*ORCHESTRATE, f"{out}.toml", "--out", out], cwd=work,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + PATIENCE
    workers: set[psutil.Process] = set()
    while records(work / out) < 3 and sweep.poll() is None and time.monotonic() < deadline:
        workers |= worker_processes(sweep.pid)
        time.sleep(POLL)
    sweep.send_signal(signal.SIGINT)
    _, err = sweep.communicate(timeout=PATIENCE)
    manifest = read_manifest(work / out)
    finished = manifest["counts"]["ok"] + manifest["counts"]["failed"]
    print(f"interrupted after {finished} of {n} runs")
    assert sweep.returncode == 130 and "interrupted; the finished runs are kept" in err, err
    assert manifest["status"] == "interrupted" and 3 <= finished < n and records(work / out) == finished
    assert len(workers) == 2 and not [w for w in workers if w.is_running() and w.status() != psutil.STATUS_ZOMBIE]
    done = orchestrate(f"{out}.toml", "--out", out, cwd=work)
    assert f"({n - finished} run{'' if n - finished == 1 else 's'} now" in done.stdout and records(work / out) == n


def test_ctrl_c_stops_the_sweep_at_once_and_keeps_every_finished_run(work: Path, engine: str) -> None:
    interrupt_and_resume(work, f"ctrl-c-{engine}")


@pytest.mark.benchmark
def test_ctrl_c_keeps_every_finished_run_200_times_in_a_row(work: Path) -> None:
    # The interrupt lands at a different point of a run's writing each time; the manifest must always agree.
    for attempt in range(200):
        interrupt_and_resume(work, f"ctrl-c-{attempt}")
        shutil.rmtree(work / f"ctrl-c-{attempt}")


def test_a_second_sweep_into_the_same_folder_refuses(work: Path, capsys: pytest.CaptureFixture) -> None:
    (work / "slow.toml").write_text(faulty([3, 0], extra="[executor]\nworkers = 1\ntimeout = 30"))
    first = subprocess.Popen([*ORCHESTRATE, "slow.toml", "--out", "shared"], cwd=work,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + PATIENCE
        while not (work / "shared" / "manifest.json").exists() and time.monotonic() < deadline:
            time.sleep(POLL)
        assert main([str(work / "slow.toml"), "--out", str(work / "shared")]) == 2
        assert (f"results folder {work / 'shared'} is in use by another sweep (process {first.pid}); expected one "
                f"sweep per folder: wait for it to finish, or give --out DIR") in capsys.readouterr().err
    finally:
        first.kill()
        first.wait()


def test_a_changed_sweep_refuses_the_folder_and_fresh_starts_over(cart_reference: Path, work: Path) -> None:
    (work / "changed.toml").write_text(CART.replace("stop_time = 1.0", "stop_time = 0.1"))
    refused = orchestrate("changed.toml", "--out", str(cart_reference), cwd=work, check=2)
    assert "holds a different sweep (the file, its FMUs or its expansion changed)" in refused.stderr
    assert "give --fresh to start over, or --out DIR" in refused.stderr
    orchestrate("changed.toml", "--out", "fresh", cwd=work)
    orchestrate("cart.toml", "--out", "fresh", "--fresh", "--workers", "1", cwd=work)
    assert_same_results(work / "fresh", cart_reference)
    assert len(read_manifest(work / "fresh")["sessions"]) == 1
    record = json.loads((work / "fresh" / "runs" / "run-000000.json").read_text())
    assert record["status"] == "ok" and record["values"] == {"system": "cart_pendulum_nstsmc", "plant.x0": 0.5}


def test_progress_bar_on_a_terminal(work: Path) -> None:
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    (work / "bar.toml").write_text(faulty([0, 1, 0], stop=0.2, extra="[executor]\nworkers = 1"))
    terminal = Terminal()
    outcome = run_sweep(prepare(load_sweep(work / "bar.toml"), work / "bar"), stream=terminal)
    assert (outcome.total, outcome.ok, outcome.failed, outcome.ran) == (3, 2, 1, 3)
    shown = terminal.getvalue()
    assert "run 1 failed: f at t = 0.05: fmi2DoStep returned discard" in shown
    assert re.search(r"faulty: 100%.*\| 3/3 \[.*run/s, failed=1, remaining=0\]", shown), shown


def test_report_of_a_grid_draws_envelopes_and_heat_maps(work: Path) -> None:
    text = faulty([0], stop=0.2, name="grid").replace('mode = "zip"', 'mode = "grid"').replace(
        '"f.mode" = { values = [0] }\n"f.rate" = { values = [1.0] }',
        '"f.rate" = { linspace = [1.0, 4.0, 4] }\n"f.x0" = { values = [1.0, 2.0, 3.0] }')
    (work / "grid.toml").write_text(text + "[executor]\nworkers = 2\n")
    orchestrate("grid.toml", "--out", "grid", cwd=work)
    orchestrate("report", "grid", cwd=work)
    plots = sorted(p.name for p in (work / "grid" / "plots").glob("*.png"))
    assert plots == ["heatmap_f.x.iae.png", "heatmap_f.x.settling_time.png", "metrics_vs_f.rate.png",
                     "metrics_vs_f.x0.png", "time_f.x.png"]
    table = summary(work / "grid")
    assert len(table) == 12 and list(table["f.x0"][:3]) == [1.0, 2.0, 3.0]  # the last axis varies fastest
