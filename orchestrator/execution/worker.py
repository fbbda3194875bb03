"""Worker processes: where the runs of a sweep execute, and how they are supervised.

A worker process is a plain ``python`` child (:func:`serve`) that builds one
:class:`~orchestrator.engine.simulator.Simulator` per system the first time it needs it and reuses it,
reset per run, for every later run. Its parent (the sweep, or a Dask worker) drives it over
two pipes and waits for each run with the per-run time limit: a child that exceeds it is
killed, and one that dies (say, an FMU that crashes the process) shows as the end of its
pipe. Either way that run becomes a failed :class:`Outcome` with the reason, and a fresh
child takes the next run, so no other run is affected.

Why not ``concurrent.futures.ProcessPoolExecutor``: it cannot time out one task, and a
dying worker breaks the whole pool without saying which task killed it.

Pipe protocol, each message an 8-byte length and a pickle: the parent sends a
:class:`WorkerInit`, then per run a :class:`Task`; the child answers ``("started", run)``
(the time limit counts from here) and ``("done", Outcome)``. This module imports only the
engine and the system layer (never pandas, pyarrow, Dask, the FMU builder or pythonfmu:
tests/test_layers.py), so a child starts in a fraction of a second.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import queue
import select
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..engine.result import SimulationError
from ..engine.simulator import Simulator
from ..errors import OrchestratorError
from ..results.outcome import Outcome
from ..system.check import models_of
from ..system.model import StartValue, System
from ..system.serial import system_data, system_from_data

if TYPE_CHECKING:
    from ..plan.sweep import SweepPlan

__all__ = ["Task", "WorkerInit", "ChildPool", "serve"]

_HEADER = struct.Struct(">Q")
_START_ATTEMPTS = 2  # a child that dies before it takes a run is replaced once, not blamed on the run
_OUTPUT_TAIL = 600  # characters of a dead child's output quoted in the failure reason
_EXIT_WAIT = 1.0  # [s] a child given the end of its input has this long to exit before it is killed
_CHILD = "import sys; from orchestrator.execution.worker import serve; serve(int(sys.argv[1]), int(sys.argv[2]))"


@dataclass(frozen=True)
class Task:
    """One run as sent to a worker process: its id, its system's label, its start values."""

    run: int
    system: str
    overrides: dict[str, StartValue]


@dataclass(frozen=True)
class WorkerInit:
    """What a worker process needs: the systems as plain data and where their FMU files are.

    The parent checked every system against its FMUs (:func:`orchestrator.plan.sweep.prepare`),
    so the child rebuilds them and trusts that check (:meth:`simulator`).

    Attributes:
        systems: label -> :func:`orchestrator.system.serial.system_data` of the system.
        fmus: sha256 -> path of the FMU file on this machine.
        record: what every run records.
    """

    systems: dict[str, dict[str, Any]]
    fmus: dict[str, str]
    record: tuple[str, ...]

    @classmethod
    def of_plan(cls, plan: SweepPlan) -> WorkerInit:
        """What a worker process needs to run ``plan``'s runs on this machine."""
        return cls({label: system_data(system, plan.fmus) for label, system in plan.systems.items()},
                   {sha: str(path.resolve()) for path, sha in plan.fmus.items()}, plan.record)

    def system(self, label: str) -> System:
        """Rebuild the system ``label`` with this machine's FMU paths."""
        return system_from_data(self.systems[label], self.fmus, label)

    def simulator(self, label: str) -> Simulator:
        """A Simulator of the system ``label``, trusting the parent's check of it."""
        system = self.system(label)
        return Simulator(system, self.record, models=models_of(system))


# -- inside the worker process -------------------------------------------------------------

def _write(fd: int, message: object) -> None:
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(_HEADER.pack(len(data)) + data)
    while view:
        view = view[os.write(fd, view):]


def _read_exact(fd: int, n: int) -> bytes | None:
    chunks, left = [], n
    while left:
        chunk = os.read(fd, min(left, 1 << 20))
        if not chunk:
            return None
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def _read(fd: int) -> Any:
    """The next message, or None at the end of the pipe (also for a message cut short)."""
    header = _read_exact(fd, _HEADER.size)
    if header is None:
        return None
    data = _read_exact(fd, _HEADER.unpack(header)[0])
    return None if data is None else pickle.loads(data)


def _execute(simulators: dict[str, Simulator | str], init: WorkerInit, task: Task) -> Outcome:
    simulator = simulators.get(task.system)
    if simulator is None:
        try:
            simulator = init.simulator(task.system)
        except OrchestratorError as exc:  # every run of this system would fail alike: say so once, reuse
            simulator = f"the system could not be instantiated: {exc}"
        simulators[task.system] = simulator
    if isinstance(simulator, str):
        return Outcome(task.run, False, simulator)
    start = time.perf_counter()
    try:
        result = simulator.run_planned(task.overrides)
        return Outcome(task.run, True, "", time.perf_counter() - start, result.time, dict(result.signals))
    except SimulationError as exc:
        partial = exc.result
        return Outcome(task.run, False, str(exc), time.perf_counter() - start, partial.time, dict(partial.signals))
    except Exception as exc:  # recorded like any failure: one run must not end the sweep
        return Outcome(task.run, False, f"{type(exc).__name__}: {exc}", time.perf_counter() - start)


def _orphan_watch(parent: int) -> None:
    # A child whose parent died must not linger, least of all one stuck in a hanging FMU.
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(1)


def serve(read_fd: int, write_fd: int) -> None:
    """Main loop of a worker process: read tasks from ``read_fd``, answer on ``write_fd``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    threading.Thread(target=_orphan_watch, args=(os.getppid(),), daemon=True).start()
    init: WorkerInit = _read(read_fd)
    simulators: dict[str, Simulator | str] = {}
    try:
        while (task := _read(read_fd)) is not None:
            _write(write_fd, ("started", task.run))
            _write(write_fd, ("done", _execute(simulators, init, task)))
    except BrokenPipeError:
        pass
    finally:
        for simulator in simulators.values():
            if isinstance(simulator, Simulator):
                simulator.close()


# -- in the parent -------------------------------------------------------------------------

class _Lost(Exception):
    """The child died or was killed; ``started`` says whether it had taken the run."""

    def __init__(self, reason: str, started: bool) -> None:
        super().__init__(reason)
        self.reason = reason
        self.started = started


class _Child:
    """One worker process and its two pipes; used by one thread at a time."""

    def __init__(self, init: WorkerInit) -> None:
        to_child, self._in = os.pipe()
        self._out, from_child = os.pipe()
        self._log = tempfile.TemporaryFile()
        self._closed = False
        try:
            self._process = subprocess.Popen(
                [sys.executable, "-c", _CHILD, str(to_child), str(from_child)], pass_fds=(to_child, from_child),
                stdin=subprocess.DEVNULL, stdout=self._log, stderr=self._log)
        except BaseException:
            for fd in (self._in, self._out):
                os.close(fd)
            self._log.close()
            raise
        finally:
            os.close(to_child)
            os.close(from_child)
        try:
            self._send(init, started=False)
        except _Lost:
            self.close()
            raise

    def _send(self, message: object, started: bool) -> None:
        try:
            _write(self._in, message)
        except OSError:  # BrokenPipeError: the child is gone
            raise _Lost(self._death(), started) from None

    def _receive(self, timeout: float | None, started: bool) -> Any:
        ready, _, _ = select.select([self._out], [], [], timeout)
        if not ready:
            self.kill()
            raise _Lost(f"exceeded the time limit of {timeout:g} s per run; the worker process was killed", started)
        message = _read(self._out)
        if message is None:
            raise _Lost(self._death(), started)
        return message

    def execute(self, task: Task, timeout: float | None) -> Outcome:
        """Run ``task``; raise _Lost if the child dies or exceeds ``timeout`` seconds."""
        self._send(task, started=False)
        self._receive(None, started=False)
        return self._receive(timeout, started=True)[1]

    def _death(self) -> str:
        try:
            code = self._process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.kill()
            code = self._process.wait()
        try:
            how = f"killed by signal {signal.Signals(-code).name}" if code < 0 else f"exited with status {code}"
        except ValueError:
            how = f"killed by signal {-code}"
        self._log.seek(0)
        tail = " ".join(self._log.read().decode(errors="replace").split())[-_OUTPUT_TAIL:]
        return f"the worker process died ({how})" + (f"; its last output: {tail}" if tail else "")

    def kill(self) -> None:
        """Kill the process (if alive) and reap it; safe from any thread."""
        with contextlib.suppress(ProcessLookupError):
            self._process.kill()
        self._process.wait()

    def end_input(self) -> None:
        """Close the child's input: it finishes its run, if any, and exits."""
        if self._in >= 0:
            os.close(self._in)
            self._in = -1

    def close(self) -> None:
        """End the child's input, kill it if it has not exited within a second, close the pipes."""
        if self._closed:
            return
        self._closed = True
        self.end_input()
        try:
            self._process.wait(timeout=_EXIT_WAIT)
        except subprocess.TimeoutExpired:
            self.kill()
        os.close(self._out)
        self._log.close()


class ChildPool:
    """Worker processes shared by threads: each call takes an idle child or starts one.

    Args:
        init: what every child needs.
        timeout: time limit of one run in seconds, or None.
    """

    def __init__(self, init: WorkerInit, timeout: float | None) -> None:
        self._init = init
        self._timeout = timeout
        self._idle: queue.SimpleQueue[_Child] = queue.SimpleQueue()
        self._busy: set[_Child] = set()
        self._lock = threading.Lock()
        self._closed = False

    def _take(self) -> _Child:
        try:
            child = self._idle.get_nowait()
        except queue.Empty:
            child = _Child(self._init)
        with self._lock:
            if self._closed:
                child.close()
                raise _Lost("the sweep is stopping", started=False)
            self._busy.add(child)
        return child

    def _give_back(self, child: _Child, alive: bool) -> None:
        with self._lock:
            self._busy.discard(child)
            keep = alive and not self._closed
        if keep:
            self._idle.put(child)
        else:
            child.close()

    def execute(self, task: Task) -> Outcome:
        """Run ``task`` in a child; a death or a timeout becomes a failed Outcome with its reason."""
        reason = ""
        for _ in range(_START_ATTEMPTS):
            try:
                child = self._take()
            except _Lost as lost:
                return Outcome(task.run, False, lost.reason)
            try:
                outcome = child.execute(task, self._timeout)
            except _Lost as lost:
                self._give_back(child, alive=False)
                if lost.started:
                    return Outcome(task.run, False, lost.reason)
                reason = lost.reason
                continue
            self._give_back(child, alive=True)
            return outcome
        return Outcome(task.run, False, f"no worker process could take the run: {reason}")

    def close(self) -> None:
        """Stop every child: idle ones now, busy ones by killing them (their callers close them)."""
        with self._lock:
            self._closed = True
            busy = list(self._busy)
        for child in busy:
            child.kill()
        idle = []
        while True:
            try:
                idle.append(self._idle.get_nowait())
            except queue.Empty:
                break
        for child in idle:  # all of them exit at once: the pool closes in one child's exit time, not the sum
            child.end_input()
        for child in idle:
            child.close()
