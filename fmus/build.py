"""Build FMUs: a declaration ``<Name>`` in ``fmus/<plant>/declared.py`` -> ``fmus/dist/<Name>.fmu``.

Every project FMU is declared once, beside its plant (:class:`fmus.declared.FmuDeclaration`
in ``fmus/<plant>/declared.py``; FMUs of no plant, a sensor say, in ``fmus/sources/declared.py``);
its script is rendered from the one template ``fmus/templates/fmu.py`` (:mod:`fmus.builder.scripts`).
FMI 2.0 FMUs are built with pythonfmu, FMI 3.0 ones, for the declarations that list 3.0, with
pythonfmu3 into ``fmus/dist/fmi3/`` (same names, same adapters, a different
:class:`fmus.slave.Kit`). The builder discovers them all; there is no other registry, and two
declarations of one name are an error. The model description is completed so
that ``fmpy validate`` reports nothing: UnitDefinitions for every unit used (units come from
:class:`fmus.slave.Kit`), ModelStructure/InitialUnknowns (FMI 2.0); the DefaultExperiment is
the declaration's (the slave's ``default_experiment``). Project FMUs must give every variable a description
and every Real a unit, or the build fails, and declare canGetAndSetFMUstate (their adapters
save and restore the whole instance).

This module discovers, keys, locks and assembles; its parts, one job each, are in
:mod:`fmus.builder`: the private names (:mod:`fmus.builder.private`), the model description and
the zip (:mod:`fmus.builder.archive`), the changes to pythonfmu's binary
(:mod:`fmus.builder.binary`), the scripts (:mod:`fmus.builder.scripts`).

Private code. pythonfmu's binary puts the FMU's ``resources/`` first on the host's sys.path and
imports the module named in ``resources/slavemodule.txt``; Python keeps every module once per
process. So each FMU carries its Python under names of its own (:func:`private_names`, both
from the build key): the script as ``<Name>_<tag>`` and our packages ``controllers/``,
``fmus/`` (without ``dist/``, the template and caches) and the pythonfmu (3.0: pythonfmu3)
package as ``_nstsmc_<tag>.controllers``, ``.fmus``, ``.pythonfmu``, every absolute import of
them rewritten (:func:`private_imports`). What no FMU imports stays out: the scripts' template, the
built FMUs, the plant designer (``controllers/design`` and ``fmus/design.py``, sympy) and the analysis code
(``controllers/settling.py``: scipy, matplotlib; ``fmus/inprocess.py``: the in-process loop).
The resources hold nothing else a host could import by name. Any number of FMUs, two builds of
one FMU included, then run in one process, each on its own code, whatever the host imported
before; fmpy deleting an FMU's extracted folder after ``simulate_fmu`` leaves the modules that
FMU imported usable for its next instantiation.

Reproducible: the same sources, options and tool versions give the same bytes. Zip entries are
sorted by name and carry one time stamp, ``SOURCE_DATE_EPOCH`` when set, else 1980-01-01, as
does ``generationDateAndTime``; the GUID (3.0: instantiationToken) is a name-based UUID of the
sha256 over every other byte of the FMU.

What makes the FMUs work in hosts that are not Python, and exit cleanly (docs/fmu-hosts.md):

- The FMU's script gets ``from fmus import embedding`` as its first import (:mod:`fmus.embedding`:
  makes libpython's symbols global for extension modules, explains a missing numpy).
- Linux, ``link_python`` (default): the binary gets this interpreter's libpython as a
  dependency (``patchelf --add-needed``, with its folder as RUNPATH), so a C host need not
  preload libpython. patchelf comes from PyPI's ``patchelf`` package.
- Linux: pythonfmu's exit-time use-after-free is disarmed (:mod:`fmus.builder.binary`).
- Linux: a parameter refused in exitInitializationMode is fmiError, not fmiFatal; FMI 2.0:
  the C++ logger's layout, which the slave reads to pass errors on with logging off, is
  checked (both :mod:`fmus.builder.binary`).

:func:`ensure_built` rebuilds only when the build key changed: a sha256 over the FMU's source,
every file that travels inside it, the build options and the pythonfmu version, kept in
``<Name>.fmu.buildkey`` next to the FMU (the key, not a hash of the FMU's bytes). Files are written under a temporary name and renamed,
and a lock file serialises concurrent builds of one FMU, so concurrent processes never see a
partial FMU. :func:`update` does so for both FMI versions (``orchestrate build``).

Run ``python -m fmus.build [--fmi-version 3.0] [NAME ...]`` to build the named FMUs, or all,
whether or not they are up to date.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import hashlib
import json
import logging
import os
import re
import secrets
import shutil
import sys
import zipfile
from pathlib import Path
from types import ModuleType
from typing import Any, Iterator, NamedTuple, Sequence

import pythonfmu
import pythonfmu3

from fmus.builder import binary
from fmus.builder.archive import archive, complete_model_description, generation_time
from fmus.builder.private import PACKAGES, import_state_restored, private_imports, private_names, with_preamble
from fmus.builder.scripts import Declaration, declarations, render

__all__ = ["ROOT", "DIST", "FMI_VERSIONS", "KEY_SUFFIX", "available", "declaration", "script", "fmu_class", "dist",
           "build", "build_all", "build_script", "ensure_built", "update", "replace_text", "temporary_folder", "private_names",
           "private_imports", "main"]

ROOT = Path(__file__).resolve().parent.parent
"""The project root: it holds the packages that travel inside the FMUs."""
DIST = ROOT / "fmus" / "dist"
"""Where project FMUs are built."""

FMI_VERSIONS = ("2.0", "3.0")
KEY_SUFFIX = ".buildkey"  # <Name>.fmu.buildkey: the build key (named .sha256 before, which read as the FMU's hash)
"""The FMI versions the builder makes."""

_LOG = logging.getLogger(__name__)
"""Says which FMU an automatic build makes and why (the CLI shows it on stderr)."""


class _Flavour(NamedTuple):
    """How one FMI version is built."""

    package: Any  # pythonfmu or pythonfmu3
    scripts: str  # the folder of a design's FMU scripts (fmus/designed/<plant>/fmi2/), which does not travel
    dist: str  # folder of fmus/dist/ with the FMUs ("" for dist itself)
    linux_binaries: str  # folder of binaries/ with the Linux library
    state_option: str  # the CoSimulation attribute that declares get/set FMU state


_FLAVOURS = {
    "2.0": _Flavour(pythonfmu, "fmi2", "", "linux64", "canGetAndSetFMUstate"),
    "3.0": _Flavour(pythonfmu3, "fmi3", "fmi3", "x86_64-linux", "canGetAndSetFMUState"),
}
# What of ours does not travel. Folders: the built FMUs, the scripts' template (each FMU carries
# its own script as its module), the plant designer (sympy). Files: the analysis code, which needs scipy,
# matplotlib or the whole loop, and the designer's FMU half (sympy), which no FMU imports.
_LEFT_OUT_OF_FMUS = frozenset({"fmus/dist", "controllers/design",
                               "controllers/settling.py", "fmus/inprocess.py", "fmus/design.py", "fmus/templates",
                               "fmus/native"})  # the native twins' C back-end (sympy, C sources)
_SCRIPT_FOLDERS = frozenset(f.scripts for f in _FLAVOURS.values())


def _flavour(fmi_version: str) -> _Flavour:
    try:
        return _FLAVOURS[fmi_version]
    except KeyError:
        raise ValueError(f"fmi_version: expected one of {', '.join(FMI_VERSIONS)}, received {fmi_version!r}") from None


def _travels(rel: str) -> bool:
    """Whether the file or folder ``rel`` (relative to the root, ``/``-separated) travels inside FMUs."""
    return rel not in _LEFT_OUT_OF_FMUS and "__pycache__" not in rel.split("/")


def _declarations(root: Path, fmi_version: str) -> dict[str, Declaration]:
    _flavour(fmi_version)
    return declarations(root, fmi_version)


def dist(root: Path = ROOT, fmi_version: str = "2.0") -> Path:
    """The folder of the built project FMUs of ``fmi_version``: ``fmus/dist`` or ``fmus/dist/fmi3``."""
    return root / "fmus" / "dist" / _flavour(fmi_version).dist


def available(root: Path = ROOT, fmi_version: str = "2.0") -> list[str]:
    """Names of the project FMUs of ``fmi_version``: every ``fmus/*/declared.py``'s that lists it, sorted.

    Args:
        root: project root.
        fmi_version: ``"2.0"`` or ``"3.0"``.

    Raises:
        ValueError: two declarations of one name.
    """
    return list(_declarations(root, fmi_version))


def _overlay_files(overlay: Path, project: set[str]) -> list[tuple[str, Path]]:
    """(path relative to ``overlay``, absolute path) of the modules of an overlay that travel with ours.

    An overlay (a design folder's ``src/``, :mod:`fmus.design`) holds ``controllers/`` and
    ``fmus/`` trees of packages the project does not have; every ``.py`` file in them travels
    beside ours, but the FMU scripts (any ``fmi2/``, ``fmi3/`` folder) and caches.

    Raises:
        ValueError: an overlay file that the project has too (it would replace ours).
    """
    files = []
    for package in PACKAGES:
        for path in sorted((overlay / package).rglob("*.py")):
            rel = path.relative_to(overlay).as_posix()
            folders = rel.split("/")[:-1]
            if "__pycache__" in folders or _SCRIPT_FOLDERS.intersection(folders):
                continue
            if rel in project:
                raise ValueError(f"overlay {overlay}: {rel} would replace the project's own {rel}; expected "
                                 f"files of packages the project does not have")
            files.append((rel, path))
    return files


def _travelling_files(root: Path) -> list[tuple[str, Path]]:
    """(path relative to ``root``, absolute path) of every file of ours that travels inside an FMU."""
    files = []
    for package in PACKAGES:
        top = root / package
        # os.walk with pruning: it never enters fmus/dist, where concurrent builds come and go.
        for folder, subfolders, names in os.walk(top):
            here = Path(folder)
            subfolders[:] = sorted(s for s in subfolders if _travels((here / s).relative_to(root).as_posix()))
            for name in sorted(names):
                path = here / name
                rel = path.relative_to(root).as_posix()
                if not name.endswith(".pyc") and _travels(rel):
                    files.append((rel, path))
    return files


class _Inputs(NamedTuple):
    """Everything an FMU is made from, read once: the build key is their hash."""

    script: bytes
    files: tuple[tuple[str, bytes], ...]  # (path inside the private namespace, bytes)
    key: str
    record: dict[str, Any]  # what the key was made from: the header and each file's sha256

    def changes_since(self, recorded: dict[str, Any]) -> str:
        """Why an FMU built from ``recorded`` (an earlier :attr:`record`) is out of date."""
        if recorded.get("header") != self.record["header"]:
            return f"the builder changed ({recorded.get('header')!r} then, {self.record['header']!r} now)"
        then, now = recorded.get("files", {}), self.record["files"]
        changed = sorted(name for name in now.keys() | then.keys() if then.get(name) != now.get(name))
        if not changed:  # the same files as recorded, but the key beside the FMU is not theirs
            return "its recorded build key is missing or does not match its sources"
        shown = ", ".join(changed[:3]) + (f" and {len(changed) - 3} more" if len(changed) > 3 else "")
        return f"{shown} changed since its last build"


def _inputs(stem: str, data: bytes, root: Path, flavour: _Flavour, options: str, overlay: Path | None = None) -> _Inputs:
    """Read what goes into the FMU of the script ``stem`` (``data``): our packages (and an overlay's), pythonfmu, the options."""
    package = flavour.package
    # pythonfmu's Python files travel too (its builder copies the same ones), privately.
    own = sorted(Path(package.__file__).parent.glob("*.py"))
    ours = _travelling_files(root)
    if overlay is not None:  # keyed by relative paths: the same overlay anywhere gives the same FMU
        ours += _overlay_files(overlay, {rel for rel, _ in ours})
    files = [(rel, path.read_bytes()) for rel, path in ours]
    files += [(f"{package.__name__}/{path.name}", path.read_bytes()) for path in own]
    # fmus/build.py and fmus/builder/ travel too: a change to the build itself changes the key.
    header = f"{package.__name__} {package.__version__} {options}"
    digest = hashlib.sha256(f"{header}\n".encode())
    record: dict[str, Any] = {"header": header, "files": {}}
    for rel, content in [(f"script/{stem}.py", data), *files]:
        digest.update(f"{rel}\0{len(content)}\0".encode())
        digest.update(content)
        record["files"][rel] = hashlib.sha256(content).hexdigest()
    return _Inputs(data, tuple(files), digest.hexdigest(), record)


def _options(link_python: bool, strict: bool, handles_state: bool) -> str:
    return f"link_python {link_python} strict {strict} handles_state {handles_state}"


def replace_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically, as UTF-8 (temporary file in the same folder, then rename)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except BaseException:  # an error, Ctrl-C or SIGTERM: no temporary file stays behind
        tmp.unlink(missing_ok=True)
        raise


_TEMP = ".build-"
"""Prefix of a build's temporary folder in its destination: ``.build-<pid>-<random>``, removed on every exit."""
_ORPHAN = re.compile(rf"{re.escape(_TEMP)}(\d+)-.+")


@contextlib.contextmanager
def temporary_folder(parent: Path, prefix: str) -> Iterator[Path]:
    """A new folder ``parent/<prefix><pid>-<random>`` for the duration, removed on every exit.

    On an error, Ctrl-C or SIGTERM too; an interrupt that lands while the folder is being removed
    (a second Ctrl-C, or the first one just as the work ended) is raised once it is gone, so
    that no half-removed folder stays behind.
    """
    # Named before it is made (not tempfile.mkdtemp): an interrupt right after the mkdir is then inside the try.
    folder = Path(parent) / f"{prefix}{os.getpid()}-{secrets.token_hex(8)}"
    taken = False  # by another folder of that name (64 random bits: never in practice), which is not ours to remove
    try:
        try:
            folder.mkdir(mode=0o700)
        except FileExistsError:
            taken = True
            raise
        yield folder
    finally:
        interrupted: BaseException | None = None
        while not taken and os.path.lexists(folder):
            try:
                shutil.rmtree(folder)
            except KeyboardInterrupt as exc:  # SIGTERM's Terminated included
                interrupted = exc
            except OSError:  # a folder turned read-only, say: a build's is removed by the next build there
                break
        if interrupted is not None:
            raise interrupted


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: alive
        return True
    return True


def _sweep_orphans(dest: Path) -> None:
    """Remove the temporary folders in ``dest`` that builds killed outright (kill -9) left behind.

    Only those whose owner process is gone: a parallel build's folder is in use. A folder of a
    process whose id was reused since stays (until that process ends too): it is never one in use.
    """
    for entry in dest.iterdir():
        match = _ORPHAN.fullmatch(entry.name)
        if match and entry.is_dir() and not entry.is_symlink() and not _alive(int(match.group(1))):
            shutil.rmtree(entry, ignore_errors=True)  # another sweep may be removing it at the same time


def build_script(script_path: str | Path, dest: str | Path, *, root: Path = ROOT, strict: bool = False,
                 fmi_version: str = "2.0", link_python: bool = True, handles_state: bool = False,
                 overlay: str | Path | None = None) -> Path:
    """Build the pythonfmu (3.0: pythonfmu3) script ``script_path`` into ``dest/<ClassName>.fmu``.

    Usable for any script, e.g. the small test FMUs in ``tests/fmus/*.py``: our packages travel
    inside it as for project FMUs (under a private namespace, :func:`private_names`), and the
    model description gets the same completion. The same inputs give the same bytes.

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
        overlay: a folder whose ``controllers/`` and ``fmus/`` packages travel beside ours, for
            scripts that import modules generated outside the project (:func:`_overlay_files`).

    Raises:
        ValueError: ``strict`` and a variable lacks a description or unit; an unknown
            ``fmi_version``; a malformed ``SOURCE_DATE_EPOCH``; an overlay file the project has too.
        RuntimeError: ``link_python`` without patchelf or without a shared libpython.
    """
    path = Path(script_path).resolve()
    return _build(path.stem, path.read_bytes(), Path(dest), root, strict, fmi_version, link_python, handles_state,
                  None if overlay is None else Path(overlay).resolve())[0]


def _build(stem: str, data: bytes, dest: Path, root: Path, strict: bool, fmi_version: str, link_python: bool,
           handles_state: bool, overlay: Path | None = None) -> tuple[Path, _Inputs]:
    """Build as :func:`build_script` does the script ``stem`` (``data``); return the FMU's path and what it was built from."""
    flavour = _flavour(fmi_version)
    link = link_python and sys.platform.startswith("linux")
    inputs = _inputs(stem, data, root, flavour, _options(link_python, strict, handles_state), overlay)
    module, namespace = private_names(stem, inputs.key)
    when = generation_time()
    dest.mkdir(parents=True, exist_ok=True)
    _sweep_orphans(dest)
    with temporary_folder(dest, _TEMP) as work:
        staging = work / "script"
        private = staging / namespace
        for rel, data in inputs.files:
            target = private / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(private_imports(data.decode("utf-8"), namespace, rel).encode("utf-8")
                              if rel.endswith(".py") else data)
        (private / "__init__.py").write_text(
            f'"""Private copy of the packages of the FMU {stem}, made by fmus.build."""\n'
            f"BUILD_KEY = {inputs.key!r}\n",
            encoding="utf-8")
        staged = staging / f"{module}.py"
        source = with_preamble(inputs.script.decode("utf-8"))
        staged.write_text(private_imports(source, namespace, f"{stem}.py"), encoding="utf-8")
        options = {flavour.state_option: True} if handles_state else {}
        with import_state_restored(module, namespace, flavour.package):
            raw = flavour.package.FmuBuilder.build_FMU(staged, dest=work / "raw", project_files=[private], **options)
        entries = {}
        with zipfile.ZipFile(raw) as zin:
            for info in zin.infolist():
                name = info.filename
                if name.startswith(f"resources/{flavour.package.__name__}/") or info.is_dir():
                    continue  # the builder's own copy of its package, on the host's import path: unused
                data = zin.read(info)
                if name == "modelDescription.xml":
                    data = complete_model_description(data, strict, fmi_version, when)
                elif name.startswith(f"binaries/{flavour.linux_binaries}/"):
                    data = binary.patched(data, fmi_version, link, work)
                entries[name] = data
        done = work / raw.name
        done.write_bytes(archive(entries, fmi_version, when))
        final = dest / raw.name
        os.replace(done, final)
    return final, inputs


def declaration(name: str, *, root: Path = ROOT, fmi_version: str = "2.0") -> Declaration:
    """The declaration of the project FMU ``name``: its file (``fmus/cart_pendulum/declared.py``), module and data.

    Args:
        name: one of :func:`available`.
        root: project root.
        fmi_version: ``"2.0"`` or ``"3.0"``.

    Raises:
        ValueError: an unknown name, with the names there are.
    """
    found = _declarations(root, fmi_version)
    if name not in found:
        of = "" if fmi_version == "2.0" else f" (FMI {fmi_version})"
        raise ValueError(f"FMU name{of}: expected one of {list(found)}, received {name!r}")
    return found[name]


def script(name: str, *, root: Path = ROOT, fmi_version: str = "2.0") -> str:
    """The script of the project FMU ``name``, as it travels inside the FMU (before its private imports).

    Rendered from its :func:`declaration` and the template (:func:`fmus.builder.scripts.render`).

    Raises:
        ValueError: an unknown name, with the names there are.
    """
    return render(declaration(name, root=root, fmi_version=fmi_version), fmi_version, root)


def fmu_class(name: str, *, fmi_version: str = "2.0") -> type:
    """The FMU class of the project FMU ``name``, from its :func:`script` run here (a module of its own).

    For Python that drives the class as a plain object (tests, benchmarks): the methods the
    FMU's C layer calls are the same.
    """
    module = ModuleType(name)
    exec(compile(script(name, fmi_version=fmi_version), f"<script of {name}>", "exec"), module.__dict__)  # noqa: S102
    return getattr(module, name)


@contextlib.contextmanager
def _locked(dest: Path, name: str) -> Iterator[None]:
    """Hold the lock that serialises builds of ``name`` in ``dest`` across processes."""
    dest.mkdir(parents=True, exist_ok=True)
    with open(dest / f".{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        yield


def _build_and_record(name: str, source: str, dest: Path, root: Path, fmi_version: str, link_python: bool) -> Path:
    path, inputs = _build(name, source.encode("utf-8"), dest, root, True, fmi_version, link_python, True)
    if path.name != f"{name}.fmu":
        raise ValueError(f"FMU {name}: expected the class {name}, found the model {path.stem}")
    # The key of the files as built: a source edited meanwhile forces a rebuild later. The
    # record beside it says which files a later rebuild is for.
    replace_text(dest / f"{name}.fmu.inputs.json", json.dumps(inputs.record, indent=1, sort_keys=True))
    replace_text(dest / f"{name}.fmu{KEY_SUFFIX}", inputs.key)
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
    source = script(name, root=root, fmi_version=fmi_version)
    dest = dist(root, fmi_version) if dest is None else Path(dest)
    with _locked(dest, name):
        return _build_and_record(name, source, dest, root, fmi_version, link_python)


def _out_of_date(fmu: Path, inputs: _Inputs) -> str | None:
    """Why the FMU at ``fmu`` must be built from ``inputs``, or None if it is up to date."""
    if not fmu.is_file():
        return "not built yet"
    sidecar = fmu.with_name(f"{fmu.name}{KEY_SUFFIX}")
    if sidecar.is_file() and sidecar.read_text() == inputs.key:
        return None
    try:
        recorded = json.loads(fmu.with_name(f"{fmu.name}.inputs.json").read_text())
    except (OSError, ValueError):
        return "no record of what it was built from"
    return inputs.changes_since(recorded)


def ensure_built(name: str, *, root: Path = ROOT, fmi_version: str = "2.0") -> Path:
    """Path of the project FMU ``name`` in :func:`dist`, built first if missing or out of date.

    Args:
        name: one of :func:`available`.
        root: project root.
        fmi_version: ``"2.0"`` or ``"3.0"``.
    """
    return _ensure(name, root, fmi_version)[0]


def _ensure(name: str, root: Path, fmi_version: str) -> tuple[Path, str | None]:
    """(path, why it was built now, or None) of the up-to-date project FMU ``name``."""
    source = script(name, root=root, fmi_version=fmi_version)
    dest = dist(root, fmi_version)
    fmu = dest / f"{name}.fmu"
    inputs = _inputs(name, source.encode("utf-8"), root, _flavour(fmi_version), _options(True, True, True))
    if _out_of_date(fmu, inputs) is None:
        return fmu, None
    with _locked(dest, name):
        why = _out_of_date(fmu, inputs)
        if why is None:  # another process built it while we waited
            return fmu, None
        _LOG.info("building %s (FMI %s): %s", name, fmi_version, why)
        return _build_and_record(name, source, dest, root, fmi_version, True), why


def update(names: Sequence[str] = (), *, root: Path = ROOT) -> list[tuple[Path, str | None]]:
    """Bring project FMUs up to date, FMI 2.0 and 3.0; (path, why it was built now or None) of each.

    Args:
        names: FMUs to update, each built for every FMI version that has its source; empty
            means all of them.
        root: project root.

    Raises:
        ValueError: a name that no FMI version has, with the names there are.
    """
    known = {version: available(root, version) for version in FMI_VERSIONS}
    for name in names:
        if not any(name in found for found in known.values()):
            raise ValueError(f"FMU name: expected one of {sorted(set().union(*known.values()))}, received {name!r}")
    return [_ensure(name, root, version) for version in FMI_VERSIONS for name in known[version]
            if not names or name in names]


def build_all(dest: str | Path | None = None, *, fmi_version: str = "2.0") -> list[Path]:
    """Build every project FMU of ``fmi_version`` (always) into ``dest`` (None: :func:`dist`); return their paths."""
    return [build(name, dest, fmi_version=fmi_version) for name in available(fmi_version=fmi_version)]


def main(argv: list[str] | None = None) -> None:
    """Command line: build the named project FMUs of one FMI version, or all of them (always)."""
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
