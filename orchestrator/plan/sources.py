"""Exporting what ``orchestrate export-ssp`` is given: a built-in system, a system file or a sweep file.

A sweep file needs the plan layer (its system with the fixed parameters, one parameter set
per run), so this sits here, above the SSP format it writes (:mod:`orchestrator.system.ssp`).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..errors import ConfigError
from ..tables import read_toml
from ..system.check import models_of
from ..system.loader import load_system
from ..system.ssp import export_ssp, with_start_values
from .sweep import load_sweep, prepare

__all__ = ["export_source"]


def export_source(source: str, out: str | os.PathLike[str]) -> Path:
    """Export a built-in system, a system file or a sweep file (``orchestrate export-ssp``).

    A TOML file with a ``[components]`` table is a system file; any other TOML file is a sweep
    file: its system with the sweep's fixed parameters is exported, and each run becomes
    ``resources/runs/run_<id>.ssv``.

    Raises:
        ConfigError: an invalid system or sweep, or a sweep over several systems.
    """
    path = Path(source)
    if path.suffix == ".toml" and path.is_file():
        _, _, data = read_toml(path, "system or sweep file")
        if "components" not in data:
            return _export_sweep(path, out)
    system = load_system(source)
    return export_ssp(system, out, models=models_of(system))  # checked on loading


def _export_sweep(path: Path, out: str | os.PathLike[str]) -> Path:
    with tempfile.TemporaryDirectory() as unused:  # export-ssp writes no results folder
        plan = prepare(load_sweep(path), Path(unused) / "results")
    if len(plan.systems) != 1:
        raise ConfigError(f"{path}: export-ssp: expected a sweep over one system, received {len(plan.systems)} "
                          f"({', '.join(plan.systems)}); export each system on its own")
    (system,) = plan.systems.values()
    fixed = {name: plan.runs[0].overrides[name] for name in plan.spec.parameters} if plan.runs else {}
    base = with_start_values(system, fixed)
    width = len(str(max(len(plan.runs) - 1, 0)))
    runs = {f"run_{run.id:0{width}d}": dict(run.overrides) for run in plan.runs}
    return export_ssp(base, out, runs, models=models_of(base))  # the system and the values checked by prepare
