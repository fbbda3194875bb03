"""The FMI 3.0 model description of a native twin: the project's FMI 3.0 route, not a converter.

The variables come from the same declarations as the FMI 2.0 twin's, through the same route
as the project's pythonfmu3 FMUs (``fmus/<plant>/fmi3/``): the FMU's adapter registers them
with the FMI 3.0 :data:`fmus.fmi3.FMI3` kit on a pythonfmu3 slave, pythonfmu3 writes the XML and
:func:`fmus.builder.archive.complete_model_description` completes it (UnitDefinitions, the
build's time stamp). The independent variable ``time`` is registered last, so every other value
reference is the FMI 2.0 twin's and the generated ``model.c`` serves both versions
(fmus/native/runtime/ns_fmi3.c: TIME_VR). The top-level attributes (model name, description,
author, default experiment) are the FMI 2.0 twin's.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any, Callable
from xml.etree import ElementTree

from pythonfmu3 import DefaultExperiment, Fmi3Slave

from fmus.builder.archive import complete_model_description, generation_time
from fmus.fmi3 import FMI3, independent_time
from fmus.slave import Kit

__all__ = ["model_description", "twin_description", "CAPABILITIES"]

CAPABILITIES = (("needsExecutionTool", "false"), ("canHandleVariableCommunicationStepSize", "true"),
                ("canBeInstantiatedOnlyOncePerProcess", "false"), ("canGetAndSetFMUState", "true"),
                ("canSerializeFMUState", "true"), ("providesDirectionalDerivatives", "false"),
                ("providesAdjointDerivatives", "false"), ("providesPerElementDependencies", "false"),
                ("hasEventMode", "false"), ("providesIntermediateUpdate", "false"),
                ("canReturnEarlyAfterIntermediateUpdate", "false"), ("providesEvaluateDiscreteStates", "false"))
"""The CoSimulation attributes of an FMI 3.0 native twin (what ns_fmi3.c provides)."""


def twin_description(adapter: Callable[[Any, Kit], Any], pythonfmu: Path) -> bytes:
    """:func:`model_description` of the FMI 3.0 twin of the pythonfmu FMU ``pythonfmu`` (FMI 2.0), for
    :func:`fmus.native.build.build_twin`."""
    with zipfile.ZipFile(pythonfmu) as z:
        return model_description(adapter, z.read("modelDescription.xml"))


def model_description(adapter: Callable[[Any, Kit], Any], fmi2_xml: bytes) -> bytes:
    """The FMI 3.0 model description of the FMU whose FMI 2.0 description is ``fmi2_xml``.

    Args:
        adapter: ``adapter(slave, kit)`` registers the FMU's variables on ``slave`` with ``kit``
            (the FMU's adapter of :mod:`fmus.designed_adapter`, as its script makes it).
        fmi2_xml: the pythonfmu FMU's FMI 2.0 model description (the names and the experiment).

    Returns:
        The XML, its instantiationToken empty, the CoSimulation element with :data:`CAPABILITIES`.
    """
    fmi2 = ElementTree.fromstring(fmi2_xml)
    identifier = fmi2.find("CoSimulation").get("modelIdentifier")
    experiment = fmi2.find("DefaultExperiment")

    def __init__(slave: Any, **kwargs: Any) -> None:
        Fmi3Slave.__init__(slave, **kwargs)
        slave.author, slave.description = fmi2.get("author"), fmi2.get("description")
        if experiment is not None:
            slave.default_experiment = DefaultExperiment(**{
                key: float(experiment.get(attribute)) for key, attribute in (
                    ("start_time", "startTime"), ("stop_time", "stopTime"), ("step_size", "stepSize"),
                    ("tolerance", "tolerance")) if experiment.get(attribute) is not None})
        adapter(slave, FMI3)
        independent_time(slave)

    # pythonfmu3 names the model after the class; its do_step is never called (only the XML is wanted)
    slave = type(identifier, (Fmi3Slave,), {"__init__": __init__, "do_step": lambda self, t, h: False})(
        instance_name="description")
    xml = ElementTree.tostring(slave.to_xml(), encoding="utf-8")
    root = ElementTree.fromstring(complete_model_description(xml, True, "3.0", generation_time()))
    root.set("modelName", fmi2.get("modelName"))
    cs = root.find("CoSimulation")
    cs.attrib.clear()
    cs.set("modelIdentifier", identifier)
    for key, value in CAPABILITIES:
        cs.set(key, value)
    ElementTree.indent(root, "  ")
    return ElementTree.tostring(root, encoding="utf-8", xml_declaration=True)
