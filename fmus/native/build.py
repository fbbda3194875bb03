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

__all__ = ["RUNTIME", "PLATFORMS", "host_platform", "build_twin", "compile_binary", "NativeBuildError"]

RUNTIME = Path(__file__).parent / "runtime"
HEADERS = Path(fmpy.__file__).parent / "c-code"
_FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
_RUNTIME_FILES = ("ns_runtime.h", "ns_core.c", "ns_fmi2.c")
_SOURCES = ("model.c", "ns_core.c", "ns_fmi2.c")

PLATFORMS = {  # FMI 2 platform folder -> (zig target, library suffix)
    "linux64": ("x86_64-linux-gnu", ".so"),
    "win64": ("x86_64-windows-gnu", ".dll"),
    "darwin64": ("x86_64-macos", ".dylib"),
}
_CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-fvisibility=hidden")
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
    files = {name: (RUNTIME / name).read_bytes() for name in _RUNTIME_FILES}
    files |= {name: (HEADERS / name).read_bytes() for name in _FMI2_HEADERS}
    draft = model_source(p, kind, md.modelVariables, "", identifier)
    digest = hashlib.sha256(draft.encode() + b"".join(files[n] for n in sorted(files)) + xml).hexdigest()
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"nstsmc-cosim:native:{identifier}:{digest}")) + "}"
    files["model.c"] = model_source(p, kind, md.modelVariables, guid, identifier).encode()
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
    dest.mkdir(parents=True, exist_ok=True)
    target = dest / pythonfmu.name
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        entries = {"modelDescription.xml": _model_description(xml, guid), **binaries,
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
