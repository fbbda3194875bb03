"""A whole system as one co-simulation FMU: fmpy's container FMU (:mod:`fmpy.container_fmu`).

``export_fmu(system, "loop.fmu")`` packs the system's FMUs, their connections and its start
values into one FMI 2.0 Co-Simulation FMU, for tools that want a single block. The container
exposes, as ``instance.variable``:

- every output of every component (outputs);
- every parameter of every component (parameters, start: the system's start value, else the
  FMU's own);
- every input that no connection feeds (inputs), so an open system stays drivable.

Coupling: fmpy's container steps every component with the inputs set from the outputs at the
start of the step, then propagates the connections: Jacobi, the orchestrator's
``coupling = "jacobi"``, with the initial outputs propagated before the first step, as the
orchestrator does. Its fixed internal step is the system's step size; a host may call doStep
with any integer multiple of it. Types the container cannot map (FMI 2.0 Enumerations,
Strings) are not exposed.
"""

from __future__ import annotations

import os
import shutil
import uuid
from collections.abc import Mapping
from pathlib import Path

import attrs
from fmpy.container_fmu.cli import create_container_fmu
from fmpy.container_fmu.config import Component as ContainerComponent
from fmpy.container_fmu.config import Configuration, Connection
from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable, Unit, Unknown

from ..errors import ConfigError
from .check import check_system
from .fmu import Model
from .model import System

__all__ = ["EXPOSED_TYPES", "export_fmu"]

EXPOSED_TYPES = ("Real", "Integer", "Boolean")
"""The variable types the container exposes and connects (FMI 2.0 names)."""

# The container's configuration names FMI 3.0 types; fmpy maps them for exposed variables only.
_CONFIGURATION_TYPE = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def _exposed(system: System, models: Mapping[str, Model]) -> list[tuple[str, str, ModelVariable]]:
    """(instance, causality in the container, component variable) of every exposed variable."""
    fed = {(c.target_instance, c.target_variable) for c in system.connections}
    exposed = []
    for component in system.components:
        for variable in models[component.name].variables.values():
            if variable.type not in EXPOSED_TYPES or variable.dimensions:
                continue
            if variable.causality == "output":
                exposed.append((component.name, "output", variable))
            elif variable.causality == "parameter" and variable.variability in ("fixed", "tunable"):
                exposed.append((component.name, "parameter", variable))
            elif variable.causality == "input" and (component.name, variable.name) not in fed:
                exposed.append((component.name, "input", variable))
    return exposed


def _container_variable(system: System, instance: str, causality: str, variable: ModelVariable) -> ModelVariable:
    start = system.component(instance).start.get(variable.name, variable.start)
    if isinstance(start, bool):
        start = "true" if start else "false"
    return ModelVariable(
        name=f"{instance}.{variable.name}", type=variable.type, causality=causality,
        variability="fixed" if causality == "parameter" else variable.variability,
        initial="calculated" if causality == "output" else None,
        start=None if causality == "output" or start is None else str(start),
        description=f"{instance}: {variable.description}" if variable.description else instance,
        unit=variable.unit if variable.type == "Real" else None,
    )


def export_fmu(system: System, out: str | os.PathLike[str], *, models: Mapping[str, Model] | None = None) -> Path:
    """Write ``system`` as one FMI 2.0 Co-Simulation FMU ``out`` (fmpy's container); return its path.

    ``models``: the models of ``system`` when it was checked already (loaded): nothing is
    checked again; None checks it here.

    Raises:
        ConfigError: the system does not match its FMUs, connects a type the container cannot
            carry, or ``out`` does not end in ``.fmu``.
    """
    out = Path(out)
    if out.suffix != ".fmu":
        raise ConfigError(f"FMU file name: expected a name ending in .fmu, received {out.name!r}")
    models = check_system(system) if models is None else models
    for component in system.components:
        # The container unpacks each FMU into resources/<file stem>: one stem, one file.
        same = {c.fmu.resolve() for c in system.components if c.fmu.stem == component.fmu.stem}
        if len(same) > 1:
            raise ConfigError(f"export-fmu: expected one FMU file per file name, received {sorted(map(str, same))} "
                              f"named {component.fmu.name}; rename one of them")
    components = {c.name: ContainerComponent(c.name, c.fmu, models[c.name].description) for c in system.components}
    connections = []
    for c in system.connections:
        source = models[c.source_instance].variables[c.source_variable]
        target = models[c.target_instance].variables[c.target_variable]
        if source.type not in EXPOSED_TYPES:
            raise ConfigError(f"export-fmu: connection {c}: expected one of {', '.join(EXPOSED_TYPES)}, "
                              f"received {source.type}")
        kind = _CONFIGURATION_TYPE[source.type]
        connections.append(Connection(components[c.source_instance], [attrs.evolve(source, type=kind)],
                                      components[c.target_instance], [attrs.evolve(target, type=kind)]))
    mappings, variables = {}, [ModelVariable(name="time", type="Real", causality="independent",
                                             variability="continuous", description="simulation time")]
    for instance, causality, variable in _exposed(system, models):
        outer = _container_variable(system, instance, causality, variable)
        variables.append(outer)
        mappings[outer] = [(components[instance], variable)]
    settings = system.settings
    description = ModelDescription(
        fmiVersion="2.0", modelName=system.name, instantiationToken=f"{{{uuid.uuid4()}}}",
        description=f"{system.name}: {', '.join(c.name for c in system.components)} in one FMU (Jacobi coupling, "
                    f"internal step {settings.step_size!r} s)",
        generationTool="nstsmc-cosim orchestrator (fmpy container FMU)", variableNamingConvention="structured",
        coSimulation=CoSimulation(needsExecutionTool=True, fixedInternalStepSize=settings.step_size,
                                  canHandleVariableCommunicationStepSize=True),
        defaultExperiment=DefaultExperiment(startTime=repr(settings.start_time), stopTime=repr(settings.stop_time),
                                            stepSize=repr(settings.output_interval or settings.step_size)),
        unitDefinitions=[Unit(name=unit) for unit in sorted({v.unit for v in variables if v.unit})],
        modelVariables=variables,
        outputs=[Unknown(variable=v) for v in variables if v.causality == "output"],
        initialUnknowns=[Unknown(variable=v) for v in variables if v.causality == "output"],
    )
    configuration = Configuration(parallelDoStep=False, modelDescription=description,
                                  components=list(components.values()), connections=connections,
                                  variableMappings=mappings)
    out.parent.mkdir(parents=True, exist_ok=True)
    from fmus.build import temporary_folder  # the builder's: removed on every exit, an interrupt's too

    with temporary_folder(out.parent, ".container-") as work:
        partial, unzipped = work / "Container.fmu", work / "unzipped"
        unzipped.mkdir()  # fmpy empties it first
        create_container_fmu(configuration, unzipped, partial)
        shutil.move(partial, out)
    return out
