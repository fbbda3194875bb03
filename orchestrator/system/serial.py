"""A System as plain data (JSON and pickle friendly) and back: the one owner of its serialisation.

:func:`system_data` is what identifies a system's results (the sweep's fingerprint hashes
it) and what a worker process receives (:func:`system_from_data` rebuilds it with that
machine's FMU paths); FMU files are named by an id (their sha256), not by a path.
:func:`system_description` is the same system as the results folder's manifest shows it to
a reader (paths, resolved settings); its shape is the one earlier folders were written in.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .model import SETTING_KEYS, Component, Connection, MasterSettings, System

__all__ = ["system_data", "system_from_data", "system_description"]


def system_data(system: System, fmu_ids: Mapping[Path, str]) -> dict[str, Any]:
    """``{"components": [[name, fmu id, start], ...], "connections": [[from, to], ...], "settings": {...}}``."""
    return {
        "components": [[c.name, fmu_ids[c.fmu], dict(c.start)] for c in system.components],
        "connections": [[c.source, c.target] for c in system.connections],
        "settings": {key: getattr(system.settings, key) for key in SETTING_KEYS},
    }


def system_from_data(data: Mapping[str, Any], fmu_paths: Mapping[str, str | Path], name: str) -> System:
    """The system of :func:`system_data`'s ``data``, its FMU ids mapped to files by ``fmu_paths``."""
    return System(
        tuple(Component(instance, Path(fmu_paths[fmu]), start) for instance, fmu, start in data["components"]),
        tuple(Connection(source, target) for source, target in data["connections"]),
        MasterSettings(**data["settings"]),
        name,
    )


def system_description(system: System, fmu_ids: Mapping[Path, str]) -> dict[str, Any]:
    """The system as the manifest shows it: FMU path and sha256 per component, settings as they apply."""
    settings = system.settings
    return {
        "components": [{"name": c.name, "fmu": str(c.fmu), "sha256": fmu_ids[c.fmu], "start": dict(c.start)}
                       for c in system.components],
        "connections": [[c.source, c.target] for c in system.connections],
        "settings": {"start_time": settings.start_time, "stop_time": settings.stop_time,
                     "step_size": settings.step_size, "output_interval": settings.output_interval or settings.step_size,
                     "coupling": settings.coupling, "order": list(system.order)},
    }
