"""The project FMUs' scripts: one template, one class, each FMU declared once beside its plant.

Every FMU's script is ``fmus/templates/fmu.py`` rendered from its declaration
(``fmus/<plant>/declared.py``) and travels as a plain class; it meets what each package's
loader needs of it (why: :mod:`fmus.declared`); and the model descriptions are those of the
hand-written scripts they replace (main at 40d2d11): :data:`BEFORE` holds, per FMU, the default
experiment and a digest of its variables' names, types, causality, variability and initial
in order (descriptions, starts and ranges come from the adapters' tables, which the scripts
never set).
"""

from __future__ import annotations

import ast
import hashlib
import re
import xml.etree.ElementTree as ET
import zipfile

import pytest

from fmus.build import FMI_VERSIONS, available, declaration, script
from fmus.builder.private import private_imports, with_preamble
from fmus.declared import AUTHOR, FmuDeclaration, catalogue
from fmus.sensor_adapter import SensorAdapter

BEFORE = {  # (FMI version, name): (stopTime [s], stepSize [s], variables, interface digest), from main's builds;
    # the cart controllers since with the input ref_input and the parameter ref_tau, the Signal new (issue 25)
    ("2.0", "CartPendulum"): (10.0, 0.001, 20, "a91bcf25273918e8"),
    ("2.0", "CartPendulumLQR"): (10.0, 0.001, 26, "ee2de0f897c80bfc"),
    ("2.0", "CartPendulumNSTSMC"): (10.0, 0.001, 56, "a9533a3f336d8e21"),
    ("2.0", "CartPendulumSMC"): (10.0, 0.001, 34, "bb6144fee3b49110"),
    ("2.0", "CartPendulumTwisting"): (10.0, 0.001, 32, "9147faa01efbcdaa"),
    ("2.0", "Quadcopter"): (10.0, 0.001, 44, "a0002cc98aeea57c"),
    ("2.0", "QuadcopterFOSMC"): (20.0, 0.001, 80, "cd5e4aeee2f698c4"),
    ("2.0", "QuadcopterNSTSMC"): (20.0, 0.001, 125, "a30616960687b2e9"),
    ("2.0", "Sensor"): (10.0, 0.001, 22, "3e9fcf95c433fc35"),
    ("2.0", "Signal"): (10.0, 0.001, 6, "99483c7e36307202"),
    ("3.0", "CartPendulum"): (10.0, 0.001, 21, "446138cad9375651"),
    ("3.0", "CartPendulumNSTSMC"): (10.0, 0.001, 57, "abfc13e13fa5be3e"),
}
CASES = [(version, name) for version in FMI_VERSIONS for name in available(fmi_version=version)]
# pythonfmu3 0.3's loader (PySlaveInstance.cpp, findClassName): the first line matching this names the class.
PYTHONFMU3_CLASS_LINE = re.compile(r"^class (\w+)\(([^)]*\bFmi3Slave(?:Base)?\b[^)]*)\)\s*:")


def interface(root: ET.Element) -> tuple[int, str]:
    rows = []
    for v in root.find("ModelVariables"):
        kind = next(iter(v)).tag if v.tag == "ScalarVariable" else v.tag
        rows.append("|".join((v.get("name"), kind, *(v.get(a) or "" for a in ("causality", "variability", "initial")))))
    return len(rows), hashlib.sha256("\n".join(rows).encode()).hexdigest()[:16]


def test_the_same_fmus_as_the_hand_written_scripts():
    assert set(CASES) == set(BEFORE)


@pytest.mark.parametrize("version,name", CASES)
def test_each_fmu_has_the_model_description_of_its_hand_written_script(built, version, name):
    fmu = built(name, fmi_version=version)
    declared = declaration(name, fmi_version=version).declared
    with zipfile.ZipFile(fmu) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    experiment = root.find("DefaultExperiment")
    assert (fmu.name, root.get("modelName"), root.find("CoSimulation").get("modelIdentifier")) == (f"{name}.fmu",) + (name,) * 2
    assert (root.get("description"), root.get("author")) == (declared.description, AUTHOR)
    stop, step, count, digest = BEFORE[version, name]
    assert [float(experiment.get(a)) for a in ("startTime", "stopTime", "stepSize")] == [0.0, stop, step]
    assert interface(root) == (count, digest)


@pytest.mark.parametrize("version,name", CASES)
def test_each_fmu_carries_the_template_rendered_as_a_plain_class(built, version, name):
    fmu = built(name, fmi_version=version)
    with zipfile.ZipFile(fmu) as archive:
        module = archive.read("resources/slavemodule.txt").decode().strip()
        inside = archive.read(f"resources/{module}.py").decode()
    namespace = f"_nstsmc_{module.removeprefix(f'{name}_')}"
    rendered = script(name, fmi_version=version)
    assert inside == private_imports(with_preamble(rendered), namespace)
    [fmu_class] = [node for node in ast.parse(rendered).body if isinstance(node, ast.ClassDef)]
    assert fmu_class.name == name and ast.get_docstring(fmu_class) == declaration(name, fmi_version=version).declared.summary
    # pythonfmu 0.7: a function of the class's own keeps the script module alive (fmus.declared).
    assert any(isinstance(node, ast.FunctionDef) for node in fmu_class.body)
    found = [m.group(1) for line in rendered.splitlines() if (m := PYTHONFMU3_CLASS_LINE.search(line))]
    assert found[:1] == ([name] if version == "3.0" else [])


def test_a_declaration_refuses_what_no_fmu_can_be():
    with pytest.raises(ValueError, match=r"FMU name: expected a class name .*, received 'sensor'"):
        FmuDeclaration("sensor", "d", "s", SensorAdapter)
    with pytest.raises(ValueError, match=r"FMU Sensor: expected 0 < step_size <= stop_time, received step_size 0.1, "
                                         r"stop_time 0.01"):
        FmuDeclaration("Sensor", "d", "s", SensorAdapter, stop_time=0.01, step_size=0.1)
    with pytest.raises(ValueError, match=r"FMU Sensor: expected FMI versions among 2.0, 3.0, received \('1.0',\)"):
        FmuDeclaration("Sensor", "d", "s", SensorAdapter, fmi_versions=("1.0",))
    with pytest.raises(ValueError, match=r"FMU Sensor: expected one declaration, received two; rename one"):
        catalogue(*[FmuDeclaration("Sensor", "d", "s", SensorAdapter)] * 2)
