"""What an FMU's zip holds besides the code: the completed model description, and the zip itself.

Reproducible: zip entries sorted by name with one time stamp (:func:`generation_time`), the
GUID (3.0: instantiationToken) a name-based UUID of the sha256 over every other byte.
"""

from __future__ import annotations

import datetime
import hashlib
import io
import os
import uuid
import xml.etree.ElementTree as ET
import zipfile

__all__ = ["DEFAULT_DATE", "GUID_ATTRIBUTES", "generation_time", "complete_model_description", "archive"]

DEFAULT_DATE = 315532800  # 1980-01-01T00:00:00Z, the earliest time a zip entry can carry
GUID_ATTRIBUTES = {"2.0": "guid", "3.0": "instantiationToken"}
"""The model description's attribute that carries the GUID, per FMI version."""


def generation_time() -> int:
    """The build's time stamp [s since 1970]: ``SOURCE_DATE_EPOCH`` if set, else :data:`DEFAULT_DATE`."""
    text = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    if not text:
        return DEFAULT_DATE
    try:
        epoch = int(text)
    except ValueError:
        raise ValueError(f"SOURCE_DATE_EPOCH: expected whole seconds since 1970-01-01 UTC, received {text!r}") from None
    if epoch < DEFAULT_DATE:
        raise ValueError(f"SOURCE_DATE_EPOCH: expected a time from 1980-01-01 on ({DEFAULT_DATE}), the earliest a "
                         f"zip entry can carry, received {epoch}")
    return epoch


def complete_model_description(xml: bytes, strict: bool, fmi_version: str, when: int) -> bytes:
    """``xml`` (the model description pythonfmu wrote) completed as :mod:`fmus.build` says, its GUID left empty."""
    root = ET.fromstring(xml)
    stamp = datetime.datetime.fromtimestamp(when, datetime.timezone.utc)
    root.set("generationDateAndTime", stamp.strftime("%Y-%m-%dT%H:%M:%SZ"))
    root.set(GUID_ATTRIBUTES[fmi_version], "")  # set from the content by archive()
    if fmi_version == "2.0":
        variables = root.find("ModelVariables").findall("ScalarVariable")
        reals = [(v, v.find("Real")) for v in variables if v.find("Real") is not None]
    else:
        variables = list(root.find("ModelVariables"))
        reals = [(v, v) for v in variables if v.tag == "Float64"]
        # pythonfmu3 0.3.4 writes this option with the value of another one: say what is true.
        root.find("CoSimulation").set("canHandleVariableCommunicationStepSize", "true")
    if strict:
        no_unit = [v.get("name") for v, real in reals if not real.get("unit")]
        no_description = [v.get("name") for v in variables if not v.get("description")]
        if no_unit or no_description:
            raise ValueError(f"every variable needs a description and every Real a unit (use fmus.fmi): "
                             f"without unit: {no_unit}, without description: {no_description}")
    units = sorted({real.get("unit") for _, real in reals if real.get("unit")})
    if units and root.find("UnitDefinitions") is None:
        definitions = ET.Element("UnitDefinitions")
        for unit in units:
            ET.SubElement(definitions, "Unit", name=unit)
        root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)
    structure = root.find("ModelStructure")
    initial_unknowns = [
        index for index, v in enumerate(variables, start=1)
        if v.get("causality") == "calculatedParameter"
        or (v.get("causality") == "output" and v.get("initial") in (None, "approx", "calculated"))
    ]
    if fmi_version == "2.0" and initial_unknowns and structure.find("InitialUnknowns") is None:
        node = ET.SubElement(structure, "InitialUnknowns")
        for index in initial_unknowns:
            ET.SubElement(node, "Unknown", index=str(index))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def archive(entries: dict[str, bytes], fmi_version: str, when: int) -> bytes:
    """The FMU's bytes: ``entries`` in name order with fixed time stamps, the GUID from their content.

    The model description arrives with an empty GUID; the GUID is a name-based UUID of the
    sha256 over every entry's name and bytes, so it changes exactly when the FMU does.
    """
    digest = hashlib.sha256()
    for name in sorted(entries):
        digest.update(f"{name}\0{len(entries[name])}\0".encode())
        digest.update(entries[name])
    guid = str(uuid.UUID(bytes=digest.digest()[:16], version=5))
    attribute = GUID_ATTRIBUTES[fmi_version]
    entries = dict(entries, **{"modelDescription.xml": entries["modelDescription.xml"].replace(
        f'{attribute}=""'.encode(), f'{attribute}="{guid}"'.encode(), 1)})
    date_time = datetime.datetime.fromtimestamp(when, datetime.timezone.utc).timetuple()[:6]
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=date_time)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3  # Unix, so that the permissions below count
            info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16
            archive.writestr(info, entries[name])
    return buffer.getvalue()
