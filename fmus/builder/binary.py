"""What :mod:`fmus.build` changes in pythonfmu's Linux binary, each change checked against the machine code.

:func:`patched` applies them in order: the logger layout is checked (FMI 2.0), the exit-time
destructor disarmed, exitInitializationMode made to return Error for a Python exception, and,
with ``link_python``, this interpreter's libpython recorded as a dependency.
"""

from __future__ import annotations

import shutil
import struct
import subprocess
import sys
import sysconfig
from pathlib import Path

import pythonfmu
import pythonfmu3

from fmus.pythonfmu_layout import LOGGER_LAYOUT

__all__ = ["patched", "link_python"]


def patched(library: bytes, fmi_version: str, link: bool, work: Path) -> bytes:
    """``library`` (pythonfmu's or pythonfmu3's Linux binary) with every change of this module.

    Args:
        library: the binary as the package ships it.
        fmi_version: ``"2.0"`` or ``"3.0"``.
        link: record this interpreter's libpython as a dependency (:func:`link_python`).
        work: a folder for patchelf's temporary file.

    Raises:
        RuntimeError: the binary is not the one these changes were written for; ``link``
            without patchelf or a shared libpython.
    """
    if fmi_version == "2.0":
        _check_logger_layout(library)
    library = _error_from_exit_initialization(_disarm_exit_destructor(library), fmi_version)
    return link_python(library, work) if link else library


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
_FMI2_DEBUG_LOG = b"_ZN12_GLOBAL__N_110Fmi2Logger8debugLog"  # prefix of the mangled name
_FMI2_LOG = b"_ZN9pythonfmu8PyLogger3logE"


def _functions(library: bytes) -> dict[bytes, tuple[int, int]]:
    """Name -> (file offset, size) of every function in the ELF symbol table of ``library``."""
    shoff, = struct.unpack_from("<Q", library, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", library, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", library, shoff + i * shentsize) for i in range(shnum)]
    symtab = next((sh for sh in sections if sh[1] == 2), None)  # SHT_SYMTAB
    found: dict[bytes, tuple[int, int]] = {}
    if symtab is None:
        return found
    strtab = sections[symtab[6]]
    for offset in range(symtab[4], symtab[4] + symtab[5], 24):
        name_at, info, _, shndx, value, size = struct.unpack_from("<IBBHQQ", library, offset)
        if info & 0xF != 2 or not 0 < shndx < len(sections):  # STT_FUNC, defined here
            continue
        end = library.index(0, strtab[4] + name_at)
        section = sections[shndx]
        found[bytes(library[strtab[4] + name_at:end])] = (value - section[3] + section[4], size)
    return found


def _binary_mismatch(expected: str) -> RuntimeError:
    return RuntimeError(f"pythonfmu binary: expected {expected}, received another binary (pythonfmu "
                        f"{pythonfmu.__version__}, pythonfmu3 {pythonfmu3.__version__}); update fmus.build and "
                        f"fmus.pythonfmu_layout.LOGGER_LAYOUT for it")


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
    at, _ = _functions(library).get(_EXIT_DESTRUCTOR, (None, 0))
    if at is not None:
        at += len(_ENDBR64) if data[at:at + len(_ENDBR64)] == _ENDBR64 else 0
        if data[at] == _JMP:
            data[at] = _RET
            return bytes(data)
    raise _binary_mismatch(f"{_EXIT_DESTRUCTOR.decode()} as [endbr64] jmp in its symbol table")


def _error_from_exit_initialization(library: bytes, fmi_version: str) -> bytes:
    """``library`` with fmi2ExitInitializationMode (3.0: fmi3...) returning Error, not Fatal, for a Python exception.

    Its exception handlers (the ``.cold`` part) log and return 4 (Fatal) for pythonfmu's
    fatal_error, which every Python exception becomes, and 3 (Error) for other C++ exceptions:
    ``mov $4,%esi`` (the log's status) and ``mov $4,%eax`` (the result) become 3. Safe because
    every project FMU runs that callback under :func:`fmus.slave.guard`, which keeps the
    objects pythonfmu then releases alive: the host may reset or free the instance, as FMI
    allows after an error.
    """
    symbol = f"fmi{fmi_version[0]}ExitInitializationMode.cold".encode()
    at, size = _functions(library).get(symbol, (0, 0))
    data = bytearray(library)
    region = bytes(data[at:at + size])
    patches = []
    for opcode in (0xBE, 0xB8):  # mov imm32 to %esi, to %eax
        fatal, error = bytes([opcode, 4, 0, 0, 0]), bytes([opcode, 3, 0, 0, 0])
        if not size or region.count(fatal) != 1 or region.count(error) != 1:
            raise _binary_mismatch(f"{symbol.decode()} with one handler each logging and returning 4 and 3")
        patches.append(at + region.index(fatal) + 1)
    for offset in patches:
        data[offset] = 3
    return bytes(data)


def _check_logger_layout(library: bytes) -> None:
    """Refuse a pythonfmu binary whose C++ logger is not laid out as :data:`fmus.pythonfmu_layout.LOGGER_LAYOUT` says.

    The slave reads that logger's fields (:func:`fmus.fmi.errors_reach_host`); these are the
    instructions of pythonfmu 0.7 that read them: ``Fmi2Logger::debugLog`` loads the callbacks
    and the instance name, ``PyLogger::log`` tests the flag and walks the categories.
    """
    layout = LOGGER_LAYOUT
    functions = _functions(library)
    expected = {
        _FMI2_DEBUG_LOG: [bytes([0x48, 0x8B, 0x47, layout["callbacks"]]),  # mov callbacks(%rdi),%rax
                          bytes([0x48, 0x8B, 0x77, layout["instance_name"]])],  # mov name(%rdi),%rsi
        _FMI2_LOG: [bytes([0x80, 0x7F, layout["debug_logging"], 0x00]),  # cmpb $0,flag(%rdi)
                    bytes([0x48, 0x8B, 0x5F, layout["categories"]]),  # mov begin(%rdi),%rbx
                    bytes([0x4C, 0x8B, 0x7F, layout["categories"] + 8])],  # mov end(%rdi),%r15
    }
    for prefix, instructions in expected.items():
        found = [(at, size) for name, (at, size) in functions.items() if name.startswith(prefix)]
        if len(found) != 1 or not all(i in library[found[0][0]:sum(found[0])] for i in instructions):
            raise _binary_mismatch(f"{prefix.decode()}... reading the logger at {layout}")


def link_python(library: bytes, work: Path) -> bytes:
    """``library`` with this interpreter's libpython recorded as a dependency, its folder as RUNPATH."""
    soname, folder = _libpython()
    path = work / "library.so"
    path.write_bytes(library)
    subprocess.run([_patchelf(), "--add-needed", soname, "--add-rpath", folder, str(path)],
                   check=True, capture_output=True)
    return path.read_bytes()
