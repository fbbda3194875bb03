"""The shape of fmus/ and controllers/: one folder per plant, arrows that point one way, lean FMUs.

- ``controllers`` never imports ``fmus`` (import circles: tests/test_layers.py).
- Every project FMU is declared in a plant's ``declared.py`` next to that plant's physics and
  adapters, or in ``fmus/sources/declared.py`` (FMUs of no plant).
- What FMUs do not need stays out of them (fmus/build.py): the analysis modules
  ``controllers/settling.py`` (scipy, matplotlib) and ``fmus/inprocess.py``, and nothing carried
  imports scipy or matplotlib; the FMU still runs without them.
"""

from __future__ import annotations

import re
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmus import build
from orchestrator.errors import ConfigError
from orchestrator.system.builtin import builtin_files
from imports import import_graph

PACKAGES = ("controllers", "fmus")
LEFT_OUT = ("controllers/settling.py", "fmus/inprocess.py", "fmus/design.py",  # analysis and designer code,
            "fmus/native/ccode.py", "fmus/native/build.py")  # and the native twins' C back-end: never carried
ANALYSIS_LIBRARIES = re.compile(rb"^\s*(import|from) (scipy|matplotlib)\b", re.M)
TILT = 0.1  # rad: the rod's angle fed to the controller, away from the upright


def test_controllers_never_import_fmus():
    arrows = {(name, target) for name, targets in import_graph(PACKAGES).items() if name.startswith("controllers")
              for target in targets if target.startswith("fmus")}
    assert arrows == set()


@pytest.mark.parametrize("version", build.FMI_VERSIONS)
def test_every_fmu_is_declared_in_a_plant_folder_or_the_shared_sources(version):
    for name in build.available(fmi_version=version):
        declared = build.declaration(name, fmi_version=version).path.relative_to(build.ROOT)
        assert declared.name == "declared.py" and declared.parent.parent == Path("fmus")
        if declared.parent.name == "sources":
            continue
        plant = build.ROOT / declared.parent
        assert {"physics.py", "plant.py", "controller.py", "__init__.py"} <= {p.name for p in plant.glob("*.py")}


def test_an_unknown_fmu_name_lists_the_known_ones():
    with pytest.raises(ValueError, match=r"FMU name: expected one of \['CartPendulum', .*received 'Cart'"):
        build.script("Cart")


def test_two_declarations_of_one_name_are_refused(tmp_path):
    for folder in ("sources", "cart_pendulum"):
        (tmp_path / "fmus" / folder).mkdir(parents=True)
        (tmp_path / "fmus" / folder / "declared.py").write_text(TWIN)
    with pytest.raises(ValueError, match=r"FMU Twin \(FMI 2.0\): expected one declaration, received "
                                         r"fmus/cart_pendulum/declared.py and fmus/sources/declared.py; rename one"):
        build.available(tmp_path)


TWIN = '''from fmus.declared import FmuDeclaration, catalogue
from fmus.sensor_adapter import SensorAdapter
FMUS = catalogue(FmuDeclaration("Twin", "a twin", "A twin.", SensorAdapter))
'''


@pytest.mark.parametrize("version", build.FMI_VERSIONS)
def test_fmus_carry_no_analysis_code_and_still_run(version):
    fmu = build.ensure_built("CartPendulumNSTSMC", fmi_version=version)
    with zipfile.ZipFile(fmu) as archive:
        names = archive.namelist()
        carried = {n for n in names if n.endswith(".py")}
        assert [n for n in carried if n.endswith("/controllers/rbf.py")]  # the laws travel
        assert [n for n in carried if n.endswith(LEFT_OUT)] == []
        assert [n for n in carried if ANALYSIS_LIBRARIES.search(archive.read(n))] == []
    signals = np.array([(0.0, TILT), (1.0, TILT)], dtype=[("time", np.float64), ("theta", np.float64)])
    result = simulate_fmu(str(fmu), stop_time=0.01, step_size=1e-3, output_interval=1e-3, input=signals,
                          output=["F"], fmi_type="CoSimulation")
    force = result["F"][1:]  # after the first sample
    # The rod leans towards +x: the law pushes the cart the same way to bring it back up.
    assert np.all(np.isfinite(force)) and np.all(force > 0.0)


def test_every_built_in_system_ships_with_the_plant_whose_fmus_it_connects():
    scripts = {name: build.declaration(name).path.relative_to(build.ROOT).parts[1] for name in build.available()}
    files = builtin_files()
    assert {"cart_pendulum_nstsmc", "quadcopter_fosmc"} <= set(files)
    for name, file in files.items():
        plant = Path(str(file)).parent.parent.name  # <plant>/systems/<name>.toml
        fmus = {c["fmu"] for c in tomllib.loads(file.read_text(encoding="utf-8"))["components"].values()}
        assert {scripts.get(fmu, "sources") for fmu in fmus} <= {plant, "sources"}, name


def test_two_built_in_systems_of_one_name_are_refused(tmp_path):
    for plant in ("crane", "tora"):
        (tmp_path / plant / "systems").mkdir(parents=True)
        (tmp_path / plant / "systems" / "twin.toml").write_text("")
    with pytest.raises(ConfigError, match=r"built-in system 'twin': expected one file, received two \(.*crane.*twin.toml "
                                          r"and .*tora.*twin.toml\); rename one"):
        builtin_files(tmp_path)
