"""Sweep files: typed loading (:func:`load_sweep`) and the checked plan of runs (:func:`prepare`).

Loading turns the TOML file into frozen dataclasses and refuses unknown keys (listing the
valid ones), wrong types and inconsistent values; it reads no FMU. Preparing resolves the
systems, checks every ``instance.variable`` of the file and every swept value against the
FMUs' model descriptions (suggesting the closest names), refuses FMU archives whose paths
escape their extraction folder, expands the runs and checks the results folder, all without
writing anything. The file is data only: nothing in it is ever evaluated.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ..engine.layout import resolve_record
from ..errors import ConfigError, unknown_name
from ..paths import check_folder_target
from ..results.schema import MANIFEST
from ..system.builtin import builtin_systems
from ..system.check import models_of
from ..system.fmu import Model
from ..system.loader import load_system
from ..system.model import SETTING_KEYS, SettingsError, StartValue, System, split_name
from ..system.serial import system_data
from ..system.values import check_start
from ..tables import as_table, build, check_keys, qualified, read_toml, typed
from .checks import Checks, parse_checks
from .expand import Axis, SweepSettings, Value, expand
from .metrics import MetricSpec, metric_columns

__all__ = [
    "SYSTEM_AXIS",
    "EXECUTORS",
    "ExecutorSettings",
    "SweepSpec",
    "Run",
    "SweepPlan",
    "load_sweep",
    "parse_sweep",
    "prepare",
    "find_variable",
    "read_axes",
    "sha256_file",
]

SYSTEM_AXIS = "system"
"""The axis key that sweeps over systems (built-in names or system files) instead of a variable."""
EXECUTORS = ("local", "dask")
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")
_ADDRESS = re.compile(r"(?:(?:tcp|tls|ws|wss)://)?"  # Dask's protocols over TCP; none means tcp
                      r"(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.-]*):(?P<port>[0-9]{1,5})")


@dataclass(frozen=True)
class ExecutorSettings:
    """The ``[executor]`` table.

    Attributes:
        kind: ``local`` (worker processes on this machine) or ``dask`` (dask.distributed).
        workers: number of worker processes; None means all cores (local, or the local Dask
            cluster started without ``address``).
        address: scheduler address of an existing Dask cluster (``kind = "dask"`` only);
            None starts a local cluster on the loopback interface.
        timeout: time limit of one run in seconds (wall clock); None means no limit.
    """

    kind: str = "local"
    workers: int | None = None
    address: str | None = None
    timeout: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in EXECUTORS:
            raise unknown_name("executor kind", str(self.kind), EXECUTORS)
        if self.workers is not None and self.workers < 1:
            raise ConfigError(f"workers: expected an integer >= 1, received {self.workers!r}")
        if self.address is not None and self.kind != "dask":
            raise ConfigError(f"address applies to kind = \"dask\" only, received kind = {self.kind!r}")
        if self.address is not None:
            match = _ADDRESS.fullmatch(self.address)
            if match is None or not 1 <= int(match["port"]) <= 65535:
                raise ConfigError(f"address: expected a Dask scheduler address such as \"tcp://HOST:PORT\" (tcp, "
                                  f"tls, ws or wss; PORT 1 to 65535), received {self.address!r}")
        if self.timeout is not None and not self.timeout > 0:
            raise ConfigError(f"timeout: expected a number of seconds > 0, received {self.timeout!r}")


@dataclass(frozen=True)
class SweepSpec:
    """A sweep file as typed values; nothing in it is checked against FMUs yet.

    Attributes:
        path: the file.
        text: the file's text, as run (kept in the manifest).
        name: the sweep's name; results go to ``results/<name>/``.
        description: free text for the report.
        system: a built-in system name, a system file path, or a ``[system]`` table; None
            when a ``system`` axis gives the systems.
        simulation: master settings that override the systems' ``[simulation]`` tables.
        parameters: fixed start values, ``instance.variable`` -> value.
        record: signals written to the time series (``instance.variable``, ``instance.*``, ``*``).
        sweep: the ``[sweep]`` table.
        metrics: the ``[metrics]`` table.
        executor: the ``[executor]`` table.
        checks: the ``[checks]`` table (pass/fail bounds evaluated after the runs).
    """

    path: Path
    text: str
    name: str
    description: str = ""
    system: str | Mapping[str, Any] | None = None
    simulation: Mapping[str, Any] = field(default_factory=dict)
    parameters: Mapping[str, Value] = field(default_factory=dict)
    record: tuple[str, ...] = ("*",)
    sweep: SweepSettings = field(default_factory=SweepSettings)
    metrics: tuple[MetricSpec, ...] = ()
    executor: ExecutorSettings = field(default_factory=ExecutorSettings)
    checks: Checks = field(default_factory=Checks)


@dataclass(frozen=True)
class Run:
    """One run of a sweep.

    Attributes:
        id: position in the expanded table, from 0.
        system: label of the run's system (as written in the file).
        values: the swept values, axis key -> value as written or expanded.
        overrides: every start value set on top of the system's own, converted to the
            variables' FMI types: the fixed parameters, then the swept ones.
    """

    id: int
    system: str
    values: Mapping[str, Value]
    overrides: Mapping[str, StartValue]


@dataclass(frozen=True)
class SweepPlan:
    """A sweep checked against its FMUs and expanded: everything needed to run it.

    Attributes:
        spec: the loaded file.
        out: the results folder.
        systems: the systems by label.
        runs: every run, in id order.
        fmus: sha256 of every FMU file used.
        record: what each run records (``spec.record`` plus the metric signals).
        fingerprint: sha256 of everything that determines the results; a results folder
            resumes only a sweep with the same fingerprint.
        axes: the keys of the runs' values that the summary shows as columns: the swept
            keys, in file order.
    """

    spec: SweepSpec
    out: Path
    systems: Mapping[str, System]
    runs: tuple[Run, ...]
    fmus: Mapping[Path, str]
    record: tuple[str, ...]
    fingerprint: str
    axes: tuple[str, ...]


# -- typed loading ---------------------------------------------------------------------------

def read_axes(table: Mapping[str, Any], name: str = "[sweep.axes]") -> tuple[Axis, ...]:
    """The axes of an axes table (``[sweep.axes]``, or a tune file's scenario axes, named by ``name``)."""
    axes = []
    for key, entry in table.items():
        where = f"{name} {key!r}"
        if key != SYSTEM_AXIS:
            qualified(key, where)
        kinds = ("values", "linspace", "geomspace", "uniform", "loguniform")
        entry = as_table(entry, f"{where} (expected e.g. {{ values = [1.0, 2.0] }})")
        check_keys(entry, kinds, f"in {where}")
        if len(entry) != 1:
            raise ConfigError(f"{where}: expected exactly one of {', '.join(kinds)}, received {len(entry)}")
        (kind, spec), = entry.items()
        if not isinstance(spec, list):
            raise ConfigError(f"{where} {kind}: expected a list, received {spec!r} ({type(spec).__name__})")
        if key == SYSTEM_AXIS and (kind != "values" or not all(isinstance(v, str) for v in spec)):
            raise ConfigError(f"{where}: expected values = [system names or .toml paths], received {kind} = {spec!r}")
        try:
            axes.append(Axis(key, kind, tuple(spec)))
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None
    return tuple(axes)


def _scalars(table: Mapping[str, Any], where: str) -> dict[str, Value]:
    for key, value in table.items():
        qualified(key, where)
        if not isinstance(value, bool | int | float | str) or (isinstance(value, float) and not math.isfinite(value)):
            raise ConfigError(f"{where} {key!r}: expected a finite number, a boolean or a string, "
                              f"received {value!r} ({type(value).__name__})")
    return dict(table)


def parse_sweep(data: Mapping[str, Any], path: Path, text: str = "") -> SweepSpec:
    """Build a :class:`SweepSpec` from a parsed sweep file (no FMU is read).

    Args:
        data: the parsed TOML.
        path: the file (its stem is the default name; relative paths are relative to its folder).
        text: the file's text, kept in the manifest.

    Raises:
        ConfigError: an unknown key, a wrong type or an inconsistent value, with its place.
    """
    valid = ("name", "description", "system", "simulation", "parameters", "record", "sweep", "metrics", "executor", "checks")
    if "tune" in data:
        raise ConfigError("[tune]: a file with a [tune] table is a tuning; expected orchestrate tune FILE "
                          "(or a sweep file without [tune])")
    check_keys(data, valid, "at the top level")
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ConfigError(f"name: expected 1 to 100 letters, digits, '.', '_' or '-', starting with a letter or "
                          f"digit (it names the folder results/<name>/, which must stay inside results/), "
                          f"received {name!r}")
    description = typed(data.get("description", ""), str, "description")
    system = data.get("system")
    if system is not None and not isinstance(system, str | dict):
        raise ConfigError(f"system: expected a built-in system name, a .toml path or a [system] table, "
                          f"received {system!r} ({type(system).__name__})")
    simulation = as_table(data.get("simulation", {}), "[simulation]")
    check_keys(simulation, SETTING_KEYS, "in [simulation]")
    parameters = _scalars(as_table(data.get("parameters", {}), "[parameters]"), "[parameters]")
    record = typed(data.get("record", ["*"]), tuple[str, ...], "record")

    sweep_table = dict(as_table(data.get("sweep", {}), "[sweep]"))
    axes = read_axes(as_table(sweep_table.pop("axes", {}), "[sweep.axes]"))
    sweep = build(SweepSettings, sweep_table, "[sweep]", axes=axes)
    keys = [a.key for a in axes]
    if system is None and SYSTEM_AXIS not in keys:
        raise ConfigError("system is missing: expected system = \"<built-in name or .toml path>\" at the top level, "
                          "a [system] table, or a 'system' axis in [sweep.axes]")
    if system is not None and SYSTEM_AXIS in keys:
        raise ConfigError("system is given both at the top level and as an axis in [sweep.axes]; expected one of them")
    for key in parameters:
        if key in keys:
            raise ConfigError(f"[parameters] {key!r} is also an axis in [sweep.axes]; expected it in one place only")

    metrics = []
    for signal, entry in as_table(data.get("metrics", {}), "[metrics]").items():
        where = f"[metrics] {signal!r}"
        qualified(signal, where)
        metric = build(MetricSpec, as_table(entry, where), where, signal=signal)
        if isinstance(metric.target, str):
            qualified(metric.target, f"{where} target")
        metrics.append(metric)
    executor = build(ExecutorSettings, as_table(data.get("executor", {}), "[executor]"), "[executor]")
    checks = parse_checks(data.get("checks", {}), metric_columns(metrics), Path(path).parent)
    return SweepSpec(Path(path), text, name, description, system, MappingProxyType(dict(simulation)),
                     MappingProxyType(parameters), record, sweep, tuple(metrics), executor, checks)


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and type-check a sweep file (see :func:`parse_sweep`); every error names the file."""
    path, text, data = read_toml(path, "sweep file")
    try:
        return parse_sweep(data, path, text)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def sha256_file(path: Path) -> str:
    """The sha256 of a file's bytes, hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _system(label: str | Mapping[str, Any], spec: SweepSpec) -> System:
    if isinstance(label, str) and "/" in label and not label.endswith(".toml"):
        raise ConfigError(f"expected a built-in system ({', '.join(builtin_systems())}) or a .toml system "
                          f"file, received {label!r}")
    try:
        return load_system(label, dict(spec.simulation), spec.path.parent)
    except SettingsError as exc:  # the system is fine on its own: the sweep's [simulation] table is to blame
        raise ConfigError(f"[simulation] (applied to the system's settings): {exc}") from None


def find_variable(models: Mapping[str, Model], key: str, where: str) -> tuple[str, Model, str]:
    """Split ``instance.variable`` and find it among ``models`` (by instance).

    Raises:
        ConfigError: an unknown instance or variable, with the closest names.
    """
    instance, name = split_name(key, where)
    if instance not in models:
        raise unknown_name("instance", instance, models, f"in {where}")
    models[instance].variable(instance, name, f"in {where}")
    return instance, models[instance], name


def _converter(models: Mapping[str, Model], key: str, where: str) -> typing.Callable[[Value], StartValue]:
    instance, model, name = find_variable(models, key, where)

    def convert(value: Value) -> StartValue:
        try:
            return check_start(model, instance, name, value, where, strings="refuse")[1]
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None

    return convert


def _check_out(out: Path) -> None:
    check_folder_target(out, "results folder", "give --out DIR")
    if out.is_dir() and any(out.iterdir()) and not (out / MANIFEST).is_file():
        raise ConfigError(f"results folder {out} is not empty and holds no {MANIFEST}, so it is not a sweep's "
                          f"results folder; expected an empty or new folder (give --out DIR)")


def _fingerprint(plan: dict[str, Any]) -> str:
    text = json.dumps(plan, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def prepare(spec: SweepSpec, out: Path | None = None, *, cwd: Path | None = None,
            axes_table: str = "[sweep.axes]", checked: Mapping[str, System] | None = None) -> SweepPlan:
    """Check a loaded sweep against its FMUs and expand it; write nothing.

    Args:
        spec: the loaded sweep file.
        out: the results folder; None means ``<cwd>/results/<name>``.
        cwd: the folder that the default results folder is relative to (default: the
            current directory).
        axes_table: where the file gives the axes, for messages (a tuning's scenarios are
            in ``[tune.scenarios.axes]``).
        checked: systems of this spec loaded and checked already, by label (a tuning's
            held-out scenarios reuse its scenarios' systems); the others are loaded here.

    Raises:
        ConfigError: an unknown system, instance or variable (with the closest names), a value
            of the wrong type, an unsafe FMU archive, or a results folder that cannot be used.
    """
    try:
        return _prepare(spec, out, Path.cwd() if cwd is None else cwd, axes_table, checked or {})
    except ConfigError as exc:
        raise ConfigError(f"{spec.path}: {exc}") from None


def _prepare(spec: SweepSpec, out: Path | None, cwd: Path, axes_table: str,
             checked: Mapping[str, System]) -> SweepPlan:
    if out is None:
        root = (cwd / "results").resolve()
        out = root / spec.name
        if out.resolve().parent != root:  # the name pattern already ensures it; a second lock on the door
            raise ConfigError(f"name {spec.name!r} leads outside {root}; expected a plain folder name")
    _check_out(out)
    axis_of = {a.key: a for a in spec.sweep.axes}
    labels: list[str | Mapping[str, Any]] = list(dict.fromkeys(axis_of[SYSTEM_AXIS].spec)) \
        if SYSTEM_AXIS in axis_of else [spec.system]
    systems: dict[str, System] = {}
    converters: dict[str, dict[str, typing.Callable[[Value], StartValue]]] = {}
    references = [m.target for m in spec.metrics if isinstance(m.target, str)]
    record = tuple(dict.fromkeys((*spec.record, *(m.signal for m in spec.metrics), *references)))
    for label in labels:
        key = label if isinstance(label, str) else "system"
        where = f"system {key!r}: " if isinstance(label, str) else "[system]: "
        try:
            system = checked[key] if key in checked else _system(label, spec)
        except ConfigError as exc:
            raise ConfigError(f"{where}{exc}") from None
        models = models_of(system)  # checked on loading
        of = f" (system {key!r})" if len(labels) > 1 else ""
        converters[key] = {
            name: _converter(models, name, f"{table} {name!r}{of}")
            for table, names in (("[parameters]", spec.parameters), (axes_table, axis_of))
            for name in names if name != SYSTEM_AXIS}
        resolve_record(models, [c.name for c in system.components], spec.record, f"record{of}")
        for metric in spec.metrics:
            place = f"[metrics] {metric.signal!r}{of}"
            for signal in [metric.signal, *([metric.target] if isinstance(metric.target, str) else [])]:
                _, model, name = find_variable(models, signal, place)
                if model.variables[name].type != "Real":
                    raise ConfigError(f"{place}: {signal} is {model.variables[name].type}; expected a Real variable")
        systems[key] = system

    runs = []
    for index, point in enumerate(expand(spec.sweep)):
        label = point.get(SYSTEM_AXIS, next(iter(systems)))
        convert = converters[label]
        overrides = {name: convert[name](value) for name, value in spec.parameters.items()}
        overrides |= {name: convert[name](value) for name, value in point.items() if name != SYSTEM_AXIS}
        runs.append(Run(index, label, MappingProxyType(point), MappingProxyType(overrides)))

    paths = dict.fromkeys(c.fmu for system in systems.values() for c in system.components)
    fmus = {path: sha256_file(path) for path in paths}
    fingerprint = _fingerprint({
        "systems": {label: system_data(system, fmus) for label, system in systems.items()},
        "runs": [[r.system, dict(r.overrides)] for r in runs],
        "record": list(record),
        # hold only where given, so that a folder written before it existed still resumes.
        "metrics": [[m.signal, m.target, m.band, m.effort, *([m.hold] if m.hold else [])] for m in spec.metrics],
    })
    return SweepPlan(spec, out, MappingProxyType(systems), tuple(runs), MappingProxyType(fmus), record, fingerprint,
                     tuple(axis_of))
