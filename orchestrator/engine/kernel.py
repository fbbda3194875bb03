"""The compiled loop: Python plans a run once, :file:`kernel.c` takes its steps.

The plan is what the Python loops of :mod:`.simulator` unpack, as C structs: per component
in execution order its instance handle, its doStep and its set and get calls (the C
functions fmpy loaded, by address, with the value references and buffer slots of
:func:`.layout.layout`), the coupling, the output grid and the record slots. ``ck_run`` then
calls the FMUs' functions itself and writes the recorded rows into the run's numpy arrays;
it returns to Python at the end, at a failing call or a non-finite value (the Simulator
turns either into the same SimulationError as its Python loops), and after a chunk of steps
that took about :data:`_CHUNK_SECONDS`, where Python's signal handlers run (Ctrl-C).

Built once per source and compiler with the system's C compiler (``$CC``, else ``cc``,
``gcc``, ``clang``), else the ``ziglang`` package's, into a per-user cache folder keyed by a
hash of both (:func:`cache_folder`), written under a temporary name and renamed, so that
parallel workers building at once never load a half-written library. ctypes, not cffi,
loads it: the kernel takes plain structs and cffi would add a build dependency for nothing.

Why not libcosim or fmpy's container FMU as the inner loop: libcosim took 1.6x-6.5x the
Python loop's time per step here, and the container couples by Jacobi only (docs/benchmarks.md).
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import os
import shutil
import signal
import subprocess
import sys
import sysconfig
import tempfile
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import ConfigError
from ..system.model import MasterSettings
from .binding import Binding
from .layout import KIND_ORDER, Layout

__all__ = ["ENGINES", "ENGINE_VARIABLE", "Stop", "CompiledLoop", "choose", "cache_folder", "describe", "held_signals"]

ENGINES = ("auto", "python", "compiled")
"""The loop choices: the compiled loop when it builds here (auto), or one of the two."""
ENGINE_VARIABLE = "ORCHESTRATE_ENGINE"
"""The environment variable that sets the default choice (``--engine`` sets it for its workers)."""
_SOURCE = Path(__file__).with_name("kernel.c")
_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-ffp-contract=off", "-shared",
          *(() if sys.platform == "win32" else ("-fPIC",)))  # clang refuses -fPIC for Windows targets
_CHUNK_SECONDS = 0.05  # a chunk of steps between two returns to Python: Ctrl-C acts within it
_FIRST_CHUNK = 64  # steps of the first chunk; chunks double while they take less than _CHUNK_SECONDS
_MAX_CHUNK = 1 << 20


class _Op(ctypes.Structure):
    _fields_ = [("function", ctypes.c_void_p), ("vr", ctypes.POINTER(ctypes.c_uint32)),
                ("sources", ctypes.POINTER(ctypes.c_int64)), ("n", ctypes.c_int64), ("n_step", ctypes.c_int64),
                ("slot", ctypes.c_int64), ("kind", ctypes.c_int32), ("fmi3", ctypes.c_int32)]


class _Component(ctypes.Structure):
    _fields_ = [("instance", ctypes.c_void_p), ("do_step", ctypes.c_void_p),
                ("sets", ctypes.POINTER(_Op)), ("gets", ctypes.POINTER(_Op)),
                ("n_sets", ctypes.c_int32), ("n_gets", ctypes.c_int32), ("fmi3", ctypes.c_int32),
                ("padding", ctypes.c_int32)]


_Kinds = ctypes.c_void_p * 3


class _Plan(ctypes.Structure):
    _fields_ = [("t0", ctypes.c_double), ("h", ctypes.c_double), ("every", ctypes.c_int64),
                ("components", ctypes.POINTER(_Component)), ("n_components", ctypes.c_int32),
                ("jacobi", ctypes.c_int32), ("values", _Kinds), ("n_values", ctypes.c_int64 * 3),
                ("records", _Kinds), ("record_slots", _Kinds), ("n_record", ctypes.c_int64 * 3),
                ("scratch_real", ctypes.c_void_p), ("scratch_int", ctypes.c_void_p),
                ("scratch_bool", ctypes.c_void_p)]


class _Stop(ctypes.Structure):
    _fields_ = [("k", ctypes.c_int64), ("reason", ctypes.c_int32), ("component", ctypes.c_int32),
                ("op", ctypes.c_int32), ("status", ctypes.c_int32)]


_DONE, _CALL, _NONFINITE = 0, 1, 2


class Stop(NamedTuple):
    """Where the compiled loop stopped before the end: step ``k`` failed.

    Attributes:
        k: the step (from t0 + k*h) that failed.
        instance: the component whose call failed, None for a non-finite value.
        function: the FMI function that failed, None for a non-finite value.
        status: what it returned.
    """

    k: int
    instance: str | None
    function: str | None
    status: int


def _compilers() -> list[tuple[list[str], str]]:
    """The C compilers to try, in order, each as a command and a name for messages."""
    # not shared with fmus/native/build.py's: the orchestrator may not import fmus (tests/test_layers.py),
    # and the only package below both, controllers, is control math.
    found = []
    if os.environ.get("CC"):
        found.append((os.environ["CC"].split(), os.environ["CC"]))
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            found.append(([path], name))
    try:
        import ziglang  # noqa: F401  (the wheel ships a whole C toolchain)

        found.append(([sys.executable, "-m", "ziglang", "cc"], "zig cc (the ziglang package)"))
    except ImportError:
        pass
    return found


def cache_folder() -> Path:
    """The per-user folder of built kernels: ``$ORCHESTRATE_CACHE``, else the platform's cache folder.

    Not the installed package: a system-wide or read-only install cannot be written to.
    """
    if os.environ.get("ORCHESTRATE_CACHE"):
        return Path(os.environ["ORCHESTRATE_CACHE"]) / "kernel"
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "nstsmc-cosim" / "kernel"


def _suffix() -> str:
    return {"win32": ".dll", "darwin": ".dylib"}.get(sys.platform, ".so")


def _compile(command: list[str], target: Path) -> str | None:
    """Build the kernel into ``target`` (atomically); the compiler's complaint if it fails."""
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{target.stem}-", suffix=target.suffix, dir=target.parent)
    os.close(handle)
    try:
        done = subprocess.run([*command, *_FLAGS, "-o", temporary, str(_SOURCE)],
                              capture_output=True, text=True, timeout=300)
        if done.returncode:
            return (done.stderr or done.stdout).strip()[-600:] or f"exit status {done.returncode}"
        os.replace(temporary, target)  # atomic: a parallel build's library is the same file
        return None
    except (OSError, subprocess.SubprocessError) as exc:
        return str(exc)
    finally:
        if os.path.exists(temporary):
            os.remove(temporary)


class _Library(NamedTuple):
    run: ctypes._CFuncPtr | None
    built: str  # by what and where, or why it is not available


def _folders() -> list[Path]:
    """Where a kernel may be cached: the user's cache folder, else a per-user temporary folder."""
    user = os.getuid() if hasattr(os, "getuid") else os.environ.get("USERNAME", "user")
    return [cache_folder(), Path(tempfile.gettempdir()) / f"nstsmc-cosim-kernel-{user}"]


def _load(target: Path) -> ctypes._CFuncPtr:
    function = ctypes.CDLL(str(target)).ck_run  # CDLL: the GIL is released while it runs
    function.argtypes = (ctypes.POINTER(_Plan), ctypes.c_int64, ctypes.c_int64, ctypes.POINTER(_Stop))
    function.restype = ctypes.c_int
    return function


@lru_cache(maxsize=1)
def _library() -> _Library:
    """The loaded kernel, built first if no cached build exists; or why it is not available."""
    source = _SOURCE.read_bytes()
    complaints = []
    for command, name in _compilers():
        key = hashlib.sha256(b"\0".join([source, " ".join(_FLAGS).encode(), name.encode(),
                                         sysconfig.get_platform().encode()])).hexdigest()[:20]
        for folder in _folders():
            target = folder / f"ck-{key}{_suffix()}"
            try:
                complaint = None if target.exists() else _compile(command, target)
                if complaint is None:
                    return _Library(_load(target), f"built by {name}, {target}")
            except OSError as exc:  # an unwritable folder, or a library this process cannot load
                complaints.append(f"{target}: {exc}")
                continue
            complaints.append(f"{name}: {complaint}")
            break  # this compiler fails in any folder
    return _Library(None, "; ".join(complaints) or "no C compiler found (cc, gcc, clang or the ziglang package)")


def describe(engine: str | None = None) -> str:
    """One line saying which loop ``engine`` (None: the default) runs, and why (builds the kernel if needed)."""
    if choose(engine) == "compiled":
        return f"compiled loop ({_library().built})"
    return "Python loop" + ("" if _requested(engine) == "python" else f" (no compiled loop: {_library().built})")


def _requested(engine: str | None) -> str:
    requested = os.environ.get(ENGINE_VARIABLE, "auto") if engine is None else engine
    if requested not in ENGINES:
        where = f"${ENGINE_VARIABLE}" if engine is None else "engine"
        raise ConfigError(f"{where}: expected one of {', '.join(ENGINES)}, received {requested!r}")
    return requested


def choose(engine: str | None) -> str:
    """The loop that runs: ``"python"`` or ``"compiled"``, for ``engine`` (None: $ORCHESTRATE_ENGINE, else auto).

    Raises:
        ConfigError: ``engine`` is not one of :data:`ENGINES`.
        ConfigError: ``"compiled"`` was asked for and the kernel cannot be built here.
    """
    requested = _requested(engine)
    if requested == "python":
        return "python"
    library = _library()
    if library.run is None:
        if requested == "compiled":
            raise ConfigError(f"the compiled loop is not available: {library.built}; "
                                    "install a C compiler (or pip install ziglang), or use engine 'python'")
        return "python"
    return "compiled"


_HELD = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM") if hasattr(signal, name))


@contextlib.contextmanager
def held_signals() -> Iterator[list[int]]:
    """Hold SIGINT and SIGTERM while a loop runs, then deliver them to the handlers there were before.

    Raised inside a pythonfmu FMU's Python (most of a step's Python, all of it in the
    kernel), a KeyboardInterrupt would become the FMU's fatal error and the run a failed one.
    So Python's handlers only note the signals meanwhile (the list yielded), the loops stop at
    their next check (a chunk of the kernel, a step of the Python loop), and the previous
    handlers (the default SIGINT one raises KeyboardInterrupt) get them on leaving. An ignored or
    non-Python handler, or a thread that is not the main one (which cannot set handlers), is
    left as is.
    """
    caught: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield caught
        return
    previous = {number: signal.getsignal(number) for number in _HELD}
    held = [number for number, handler in previous.items() if callable(handler)]
    for number in held:
        signal.signal(number, lambda signum, _frame: caught.append(signum))
    try:
        yield caught
    finally:  # also after a failure: the interrupt is what the caller asked for
        for number in held:
            signal.signal(number, previous[number])
        for number in dict.fromkeys(caught):
            previous[number](number, sys._getframe())


def _array(ctype: type, values: Sequence[int]) -> ctypes.Array:
    return (ctype * max(1, len(values)))(*values)


class CompiledLoop:
    """The C structs of one Simulator's loop, made once; :meth:`run` takes the steps of a run.

    Args:
        bindings: the instances in execution order.
        layout: the Simulator's layout.
        values: the Simulator's value buffers by kind (the kernel reads and writes them in place).
        settings: the system's master settings.
    """

    def __init__(self, bindings: Sequence[Binding], layout: Layout, values: Mapping[str, np.ndarray],
                 settings: MasterSettings) -> None:
        self._run = _library().run
        self._settings = settings
        self._keep: list[object] = [values]  # everything the structs point into
        self._names: list[tuple[str, list[str], str]] = []  # per component: instance, op functions, doStep
        longest = 1
        components = (_Component * len(bindings))()
        for component, binding in zip(components, bindings):
            sets, set_names = self._ops(binding, "Set", [(w.kind, w.vrs, w.sources, len(w.vrs), 0, 0)
                                                          for w in layout.writes[binding.instance]])
            gets, get_names = self._ops(binding, "Get", [(r.kind, r.vrs, (), r.count, r.every, r.offset)
                                                          for r in layout.reads[binding.instance]])
            longest = max([longest, *(len(w.vrs) for w in layout.writes[binding.instance])])
            fmi3 = int(binding.version == "3.0")
            component.instance, component.do_step, component.fmi3 = binding.handle, binding.step_pointer(), fmi3
            component.sets, component.n_sets = sets, len(set_names)
            component.gets, component.n_gets = gets, len(get_names)
            self._names.append((binding.instance, set_names + get_names, binding.step_function))
        longest = max([longest, *(r.count for rs in layout.reads.values() for r in rs)])
        self._scratch = (np.zeros(longest, np.float64), np.zeros(longest, np.int32), np.zeros(longest, np.bool_))
        self._slots = [np.asarray(idx, dtype=np.int64) for _, idx in layout.records]
        plan = _Plan(t0=settings.start_time, h=settings.step_size, every=settings.output_every,
                     components=components, n_components=len(bindings), jacobi=int(settings.coupling == "jacobi"))
        for i, kind in enumerate(KIND_ORDER):
            plan.values[i] = values[kind].ctypes.data
            plan.n_values[i] = len(values[kind])
            plan.record_slots[i] = self._slots[i].ctypes.data
            plan.n_record[i] = len(self._slots[i])
        plan.scratch_real, plan.scratch_int, plan.scratch_bool = (s.ctypes.data for s in self._scratch)
        self._keep.append(components)
        self._plan = plan
        self._stop = _Stop()
        self._chunk = _FIRST_CHUNK

    def _ops(self, binding: Binding, direction: str,
             specs: list[tuple[str, Sequence[int], Sequence[int], int, int, int]]) -> tuple[ctypes.Array, list[str]]:
        ops = (_Op * max(1, len(specs)))()
        names = []
        for op, (kind, vrs, sources, n, n_step, slot) in zip(ops, specs):
            vr, source = _array(ctypes.c_uint32, vrs), _array(ctypes.c_int64, sources)
            self._keep += [vr, source]
            op.function, op.vr, op.sources = binding.pointer(direction, kind), vr, source
            op.n, op.n_step, op.slot = n, n_step, slot
            op.kind, op.fmi3 = KIND_ORDER.index(kind), int(binding.version == "3.0")
            names.append(binding.function(direction, kind))
        self._keep.append(ops)
        return ops, names

    def run(self, records: Mapping[str, np.ndarray], begin: int, end: int, interrupted: list[int]) -> Stop | None:
        """Take the steps ``begin`` .. ``end - 1``, recording grid rows into ``records``; None, or where it stopped.

        Returns to Python between chunks of about :data:`_CHUNK_SECONDS`, and stops there
        once ``interrupted`` (:func:`held_signals`) is not empty.
        """
        plan, stop, run = self._plan, self._stop, self._run
        for i, kind in enumerate(KIND_ORDER):
            plan.records[i] = records[kind].ctypes.data
        pointer_plan, pointer_stop = ctypes.byref(plan), ctypes.byref(stop)
        k = begin
        while k < end and not interrupted:
            chunk = min(self._chunk, end - k)
            started = time.perf_counter()
            reason = run(pointer_plan, k, k + chunk, pointer_stop)
            if reason != _DONE:
                if reason == _NONFINITE:
                    return Stop(stop.k, None, None, 0)
                instance, functions, step = self._names[stop.component]
                return Stop(stop.k, instance, step if stop.op < 0 else functions[stop.op], stop.status)
            k += chunk
            if time.perf_counter() - started < _CHUNK_SECONDS and self._chunk < _MAX_CHUNK:
                self._chunk *= 2
        return None
