"""docs/notebook.ipynb runs headless (nbclient, a fresh ipykernel) and gives the CLI's results.

The notebook runs in a copy of docs/ (its sweep file beside it), so nothing is written into
the project; its results folder is then compared with ``orchestrate`` on the same file.
"""

from __future__ import annotations

import contextlib
import io
import shutil
from pathlib import Path

import nbformat
import pandas as pd
import pyarrow.parquet as pq
from nbclient import NotebookClient

import orchestrator as orc
from orchestrator.cli import main

DOCS = Path(__file__).parent.parent / "docs"
CELL_TIMEOUT = 600  # s per cell: the kernel's first cell imports everything, the sweep builds missing FMUs
WIDGET = "application/vnd.jupyter.widget-view+json"


def outputs(cell: nbformat.NotebookNode, kind: str) -> list[str]:
    """The ``kind`` data (a MIME type) of a code cell's outputs."""
    return [out["data"][kind] for out in cell.get("outputs", []) if kind in out.get("data", {})]


def test_the_example_notebook_runs_headless_and_matches_the_cli(tmp_path: Path) -> None:
    for name in ("notebook.ipynb", "notebook-sweep.toml"):
        shutil.copy(DOCS / name, tmp_path / name)
    notebook = nbformat.read(tmp_path / "notebook.ipynb", as_version=4)
    NotebookClient(notebook, timeout=CELL_TIMEOUT, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()  # raises on any cell's error
    cells = {cell["source"].splitlines()[0]: cell for cell in notebook.cells if cell["cell_type"] == "code"}

    assert outputs(cells["results = sweep.run(workers=2)"], WIDGET)  # tqdm.auto's widget, not text lines
    assert outputs(cells["run = results.run(2)"], "image/png")
    assert outputs(cells["from IPython.display import Image"], "image/png")
    names = outputs(cells["figures = results.report()"], "text/plain")[0]
    assert "'time_plant.theta.png'" in names and (tmp_path / "results" / "notebook" / "report.html").is_file()

    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(tmp_path), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        assert main(["notebook-sweep.toml", "--out", "cli", "--workers", "1"]) == 0, err.getvalue()
    checks = cells["checks = results.checks()"]  # the file's [checks]: the CLI's table, and they pass
    printed = "".join(out["text"] for out in checks.get("outputs", []) if out["output_type"] == "stream")
    assert printed.startswith("checks: 2 of 2 passed\n") and printed.strip() in out.getvalue()
    assert outputs(checks, "text/plain") == ["True"]
    ours, cli = pd.read_parquet(tmp_path / "results" / "notebook" / "summary.parquet"), \
        pd.read_parquet(tmp_path / "cli" / "summary.parquet")
    pd.testing.assert_frame_equal(ours.drop(columns="wall_time"), cli.drop(columns="wall_time"), check_exact=True)
    assert pq.read_table(tmp_path / "results" / "notebook" / "runs" / "run-000002.parquet").equals(
        pq.read_table(tmp_path / "cli" / "runs" / "run-000002.parquet"))
    assert ours["plant.theta.settling_time"].notna().all()  # every start angle is caught within the 5 s

    theta = orc.simulate("cart_pendulum_nstsmc", start_values={"plant.theta0": 0.5}, stop_time=5.0).final()
    assert outputs(cells['one.final()["plant.theta"]'], "text/plain") == [repr(theta["plant.theta"])]
