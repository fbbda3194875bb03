"""Build FMUs: ``fmus/sources/<Name>.py`` (class ``<Name>``) -> ``fmus/dist/<Name>.fmu``.

FMI 2.0 FMUs are built with pythonfmu from ``fmus/sources/``; FMI 3.0 FMUs with pythonfmu3
from ``fmus/sources3/`` into ``fmus/dist/fmi3/`` (same names, same adapters, a different
:class:`fmus.slave.Kit`). Our packages ``controllers/`` and ``fmus/`` (without ``dist/``,
the sources and caches) travel inside every FMU as project files, so an FMU imports the same
module paths as the installed project and needs nothing of ours installed. The model
description is completed so that ``fmpy validate`` reports nothing: UnitDefinitions for every
unit used (units come from :class:`fmus.slave.Kit`), ModelStructure/InitialUnknowns (FMI 2.0);
the DefaultExperiment is the slave class's ``default_experiment``. Project FMUs must give
every variable a description and every Real a unit, or the build fails, and declare
canGetAndSetFMUstate (their adapters save and restore the whole instance).

What makes the FMUs work in hosts that are not Python, and exit cleanly (docs/fmu-hosts.md):

- The FMU's script gets ``import fmus.embedding`` as its first import (:mod:`fmus.embedding`:
  makes libpython's symbols global for extension modules, explains a missing numpy).
- Linux, ``link_python`` (default): the binary gets this interpreter's libpython as a
  dependency (``patchelf --add-needed``, with its folder as RUNPATH), so a C host need not
  preload libpython. patchelf comes from PyPI's ``patchelf`` package.
- Linux: pythonfmu's exit-time use-after-free is disarmed (:func:`_disarm_exit_destructor`).

:func:`ensure_built` rebuilds only when the build key changed: a sha256 over the FMU's source,
every file that travels inside it, the build options and the pythonfmu version, kept in
``<Name>.fmu.sha256`` next to the FMU. Files are written under a temporary name and renamed,
and a lock file serialises concurrent builds of one FMU, so concurrent processes never see a
partial FMU.

Run ``python -m fmus.build [--fmi-version 3.0] [NAME ...]`` to build the named FMUs, or all.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import fcntl
import hashlib
import os
import shutil
import struct
import subprocess
import sys
import sysconfig
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Iterator, NamedTuple

import pythonfmu
import pythonfmu3

__all__ = ["ROOT", "DIST", "FMI_VERSIONS", "available", "dist", "build", "build_all", "build_script",
           "ensure_built", "main"]

ROOT = Path(__file__).resolve().parent.parent
"""The project root: it holds the packages that travel inside the FMUs."""
DIST = ROOT / "fmus" / "dist"
"""Where project FMUs are built."""

FMI_VERSIONS = ("2.0", "3.0")
"""The FMI versions the builder makes."""


class _Flavour(NamedTuple):
    """How one FMI version is built."""

    package: object  # pythonfmu or pythonfmu3
    sources: str  # folder of fmus/ with the scripts
    dist: str  # folder of fmus/dist/ with the FMUs ("" for dist itself)
    linux_binaries: str  # folder of binaries/ with the Linux library
    state_option: str  # the CoSimulation attribute that declares get/set FMU state
    module_suffix: str  # of the script inside the FMU: its module name is process-wide


_FLAVOURS = {
    "2.0": _Flavour(pythonfmu, "sources", "", "linux64", "canGetAndSetFMUstate", ""),
    # CartPendulum_fmi3, so that both builds of one FMU can run in one process.
    "3.0": _Flavour(pythonfmu3, "sources3", "fmi3", "x86_64-linux", "canGetAndSetFMUState", "_fmi3"),
}
_PACKAGES = ("controllers", "fmus")
_LEFT_OUT_OF_FMUS = ("dist", *(f.sources for f in _FLAVOURS.values()))  # subfolders of fmus/ that do not travel
_PREAMBLE = "import fmus.embedding  # noqa: F401  added by fmus.build: runs first (fmus/embedding.py)\n"


def _flavour(fmi_version: str) -> _Flavour:
    try:
        return _FLAVOURS[fmi_version]
    except KeyError:
        raise ValueError(f"fmi_version: expected one of {', '.join(FMI_VERSIONS)}, received {fmi_version!r}") from None


def _sources(root: Path, fmi_version: str = "2.0") -> Path:
    return root / "fmus" / _flavour(fmi_version).sources


def dist(root: Path = ROOT, fmi_version: str = "2.0") -> Path:
    """The folder of the built project FMUs of ``fmi_version``: ``fmus/dist`` or ``fmus/dist/fmi3``."""
    return root / "fmus" / "dist" / _flavour(fmi_version).dist


def available(root: Path = ROOT, fmi_version: str = "2.0") -> list[str]:
    """Names of the project FMUs: the stem of every ``fmus/sources/*.py`` (3.0: ``sources3``), sorted.

    Args:
        root: project root.
        fmi_version: ``"2.0"`` or ``"3.0"``.
    """
    return sorted(p.stem for p in _sources(root, fmi_version).glob("*.py"))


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


def _build_key(script: Path, root: Path, fmi_version: str = "2.0", link_python: bool = True) -> str:
    package = _flavour(fmi_version).package
    # fmus/build.py travels too: a change to the build itself changes the key.
    digest = hashlib.sha256(f"{package.__name__} {package.__version__} link_python {link_python}\n".encode())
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


def _complete_model_description(xml: bytes, strict: bool, fmi_version: str) -> bytes:
    root = ET.fromstring(xml)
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


def _replace_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (temporary file in the same folder, then rename)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def _with_preamble(source: str) -> str:
    """``source`` with :data:`_PREAMBLE` after its docstring and ``__future__`` imports."""
    body = ast.parse(source).body
    line = 0
    for i, node in enumerate(body):
        docstring = i == 0 and isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) \
            and isinstance(node.value.value, str)
        if not (docstring or (isinstance(node, ast.ImportFrom) and node.module == "__future__")):
            break
        line = node.end_lineno
    lines = source.splitlines(keepends=True)
    return "".join(lines[:line]) + _PREAMBLE + "".join(lines[line:])


def _libpython() -> tuple[str, str]:
    """(soname, folder) of this interpreter's shared libpython."""
    soname, folder = sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LIBDIR")
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not soname or not (Path(folder) / soname).is_file():
        raise RuntimeError(f"link_python: expected the shared libpython of {sys.executable} in {folder}, received "
                           f"none (a Python built without --enable-shared); build with link_python=False, and "
                           f"C hosts must then preload libpython (docs/fmu-hosts.md)")
    return soname, folder


def _patchelf() -> str:
    found = shutil.which("patchelf") or shutil.which("patchelf", path=str(Path(sys.executable).parent))
    if found is None:
        raise RuntimeError(f"link_python: expected patchelf on PATH or next to {sys.executable}, received "
                           f"none: pip install patchelf, or build with link_python=False")
    return found


_EXIT_DESTRUCTOR = b"_ZN12_GLOBAL__N_115onLibraryUnloadEv"
_ENDBR64 = bytes.fromhex("f30f1efa")
_JMP, _RET = 0xE9, 0xC3


def _disarm_exit_destructor(library: bytes) -> bytes:
    """``library`` (pythonfmu's Linux binary) with its ELF destructor ``onLibraryUnload`` made a no-op.

    pythonfmu's library holds STB_GNU_UNIQUE symbols, so glibc never unloads it: at process
    exit its static PyState is destroyed first (an atexit handler) and then that destructor
    resets it again, a use-after-free that aborts some exits with "corrupted double-linked
    list" (valgrind: invalid read in finalizePythonInterpreter from _dl_fini). The static
    destructor alone does the cleanup. The function is ``[endbr64] jmp finalizePythonInterpreter``;
    its jmp becomes a ret.
    """
    data = bytearray(library)
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)]
    symtab = next((sh for sh in sections if sh[1] == 2), None)  # SHT_SYMTAB
    if symtab is not None:
        strtab = sections[symtab[6]]
        for offset in range(symtab[4], symtab[4] + symtab[5], 24):
            name_at, _, _, shndx, value, _ = struct.unpack_from("<IBBHQQ", data, offset)
            end = data.index(0, strtab[4] + name_at)
            if data[strtab[4] + name_at:end] == _EXIT_DESTRUCTOR:
                section = sections[shndx]
                at = value - section[3] + section[4]
                at += len(_ENDBR64) if data[at:at + len(_ENDBR64)] == _ENDBR64 else 0
                if data[at] == _JMP:
                    data[at] = _RET
                    return bytes(data)
                break
    raise RuntimeError(f"pythonfmu binary: expected {_EXIT_DESTRUCTOR.decode()} as [endbr64] jmp in its symbol "
                       f"table, received another binary (pythonfmu {pythonfmu.__version__}, pythonfmu3 "
                       f"{pythonfmu3.__version__}); update fmus.build._disarm_exit_destructor")


def _link_python(library: bytes, work: Path) -> bytes:
    """``library`` with this interpreter's libpython recorded as a dependency, its folder as RUNPATH."""
    soname, folder = _libpython()
    path = work / "library.so"
    path.write_bytes(library)
    subprocess.run([_patchelf(), "--add-needed", soname, "--add-rpath", folder, str(path)],
                   check=True, capture_output=True)
    return path.read_bytes()


def build_script(script_path: str | Path, dest: str | Path, *, root: Path = ROOT, strict: bool = False,
                 fmi_version: str = "2.0", link_python: bool = True, handles_state: bool = False) -> Path:
    """Build the pythonfmu (3.0: pythonfmu3) script ``script_path`` into ``dest/<ClassName>.fmu``.

    Usable for any script, e.g. the small test FMUs in ``tests/fmus/*.py``: our packages travel
    inside it as for project FMUs, and the model description gets the same completion.

    Args:
        script_path: a Python file with one Fmi2Slave (3.0: Fmi3Slave) subclass.
        dest: destination folder (created if missing).
        root: project root, whose packages travel inside the FMU.
        strict: refuse variables without a description or Reals without a unit.
        fmi_version: ``"2.0"`` (pythonfmu) or ``"3.0"`` (pythonfmu3).
        link_python: on Linux, record this interpreter's libpython as a dependency of the
            FMU's binary, so that C hosts need not preload it.
        handles_state: declare canGetAndSetFMUstate (the slave saves and restores itself whole,
            as :func:`fmus.slave.keep_state` makes it).

    Raises:
        ValueError: ``strict`` and a variable lacks a description or unit; an unknown ``fmi_version``.
        RuntimeError: ``link_python`` without patchelf or without a shared libpython.
    """
    flavour = _flavour(fmi_version)
    script = Path(script_path).resolve()
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    link = link_python and sys.platform.startswith("linux")
    with tempfile.TemporaryDirectory(prefix=".build-", dir=dest) as tmp:
        work = Path(tmp)
        staging = work / "staging"
        for rel, path in _travelling_files(root):
            target = staging / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, target)
        packages = [staging / p for p in _PACKAGES if (staging / p).is_dir()]
        staged = work / "script" / f"{script.stem}{flavour.module_suffix}.py"
        staged.parent.mkdir()
        staged.write_text(_with_preamble(script.read_text(encoding="utf-8")), encoding="utf-8")
        options = {flavour.state_option: True} if handles_state else {}
        with _import_state_restored(staged):
            raw = flavour.package.FmuBuilder.build_FMU(staged, dest=work / "raw", project_files=packages, **options)
        done = work / raw.name
        with zipfile.ZipFile(raw) as zin, zipfile.ZipFile(done, "w") as zout:
            for info in zin.infolist():
                data = zin.read(info)
                if info.filename == "modelDescription.xml":
                    data = _complete_model_description(data, strict, fmi_version)
                elif info.filename.startswith(f"binaries/{flavour.linux_binaries}/"):
                    data = _disarm_exit_destructor(data)
                    if link:
                        data = _link_python(data, work)
                info.compress_type = zipfile.ZIP_DEFLATED
                zout.writestr(info, data)
        final = dest / raw.name
        os.replace(done, final)
    return final


def _source(name: str, root: Path, fmi_version: str) -> Path:
    script = _sources(root, fmi_version) / f"{name}.py"
    if not script.is_file():
        of = "" if fmi_version == "2.0" else f" (FMI {fmi_version})"
        raise ValueError(f"FMU name{of}: expected one of {available(root, fmi_version)}, received {name!r}")
    return script


@contextlib.contextmanager
def _locked(dest: Path, name: str) -> Iterator[None]:
    """Hold the lock that serialises builds of ``name`` in ``dest`` across processes."""
    dest.mkdir(parents=True, exist_ok=True)
    with open(dest / f".{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        yield


def _build_and_record(name: str, script: Path, key: str, dest: Path, root: Path, fmi_version: str,
                      link_python: bool) -> Path:
    path = build_script(script, dest, root=root, strict=True, fmi_version=fmi_version, link_python=link_python,
                        handles_state=True)
    if path.name != f"{name}.fmu":
        raise ValueError(f"{script}: expected the class {name}, found the model {path.stem}")
    _replace_text(dest / f"{name}.fmu.sha256", key)
    return path


def build(name: str, dest: str | Path | None = None, *, root: Path = ROOT, fmi_version: str = "2.0",
          link_python: bool = True) -> Path:
    """Build the project FMU ``name`` into ``dest/<name>.fmu`` (always) and record its build key.

    Args:
        name: one of :func:`available`.
        dest: destination folder; None means :func:`dist`.
        root: project root.
        fmi_version: ``"2.0"`` or ``"3.0"``.
        link_python: as for :func:`build_script`.
    """
    script = _source(name, root, fmi_version)
    dest = dist(root, fmi_version) if dest is None else Path(dest)
    # The key before the build: a source edited meanwhile forces a rebuild later.
    key = _build_key(script, root, fmi_version, link_python)
    with _locked(dest, name):
        return _build_and_record(name, script, key, dest, root, fmi_version, link_python)


def ensure_built(name: str, *, root: Path = ROOT, fmi_version: str = "2.0") -> Path:
    """Path of the project FMU ``name`` in :func:`dist`, built first if missing or out of date.

    Args:
        name: one of :func:`available`.
        root: project root.
        fmi_version: ``"2.0"`` or ``"3.0"``.
    """
    script = _source(name, root, fmi_version)
    dest = dist(root, fmi_version)
    fmu, sidecar = dest / f"{name}.fmu", dest / f"{name}.fmu.sha256"
    key = _build_key(script, root, fmi_version)

    def current() -> bool:
        return fmu.is_file() and sidecar.is_file() and sidecar.read_text() == key

    if current():
        return fmu
    with _locked(dest, name):
        if not current():  # another process may have built it while we waited
            _build_and_record(name, script, key, dest, root, fmi_version, True)
    return fmu


def build_all(dest: str | Path | None = None, *, fmi_version: str = "2.0") -> list[Path]:
    """Build every project FMU of ``fmi_version`` (always) into ``dest`` (None: :func:`dist`); return their paths."""
    return [build(name, dest, fmi_version=fmi_version) for name in available(fmi_version=fmi_version)]


def main(argv: list[str] | None = None) -> None:
    """Command line: build the named project FMUs, or all of them."""
    parser = argparse.ArgumentParser(prog="python -m fmus.build", description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="FMUs to build (default: all of the FMI version's)")
    parser.add_argument("--fmi-version", choices=FMI_VERSIONS, default="2.0", help="FMI version (default 2.0)")
    args = parser.parse_args(argv)
    version = args.fmi_version
    paths = [build(name, fmi_version=version) for name in args.names] if args.names \
        else build_all(fmi_version=version)
    for path in paths:
        print(path)


if __name__ == "__main__":
    main()
