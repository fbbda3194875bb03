"""The layout of a Simulator's value buffers: a pure function of the checked system and its models.

:func:`layout` decides, before any FMU is instantiated, where every connected or recorded
value lives (one buffer per FMI API kind: Real, Integer, Boolean), which value references
each component reads after its doStep (those read at every step first), where each input
takes its value from, and which buffer slots make a recorded row. The Simulator turns it
into ctypes arrays and C function calls; tests check it with model descriptions alone.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

from fmpy.model_description import ScalarVariable

from ..errors import ConfigError, unknown_name
from ..system.fmu import Model
from ..system.model import TRANSFER_TYPES, System

__all__ = ["KIND_ORDER", "API_KIND", "Recorded", "ReadPlan", "WritePlan", "Layout", "resolve_record", "check_record",
           "select_record", "layout"]

KIND_ORDER = ("Real", "Integer", "Boolean")
"""The FMI API kinds, in the order of the buffers."""
API_KIND = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean"}
"""FMI type -> the API kind that transfers it (Enumeration goes through the Integer API)."""


class Recorded(NamedTuple):
    """One recorded variable: its instance and its model variable."""

    instance: str
    variable: ScalarVariable


class ReadPlan(NamedTuple):
    """What one component reads of one kind: value references, where they land, how many at every step.

    The first ``every`` of ``vrs`` are read at every step (connected variables, and every
    Real, which the NaN check needs); the rest only on steps that end on the output grid.
    """

    kind: str
    vrs: tuple[int, ...]
    offset: int
    count: int
    every: int


class WritePlan(NamedTuple):
    """The inputs of one kind of one component: value references and the buffer slots of their sources."""

    kind: str
    vrs: tuple[int, ...]
    sources: tuple[int, ...]


@dataclass(frozen=True)
class Layout:
    """Where every value a run moves lives.

    Attributes:
        names: per kind, the ``instance.variable`` of each buffer slot.
        reads: per instance, its :class:`ReadPlan` per kind (kinds without a read left out).
        writes: per instance, its :class:`WritePlan` per kind (kinds without an input left out).
        records: per kind (all of :data:`KIND_ORDER`), the buffer slots of the recorded values.
        recorded: per recorded signal, in recording order: name, kind, and whether it is Boolean.
    """

    names: Mapping[str, tuple[str, ...]]
    reads: Mapping[str, tuple[ReadPlan, ...]]
    writes: Mapping[str, tuple[WritePlan, ...]]
    records: tuple[tuple[str, tuple[int, ...]], ...]
    recorded: tuple[tuple[str, str, bool], ...]


def resolve_record(models: Mapping[str, Model], instances: Sequence[str], record: Sequence[str],
                   where: str = "record") -> list[Recorded]:
    """Check ``record`` where it comes in, then :func:`select_record` it.

    Raises:
        ConfigError: not a list of names, an unknown instance or variable (the closest names
            suggested), or a variable of a type that cannot be recorded; ``where`` names the place.
    """
    if isinstance(record, str):
        raise ConfigError(f"{where}: expected a list of names, received the string {record!r}")
    for entry in record:
        if not isinstance(entry, str):
            raise ConfigError(f"{where}: expected 'instance.variable' names, received {entry!r}")
        if entry == "*" or entry.endswith(".*"):
            for instance in (instances if entry == "*" else [entry[:-2]]):
                if instance not in models:
                    raise unknown_name("instance", instance, instances, f"in {where}")
            continue
        instance, dot, name = entry.partition(".")  # an empty instance is an unknown one, named so below
        if not dot or not name:
            raise ConfigError(f"{where}: expected 'instance.variable', 'instance.*' or '*', received {entry!r}")
        if instance not in models:
            raise unknown_name("instance", instance, instances, f"in {where}")
        variable = models[instance].variable(instance, name, f"in {where}")
        if variable.type not in TRANSFER_TYPES:
            raise ConfigError(f"{where}: cannot record {entry} of type {variable.type}; "
                              f"expected one of {', '.join(TRANSFER_TYPES)}")
    return select_record(models, instances, record)


def check_record(system: System, models: Mapping[str, Model], record: Sequence[str] | None) -> list[Recorded]:
    """:func:`resolve_record` of a front end's ``record`` (None: ``["*"]``) for a loaded ``system``, where it enters."""
    return resolve_record(models, [c.name for c in system.components], ["*"] if record is None else record)


def select_record(models: Mapping[str, Model], instances: Sequence[str], record: Sequence[str]) -> list[Recorded]:
    """The variables a checked ``record`` names (``instance.variable``, ``instance.*``, ``*``), once each, in order.

    ``instance.*`` and ``*`` select outputs of a transferable type. Nothing is checked: the
    names were, where they came in (:func:`resolve_record`: a sweep's ``prepare``, the API).
    """
    chosen: dict[str, Recorded] = {}
    for entry in record:
        if entry == "*" or entry.endswith(".*"):
            for instance in (instances if entry == "*" else [entry[:-2]]):
                for variable in models[instance].variables.values():
                    if variable.causality == "output" and variable.type in TRANSFER_TYPES:
                        chosen.setdefault(f"{instance}.{variable.name}", Recorded(instance, variable))
        else:
            instance, _, name = entry.partition(".")
            chosen.setdefault(entry, Recorded(instance, models[instance].variables[name]))
    return list(chosen.values())


def layout(system: System, models: Mapping[str, Model], recorded: Sequence[Recorded]) -> Layout:
    """Lay out the value buffers of ``system`` (checked against ``models``) recording ``recorded``."""
    # Connected outputs come first, in connection order, so that an input set fed by one
    # source in the same order is a contiguous slice that set calls can read in place.
    reads: dict[str, dict[str, list[ScalarVariable]]] = {
        c.name: {kind: [] for kind in KIND_ORDER} for c in system.components}
    seen: set[tuple[str, str]] = set()
    sources = [Recorded(c.source_instance, models[c.source_instance].variables[c.source_variable])
               for c in system.connections]
    for instance, variable in [*sources, *recorded]:
        if (instance, variable.name) not in seen:
            seen.add((instance, variable.name))
            reads[instance][API_KIND[variable.type]].append(variable)
    connected = {(instance, variable.name) for instance, variable in sources}

    names: dict[str, tuple[str, ...]] = {}
    position: dict[tuple[str, str], int] = {}
    read_plan: dict[str, list[ReadPlan]] = {c.name: [] for c in system.components}
    for kind in KIND_ORDER:
        slots: list[str] = []
        for component in system.components:
            variables = reads[component.name][kind]
            every = len(variables) if kind == "Real" else \
                sum((component.name, v.name) in connected for v in variables)
            if variables:
                read_plan[component.name].append(
                    ReadPlan(kind, tuple(v.valueReference for v in variables), len(slots), len(variables), every))
            for variable in variables:
                position[(component.name, variable.name)] = len(slots)
                slots.append(f"{component.name}.{variable.name}")
        names[kind] = tuple(slots)

    write_plan: dict[str, list[WritePlan]] = {c.name: [] for c in system.components}
    for component in system.components:
        for kind in KIND_ORDER:
            vrs, idx = [], []
            for c in system.connections:
                target = models[c.target_instance].variables[c.target_variable]
                if c.target_instance == component.name and API_KIND[target.type] == kind:
                    vrs.append(target.valueReference)
                    idx.append(position[(c.source_instance, c.source_variable)])
            if vrs:
                write_plan[component.name].append(WritePlan(kind, tuple(vrs), tuple(idx)))

    records = tuple((kind, tuple(position[(instance, v.name)] for instance, v in recorded if API_KIND[v.type] == kind))
                    for kind in KIND_ORDER)
    signals = tuple((f"{instance}.{v.name}", API_KIND[v.type], v.type == "Boolean") for instance, v in recorded)
    return Layout(names, {k: tuple(v) for k, v in read_plan.items()}, {k: tuple(v) for k, v in write_plan.items()},
                  records, signals)
