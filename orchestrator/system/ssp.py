"""SSP 1.0 archives: export a system (or a sweep's system and runs), and read one back as a system.

An exported ``.ssp`` is a zip with:

- ``SystemStructure.ssd`` (named as the system): one flat system ``root``, an FMU component
  per instance (every connection end and every parameter set is a connector), the
  connections, the run's start and stop time (DefaultExperiment) and, as an annotation of type
  :data:`ANNOTATION`, the master settings SSP 1.0 has no place for (step size, output
  interval, coupling, order);
- ``resources/<Name>.fmu``: the FMUs, each file once;
- the start values of each component in a parameter binding on that component, names
  relative to it (``theta0``): libcosim, OMSimulator and the SSP standard apply these; libcosim
  ignores bindings on the system;
- ``resources/parameters.ssv``: the same start values as one parameter set named
  ``instance.variable``, bound to nothing, for fmpy, whose ``simulate_ssp`` reads no binding
  and applies only the set it is given (``parameter_set=read_ssv(archive, resource)``);
- for a sweep, ``resources/runs/run_<id>.ssv``: every start value of each run, named so too.

fmpy's SSP support (:mod:`fmpy.ssp`) reads and validates the SSD against the SSP 1.0 schema;
this module writes it with ElementTree (fmpy has no SSD writer) and reads it with fmpy plus
the two things fmpy leaves out (DefaultExperiment, the annotation). :func:`read_ssp` extracts
the archive once per content into a cache folder, so the system's FMU paths stay valid for
worker processes. It accepts flat systems of FMU components; everything else it refuses by
name (nested systems, system connectors, parameter mappings, linear transformations).
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping
from pathlib import Path, PurePosixPath
from typing import Any

from fmpy.ssp.ssd import Component as SsdComponent
from fmpy.ssp.ssd import System as SsdSystem
from fmpy.ssp.ssd import read_ssd

from ..errors import ConfigError
from .check import check_system
from .fmu import Model
from .model import SettingsError, StartValue, System, split_name
from .toml import system_from_table
from .values import EXPECTED, parse_text

__all__ = ["ANNOTATION", "export_ssp", "read_ssp", "with_start_values"]

ANNOTATION = "org.nstsmc-cosim.simulation"
"""Annotation type of the master settings in the SSD's DefaultExperiment."""

_NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osc": "urn:nstsmc-cosim:ssp",  # our annotation's content
}
for _prefix, _uri in _NS.items():
    ET.register_namespace(_prefix, _uri)
_FMU_TYPE = "application/x-fmu-sharedlibrary"
_SSV_TYPE = "application/x-ssp-parameter-set"
_PARAMETERS = "resources/parameters.ssv"
_SSV_TYPES = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean", "String": "String"}
_CACHE = Path(tempfile.gettempdir()) / "orchestrator-ssp"


def _q(prefix: str, tag: str) -> str:
    return f"{{{_NS[prefix]}}}{tag}"


def _literal(value: StartValue) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def _parameter_set_element(name: str, values: Mapping[str, tuple[str, StartValue]]) -> ET.Element:
    """An ssv:ParameterSet: ``values`` maps a parameter name to (FMI type, value)."""
    root = ET.Element(_q("ssv", "ParameterSet"), version="1.0", name=name)
    parameters = ET.SubElement(root, _q("ssv", "Parameters"))
    for qualified, (kind, value) in values.items():
        parameter = ET.SubElement(parameters, _q("ssv", "Parameter"), name=qualified)
        ET.SubElement(parameter, _q("ssv", _SSV_TYPES[kind]), value=_literal(value))
    return root


def _parameter_set(name: str, values: Mapping[str, tuple[str, StartValue]]) -> bytes:
    """An .ssv document: ``values`` maps ``instance.variable`` to (FMI type, value)."""
    root = _parameter_set_element(name, values)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _typed_starts(system: System, models: Mapping[str, Any], overrides: Mapping[str, StartValue]
                  ) -> dict[str, tuple[str, StartValue]]:
    """Every start value of a run (the system's, then ``overrides``) as ``instance.variable`` -> (type, value)."""
    values = {f"{c.name}.{name}": value for c in system.components for name, value in c.start.items()}
    values.update(overrides)
    typed = {}
    for qualified, value in values.items():
        instance, name = split_name(qualified, "start value")
        variable = models[instance].variable(instance, name, "in the start values")
        typed[qualified] = (variable.type, value)
    return typed


def _archive_names(system: System) -> dict[Path, str]:
    """``resources/<Name>.fmu`` for each FMU file, each file once, names made unique."""
    names: dict[Path, str] = {}
    for component in system.components:
        path = component.fmu.resolve()
        if path not in names:
            stem, n = path.stem, 1
            while f"resources/{stem}.fmu" in names.values():
                n += 1
                stem = f"{path.stem}_{n}"
            names[path] = f"resources/{stem}.fmu"
    return names


def _ssd(system: System, models: Mapping[str, Any], files: Mapping[Path, str],
         parameters: Mapping[str, tuple[str, StartValue]]) -> bytes:
    settings = system.settings
    root = ET.Element(_q("ssd", "SystemStructureDescription"), version="1.0", name=system.name,
                      generationTool="nstsmc-cosim orchestrator")
    top = ET.SubElement(root, _q("ssd", "System"), name="root")  # OMSimulator's name: <model>.root.<component>
    elements = ET.SubElement(top, _q("ssd", "Elements"))
    ends: dict[str, dict[str, None]] = {c.name: {} for c in system.components}
    for connection in system.connections:
        ends[connection.source_instance][connection.source_variable] = None
        ends[connection.target_instance][connection.target_variable] = None
    for qualified in parameters:
        instance, name = split_name(qualified, "start value")
        ends[instance][name] = None
    for component in system.components:
        element = ET.SubElement(elements, _q("ssd", "Component"), name=component.name, type=_FMU_TYPE,
                                source=files[component.fmu.resolve()])
        connectors = ET.SubElement(element, _q("ssd", "Connectors"))
        for name in ends[component.name]:
            variable = models[component.name].variables[name]
            kind = variable.causality if variable.causality in ("input", "output", "calculatedParameter") \
                else "parameter"
            connector = ET.SubElement(connectors, _q("ssd", "Connector"), name=name, kind=kind)
            ET.SubElement(connector, _q("ssc", _SSV_TYPES.get(variable.type, "Real")))
        own = {name: typed for (instance, name), typed in
               ((split_name(q, "start value"), typed) for q, typed in parameters.items()) if instance == component.name}
        if own:
            # The component's start values, named relative to it, in the binding on the component:
            # the one place every SSP host applies (libcosim ignores bindings on the system).
            binding = ET.SubElement(ET.SubElement(element, _q("ssd", "ParameterBindings")),
                                    _q("ssd", "ParameterBinding"), type=_SSV_TYPE)
            values = ET.SubElement(binding, _q("ssd", "ParameterValues"))
            values.append(_parameter_set_element(f"{component.name} start values", own))
    connections = ET.SubElement(top, _q("ssd", "Connections"))
    for connection in system.connections:
        ET.SubElement(connections, _q("ssd", "Connection"), startElement=connection.source_instance,
                      startConnector=connection.source_variable, endElement=connection.target_instance,
                      endConnector=connection.target_variable)
    experiment = ET.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=repr(settings.start_time),
                               stopTime=repr(settings.stop_time))
    annotation = ET.SubElement(ET.SubElement(experiment, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                               type=ANNOTATION)
    master = {"step_size": repr(settings.step_size), "coupling": settings.coupling, "order": " ".join(system.order)}
    if settings.output_interval is not None:
        master["output_interval"] = repr(settings.output_interval)
    ET.SubElement(annotation, _q("osc", "simulation"), master)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def export_ssp(system: System, out: str | os.PathLike[str],
               runs: Mapping[str, Mapping[str, StartValue]] | None = None, *,
               models: Mapping[str, Model] | None = None) -> Path:
    """Write ``system`` as the SSP 1.0 archive ``out``; return its path.

    Args:
        system: the system; its start values become the bound parameter set.
        out: the ``.ssp`` file to write (replaced atomically).
        runs: more parameter sets, written as ``resources/runs/<name>.ssv``: each is every
            start value of one run (the system's, then these ``instance.variable`` overrides).
        models: the models of ``system`` when it and ``runs`` were checked already (loaded,
            or a sweep's ``prepare``): nothing is checked again. None checks ``system`` here.

    Raises:
        ConfigError: the system does not match its FMUs, or a run names an unknown variable.
    """
    out = Path(out)
    if out.suffix != ".ssp":
        raise ConfigError(f"SSP file name: expected a name ending in .ssp, received {out.name!r}")
    models = check_system(system) if models is None else models
    files = _archive_names(system)
    parameters = _typed_starts(system, models, {})
    documents = {"SystemStructure.ssd": _ssd(system, models, files, parameters),
                 _PARAMETERS: _parameter_set(f"{system.name} start values", parameters)}
    for name, overrides in (runs or {}).items():
        documents[f"resources/runs/{name}.ssv"] = _parameter_set(name, _typed_starts(system, models, overrides))
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(f".{out.name}.{os.getpid()}")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
        for arcname, data in documents.items():
            archive.writestr(arcname, data)
        for path, arcname in files.items():
            archive.write(path, arcname)
    os.replace(partial, out)
    return out


def with_start_values(system: System, values: Mapping[str, StartValue]) -> System:
    """A copy of ``system`` with ``values`` (``instance.variable`` -> value) added to its components' start values."""
    components = []
    for component in system.components:
        start = dict(component.start)
        start.update({name: v for (instance, name), v in ((split_name(q, "start value"), v) for q, v in values.items())
                      if instance == component.name})
        components.append(dataclasses.replace(component, start=start))
    return dataclasses.replace(system, components=tuple(components))


def _extract(archive: Path) -> Path:
    """Extract ``archive`` once per content into the cache; return the folder."""
    digest = hashlib.sha256(archive.read_bytes()).hexdigest()[:32]
    folder = _CACHE / digest
    if folder.is_dir():
        return folder
    _CACHE.mkdir(parents=True, exist_ok=True)
    partial = Path(tempfile.mkdtemp(prefix=f".{digest}-", dir=_CACHE))
    try:
        with zipfile.ZipFile(archive) as zf:
            for info in zf.infolist():
                name = PurePosixPath(info.filename)
                if name.is_absolute() or ".." in name.parts or "\\" in info.filename:
                    raise ConfigError(f"{archive}: archive member {info.filename!r} leads outside the archive; "
                                      f"expected relative paths")
            zf.extractall(partial)
        os.replace(partial, folder)
    except OSError:
        if not folder.is_dir():  # another process won the race: its folder is as good as ours
            raise
    finally:
        shutil.rmtree(partial, ignore_errors=True)
    return folder


def _refuse(condition: bool, archive: Path, what: str) -> None:
    if condition:
        raise ConfigError(f"{archive}: {what} is not supported; expected a flat system of FMU components with "
                          f"connections between them and parameter sets (.ssv) bound to the system or a component")


def _value(kind: str | None, text: str | None, qualified: str, archive: Path) -> StartValue:
    value = None if kind not in EXPECTED else parse_text(kind, text or "")
    if value is None:
        raise ConfigError(f"{archive}: parameter {qualified}: expected a Real, Integer, Enumeration, Boolean or "
                          f"String value, received {kind} {text!r}")
    return value


def _start_values(element: Any, archive: Path, prefix: str) -> dict[str, StartValue]:
    values = {}
    for binding in element.parameterBindings:
        _refuse(bool(binding.parameterMapping), archive, f"the parameter mapping of {element.name!r}")
        for parameter_set in binding.parameterValues:
            for parameter in parameter_set.parameters:
                qualified = f"{prefix}{binding.prefix or ''}{parameter.name}"
                values[qualified] = _value(parameter.type, parameter.value, qualified, archive)
    return values


def _master_settings(ssd_xml: bytes) -> dict[str, Any]:
    """start/stop time from the DefaultExperiment and the settings of our annotation, if any."""
    root = ET.fromstring(ssd_xml)
    settings: dict[str, Any] = {}
    experiment = root.find("ssd:DefaultExperiment", _NS)
    if experiment is None:
        return settings
    for attribute, key in (("startTime", "start_time"), ("stopTime", "stop_time")):
        if experiment.get(attribute) is not None:
            settings[key] = float(experiment.get(attribute))
    master = experiment.find(f"ssd:Annotations/ssc:Annotation[@type='{ANNOTATION}']/osc:simulation", _NS)
    if master is not None:
        for key in ("step_size", "output_interval"):
            if master.get(key) is not None:
                settings[key] = float(master.get(key))
        if master.get("coupling") is not None:
            settings["coupling"] = master.get("coupling")
        if master.get("order"):
            settings["order"] = master.get("order").split()
    return settings


def read_ssp(path: str | os.PathLike[str], settings: Mapping[str, Any] | None = None) -> System:
    """Load the SSP archive ``path`` as a system, checked against its FMUs.

    Args:
        path: the ``.ssp`` file.
        settings: master settings that complete or override the archive's (an SSP written
            by another tool has no step size: give it here).

    Raises:
        ConfigError: not an SSP 1.0 archive, an unsupported construct, or a system that does
            not match its FMUs.
    """
    archive = Path(path)
    try:
        ssd = read_ssd(str(archive))
        with zipfile.ZipFile(archive) as zf:
            ssd_xml = zf.read("SystemStructure.ssd")
    except (OSError, KeyError, zipfile.BadZipFile) as exc:
        raise ConfigError(f"{archive}: expected an SSP archive with SystemStructure.ssd, received {exc}") from None
    except Exception as exc:  # fmpy raises Exception for schema violations
        raise ConfigError(f"{archive}: invalid SSP 1.0 system structure: {exc}") from None
    system = ssd.system
    folder = _extract(archive)
    _refuse(bool(system.connectors), archive, "a connector of the system itself")
    components, starts = {}, _start_values(system, archive, "")
    for element in system.elements:
        _refuse(isinstance(element, SsdSystem) or not isinstance(element, SsdComponent), archive,
                f"the element {element.name!r} ({type(element).__name__})")
        _refuse(element.type not in (None, _FMU_TYPE), archive, f"the component type {element.type!r}")
        components[element.name] = {"fmu": str(folder / element.source), "start": {}}
        starts.update(_start_values(element, archive, f"{element.name}."))
    for qualified, value in starts.items():
        instance, dot, name = qualified.partition(".")
        if not dot or instance not in components:
            raise ConfigError(f"{archive}: parameter {qualified!r}: expected 'component.variable' with one of the "
                              f"components {', '.join(components)}")
        components[instance]["start"][name] = value
    connections = []
    for c in system.connections:
        _refuse(c.startElement is None or c.endElement is None, archive, "a connection to the system's connectors")
        _refuse(getattr(c, "linearTransformation", None) is not None, archive, "a linear transformation")
        connections.append({"from": f"{c.startElement}.{c.startConnector}", "to": f"{c.endElement}.{c.endConnector}"})
    data = {"simulation": _master_settings(ssd_xml), "components": components, "connections": connections}
    try:
        return system_from_table(data, folder, ssd.name or archive.stem, settings)
    except SettingsError:
        raise  # the caller's settings are to blame, not the archive
    except ConfigError as exc:
        raise ConfigError(f"{archive}: {exc}") from None
