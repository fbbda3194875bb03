"""A session: one results folder open for writing and the executor that runs its runs.

A sweep (:mod:`.sweep`) and a tuning (:mod:`.tune`) open the same session: the number of
workers settled, the Dask address checked before any folder is made, the folder locked with
the session's executor settings in its manifest; their runs go through :meth:`Session.record`,
which writes each outcome as it comes.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import asdict, replace
from typing import Any

from ..errors import ConfigError
from ..results.folder import ResultsFolder
from ..results.outcome import Outcome
from ..plan.sweep import ExecutorSettings, Run, SweepPlan
from .worker import Task, WorkerInit

__all__ = ["default_workers", "session_workers", "task", "Session", "open_session"]


def default_workers() -> int:
    """The number of cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def session_workers(settings: ExecutorSettings, workers: int | None) -> int:
    """The workers of a session: ``workers`` (``--workers``), else the file's ``[executor] workers``, else every core.

    Raises:
        ConfigError: ``workers`` < 1.
    """
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers: expected an integer >= 1, received {workers}")
    return workers or settings.workers or default_workers()


def task(run: Run) -> Task:
    """The task that sends ``run`` to a worker process."""
    return Task(run.id, run.system, dict(run.overrides))


class Session:
    """An open results folder, and how to run its runs.

    Attributes:
        folder: the locked results folder.
        workers: the session's number of worker processes.
    """

    def __init__(self, folder: ResultsFolder, settings: ExecutorSettings, workers: int, executors: Any) -> None:
        self.folder = folder
        self.workers = workers
        self._settings = settings
        self._executors = executors

    def executor(self, workers: int | None = None) -> Any:
        """An executor session (a context manager) of ``workers`` (default: the session's) worker processes."""
        init = WorkerInit.of_plan(self.folder.plan)
        return self._executors.open_executor(self._settings, init, self.workers if workers is None else workers)

    def record(self, executor: Any, tasks: Iterable[Task]) -> Iterator[Outcome]:
        """Run ``tasks`` on ``executor``; write each outcome to the folder as it comes, then yield it."""
        for outcome in executor.map(tasks):
            self.folder.add(outcome)
            yield outcome


@contextlib.contextmanager
def open_session(plan: SweepPlan, settings: ExecutorSettings, workers: int | None, *, fresh: bool,
                 manifest: Mapping[str, Any] | None = None) -> Iterator[Session]:
    """Open the session of ``plan``: settle the workers, check the executor, lock the folder.

    Args:
        plan: the prepared sweep (a tuning's base plan).
        settings: the ``[executor]`` table.
        workers: ``--workers``, or None.
        fresh: delete the folder's earlier results and start over.
        manifest: entries added to the manifest (a tuning's settings).

    Raises:
        ConfigError: ``workers`` < 1, an unreachable Dask scheduler, or a folder that holds
            another sweep or is in use (nothing is written).
    """
    workers = session_workers(settings, workers)
    from . import executors  # imports Dask: only once the plan is known to be runnable

    executors.check_reachable(settings)  # before the folder: an unreachable cluster writes nothing
    with ResultsFolder(plan, fresh, asdict(replace(settings, workers=workers)), manifest) as folder:
        yield Session(folder, settings, workers, executors)
