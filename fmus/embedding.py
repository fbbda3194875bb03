"""Runs first in every FMU (:mod:`fmus.build` imports it at the top of the FMU's script).

pythonfmu's binary starts an interpreter inside the host. Two things then go wrong in hosts
that are not Python, and this module fixes or explains them before anything else is imported:

- Linux: a C/C++ host loads the FMU binary with RTLD_LOCAL, so libpython (which the build
  records as a dependency of that binary) is loaded, but its symbols stay private to the
  binary; every extension module (``math``, numpy) then fails to import with ``undefined
  symbol: Py...``. :func:`_share_libpython` reopens the loaded libpython with RTLD_GLOBAL.
  It must not import any extension module itself, hence ``_imp`` (built in) and not ctypes.
- numpy must be importable by the interpreter the host runs: if it is not, the import error
  says which interpreter that is and how to point it elsewhere.

Nothing happens in a Python host: libpython's symbols are already global there.
"""

import os
import sys

__all__: list[str] = []


def _loaded_libpythons() -> set[str]:
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as maps:
            paths = {line.split(None, 5)[5].strip() for line in maps if line.count(" ") >= 5 and "/libpython" in line}
    except OSError:  # not Linux
        return set()
    return {p for p in paths if ".so" in os.path.basename(p)}


def _share_libpython() -> None:
    import _imp
    from importlib.machinery import ModuleSpec

    flags = sys.getdlopenflags()
    sys.setdlopenflags(os.RTLD_NOW | os.RTLD_GLOBAL | os.RTLD_NOLOAD)
    try:
        for path in _loaded_libpythons():
            try:
                # dlopen(path, RTLD_GLOBAL | RTLD_NOLOAD) promotes the loaded library; looking for
                # the module init function then fails, as expected: libpython is no module.
                _imp.create_dynamic(ModuleSpec("_libpython_made_global", None, origin=path))
            except ImportError:
                pass
    finally:
        sys.setdlopenflags(flags)


def _require_numpy() -> None:
    try:
        import numpy  # noqa: F401
    except ImportError as exc:
        raise ImportError(
            f"this FMU needs numpy in the Python that runs it, expected it importable, received "
            f"{type(exc).__name__}: {exc}; the FMU runs Python {sys.version.split()[0]} from "
            f"sys.prefix {sys.prefix!r} with sys.path {sys.path!r}: install numpy there "
            f"(python -m pip install numpy), or set PYTHONPATH to a site-packages folder that has "
            f"it (and PYTHONHOME to the Python installation if the host finds the wrong one)") from exc


if sys.platform.startswith("linux"):
    _share_libpython()
_require_numpy()
