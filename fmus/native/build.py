"""Native twins: a designed plant's FMUs as self-contained C FMUs (FMI 2.0 or 3.0 Co-Simulation).

:func:`build_twin` writes one native FMU beside nothing else: its model description is the
pythonfmu twin's (the same variables, written from the same Python declarations; FMI 3.0:
the one its caller wrote through the project's FMI 3.0 route, :mod:`fmus.native.fmi3`: this module
imports no FMU wrapper, it knows the FMU's sources and the runtime) with the capabilities of the C
runtime; its sources are the generated ``model.c`` (:mod:`fmus.native.ccode`), the runtime
(``fmus/native/runtime/``: the core and the version's entry points) and the FMI headers fmpy
ships, listed in the FMI 2.0 ``<SourceFiles>`` or FMI 3.0 ``sources/buildDescription.xml``; its
binary is compiled on the spot for this platform with the system ``cc`` (else zig, the
``ziglang`` package), and for the other platforms with zig (``platforms``).
"""

from __future__ import annotations

import hashlib
import io
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from typing import Any, NamedTuple, Sequence
from xml.etree import ElementTree

import fmpy

from fmus.native.ccode import model_source

__all__ = ["RUNTIME", "PLATFORMS", "FMI_VERSIONS", "LAYOUTS", "host_platform", "build_twin", "build_model",
           "compile_binary", "build_description", "platform_name", "NativeBuildError"]

RUNTIME = Path(__file__).parent / "runtime"
HEADERS = Path(fmpy.__file__).parent / "c-code"
_CORE = ("ns_core.c", "ns_numeric.c", "ns_shaping.c", "ns_state.c")  # the version-independent runtime


class Layout(NamedTuple):
    """What one FMI version's native FMU carries and where its binaries go."""

    headers: tuple[str, ...]  # fmpy's FMI headers
    sources: tuple[str, ...]  # compiled, in this order: model.c, the core, the version's entry points
    platforms: dict[str, tuple[str, str]]  # binaries/ folder -> (zig target, library suffix)


LAYOUTS = {
    "2.0": Layout(("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
                  ("model.c", *_CORE, "ns_fmi2.c"),
                  {"linux64": ("x86_64-linux-gnu", ".so"), "win64": ("x86_64-windows-gnu", ".dll"),
                   "darwin64": ("x86_64-macos", ".dylib")}),
    "3.0": Layout(("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
                  ("model.c", *_CORE, "ns_fmi3.c", "ns_fmi3_absent.c"),
                  {"x86_64-linux": ("x86_64-linux-gnu", ".so"), "x86_64-windows": ("x86_64-windows-gnu", ".dll"),
                   "x86_64-darwin": ("x86_64-macos", ".dylib"), "aarch64-darwin": ("aarch64-macos", ".dylib")}),
}
"""Per FMI version: the headers, the sources and the platforms (FMI 3.0 also aarch64-darwin)."""
FMI_VERSIONS = tuple(LAYOUTS)
PLATFORMS = LAYOUTS["2.0"].platforms
"""The FMI 2.0 platform folders -> (zig target, library suffix)."""
_FMI3_NAMES = {"linux64": "x86_64-linux", "win64": "x86_64-windows", "darwin64": "x86_64-darwin"}


def platform_name(name: str, fmi_version: str) -> str:
    """``name`` as a platform folder of ``fmi_version``: FMI 3.0 reads the FMI 2.0 names as their x86_64 platforms."""
    return _FMI3_NAMES.get(name, name) if fmi_version == "3.0" else name
# -fno-builtin-pow: the compilers fold pow(x, 2) into x*x, while the Python FMU's x**2 calls libm pow, which
# is not always correctly rounded; folded, the TORA NSTSMC twin drifted 4.4e-12 of the input's peak from t = 6.92 s.
_CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-fvisibility=hidden", "-fno-builtin-pow")
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


class NativeBuildError(RuntimeError):
    """The C compiler refused the sources or is missing; the message has its output."""


def host_platform(fmi_version: str = "2.0") -> str:
    """The platform folder of this machine: FMI 2.0 linux64, win64, darwin64; FMI 3.0 x86_64-linux, ..."""
    system = {"Linux": "linux", "Windows": "win", "Darwin": "darwin"}.get(platform.system())
    machine = {"x86_64": "x86_64", "amd64": "x86_64", "arm64": "aarch64", "aarch64": "aarch64"}.get(
        platform.machine().lower())
    name = (f"{system}64" if machine == "x86_64" else None) if fmi_version == "2.0" else \
        f"{machine}-{'windows' if system == 'win' else system}"
    if system is None or machine is None or sys.maxsize < 2**32 or name not in LAYOUTS[fmi_version].platforms:
        raise NativeBuildError(f"no FMI {fmi_version} platform for {platform.system()} {platform.machine()}")
    return name


def _compiler(target: str | None) -> list[str]:
    """The host's ``cc`` for the host build where it exists, else zig (always for a cross build)."""
    # orchestrator/engine/kernel.py finds its compiler on its own: fmus sits below the orchestrator
    # (docs/design.md), and the only package below both, controllers, is control math.
    if target is None:
        cc = shutil.which("cc")
        if cc is not None:
            return [cc]
    return [sys.executable, "-m", "ziglang", "cc"] + (["-target", target] if target else [])


def compile_binary(sources: Path, out: Path, platform_name: str, fmi_version: str = "2.0") -> Path:
    """Compile the FMU sources in ``sources`` into the shared library ``out`` for ``platform_name``.

    Raises:
        NativeBuildError: the compiler failed (its output in the message) or is missing.
    """
    layout = LAYOUTS[fmi_version]
    target = None if platform_name == host_platform(fmi_version) else layout.platforms[platform_name][0]
    command = [*_compiler(target), *_CFLAGS, "-shared", f"-I{sources}", "-o", str(out),
               *(str(sources / name) for name in layout.sources)]
    if layout.platforms[platform_name][1] != ".dll":
        command += ["-fPIC", "-lm"]
    env = dict(os.environ)
    if target is not None:  # zig's cache: one per user, so the libc it builds once is reused
        env.setdefault("ZIG_GLOBAL_CACHE_DIR", str(Path.home() / ".cache" / "zig"))
    try:
        done = subprocess.run(command, capture_output=True, text=True, env=env)
    except OSError as err:
        raise NativeBuildError(f"cannot run the C compiler {command[0]}: {err}") from err
    if done.returncode != 0 or not out.exists():
        raise NativeBuildError(f"{' '.join(command)} failed ({done.returncode}):\n{done.stdout}{done.stderr}")
    return out


def _model_description(xml: bytes, guid: str, fmi_version: str = "2.0") -> bytes:
    """The pythonfmu twin's model description with the native FMU's capabilities and sources.

    FMI 3.0: ``xml`` is the description :func:`fmus.native.fmi3.model_description` wrote, its
    capabilities set; its sources are listed in buildDescription.xml (:func:`build_description`).
    """
    root = ElementTree.fromstring(xml)
    if fmi_version == "3.0":
        root.set("instantiationToken", guid)
        root.set("generationTool", "nstsmc-cosim native runtime (fmus/native)")
        ElementTree.indent(root, "  ")
        return b"<?xml version='1.0' encoding='UTF-8'?>\n" + ElementTree.tostring(root, encoding="utf-8")
    root.set("guid", guid)
    root.set("generationTool", "nstsmc-cosim native runtime (fmus/native)")
    cs = root.find("CoSimulation")
    for key, value in (("needsExecutionTool", "false"), ("canHandleVariableCommunicationStepSize", "true"),
                       ("canInterpolateInputs", "false"), ("canBeInstantiatedOnlyOncePerProcess", "false"),
                       ("canGetAndSetFMUstate", "true"), ("canSerializeFMUstate", "true"),
                       ("canNotUseMemoryManagementFunctions", "true")):
        cs.set(key, value)
    for old in cs.findall("SourceFiles"):
        cs.remove(old)
    files = ElementTree.SubElement(cs, "SourceFiles")
    for name in LAYOUTS["2.0"].sources:
        ElementTree.SubElement(files, "File", name=name)
    ElementTree.indent(root, "  ")
    return b"<?xml version='1.0' encoding='UTF-8'?>\n" + ElementTree.tostring(root, encoding="utf-8")


def build_twin(p: Any, kind: str | None, pythonfmu: Path, dest: Path, platforms: Sequence[str] = (),
               fmi_version: str = "2.0", fmi3_description: bytes | None = None) -> Path:
    """Build the native twin of the pythonfmu FMU ``pythonfmu`` into ``dest`` (same file name).

    Args:
        p: the design's names (``fmus.design._Plant``).
        kind: None (the plant), ``"nstsmc"``, ``"smc"`` or ``"lqr"``.
        pythonfmu: the pythonfmu twin (FMI 2.0), built from the same declarations.
        dest: the folder of the native FMU.
        platforms: platforms besides the host's to cross-compile for (keys of the version's
            :data:`LAYOUTS` platforms).
        fmi_version: the twin's FMI version, ``"2.0"`` or ``"3.0"``.
        fmi3_description: FMI 3.0: the twin's model description, written from the FMU's adapter
            (:func:`fmus.native.fmi3.model_description`).

    Raises:
        NativeBuildError: a compiler failed.
    """
    md = fmpy.read_model_description(str(pythonfmu))
    identifier = md.coSimulation.modelIdentifier
    with zipfile.ZipFile(pythonfmu) as z:
        xml = z.read("modelDescription.xml")
    if fmi_version == "3.0":
        if fmi3_description is None:
            raise ValueError(f"{identifier}: an FMI 3.0 twin needs its model description (fmus.native.fmi3)")
        xml = fmi3_description
    files = _runtime_files(fmi_version)
    draft = model_source(p, kind, md.modelVariables, "", identifier)
    digest = hashlib.sha256(draft.encode() + b"".join(files[n] for n in sorted(files)) + xml).hexdigest()
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"nstsmc-cosim:native:{fmi_version}:{identifier}:{digest}")) + "}"
    files["model.c"] = model_source(p, kind, md.modelVariables, guid, identifier).encode()
    return _package(identifier, files, _model_description(xml, guid, fmi_version), dest / pythonfmu.name, platforms,
                    fmi_version)


def build_model(folder: Path, dest: Path, platforms: Sequence[str] = ()) -> Path:
    """Build a native FMU (FMI 2.0) from a hand-written ``model.c`` (its own ``const ns_model``) and its model description.

    For models that no design derives, such as the benchmarks' and tests' trivial pair
    (tests/fmus/native/): ``folder`` holds ``model.c`` and ``modelDescription.xml`` (the
    variables; the GUID, which ``model.c`` must repeat). The FMU is packed as a twin is: the
    same runtime sources, capabilities and compile. Its file is ``<modelIdentifier>.fmu`` in ``dest``.

    Raises:
        NativeBuildError: a compiler failed, or ``model.c`` does not carry the description's GUID.
    """
    xml = (folder / "modelDescription.xml").read_bytes()
    root = ElementTree.fromstring(xml)
    guid, identifier = root.get("guid", ""), root.find("CoSimulation").get("modelIdentifier")
    files = _runtime_files("2.0")
    files["model.c"] = (folder / "model.c").read_bytes()
    if f'"{guid}"'.encode() not in files["model.c"]:
        raise NativeBuildError(f"{folder / 'model.c'}: expected the GUID {guid} of its modelDescription.xml")
    return _package(identifier, files, _model_description(xml, guid), dest / f"{identifier}.fmu", platforms, "2.0")


def _runtime_files(fmi_version: str) -> dict[str, bytes]:
    """What every native FMU of ``fmi_version`` carries besides its model.c: the runtime and the FMI headers, by name."""
    layout = LAYOUTS[fmi_version]
    files = {name: (RUNTIME / name).read_bytes() for name in ("ns_runtime.h", *layout.sources[1:])}
    return files | {name: (HEADERS / name).read_bytes() for name in layout.headers}


def build_description(identifier: str, fmi_version: str = "3.0") -> bytes:
    """FMI 3.0's ``sources/buildDescription.xml``: the sources to compile (C99) and the math library to link."""
    root = ElementTree.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ElementTree.SubElement(root, "BuildConfiguration", modelIdentifier=identifier,
                                    description="the generated model.c and the native runtime (fmus/native)")
    files = ElementTree.SubElement(config, "SourceFileSet", language="C99")
    for name in LAYOUTS[fmi_version].sources:
        ElementTree.SubElement(files, "SourceFile", name=name)
    ElementTree.SubElement(config, "Library", name="m", description="libm (not on Windows, where the C runtime has it)")
    ElementTree.indent(root, "  ")
    return b"<?xml version='1.0' encoding='UTF-8'?>\n" + ElementTree.tostring(root, encoding="utf-8")


def _package(identifier: str, files: dict[str, bytes], xml: bytes, target: Path, platforms: Sequence[str],
             fmi_version: str) -> Path:
    """Compile ``files`` (the sources, by name) for the host and ``platforms`` and zip the FMU at ``target``."""
    layout, host = LAYOUTS[fmi_version], host_platform(fmi_version)
    wanted = [host, *(x for x in platforms if x != host)]
    binaries: dict[str, bytes] = {}
    with tempfile.TemporaryDirectory(prefix="nstsmc-native-") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for name, data in files.items():
            (src / name).write_bytes(data)
        for name in wanted:
            suffix = layout.platforms[name][1]
            out = compile_binary(src, Path(tmp) / f"{identifier}-{name}{suffix}", name, fmi_version)
            binaries[f"binaries/{name}/{identifier}{suffix}"] = out.read_bytes()
    if fmi_version == "3.0":
        files = dict(files, **{"buildDescription.xml": build_description(identifier, fmi_version)})
    target.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        entries = {"modelDescription.xml": xml, **binaries,
                   **{f"sources/{name}": data for name, data in sorted(files.items())}}
        for name, data in entries.items():
            info = zipfile.ZipInfo(name, _ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, data)
    partial = target.with_name(target.name + ".partial")
    partial.write_bytes(buffer.getvalue())
    os.replace(partial, target)
    return target
