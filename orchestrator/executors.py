"""Executors: run a sweep's tasks in worker processes here, or on a Dask cluster.

Both drive the same worker processes (:mod:`orchestrator.worker`), so a run gives the same
numbers bit for bit wherever it runs, and both apply the per-run time limit and turn a
crashed worker process into a failed run.

- :func:`run_local`: one thread per worker, each driving one worker process.
- :func:`run_dask`: a worker plugin carries the FMU files as bytes to every Dask worker,
  including workers that join or restart later, so no shared file system is needed; each
  Dask worker writes them to its local folder and drives its own worker processes. A Dask
  worker lost mid-run has that run rescheduled by Dask. Without an address a
  ``LocalCluster`` is started on 127.0.0.1.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import uuid
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import replace
from pathlib import Path
from typing import Any

from dask.distributed import Client, LocalCluster, WorkerPlugin, get_worker
from dask.distributed import as_completed as dask_completed

from .errors import OrchestratorError
from .worker import ChildPool, Outcome, Task, WorkerInit

__all__ = ["run_local", "run_dask"]


def run_local(init: WorkerInit, tasks: Sequence[Task], workers: int, timeout: float | None) -> Iterator[Outcome]:
    """Run ``tasks`` in ``workers`` worker processes on this machine; yield outcomes as they finish.

    Closing the generator early (an interrupted sweep) stops every worker process.
    """
    if not tasks:
        return
    pool = ChildPool(init, timeout)
    threads = ThreadPoolExecutor(max_workers=min(workers, len(tasks)), thread_name_prefix="orchestrate-run")
    futures = []
    try:
        futures = [threads.submit(pool.execute, task) for task in tasks]
        for future in as_completed(futures):
            yield future.result()
    finally:
        for future in futures:
            future.cancel()
        pool.close()
        threads.shutdown(wait=True)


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


def run_dask(init: WorkerInit, tasks: Sequence[Task], workers: int, timeout: float | None,
             address: str | None = None) -> Iterator[Outcome]:
    """Run ``tasks`` on a Dask cluster (at ``address``, else a LocalCluster on 127.0.0.1).

    The workers need this package installed, not the FMU files. A run that takes down
    several Dask workers (Dask gives up on it) comes back as a failed Outcome naming the
    Dask error.

    Args:
        init: the systems; its ``fmus`` are paths on this machine, sent as bytes.
        tasks: the runs.
        workers: number of workers of the LocalCluster (ignored with ``address``).
        timeout: time limit of one run in seconds, or None.
        address: scheduler address of an existing cluster.
    """
    if not tasks:
        return
    files = {sha: Path(path).read_bytes() for sha, path in init.fmus.items()}
    plugin = _FmuFiles(f"orchestrator-{uuid.uuid4().hex}", replace(init, fmus={}), files, timeout)
    with contextlib.ExitStack() as stack:
        if address is None:
            cluster = stack.enter_context(LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address=None, silence_logs=logging.ERROR))
            client = stack.enter_context(Client(cluster))
        else:
            client = stack.enter_context(Client(address))
        client.register_plugin(plugin, name=plugin.name)
        stack.callback(client.unregister_worker_plugin, plugin.name)
        futures = {client.submit(_dask_execute, plugin.name, task, key=f"{plugin.name}-run-{task.run}",
                                 pure=False): task for task in tasks}
        stack.callback(client.cancel, list(futures))
        for future in dask_completed(futures):
            try:
                yield future.result()
            except Exception as exc:  # e.g. KilledWorker: Dask gave up on the run
                yield Outcome(futures[future].run, False, f"dask: {type(exc).__name__}: {exc}")
