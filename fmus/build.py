"""Build FMUs with pythonfmu: ``fmus/sources/<Name>.py`` (class ``<Name>``) -> ``fmus/dist/<Name>.fmu``.

Our packages ``controllers/`` and ``fmus/`` (without ``dist/``, ``sources/`` and caches) travel
inside every FMU as pythonfmu project files, so an FMU imports the same module paths as the
installed project. The model description that pythonfmu writes is completed so that
``fmpy validate`` reports nothing: UnitDefinitions for every unit used (units come from
:func:`fmus.fmi.real`), ModelStructure/InitialUnknowns (outputs, calculated parameters); the
DefaultExperiment is the slave class's ``default_experiment``. Project FMUs must give every
variable a description and every Real a unit, or the build fails.

:func:`ensure_built` rebuilds only when the build key changed: a sha256 over the FMU's source,
every file that travels inside it, and the pythonfmu version, kept in ``<Name>.fmu.sha256``
next to the FMU. Files are written under a temporary name and renamed, and a lock file
serialises concurrent builds of one FMU, so concurrent processes never see a partial FMU.

Run ``python -m fmus.build [NAME ...]`` to build the named FMUs, or all of them.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import hashlib
import os
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Iterator

import pythonfmu
from pythonfmu import FmuBuilder

__all__ = ["ROOT", "DIST", "available", "build", "build_all", "build_script", "ensure_built", "main"]

ROOT = Path(__file__).resolve().parent.parent
"""The project root: it holds the packages that travel inside the FMUs."""
DIST = ROOT / "fmus" / "dist"
"""Where project FMUs are built."""

_PACKAGES = ("controllers", "fmus")
_LEFT_OUT_OF_FMUS = ("dist", "sources")  # subfolders of fmus/ that do not travel


def _sources(root: Path) -> Path:
    return root / "fmus" / "sources"


def available(root: Path = ROOT) -> list[str]:
    """Names of the project FMUs: the stem of every ``fmus/sources/*.py``, sorted.

    Args:
        root: project root.
    """
    return sorted(p.stem for p in _sources(root).glob("*.py"))


def _travelling_files(root: Path) -> list[tuple[str, Path]]:
    """(path relative to ``root``, absolute path) of every file that travels inside an FMU."""
    files = []
    for package in _PACKAGES:
        top = root / package
        # os.walk with pruning: it never enters fmus/dist, where concurrent builds come and go.
        for folder, subfolders, names in os.walk(top):
            here = Path(folder)
            subfolders[:] = sorted(
                s for s in subfolders
                if s != "__pycache__" and not (here == root / "fmus" and s in _LEFT_OUT_OF_FMUS)
            )
            for name in sorted(names):
                if not name.endswith(".pyc"):
                    path = here / name
                    files.append((path.relative_to(root).as_posix(), path))
    return files


def _build_key(script: Path, root: Path) -> str:
    digest = hashlib.sha256(f"pythonfmu {pythonfmu.__version__}\n".encode())
    for rel, path in [(f"script/{script.name}", script), *_travelling_files(root)]:
        data = path.read_bytes()
        digest.update(f"{rel}\0{len(data)}\0".encode())
        digest.update(data)
    return digest.hexdigest()


@contextlib.contextmanager
def _import_state_restored(script: Path) -> Iterator[None]:
    """Undo what pythonfmu's builder does to this process's imports.

    It puts the script's folder and a temporary copy of the FMU's files first on sys.path
    and imports the script, so the script, and any of our packages not imported before,
    would stay imported, the latter from files deleted after the build.
    """
    saved_path = list(sys.path)
    before = set(sys.modules)
    try:
        yield
    finally:
        sys.path[:] = saved_path
        for name in set(sys.modules) - before:
            origin = getattr(sys.modules[name], "__file__", None)
            if name == script.stem or (origin and not Path(origin).exists()):
                del sys.modules[name]


def _complete_model_description(xml: bytes, strict: bool) -> bytes:
    root = ET.fromstring(xml)
    variables = root.find("ModelVariables").findall("ScalarVariable")
    if strict:
        no_unit = [v.get("name") for v in variables if v.find("Real") is not None and not v.find("Real").get("unit")]
        no_description = [v.get("name") for v in variables if not v.get("description")]
        if no_unit or no_description:
            raise ValueError(f"every variable needs a description and every Real a unit (use fmus.fmi): "
                             f"without unit: {no_unit}, without description: {no_description}")
    units = sorted({real.get("unit") for v in variables for real in v.findall("Real") if real.get("unit")})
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
    if initial_unknowns and structure.find("InitialUnknowns") is None:
        node = ET.SubElement(structure, "InitialUnknowns")
        for index in initial_unknowns:
            ET.SubElement(node, "Unknown", index=str(index))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _replace_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (temporary file in the same folder, then rename)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def build_script(script_path: str | Path, dest: str | Path, *, root: Path = ROOT, strict: bool = False) -> Path:
    """Build the pythonfmu script ``script_path`` into ``dest/<ClassName>.fmu`` and return its path.

    Usable for any script, e.g. the small test FMUs in ``tests/fmus/*.py``: our packages travel
    inside it as for project FMUs, and the model description gets the same completion.

    Args:
        script_path: a Python file with one Fmi2Slave subclass.
        dest: destination folder (created if missing).
        root: project root, whose packages travel inside the FMU.
        strict: refuse variables without a description or Reals without a unit.

    Raises:
        ValueError: ``strict`` and a variable lacks a description or unit.
    """
    script = Path(script_path).resolve()
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".build-", dir=dest) as tmp:
        work = Path(tmp)
        staging = work / "staging"
        for rel, path in _travelling_files(root):
            target = staging / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, target)
        packages = [staging / p for p in _PACKAGES if (staging / p).is_dir()]
        with _import_state_restored(script):
            raw = FmuBuilder.build_FMU(script, dest=work / "raw", project_files=packages)
        done = work / raw.name
        with zipfile.ZipFile(raw) as zin, zipfile.ZipFile(done, "w") as zout:
            for info in zin.infolist():
                data = zin.read(info)
                if info.filename == "modelDescription.xml":
                    data = _complete_model_description(data, strict)
                info.compress_type = zipfile.ZIP_DEFLATED
                zout.writestr(info, data)
        final = dest / raw.name
        os.replace(done, final)
    return final


def _source(name: str, root: Path) -> Path:
    script = _sources(root) / f"{name}.py"
    if not script.is_file():
        raise ValueError(f"FMU name: expected one of {available(root)}, received {name!r}")
    return script


@contextlib.contextmanager
def _locked(dest: Path, name: str) -> Iterator[None]:
    """Hold the lock that serialises builds of ``name`` in ``dest`` across processes."""
    dest.mkdir(parents=True, exist_ok=True)
    with open(dest / f".{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        yield


def _build_and_record(name: str, script: Path, key: str, dest: Path, root: Path) -> Path:
    path = build_script(script, dest, root=root, strict=True)
    if path.name != f"{name}.fmu":
        raise ValueError(f"{script}: expected the class {name}, found the model {path.stem}")
    _replace_text(dest / f"{name}.fmu.sha256", key)
    return path


def build(name: str, dest: str | Path = DIST, *, root: Path = ROOT) -> Path:
    """Build the project FMU ``name`` into ``dest/<name>.fmu`` (always) and record its build key.

    Args:
        name: one of :func:`available`.
        dest: destination folder.
        root: project root.
    """
    script = _source(name, root)
    key = _build_key(script, root)  # before the build: a source edited meanwhile forces a rebuild later
    with _locked(Path(dest), name):
        return _build_and_record(name, script, key, Path(dest), root)


def ensure_built(name: str, *, root: Path = ROOT) -> Path:
    """Path of ``<root>/fmus/dist/<name>.fmu``, built first if missing or out of date.

    Args:
        name: one of :func:`available`.
        root: project root.
    """
    script = _source(name, root)
    dest = root / "fmus" / "dist"
    fmu, sidecar = dest / f"{name}.fmu", dest / f"{name}.fmu.sha256"
    key = _build_key(script, root)

    def current() -> bool:
        return fmu.is_file() and sidecar.is_file() and sidecar.read_text() == key

    if current():
        return fmu
    with _locked(dest, name):
        if not current():  # another process may have built it while we waited
            _build_and_record(name, script, key, dest, root)
    return fmu


def build_all(dest: str | Path = DIST) -> list[Path]:
    """Build every project FMU (always) into ``dest``; return their paths."""
    return [build(name, dest) for name in available()]


def main(argv: list[str] | None = None) -> None:
    """Command line: build the named project FMUs, or all of them."""
    parser = argparse.ArgumentParser(prog="python -m fmus.build", description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help=f"FMUs to build (default: all of {', '.join(available())})")
    args = parser.parse_args(argv)
    for path in [build(name) for name in args.names] if args.names else build_all():
        print(path)


if __name__ == "__main__":
    main()
