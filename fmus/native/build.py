"""Native twins: a designed plant's FMUs as self-contained C FMUs (FMI 2.0 Co-Simulation).

:func:`build_twin` writes one native FMU beside nothing else: its model description is the
pythonfmu twin's (the same variables, written from the same Python declarations) with the
capabilities of the C runtime; its sources are the generated ``model.c``
(:mod:`fmus.native.ccode`), the runtime (``fmus/native/runtime/``) and the FMI headers fmpy
ships; its binary is compiled on the spot for this platform with the system ``cc`` (else zig,
the ``ziglang`` package), and for the other platforms with zig (``platforms``).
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
from typing import Any, Sequence
from xml.etree import ElementTree

import fmpy

from fmus.native.ccode import model_source

__all__ = ["RUNTIME", "PLATFORMS", "host_platform", "build_twin", "build_model", "compile_binary", "NativeBuildError"]

RUNTIME = Path(__file__).parent / "runtime"
HEADERS = Path(fmpy.__file__).parent / "c-code"
_FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
_RUNTIME_FILES = ("ns_runtime.h", "ns_core.c", "ns_numeric.c", "ns_fmi2.c", "ns_shaping.c")
_SOURCES = ("model.c", "ns_core.c", "ns_numeric.c", "ns_fmi2.c", "ns_shaping.c")

PLATFORMS = {  # FMI 2 platform folder -> (zig target, library suffix)
    "linux64": ("x86_64-linux-gnu", ".so"),
    "win64": ("x86_64-windows-gnu", ".dll"),
    "darwin64": ("x86_64-macos", ".dylib"),
}
# -fno-builtin-pow: the compilers fold pow(x, 2) into x*x, while the Python FMU's x**2 calls libm pow, which
# is not always correctly rounded; folded, the TORA NSTSMC twin drifted 4.4e-12 of the input's peak from t = 6.92 s.
_CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-fvisibility=hidden", "-fno-builtin-pow")
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


class NativeBuildError(RuntimeError):
    """The C compiler refused the sources or is missing; the message has its output."""


def host_platform() -> str:
    """The FMI 2 platform folder of this machine (linux64, win64, darwin64)."""
    system = {"Linux": "linux", "Windows": "win", "Darwin": "darwin"}.get(platform.system())
    if system is None or sys.maxsize < 2**32:
        raise NativeBuildError(f"no FMI 2 platform for {platform.system()} {platform.machine()}")
    return f"{system}64"


def _compiler(target: str | None) -> list[str]:
    """The host's ``cc`` for the host build where it exists, else zig (always for a cross build)."""
    # orchestrator/engine/kernel.py finds its compiler on its own: fmus sits below the orchestrator
    # (docs/design.md), and the only package below both, controllers, is control math.
    if target is None:
        cc = shutil.which("cc")
        if cc is not None:
            return [cc]
    return [sys.executable, "-m", "ziglang", "cc"] + (["-target", target] if target else [])


def compile_binary(sources: Path, out: Path, platform_name: str) -> Path:
    """Compile the FMU sources in ``sources`` into the shared library ``out`` for ``platform_name``.

    Raises:
        NativeBuildError: the compiler failed (its output in the message) or is missing.
    """
    target = None if platform_name == host_platform() else PLATFORMS[platform_name][0]
    command = [*_compiler(target), *_CFLAGS, "-shared", f"-I{sources}", "-o", str(out),
               *(str(sources / name) for name in _SOURCES)]
    if platform_name != "win64":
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


def _model_description(xml: bytes, guid: str) -> bytes:
    """The pythonfmu twin's model description with the native FMU's capabilities and sources."""
    root = ElementTree.fromstring(xml)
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
    for name in _SOURCES:
        ElementTree.SubElement(files, "File", name=name)
    ElementTree.indent(root, "  ")
    return b"<?xml version='1.0' encoding='UTF-8'?>\n" + ElementTree.tostring(root, encoding="utf-8")


def build_twin(p: Any, kind: str | None, pythonfmu: Path, dest: Path, platforms: Sequence[str] = ()) -> Path:
    """Build the native twin of the pythonfmu FMU ``pythonfmu`` into ``dest`` (same file name).

    Args:
        p: the design's names (``fmus.design._Plant``).
        kind: None (the plant), ``"nstsmc"``, ``"smc"`` or ``"lqr"``.
        pythonfmu: the pythonfmu twin, built from the same declarations.
        dest: the folder of the native FMU.
        platforms: platforms besides the host's to cross-compile for (keys of :data:`PLATFORMS`).

    Raises:
        NativeBuildError: a compiler failed.
    """
    md = fmpy.read_model_description(str(pythonfmu))
    identifier = md.coSimulation.modelIdentifier
    with zipfile.ZipFile(pythonfmu) as z:
        xml = z.read("modelDescription.xml")
    files = _runtime_files()
    draft = model_source(p, kind, md.modelVariables, "", identifier)
    digest = hashlib.sha256(draft.encode() + b"".join(files[n] for n in sorted(files)) + xml).hexdigest()
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"nstsmc-cosim:native:{identifier}:{digest}")) + "}"
    files["model.c"] = model_source(p, kind, md.modelVariables, guid, identifier).encode()
    return _package(identifier, files, _model_description(xml, guid), dest / pythonfmu.name, platforms)


def build_model(folder: Path, dest: Path, platforms: Sequence[str] = ()) -> Path:
    """Build a native FMU from a hand-written ``model.c`` (its own ``const ns_model``) and its model description.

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
    files = _runtime_files()
    files["model.c"] = (folder / "model.c").read_bytes()
    if f'"{guid}"'.encode() not in files["model.c"]:
        raise NativeBuildError(f"{folder / 'model.c'}: expected the GUID {guid} of its modelDescription.xml")
    return _package(identifier, files, _model_description(xml, guid), dest / f"{identifier}.fmu", platforms)


def _runtime_files() -> dict[str, bytes]:
    """What every native FMU carries besides its model.c: the runtime and the FMI 2 headers, by name."""
    files = {name: (RUNTIME / name).read_bytes() for name in _RUNTIME_FILES}
    return files | {name: (HEADERS / name).read_bytes() for name in _FMI2_HEADERS}


def _package(identifier: str, files: dict[str, bytes], xml: bytes, target: Path, platforms: Sequence[str]) -> Path:
    """Compile ``files`` (the sources, by name) for the host and ``platforms`` and zip the FMU at ``target``."""
    wanted = [host_platform(), *(x for x in platforms if x != host_platform())]
    binaries: dict[str, bytes] = {}
    with tempfile.TemporaryDirectory(prefix="nstsmc-native-") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for name, data in files.items():
            (src / name).write_bytes(data)
        for name in wanted:
            suffix = PLATFORMS[name][1]
            out = compile_binary(src, Path(tmp) / f"{identifier}-{name}{suffix}", name)
            binaries[f"binaries/{name}/{identifier}{suffix}"] = out.read_bytes()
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
