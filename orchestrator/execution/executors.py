"""Executors: run a sweep's tasks in worker processes here, or on a Dask cluster.

Both drive the same worker processes (:mod:`orchestrator.execution.worker`), so a run gives the same
numbers bit for bit wherever it runs, and both apply the per-run time limit and turn a
crashed worker process into a failed run. An executor is a session: opened once, it runs
any number of batches of tasks (a sweep is one batch, a tuning one batch per generation),
keeping its worker processes, and stops them when closed.

- :class:`LocalExecutor`: one thread per worker, each driving one worker process.
- :class:`DaskExecutor`: a worker plugin carries the FMU files as bytes to every Dask worker,
  including workers that join or restart later, so no shared file system is needed; each
  Dask worker writes them to its local folder and drives its own worker processes. A Dask
  worker lost mid-run has that run rescheduled by Dask. Without an address a
  ``LocalCluster`` of thread workers is started on 127.0.0.1.
- Both stream: a task is handed out when a worker is free (local) and a finished run's
  outcome is released once taken (both), so a batch of any length holds only the runs in
  flight and the outcomes not yet taken.
- :func:`open_executor`: the one of them that ``[executor] kind`` names.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import queue
import socket
import threading
import uuid
from collections.abc import Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import dask
from dask.distributed import Client, LocalCluster, WorkerPlugin, get_worker
from dask.distributed import as_completed as dask_completed

from ..errors import ConfigError, OrchestratorError
from ..results.outcome import Outcome
from .worker import ChildPool, Task, WorkerInit

if TYPE_CHECKING:
    from ..plan.sweep import ExecutorSettings

__all__ = ["CONNECT_TIMEOUT", "LocalExecutor", "DaskExecutor", "check_reachable", "open_executor"]

CONNECT_TIMEOUT = 4.0
"""[s] to reach a Dask scheduler at an address; the checks of an unreachable one end within 10 s."""


class LocalExecutor:
    """Worker processes on this machine, one thread each; use as a context manager.

    Args:
        init: the systems and their FMU files.
        workers: number of worker processes (started when first needed).
        timeout: time limit of one run in seconds, or None.
    """

    def __init__(self, init: WorkerInit, workers: int, timeout: float | None) -> None:
        self._pool = ChildPool(init, timeout)
        self._workers = workers
        self._threads = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="orchestrate-run")
        self._closed = threading.Event()

    def map(self, tasks: Iterable[Task]) -> Iterator[Outcome]:
        """Run ``tasks``; yield their outcomes as they finish (closing early cancels the rest).

        Each thread takes the next task when its run ends, so only the runs in flight and the
        outcomes not yet taken are in memory, however long the batch.
        """
        todo = iter(tasks)
        lock = threading.Lock()
        stop = threading.Event()
        done: queue.SimpleQueue[Outcome | None] = queue.SimpleQueue()  # None: a thread found no task left

        def drive() -> None:
            try:
                while not (stop.is_set() or self._closed.is_set()):
                    with lock:
                        task = next(todo, None)
                    if task is None:
                        return
                    done.put(self._pool.execute(task))
            finally:
                done.put(None)

        drivers = [self._threads.submit(drive) for _ in range(self._workers)]
        running = len(drivers)
        try:
            while running:
                outcome = done.get()
                if outcome is None:
                    running -= 1
                else:
                    yield outcome
        finally:
            stop.set()
        for driver in drivers:
            driver.result()  # a thread's own error (ChildPool.execute turns a run's into an Outcome)

    def close(self) -> None:
        """Stop every worker process (a run in flight is killed)."""
        self._closed.set()
        self._pool.close()
        self._threads.shutdown(wait=True)

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


class _FmuFiles(WorkerPlugin):
    """Writes the FMU bytes on each Dask worker and keeps that worker's worker processes."""

    def __init__(self, name: str, init: WorkerInit, files: dict[str, bytes], timeout: float | None) -> None:
        self.name = name
        self._init = init
        self._files = files
        self._timeout = timeout
        self.pool: ChildPool | None = None

    def setup(self, worker: Any) -> None:
        """Write the FMUs into the worker's local folder, named by their sha256."""
        folder = Path(worker.local_directory) / "orchestrator-fmus"
        folder.mkdir(parents=True, exist_ok=True)
        paths = {}
        for sha, data in self._files.items():
            if hashlib.sha256(data).hexdigest() != sha:
                raise OrchestratorError(f"the FMU with sha256 {sha} arrived corrupted; expected that sha256")
            path = folder / f"{sha}.fmu"
            if not path.is_file():
                partial = folder / f".{sha}.{os.getpid()}"
                partial.write_bytes(data)
                os.replace(partial, path)
            paths[sha] = str(path)
        self.pool = ChildPool(replace(self._init, fmus=paths), self._timeout)

    def teardown(self, worker: Any) -> None:
        """Stop the worker processes."""
        if self.pool is not None:
            self.pool.close()


def _dask_execute(plugin: str, task: Task) -> Outcome:
    return get_worker().plugins[plugin].pool.execute(task)


class DaskExecutor:
    """A Dask cluster (at ``address``, else a LocalCluster on 127.0.0.1); use as a context manager.

    The workers need this package installed, not the FMU files. A run that takes down
    several Dask workers (Dask gives up on it) comes back as a failed Outcome naming the
    Dask error.

    Args:
        init: the systems; its ``fmus`` are paths on this machine, sent as bytes.
        workers: number of workers of the LocalCluster (ignored with ``address``).
        timeout: time limit of one run in seconds, or None.
        address: scheduler address of an existing cluster.
    """

    def __init__(self, init: WorkerInit, workers: int, timeout: float | None, address: str | None = None) -> None:
        files = {sha: Path(path).read_bytes() for sha, path in init.fmus.items()}
        self._plugin = _FmuFiles(f"orchestrator-{uuid.uuid4().hex}", replace(init, fmus={}), files, timeout)
        self._batches = 0
        with contextlib.ExitStack() as stack:
            if address is None:
                # Thread workers: each already drives its own worker process, which is where the runs
                # execute and crash; a process per Dask worker would be a second layer to start and feed.
                # Their profiler would sample threads that only wait on a pipe, on the cores the runs need.
                with dask.config.set({"distributed.worker.profile.enabled": False}):
                    cluster = stack.enter_context(LocalCluster(
                        n_workers=workers, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
                        dashboard_address=None, silence_logs=logging.ERROR))
                self._client = stack.enter_context(Client(cluster))
            else:
                self._client = stack.enter_context(Client(address, timeout=CONNECT_TIMEOUT))
            self._client.register_plugin(self._plugin, name=self._plugin.name)
            stack.callback(self._client.unregister_worker_plugin, self._plugin.name)
            self._stack = stack.pop_all()

    def map(self, tasks: Iterable[Task]) -> Iterator[Outcome]:
        """Run ``tasks``; yield their outcomes as they finish (closing early cancels the rest)."""
        self._batches += 1
        name = self._plugin.name
        pending = {self._client.submit(_dask_execute, name, task, key=f"{name}-{self._batches}-run-{task.run}",
                                       pure=False): task.run for task in tasks}
        try:
            for future in dask_completed(pending):
                # Released once yielded: Dask then frees the run's arrays on its worker.
                run = pending.pop(future)
                try:
                    outcome = future.result()
                except Exception as exc:  # e.g. KilledWorker: Dask gave up on the run
                    outcome = Outcome(run, False, f"dask: {type(exc).__name__}: {exc}")
                future.release()
                yield outcome
        finally:
            self._client.cancel(list(pending))

    def close(self) -> None:
        """Unregister the plugin (stopping its worker processes) and the cluster started here."""
        self._stack.close()

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


def check_reachable(settings: ExecutorSettings) -> None:
    """Refuse a Dask ``address`` where no scheduler answers, within :data:`CONNECT_TIMEOUT` seconds twice at most.

    Called before the results folder is made, so that an unreachable cluster writes nothing.

    Raises:
        ConfigError: the host does not resolve, nothing listens there, or what listens is no
            Dask scheduler; the message names the address and what was tried.
    """
    address = settings.address
    if settings.kind != "dask" or address is None:
        return
    host, _, port = address.rpartition("://")[2].rpartition(":")
    host = host.strip("[]")
    expected = "expected a running Dask scheduler there (dask scheduler --port PORT), or no address for a local cluster"
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT).close()
    except OSError as exc:
        reason = "timed out" if isinstance(exc, TimeoutError) else exc.strerror or str(exc)
        raise ConfigError(f"[executor] address {address!r}: no Dask scheduler reachable (tried a TCP connection to "
                          f"{host} port {port} for up to {CONNECT_TIMEOUT:g} s: {reason}); {expected}") from None
    try:
        Client(address, timeout=CONNECT_TIMEOUT).close()
    except Exception as exc:  # OSError, or the handshake's own error from whatever listens there
        raise ConfigError(f"[executor] address {address!r}: {host} port {port} accepts connections, but no Dask "
                          f"scheduler answered within {CONNECT_TIMEOUT:g} s ({type(exc).__name__}: {exc}); "
                          f"{expected}") from None


def open_executor(settings: ExecutorSettings, init: WorkerInit, workers: int) -> LocalExecutor | DaskExecutor:
    """The executor that ``settings.kind`` names, with ``workers`` workers (a context manager)."""
    if settings.kind == "dask":
        return DaskExecutor(init, workers, settings.timeout, settings.address)
    return LocalExecutor(init, workers, settings.timeout)
