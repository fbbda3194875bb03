"""orchestrate export: each run's .mat file gives back every start value the run set, exactly.

MATLAB users rebuild a run from ``parameters`` (the system's own start values, the file's
``[parameters]``, the run's swept values, later ones overriding), so it is compared with the
plan's start values of the same run, number for number.
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.io

from orchestrator.cli import main
from orchestrator.results.mat import matlab_name
from orchestrator.plan.sweep import load_sweep, prepare

SWEEP = """
name = "starts"
system = "cart_pendulum_nstsmc"
record = ["plant.theta", "controller.F"]
[simulation]
stop_time = 0.05
[parameters]
"plant.theta0" = 0.2
"controller.rbf_on" = false
"controller.rbf_nodes" = 3
"controller.M_nom" = 3
[sweep]
mode = "zip"
[sweep.axes]
"controller.alpha1" = { values = [0.2, 0.45] }
"controller.ref_shape" = { values = [0, 2] }
"plant.x0" = { linspace = [0.1, 0.7, 2] }
"""


def orchestrate(*args: str, cwd: Path) -> str:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(list(args))
    assert status == 0, err.getvalue()
    return out.getvalue()


def start_values(folder: Path, sweep: Path) -> list[dict[str, object]]:
    """Each run's start values from the plan: the system's own, then the overrides (fixed, then swept)."""
    plan = prepare(load_sweep(sweep), folder)
    return [{f"{c.name}.{name}": value for c in plan.systems[run.system].components for name, value in c.start.items()}
            | dict(run.overrides) for run in plan.runs]


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, str]:
    """The sweep, run and exported without ``--mat`` (the default format): (folder, sweep file, stdout)."""
    work = tmp_path_factory.mktemp("export")
    (work / "starts.toml").write_text(SWEEP, encoding="utf-8")
    orchestrate("starts.toml", "--out", "starts", "--workers", "1", cwd=work)
    return work / "starts", work / "starts.toml", orchestrate("export", "starts", cwd=work)


def test_parameters_hold_every_start_value_of_the_run_exactly(exported: tuple[Path, Path, str]) -> None:
    folder, sweep, printed = exported
    assert printed == f"3 .mat files in {Path('starts') / 'mat'}\n"  # two runs and the summary
    expected = start_values(folder, sweep)
    assert expected[1]["plant.theta0"] == 0.2 and expected[1]["plant.x0"] == 0.7  # the file over the system's 0.3, 0.5
    for run, values in enumerate(expected):
        mat = scipy.io.loadmat(folder / "mat" / f"run-{run:06d}.mat", simplify_cells=True)["parameters"]
        flat = {f"{instance}.{name}": value for instance, variables in mat.items() for name, value in variables.items()}
        assert flat == {f"{matlab_name(k.partition('.')[0])}.{matlab_name(k.partition('.')[2])}": v
                        for k, v in values.items()}
        assert all(type(flat[key]) is float for key in ("controller.rbf_nodes", "controller.ref_shape",
                                                        "controller.M_nom"))  # doubles, as MATLAB computes


def test_mat_flag_is_still_accepted_and_writes_the_same_files(exported: tuple[Path, Path, str]) -> None:
    folder, _, _ = exported
    before = scipy.io.loadmat(folder / "mat" / "run-000001.mat", simplify_cells=True)
    assert orchestrate("export", str(folder), "--mat", cwd=folder.parent) == f"3 .mat files in {folder / 'mat'}\n"
    after = scipy.io.loadmat(folder / "mat" / "run-000001.mat", simplify_cells=True)
    assert after["parameters"] == before["parameters"] and after["run"] == 1
    series = pd.read_parquet(folder / "runs" / "run-000001.parquet")
    np.testing.assert_array_equal(after["signals"]["controller"]["F"], series["controller.F"])
