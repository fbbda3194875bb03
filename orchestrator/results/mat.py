"""Export of a results folder for MATLAB/Simulink users (``orchestrate export DIR``).

Writes ``mat/`` inside the results folder (scipy.io.savemat, MATLAB 5 format):

- ``mat/run-000012.mat`` per finished run: ``time`` (column), ``signals`` (a struct per
  instance: ``signals.plant.theta``), ``parameters`` (every start value the run set, nested
  the same way: the system's own ``start`` values, then the file's ``[parameters]``, then the
  run's swept values, each later one overriding; numbers as doubles, which hold every FMI 2.0
  Integer exactly, Booleans and Strings as scipy.io.savemat writes them), ``run``,
  ``system``, ``status`` and ``error``.
- ``mat/summary.mat`` (once the sweep is finished): struct ``summary`` with one field per
  column, ``.`` replaced by ``_`` (``summary.plant_theta_iae``), and cell ``columns`` with
  the original column names in the same order.

Names that are not MATLAB identifiers (e.g. a Modelica ``body.w`` or ``x[1]``) have every
other character replaced by ``_``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import scipy.io

from ..paths import check_folder_target
from .atomic import atomic_write
from .folder import check_intact, read_run, read_summary
from .schema import MAT, RUNS, SUMMARY, Manifest, run_stem

__all__ = ["matlab_name", "export_mat"]


def matlab_name(name: str) -> str:
    """``name`` as a MATLAB identifier: other characters become ``_``, a leading non-letter gets ``x``."""
    clean = re.sub(r"\W", "_", name, flags=re.ASCII)
    return clean if clean[:1].isalpha() else f"x{clean}"


def _by_instance(flat: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    nested: dict[str, dict[str, Any]] = {}
    for name, value in flat.items():
        instance, _, variable = name.partition(".")
        nested.setdefault(matlab_name(instance), {})[matlab_name(variable or instance)] = value
    return nested


def _start_values(manifest: Manifest, record: Mapping[str, Any]) -> dict[str, Any]:
    """Every start value of a run, ``instance.variable`` -> value, in the order the engine applies them."""
    system = manifest.systems[record["system"]]
    values = {f"{c['name']}.{name}": value for c in system["components"] for name, value in c["start"].items()}
    values |= manifest.fixed_parameters
    values |= {key: value for key, value in record["values"].items() if "." in key}  # not system, candidate, scenario
    return {key: value if isinstance(value, bool | str) else float(value) for key, value in values.items()}


def _save(path: Path, data: dict[str, Any]) -> None:
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as handle:
            scipy.io.savemat(handle, data, long_field_names=True, do_compression=True, oned_as="column")

    atomic_write(path, write)


def export_mat(folder: str | Path) -> list[Path]:
    """Write the ``.mat`` files of every finished run (and of the summary, if finished).

    Returns:
        The files written.

    Raises:
        ConfigError: ``folder`` is not a sweep's results folder, is damaged (naming the
            damaged files), or cannot be written.
    """
    folder = Path(folder)
    manifest = check_intact(folder)
    out = folder / MAT
    check_folder_target(out, "the export's folder", "make a copy of the results folder elsewhere")
    out.mkdir(exist_ok=True)
    written = []
    for entry in manifest.table:
        stem = run_stem(entry["run"])
        try:
            record = json.loads((folder / RUNS / f"{stem}.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue  # not finished
        series = read_run(folder, entry["run"])
        signals = {name: series[name].to_numpy() for name in series.columns if name != "time"}
        path = out / f"{stem}.mat"
        _save(path, {"time": series["time"].to_numpy(), "signals": _by_instance(signals),
                     "parameters": _by_instance(_start_values(manifest, record)), "run": record["run"],
                     "system": record["system"], "status": record["status"], "error": record["error"]})
        written.append(path)
    if (folder / SUMMARY).is_file():
        summary = read_summary(folder)
        columns = {matlab_name(c): (summary[c].to_numpy() if pd.api.types.is_numeric_dtype(summary[c])
                                    else summary[c].to_numpy(dtype=object)) for c in summary.columns}
        path = out / "summary.mat"
        _save(path, {"summary": columns, "columns": np.array(list(summary.columns), dtype=object)})
        written.append(path)
    return written
