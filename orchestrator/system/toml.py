"""System files in TOML: the ``[simulation]``, ``[components]`` and ``[[connections]]`` tables.

A system file::

    [simulation]            # optional; any setting may also come from the caller
    start_time = 0.0
    stop_time = 20.0
    step_size = 1e-3
    output_interval = 1e-2  # an integer multiple of step_size; default step_size
    coupling = "gauss-seidel"      # or "jacobi"
    order = ["controller", "plant"]  # Gauss-Seidel order; default: declaration order

    [components.plant]
    fmu = "CartPendulum"    # bare name: project FMU (fmus.build.ensure_built); else a path
    fmi_version = "2.0"     # optional, project FMUs only: "3.0" for the FMI 3.0 build
    [components.plant.start]
    theta0 = 0.3

    [[connections]]
    from = "plant.x"
    to = "controller.x"

The same tables make a sweep file's ``[system]`` table and an SSP archive's system
(:func:`system_from_table`); every system read here is checked against its FMUs.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..tables import as_table, check_keys, parse_toml, typed
from .check import check_system
from .fmu import resolve_fmu
from .model import SETTING_KEYS, Component, Connection, MasterSettings, SettingsError, System, check_instance_name

__all__ = ["system_from_table", "load_text"]


def _master(simulation: Mapping[str, Any], where: str = "[simulation] ") -> MasterSettings:
    """The settings of a (merged) ``[simulation]`` table; ``where`` names it in messages."""
    simulation = dict(simulation)
    for key in ("stop_time", "step_size"):
        if key not in simulation:
            raise ConfigError(f"{key} is missing: expected it in [simulation] or from the caller")
    if "order" in simulation:
        order = simulation["order"]
        if not isinstance(order, list | tuple):
            raise ConfigError(f"{where}order: expected a list of instance names, received {order!r}")
        simulation["order"] = tuple(order)
    return MasterSettings(**simulation)


def _assemble(components: tuple[Component, ...], connections: tuple[Connection, ...], simulation: Mapping[str, Any],
              settings: Mapping[str, Any] | None, name: str) -> System:
    """The system with the caller's ``settings`` over its own ``simulation``.

    Raises:
        SettingsError: the system is valid with its own settings and the caller's make it invalid
            (the message says how), so the caller's are to blame; found without reading anything again.
        ConfigError: anything else.
    """
    try:
        return System(components, connections, _master({**simulation, **(settings or {})}), name)
    except ConfigError as exc:
        if not settings:
            raise
        error = exc
    try:
        System(components, connections, _master(simulation), name)
    except ConfigError:
        raise error from None
    try:  # the caller's settings over the system's own, in their words
        System(components, connections, _master({**simulation, **settings}, ""), name)
    except ConfigError as exc:
        raise SettingsError(str(exc)) from None
    raise error


def _parse(data: dict[str, Any], base_dir: Path, name: str, settings: Mapping[str, Any] | None) -> System:
    check_keys(data, ("simulation", "components", "connections"), "at the top level")
    simulation = dict(as_table(data.get("simulation", {}), "[simulation]"))
    check_keys(simulation, SETTING_KEYS, "in [simulation]")
    if settings:
        check_keys(settings, SETTING_KEYS, "in the settings given by the caller")

    components = []
    for instance, entry in as_table(data.get("components", {}), "[components]").items():
        entry = as_table(entry, f"[components.{instance}]")
        check_keys(entry, ("fmu", "start", "fmi_version"), f"in [components.{instance}]")
        if "fmu" not in entry:
            raise ConfigError(f"[components.{instance}]: fmu is missing; expected a project FMU name or a path")
        fmu = typed(entry["fmu"], str, f"[components.{instance}] fmu")
        version = entry.get("fmi_version")
        if version is not None:
            version = typed(version, str, f"[components.{instance}] fmi_version")
        start = as_table(entry.get("start", {}), f"[components.{instance}.start]")
        check_instance_name(instance)  # before resolving the FMU: resolving may build it
        components.append(Component(instance, resolve_fmu(fmu, base_dir, version), start))

    connections = []
    entries = data.get("connections", [])
    if not isinstance(entries, list):
        raise ConfigError(f"connections: expected an array of tables ([[connections]]), received {entries!r}")
    for i, entry in enumerate(entries):
        where = f"[[connections]] #{i + 1}"
        entry = as_table(entry, where)
        check_keys(entry, ("from", "to"), f"in {where}")
        for key in ("from", "to"):
            if key not in entry:
                raise ConfigError(f"{where}: {key!r} is missing; expected 'instance.variable'")
        connections.append(Connection(typed(entry["from"], str, f"{where} from"),
                                      typed(entry["to"], str, f"{where} to")))

    return _assemble(tuple(components), tuple(connections), simulation, settings, name)


def system_from_table(data: Mapping[str, Any], base_dir: Path, name: str = "system",
                      settings: Mapping[str, Any] | None = None) -> System:
    """Build a system from a parsed table with the keys of a system file, checked against its FMUs.

    For systems embedded in other files (a sweep file's ``[system]`` table).

    Args:
        data: the table: ``simulation``, ``components``, ``connections``.
        base_dir: directory that relative FMU paths are relative to.
        name: a label for messages and reports.
        settings: master settings that complete or override the table's ``simulation``.

    Raises:
        ConfigError: anything wrong in the table, the names, or the FMUs.
    """
    system = _parse(dict(as_table(data, "system")), Path(base_dir), name, settings)
    check_system(system)
    return system



def load_text(text: str, path: Path, base_dir: Path, name: str, settings: Mapping[str, Any] | None) -> System:
    """Load a system file's text (``path`` names it in messages); check it against its FMUs."""
    data = parse_toml(text, path)
    try:
        system = _parse(data, base_dir, name, settings)
        check_system(system)
    except SettingsError:
        raise  # the caller's settings are to blame, not this file
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    return system
