"""The executors as a sweep drives them: outcomes stream (none is kept once taken), and closing stops every worker.

The sweep-level behaviour (identical results local and on Dask, crashes, kills, resume) is
in ``test_sweep_run.py``; this file holds what a long sweep relies on underneath it.
"""

from __future__ import annotations

import contextlib
import gc
import time
import weakref
from pathlib import Path

import numpy as np
import psutil
import pytest

from orchestrator.execution.executors import open_executor
from orchestrator.plan.sweep import SweepPlan, parse_sweep, prepare
from orchestrator.results.outcome import Outcome
from orchestrator.execution.worker import Task, WorkerInit

RUNS = 6
POLL = 0.01  # [s] between looks at the Dask workers' memory
PATIENCE = 30.0  # [s] before a test gives up waiting for it
STOP_TIME = 0.2  # [s] per run: the runs' length is not what is tested


def plan(folder: Path, kind: str, **executor: str) -> SweepPlan:
    """A cart-pendulum sweep of RUNS runs over the initial angle, on executor ``kind``."""
    spec = parse_sweep({"name": f"streaming-{kind}", "system": "cart_pendulum_nstsmc",
                        "simulation": {"stop_time": STOP_TIME},
                        "sweep": {"axes": {"plant.theta0": {"values": np.linspace(0.05, 0.3, RUNS).tolist()}}},
                        "executor": {"kind": kind, **executor}}, folder / f"{kind}.toml")
    return prepare(spec, folder / kind)


def tasks(sweep: SweepPlan) -> list[Task]:
    return [Task(run.id, run.system, dict(run.overrides)) for run in sweep.runs]


def worker_processes() -> set[int]:
    """Pids of this process's live descendants that run ``orchestrator.execution.worker``."""
    pids = set()
    for child in psutil.Process().children(recursive=True):
        try:
            if child.status() != psutil.STATUS_ZOMBIE and "orchestrator.execution.worker" in " ".join(child.cmdline()):
                pids.add(child.pid)
        except psutil.NoSuchProcess:
            pass
    return pids


def test_an_outcome_taken_from_the_local_executor_is_not_kept_by_it(tmp_path: Path) -> None:
    # A sweep writes each outcome to disk and drops it; the executor must not keep the arrays alive until the batch
    # ends, or a sweep's memory grows with its run count.
    sweep = plan(tmp_path, "local")
    taken: list[weakref.ref[Outcome]] = []
    with open_executor(sweep.spec.executor, WorkerInit.of_plan(sweep), 2) as executor:
        for outcome in executor.map(tasks(sweep)):
            assert outcome.ok, outcome.error
            assert outcome.time[-1] == pytest.approx(STOP_TIME)  # it carries the whole run's arrays
            taken.append(weakref.ref(outcome))
            del outcome
            gc.collect()
            kept = [ref for ref in taken[:-1] if ref() is not None]
            assert not kept, f"{len(kept)} earlier outcomes still referenced after being taken"
    assert len(taken) == RUNS


def test_a_dask_worker_frees_each_outcome_once_taken(tmp_path: Path) -> None:
    # On Dask the arrays live in the workers' memory until the client releases the run's future.
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        sweep = plan(tmp_path, "dask", address=cluster.scheduler_address)
        with open_executor(sweep.spec.executor, WorkerInit.of_plan(sweep), 2) as executor, \
                contextlib.closing(executor.map(tasks(sweep))) as batch:
            taken = [next(batch) for _ in range(RUNS)]  # every run taken, the batch not yet ended
            assert all(outcome.ok for outcome in taken)
            deadline = time.monotonic() + PATIENCE  # the release travels client -> scheduler -> worker
            while (held := sum(client.run(lambda dask_worker: len(dask_worker.data)).values())) and \
                    time.monotonic() < deadline:
                time.sleep(POLL)
            assert held == 0, f"the Dask workers still hold {held} of {RUNS} taken outcomes"


def test_closing_the_local_executor_stops_every_worker_process(tmp_path: Path) -> None:
    sweep = plan(tmp_path, "local")
    before = worker_processes()
    with open_executor(sweep.spec.executor, WorkerInit.of_plan(sweep), 2) as executor:
        assert sum(outcome.ok for outcome in executor.map(tasks(sweep))) == RUNS
        started = worker_processes() - before
        assert len(started) == 2, f"expected 2 worker processes for 2 workers, found {len(started)}"
    assert not worker_processes() & started, "worker processes still alive after the executor closed"


def test_a_batch_closed_early_leaves_the_executor_usable(tmp_path: Path) -> None:
    # Closing a batch early cancels its rest (map's contract); the executor, kept open, still runs every later task.
    sweep = plan(tmp_path, "local")
    with open_executor(sweep.spec.executor, WorkerInit.of_plan(sweep), 2) as executor:
        batch = executor.map(tasks(sweep))
        next(batch)
        batch.close()
        again = sorted(outcome.run for outcome in executor.map(tasks(sweep)) if outcome.ok)
    assert again == [run.id for run in sweep.runs]
