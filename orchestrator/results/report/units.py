"""The units of a results folder's variables and metrics, from its manifest.

The sweep writes every variable's unit into manifest.json when it runs
(:attr:`~orchestrator.results.schema.Manifest.units`), so the report needs no FMU: the folder
reports the same after its FMUs were moved or deleted. A folder written before units were
recorded has none in its manifest; its units are read from the FMU files the manifest names,
as the report did then, and variables of a file that is gone have no unit (the page says which).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

from ...plan.metrics import metric_unit
from ...system.fmu import read_model
from ..schema import Manifest

__all__ = ["Units", "read_units", "with_unit", "column_unit"]


class Units(NamedTuple):
    """What the report knows of units.

    Attributes:
        units: the unit of every variable that declares one, by ``instance.variable``.
        unreadable: the FMU files that were read for the units and could not be (an older folder's).
        recorded: whether the units come from the manifest (False: from the FMU files).
    """

    units: dict[str, str]
    unreadable: list[str]
    recorded: bool


def read_units(manifest: Manifest | Mapping[str, Any]) -> Units:
    """The units of a results folder, from its manifest (typed or as its JSON object)."""
    if not isinstance(manifest, Manifest):
        manifest = Manifest.from_json(manifest)
    if manifest.units is not None:
        return Units(dict(manifest.units), [], True)
    units: dict[str, str] = {}
    unreadable: list[str] = []
    for system in manifest.systems.values():
        for component in system["components"]:
            try:
                model = read_model(Path(component["fmu"]))
            except Exception:  # noqa: BLE001 - any unreadable file only costs the units
                unreadable.append(component["fmu"])
                continue
            for name, unit in model.units.items():
                units.setdefault(f"{component['name']}.{name}", unit)
    return Units(units, list(dict.fromkeys(unreadable)), False)


def with_unit(name: str, unit: str | None) -> str:
    """``name [unit]``, or the name alone when the unit is unknown."""
    return f"{name} [{unit}]" if unit else name


def column_unit(column: str, units: Mapping[str, str]) -> str | None:
    """The unit of a summary metric column ``instance.variable.metric``."""
    signal, metric = column.rsplit(".", 1)
    return metric_unit(metric, units.get(signal))
