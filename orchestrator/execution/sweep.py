"""Running a prepared sweep: the results folder, the executor, the progress display.

:func:`run_sweep` locks the results folder, skips the runs already finished there, runs
the others on the chosen executor, writes each run as it finishes, and writes the summary
once every run is finished. Progress goes to ``stream``: a tqdm bar on a terminal (runs
done, failed, remaining, rate, ETA), tqdm's widget in a Jupyter notebook (``tqdm.auto``, with
ipywidgets installed), one plain line per finished run otherwise.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import pandas as pd
from tqdm.auto import tqdm

from ..results.outcome import Outcome
from ..plan.sweep import SweepPlan
from .session import open_session, task

__all__ = ["SweepOutcome", "run_sweep"]

_REASON = 300  # characters of a failure reason shown in the progress output (the record has all of it)
_NOTEBOOK = any(base.__module__ == "tqdm.notebook" for base in tqdm.__mro__)  # tqdm.auto chose the Jupyter widget


@dataclass(frozen=True)
class SweepOutcome:
    """What a sweep session did.

    Attributes:
        out: the results folder.
        total: runs in the sweep.
        ok: finished runs that succeeded (this session and earlier ones).
        failed: finished runs that failed.
        ran: runs executed in this session.
        seconds: wall time of this session's runs.
        summary: the summary table (None if the sweep is not finished).
    """

    out: Path
    total: int
    ok: int
    failed: int
    ran: int
    seconds: float
    summary: pd.DataFrame | None


def _bar(stream: TextIO) -> bool:
    """Whether progress on ``stream`` is a bar: a terminal, or the notebook widget for the standard streams."""
    return stream.isatty() or (_NOTEBOOK and stream in (sys.stdout, sys.stderr))


class _Progress:
    """A tqdm bar on a terminal or in a notebook, one line per finished run otherwise."""

    def __init__(self, name: str, total: int, ok: int, failed: int, stream: TextIO) -> None:
        self._name, self._total, self._ok, self._failed = name, total, ok, failed
        self._stream = stream
        self._start = time.monotonic()
        self._ran = 0
        self._bar = tqdm(total=total, initial=ok + failed, unit="run", desc=name, file=stream, dynamic_ncols=True,
                         disable=not _bar(stream))
        self._bar.set_postfix(failed=failed, remaining=total - ok - failed)

    def update(self, outcome: Outcome) -> None:
        self._ran += 1
        self._ok += outcome.ok
        self._failed += not outcome.ok
        done = self._ok + self._failed
        reason = "" if outcome.ok else f": {outcome.error[:_REASON]}"
        if not self._bar.disable:
            if not outcome.ok:
                self._bar.write(f"run {outcome.run} failed{reason}", file=self._stream)
            self._bar.set_postfix(failed=self._failed, remaining=self._total - done, refresh=False)
            self._bar.update(1)
            return
        elapsed = time.monotonic() - self._start
        rate = self._ran / elapsed if elapsed > 0 else float("inf")
        eta = tqdm.format_interval((self._total - done) / rate) if rate > 0 else "?"
        print(f"{self._name}: [{done}/{self._total}] run {outcome.run} {'ok' if outcome.ok else 'failed'}{reason} | "
              f"{self._failed} failed, {self._total - done} remaining, {rate:.3g} runs/s, ETA {eta}",
              file=self._stream, flush=True)

    def close(self) -> None:
        self._bar.close()


def run_sweep(plan: SweepPlan, *, fresh: bool = False, workers: int | None = None,
              stream: TextIO | None = None) -> SweepOutcome:
    """Run every unfinished run of ``plan`` and write the results folder.

    Args:
        plan: the prepared sweep (see :func:`orchestrator.plan.sweep.prepare`).
        fresh: delete the folder's earlier results of this sweep and start over.
        workers: number of worker processes; None means the file's ``[executor] workers``,
            else every core.
        stream: where progress goes (default: stderr).

    Raises:
        ConfigError: the folder holds another sweep or is in use by one (nothing is run).
        KeyboardInterrupt: interrupted; every run finished so far is kept.
    """
    stream = sys.stderr if stream is None else stream
    with open_session(plan, plan.spec.executor, workers, fresh=fresh) as session:
        folder = session.folder
        pending = folder.pending
        # Made as the workers take them (the local executor reads lazily), not held for the whole sweep.
        tasks = (task(plan.runs[i]) for i in pending)
        counts = folder.counts()
        progress = _Progress(plan.spec.name, len(plan.runs), counts["ok"], counts["failed"], stream)
        start = time.monotonic()
        try:
            if pending:
                with session.executor(min(session.workers, len(pending))) as executor:
                    for outcome in session.record(executor, tasks):
                        progress.update(outcome)
        finally:
            progress.close()
        seconds = time.monotonic() - start
        counts = folder.counts()
        summary = folder.write_summary() if counts["missing"] == 0 else None
    return SweepOutcome(plan.out, len(plan.runs), counts["ok"], counts["failed"], len(pending), seconds, summary)
