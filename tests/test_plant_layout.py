"""The shape of fmus/ and controllers/: one folder per plant, arrows that point one way, lean FMUs.

- The modules of ``controllers`` and ``fmus`` import each other without a circle (read with
  ast, function-level imports included: a late import is still an arrow).
- Every project FMU's script sits in a plant's ``fmi2/`` or ``fmi3/`` folder next to that
  plant's physics and adapters, or in ``fmus/sources*/`` (FMUs of no plant).
- What FMUs do not need stays out of them (fmus/build.py): the analysis modules
  ``controllers/settling.py`` (scipy, matplotlib) and ``fmus/inprocess.py``, and nothing carried
  imports scipy or matplotlib; the FMU still runs without them.
"""

from __future__ import annotations

import ast
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmus import build

PACKAGES = ("controllers", "fmus")
LEFT_OUT = ("controllers/settling.py", "fmus/inprocess.py")  # analysis code, never carried
ANALYSIS_LIBRARIES = re.compile(rb"^\s*(import|from) (scipy|matplotlib)\b", re.M)
TILT = 0.1  # rad: the rod's angle fed to the controller, away from the upright


def _module_of(path: Path) -> str:
    parts = path.relative_to(build.ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    """Module name -> file of every module of our packages that is imported by name (FMU scripts are not)."""
    found = {}
    for package in PACKAGES:
        for path in sorted((build.ROOT / package).rglob("*.py")):
            rel = path.relative_to(build.ROOT).parts
            if "dist" in rel or rel[-2] in ("fmi2", "fmi3", "sources", "sources3"):
                continue
            found[_module_of(path)] = path
    return found


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """Our modules that ``name`` imports anywhere in its file, relative imports resolved."""
    is_package = path.name == "__init__.py"
    here = name.split(".") if is_package else name.split(".")[:-1]
    targets = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            targets.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = ".".join(here[:len(here) - node.level + 1]) if node.level else ""
            module = ".".join(p for p in (base, node.module or "") if p)
            targets.add(module)
            targets.update(f"{module}.{alias.name}" for alias in node.names)  # from package import module
    return {t for t in targets if t in modules and t != name}


def _cycle(graph: dict[str, set[str]]) -> list[str]:
    """One import circle of ``graph`` as [a, b, ..., a], or [] if there is none."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str]:
        state[node] = 1
        path.append(node)
        for target in sorted(graph[node]):
            if state.get(target) == 1:
                return path[path.index(target):] + [target]
            if target not in state and (found := visit(target)):
                return found
        state[node] = 2
        path.pop()
        return []

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return []


def test_the_cycle_finder_finds_a_circle_and_accepts_a_tree():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) == []


def test_controllers_and_fmus_have_no_import_circle():
    modules = _modules()
    graph = {name: _imports(name, path, modules) for name, path in modules.items()}
    assert "fmus.slave" in graph["fmus.fmi"]  # the finder sees the arrows there are
    assert _cycle(graph) == []


def test_controllers_never_import_fmus():
    modules = _modules()
    arrows = {(name, target) for name, path in modules.items() if name.startswith("controllers")
              for target in _imports(name, path, modules) if target.startswith("fmus")}
    assert arrows == set()


@pytest.mark.parametrize("version", build.FMI_VERSIONS)
def test_every_fmu_script_lives_in_a_plant_folder_or_the_shared_sources(version):
    for name in build.available(fmi_version=version):
        script = build.script(name, fmi_version=version).relative_to(build.ROOT)
        folder = script.parent
        if folder.name.startswith("sources"):
            continue
        assert folder.name == {"2.0": "fmi2", "3.0": "fmi3"}[version]
        plant = build.ROOT / folder.parent
        assert {"physics.py", "plant.py", "controller.py", "__init__.py"} <= {p.name for p in plant.glob("*.py")}


def test_an_unknown_fmu_name_lists_the_known_ones():
    with pytest.raises(ValueError, match=r"FMU name: expected one of \['CartPendulum', .*received 'Cart'"):
        build.script("Cart")


def test_two_scripts_of_one_name_are_refused(tmp_path):
    for folder in ("fmus/sources", "fmus/cart_pendulum/fmi2"):
        (tmp_path / folder).mkdir(parents=True)
        (tmp_path / folder / "Twin.py").write_text("# a script\n")
    with pytest.raises(ValueError, match=r"FMU Twin \(FMI 2.0\): expected one script, received .*Twin.py and "
                                         r".*Twin.py; rename one"):
        build.available(tmp_path)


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
