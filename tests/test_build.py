"""The FMU builder: valid model descriptions, what travels inside, rebuilding only on change."""

import hashlib
import logging
import os
import re
import shutil
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.simulation import simulate_fmu
from fmpy.validation import validate_fmu

from fmus import build

PROJECT_FMUS = build.available()

HELPER_SCRIPT = '''
"""Small FMU built with the fmus.fmi helpers: every type and causality they offer."""
from pythonfmu import Fmi2Slave
from fmus import fmi


class {name}(Fmi2Slave):
    description = "builder test"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        fmi.real(self, "gain", "parameter", 2.0, "1", "gain")
        fmi.integer(self, "repeat", "parameter", 3, "steps per count")
        fmi.boolean(self, "enabled", "parameter", True, "count steps")
        fmi.real(self, "double_gain", "calculatedParameter", 0.0, "1", "2 gain", getter=lambda: 2 * self.gain)
        fmi.real(self, "u", "input", 0.0, "m", "input")
        fmi.real(self, "y", "output", 0.0, "m", "gain u")
        fmi.integer(self, "count", "output", 0, "steps times repeat")
        fmi.boolean(self, "odd", "output", False, "count is odd")

    def do_step(self, current_time, step_size):
        self.y = self.gain * self.u
        self.count += self.repeat if self.enabled else 0
        self.odd = self.count % 2 == 1
        return True
'''

BARE_SCRIPT = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class {name}(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))

    def do_step(self, current_time, step_size):
        return True
'''


def model_description(path):
    with zipfile.ZipFile(path) as archive:
        return ET.fromstring(archive.read("modelDescription.xml"))


def test_available_lists_the_plants():
    assert {"CartPendulum", "Quadcopter"} <= set(PROJECT_FMUS)


@pytest.mark.parametrize("name", PROJECT_FMUS)
def test_fmpy_validate_reports_nothing(built, name):
    assert validate_fmu(str(built(name))) == []


@pytest.mark.parametrize("name", PROJECT_FMUS)
def test_model_description_is_complete(built, name):
    root = model_description(built(name))
    variables = root.find("ModelVariables").findall("ScalarVariable")
    assert all(v.get("description") for v in variables)
    units = {real.get("unit") for v in variables for real in v.findall("Real")}
    assert None not in units
    assert {u.get("name") for u in root.find("UnitDefinitions")} == units
    outputs = [str(i) for i, v in enumerate(variables, 1) if v.get("causality") == "output"]
    assert [u.get("index") for u in root.find("ModelStructure/InitialUnknowns")] == outputs
    assert root.find("DefaultExperiment").get("stepSize") is not None


def private(path):
    """(script module, namespace) of a built FMU, read from what its loader reads."""
    with zipfile.ZipFile(path) as archive:
        module = archive.read("resources/slavemodule.txt").decode()
    stem, tag = module.rsplit("_", 1)
    assert build.private_names(stem, tag) == (module, f"_nstsmc_{tag}")
    return module, f"_nstsmc_{tag}"


def test_our_packages_travel_inside_privately_without_build_products(built):
    module, ns = private(built("CartPendulum"))
    with zipfile.ZipFile(built("CartPendulum")) as archive:
        names = set(archive.namelist())
        script = archive.read(f"resources/{module}.py").decode()
    assert {f"resources/{module}.py", f"resources/{ns}/fmus/cart_pendulum/physics.py", f"resources/{ns}/fmus/fmi.py",
            f"resources/{ns}/controllers/__init__.py", f"resources/{ns}/pythonfmu/fmi2slave.py"} <= names
    # Nothing the host could import by a public name: only the script module and the namespace.
    assert {n.split("/")[1] for n in names if n.startswith("resources/")} == {f"{module}.py", ns, "slavemodule.txt"}
    assert not [n for n in names if "__pycache__" in n or n.startswith((f"resources/{ns}/fmus/dist",
                                                                          f"resources/{ns}/fmus/templates",
                                                                          f"resources/{ns}/controllers/design"))]
    assert not [n for n in names if n.endswith(".py")
                and re.search(rb"^\s*(import|from) sympy\b", archive_bytes(built("CartPendulum"), n), re.M)]
    assert f"from {ns}.pythonfmu import Fmi2Slave" in script and f"from {ns}.fmus.fmi import Declared" in script
    assert f"from {ns}.fmus import embedding" in script


def archive_bytes(fmu: Path, member: str) -> bytes:
    with zipfile.ZipFile(fmu) as archive:
        return archive.read(member)


def identity(path):
    return path.stat().st_ino, path.stat().st_mtime_ns


def copy_project(destination: Path) -> Path:
    for package in ("controllers", "fmus"):
        shutil.copytree(build.ROOT / package, destination / package,
                        ignore=shutil.ignore_patterns("dist", "__pycache__"))
    return destination


def test_ensure_built_rebuilds_only_when_a_travelling_file_changes(tmp_path):
    root = copy_project(tmp_path)
    fmu = build.ensure_built("CartPendulum", root=root)
    first = identity(fmu)
    assert identity(build.ensure_built("CartPendulum", root=root)) == first  # nothing changed: same file
    (root / "fmus" / "templates" / "notes.txt").write_text("beside the template: does not travel\n")
    (root / "fmus" / "dist" / "notes.txt").write_text("build products do not count\n")
    (root / "controllers" / "design" / "__init__.py").write_text("# the designer does not travel\n")
    assert identity(build.ensure_built("CartPendulum", root=root)) == first
    plant = root / "fmus" / "cart_pendulum" / "physics.py"
    plant.write_text(plant.read_text() + "\n# edited\n")
    assert identity(build.ensure_built("CartPendulum", root=root)) != first
    with zipfile.ZipFile(fmu) as archive:
        assert archive.read(f"resources/{private(fmu)[1]}/fmus/cart_pendulum/physics.py").endswith(b"# edited\n")
    second = identity(fmu)
    (root / "controllers" / "__init__.py").write_text("# edited controllers\n")
    assert identity(build.ensure_built("CartPendulum", root=root)) != second
    third = identity(fmu)
    source = root / "fmus" / "templates" / "fmu.py"  # the script rendered from it changes
    source.write_text(source.read_text() + "\n# edited template\n")
    assert identity(build.ensure_built("CartPendulum", root=root)) != third


def test_a_build_says_which_fmu_it_makes_and_why(tmp_path, caplog):
    root = copy_project(tmp_path)
    caplog.set_level(logging.INFO, logger=build.__name__)

    def whys():
        caplog.clear()
        found = [why for _, why in build.update(["CartPendulum"], root=root)]
        assert [r.getMessage() for r in caplog.records] == [
            f"building CartPendulum (FMI {version}): {why}" for version, why in zip(build.FMI_VERSIONS, found) if why]
        return found

    assert whys() == ["not built yet", "not built yet"]
    assert whys() == [None, None]
    plant = root / "fmus" / "cart_pendulum" / "physics.py"
    plant.write_text(plant.read_text() + "\n# edited\n")
    assert whys() == ["fmus/cart_pendulum/physics.py changed since its last build"] * 2
    for name in ("rbf.py", "fixed_time.py", "reference.py", "fractional.py"):
        (root / "controllers" / name).write_text((root / "controllers" / name).read_text() + "\n# edited\n")
    assert whys() == ["controllers/fixed_time.py, controllers/fractional.py, controllers/rbf.py and 1 more changed "
                      "since its last build"] * 2
    (root / "fmus" / "dist" / "CartPendulum.fmu.inputs.json").unlink()
    plant.write_text(plant.read_text() + "\n# edited again\n")
    assert whys() == ["no record of what it was built from", "fmus/cart_pendulum/physics.py changed since its last build"]
    (root / "fmus" / "dist" / "CartPendulum.fmu.buildkey").unlink()
    assert whys() == ["its recorded build key is missing or does not match its sources", None]


def test_concurrent_ensure_built_yields_one_valid_fmu(tmp_path):
    root = copy_project(tmp_path)
    code = f"from pathlib import Path; from fmus.build import ensure_built; print(ensure_built('Quadcopter', root=Path({str(root)!r})))"
    workers = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True) for _ in range(3)]
    paths = {worker.communicate(timeout=120)[0].strip() for worker in workers}
    assert [worker.returncode for worker in workers] == [0, 0, 0]
    assert paths == {str(root / "fmus" / "dist" / "Quadcopter.fmu")}
    assert validate_fmu(paths.pop()) == []
    assert not list((root / "fmus" / "dist").glob(".build-*"))  # no temporary left behind


def test_build_script_with_the_fmi_helpers(tmp_path):
    script = tmp_path / "HelperFmu.py"
    script.write_text(HELPER_SCRIPT.format(name="HelperFmu"))
    fmu = build.build_script(script, tmp_path / "out", strict=True)
    assert fmu == tmp_path / "out" / "HelperFmu.fmu"
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    kinds = {v.name: (v.type, v.causality, v.variability, v.unit) for v in md.modelVariables}
    assert kinds == {
        "gain": ("Real", "parameter", "fixed", "1"),
        "repeat": ("Integer", "parameter", "fixed", None),
        "enabled": ("Boolean", "parameter", "fixed", None),
        "double_gain": ("Real", "calculatedParameter", "fixed", "1"),
        "u": ("Real", "input", "continuous", "m"),
        "y": ("Real", "output", "continuous", "m"),
        "count": ("Integer", "output", "discrete", None),
        "odd": ("Boolean", "output", "discrete", None),
    }
    assert {u.variable.name for u in md.initialUnknowns} == {"double_gain", "y", "count", "odd"}
    result = simulate_fmu(str(fmu), stop_time=0.3, step_size=0.1, output_interval=0.1,
                          start_values={"gain": 4.0, "repeat": 1}, input=None,
                          output=["y", "count", "odd", "double_gain"])
    assert list(result["count"]) == [0, 1, 2, 3] and list(result["odd"]) == [False, True, False, True]
    assert result["double_gain"][0] == 8.0


def test_strict_build_refuses_variables_without_units(tmp_path):
    script = tmp_path / "BareFmu.py"
    script.write_text(BARE_SCRIPT.format(name="BareFmu"))
    with pytest.raises(ValueError, match=r"without unit: \['u'\], without description: \['u'\]"):
        build.build_script(script, tmp_path / "strict", strict=True)
    assert validate_fmu(str(build.build_script(script, tmp_path / "lenient"))) == []


def test_unknown_name_lists_the_available_ones():
    with pytest.raises(ValueError, match=r"FMU name: expected one of \[.*'CartPendulum'.*\], received 'Cartpendulum'"):
        build.ensure_built("Cartpendulum")


LAZY_SCRIPT = '''
from pythonfmu import Fmi2Slave
from fmus import fmi


class {name}(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        import controllers.errors  # imported while pythonfmu has its temporary copy first on sys.path
        fmi.real(self, "y", "output", 0.0, "1", "output")

    def do_step(self, current_time, step_size):
        return True
'''


def test_building_leaves_no_module_imported_from_deleted_files(tmp_path):
    script = tmp_path / "UsesControllers.py"
    script.write_text(LAZY_SCRIPT.format(name="UsesControllers"))
    code = textwrap.dedent(f"""
        import sys
        from fmus.build import build_script
        build_script({str(script)!r}, {str(tmp_path / 'out')!r})
        assert "UsesControllers" not in sys.modules
        import controllers
        print(controllers.__file__)
    """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert Path(done.stdout.strip()) == build.ROOT / "controllers" / "__init__.py"


PRIVATE_CASES = [
    ("from fmus.slave import guard\n", "from NS.fmus.slave import guard\n"),
    ("from controllers import rbf as r  # x\n", "from NS.controllers import rbf as r  # x\n"),
    ("import fmus\n", "import NS.fmus as fmus\n"),
    ("import fmus.plants.integrate\n", "import NS.fmus.plants.integrate; from NS import fmus\n"),
    ("import fmus.cart_pendulum.physics as p\n", "import NS.fmus.cart_pendulum.physics as p\n"),  # a plant's folder
    ("import os, fmus.fmi as f, pythonfmu\n", "import os, NS.fmus.fmi as f, NS.pythonfmu as pythonfmu\n"),
    ("from pythonfmu3 import (\n    Fmi3Slave,  # the base\n)\n",
     "from NS.pythonfmu3 import (\n    Fmi3Slave,  # the base\n)\n"),
    ("def f():\n    from fmus.fmi import FMI2\n    return 'fmus.fmi'\n",
     "def f():\n    from NS.fmus.fmi import FMI2\n    return 'fmus.fmi'\n"),
    # Left alone: relative imports, names that merely start alike, other packages, strings, comments.
    ("from .errors import require\nimport fmusic\nfrom controllersx import y\nimport numpy as np\n"
     "s = 'from fmus import x'  # import fmus\n", None),
    ("π = 1; from fmus.fmi import real\n", "π = 1; from NS.fmus.fmi import real\n"),  # columns in characters
]


@pytest.mark.parametrize("source, expected", PRIVATE_CASES)
def test_private_imports_rewrites_imports_of_carried_packages_only(source, expected):
    rewritten = build.private_imports(source, "NS")
    assert rewritten == (source if expected is None else expected)
    assert rewritten.count("\n") == source.count("\n")  # line numbers stay


def test_a_rewritten_dotted_import_keeps_every_name_working(tmp_path):
    (tmp_path / "NS" / "fmus" / "plants").mkdir(parents=True)
    for package in ("NS", "NS/fmus", "NS/fmus/plants"):
        (tmp_path / package / "__init__.py").write_text("")
    (tmp_path / "NS" / "fmus" / "plants" / "rk.py").write_text("ORDER = 4\n")
    code = build.private_imports("import fmus.plants.rk\nprint(fmus.plants.rk.ORDER, fmus.__name__)\n", "NS")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=60)
    assert (done.returncode, done.stdout) == (0, "4 NS.fmus\n"), done.stderr


def test_the_same_sources_give_the_same_bytes_and_a_guid_from_the_content(tmp_path):
    one, two = copy_project(tmp_path / "one"), copy_project(tmp_path / "two")  # two clean trees
    for version in build.FMI_VERSIONS:
        first = build.build("CartPendulum", tmp_path / "a", root=one, fmi_version=version)
        second = build.build("CartPendulum", tmp_path / "b", root=two, fmi_version=version)
        assert first.read_bytes() == second.read_bytes()
        guid = read_model_description(str(first)).guid
        plant = two / "fmus" / "cart_pendulum" / "physics.py"
        plant.write_text(plant.read_text() + "\n# edited\n")
        edited = build.build("CartPendulum", tmp_path / "c", root=two, fmi_version=version)
        assert read_model_description(str(edited)).guid != guid
        with zipfile.ZipFile(first) as archive:
            assert {info.date_time for info in archive.infolist()} == {(1980, 1, 1, 0, 0, 0)}
            assert archive.namelist() == sorted(archive.namelist())
        assert model_description(first).get("generationDateAndTime") == "1980-01-01T00:00:00Z"
        plant.write_text(plant.read_text().removesuffix("\n# edited\n"))


def test_source_date_epoch_dates_the_build(tmp_path, monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    fmu = build.build("CartPendulum", tmp_path, fmi_version="3.0")
    assert model_description(fmu).get("generationDateAndTime") == "2023-11-14T22:13:20Z"
    with zipfile.ZipFile(fmu) as archive:
        assert {info.date_time for info in archive.infolist()} == {(2023, 11, 14, 22, 13, 20)}
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "yesterday")
    with pytest.raises(ValueError, match=r"SOURCE_DATE_EPOCH: expected whole seconds .*, received 'yesterday'"):
        build.build("CartPendulum", tmp_path, fmi_version="3.0")


SMALL_SWEEP = '''
name = "small"
record = ["plant.theta", "controller.F"]

[simulation]
stop_time = 0.05
step_size = 1e-3
output_interval = 1e-2

[sweep]
mode = "grid"

[sweep.axes]
system = { values = ["cart_pendulum_nstsmc", "cart_pendulum_lqr"] }
"plant.theta0" = { values = [0.1, 0.3] }
'''


def test_orchestrate_build_twice_from_a_clean_tree_gives_the_same_fmus_and_results_stay_valid(tmp_path):
    project = tmp_path / "project"  # a clean tree: no fmus/dist
    for package in ("controllers", "fmus", "orchestrator"):
        shutil.copytree(build.ROOT / package, project / package, ignore=shutil.ignore_patterns("dist", "__pycache__"))
    (project / "small.toml").write_text(SMALL_SWEEP)
    environment = {**os.environ, "PYTHONPATH": str(project)}  # the copy comes before the installed project

    def orchestrate(*args):
        done = subprocess.run([sys.executable, "-m", "orchestrator.cli", *args], cwd=project, env=environment,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-3000:]
        return done.stdout.splitlines()

    dist = project / "fmus" / "dist"
    names = [f"{name}.fmu" for name in PROJECT_FMUS]
    names += [f"fmi3/{name}.fmu" for name in build.available(fmi_version="3.0")]
    first = orchestrate("build")
    assert first == [f"built: {dist / name} (not built yet)" for name in names]
    digests = {name: hashlib.sha256((dist / name).read_bytes()).hexdigest() for name in names}
    swept = orchestrate("small.toml", "--out", "results")
    assert swept[-1].startswith("small: 4 runs, 4 ok, 0 failed (4 runs now")
    shutil.rmtree(dist)
    assert orchestrate("build") == first
    assert {name: hashlib.sha256((dist / name).read_bytes()).hexdigest() for name in names} == digests
    assert orchestrate("build", "CartPendulum") == [f"up to date: {dist / 'CartPendulum.fmu'}",
                                                   f"up to date: {dist / 'fmi3' / 'CartPendulum.fmu'}"]
    resumed = orchestrate("small.toml", "--out", "results")  # no --fresh: the folder is still this sweep's
    assert resumed[-1].startswith("small: 4 runs, 4 ok, 0 failed (0 runs now")
    (dist / "CartPendulum.fmu").unlink()  # a command that needs it builds it, and says so on stderr
    done = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", "cart_pendulum_open_loop", "--stop-time",
                           "0.01"], cwd=project, env=environment, capture_output=True, text=True, timeout=300)
    assert (done.returncode, done.stderr) == (0, "orchestrate: building CartPendulum (FMI 2.0): not built yet\n")


def test_building_while_the_same_build_runs_in_this_process_keeps_both_working(built, tmp_path):
    # The same sources give the same build key, so the same private module names: the build
    # must neither take the running FMU's modules for its own nor break them.
    from orchestrator.engine.simulator import Simulator
    from orchestrator.system.loader import load_system

    system = load_system("cart_pendulum_nstsmc").with_settings(stop_time=0.05)
    with Simulator(system) as simulator:
        first = simulator.run()
        rebuilt = build.build("CartPendulumNSTSMC", tmp_path, root=copy_project(tmp_path / "copy"))
        assert rebuilt.read_bytes() == built("CartPendulumNSTSMC").read_bytes()
        again = simulator.run()
    assert np.array_equal(first["controller.F"], again["controller.F"]) and first["controller.F"][-1] != 0.0
