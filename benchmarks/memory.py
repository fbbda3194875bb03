"""Memory: the peak RSS of a sweep's worker processes, and of the sweep itself, as the sweep grows.

Each sweep (2 local workers, short cart-pendulum runs, everything recorded) runs in a fresh
Python process, so the peaks are its own: ``getrusage`` gives the sweep process's peak
(RUSAGE_SELF: it streams every run to disk, so nothing should grow with the run count) and
the largest worker process's peak (RUSAGE_CHILDREN: the workers are reaped when the pool
closes). Flat means the ratio of the peaks at the largest and the smallest sweep stays
near 1.

    python benchmarks/memory.py [--quick]
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from common import options, print_table, ratio, sweep_plan
from orchestrator.execution.sweep import run_sweep

__all__ = ["measure", "main"]

_LOOP = "cart_pendulum_nstsmc"
_STOP = 0.05  # [s] per run: short runs, so that 5,000 of them take minutes, not hours
_CHILD = "import sys; sys.path.insert(0, sys.argv[1]); from memory import measure; measure(*sys.argv[2:])"


def measure(folder: str, runs: str) -> None:
    """In the child process: run the sweep of ``runs`` runs in ``folder``; print the peaks as JSON."""
    plan = sweep_plan(Path(folder), _LOOP, int(runs), _STOP)
    with open(os.devnull, "w") as progress:  # not a StringIO: kept lines would count in the peak
        outcome = run_sweep(plan, fresh=True, workers=2, stream=progress)
    # ru_maxrss is in KiB on Linux.
    print(json.dumps({"ok": outcome.ok, "seconds": outcome.seconds,
                      "sweep": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      "worker": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}))


def main(argv: Sequence[str] | None = None) -> None:
    """Run each sweep size in its own process; print the peaks and their ratios."""
    args = options(__doc__.splitlines()[0], argv, repeats=1, quick_repeats=1)
    sizes = (20, 100) if args.quick else (100, 1000, 5000)
    rows, peaks = [], {}
    with tempfile.TemporaryDirectory(prefix="sweep-memory-") as tmp:
        for runs in sizes:
            done = subprocess.run([sys.executable, "-c", _CHILD, str(Path(__file__).parent), tmp, str(runs)],
                                  capture_output=True, text=True, check=True)
            result = json.loads(done.stdout.splitlines()[-1])
            if result["ok"] != runs:
                raise RuntimeError(f"{runs} runs: only {result['ok']} succeeded")
            peaks[runs] = result
            rows.append((runs, result["worker"], result["sweep"], result["seconds"], runs / result["seconds"]))
    print_table(f"{_LOOP}: sweeps of {_STOP:g} s runs, 2 local workers",
                ("runs", "worker peak RSS [MB]", "sweep peak RSS [MB]", "seconds", "runs/s"), rows)
    small, large = peaks[sizes[0]], peaks[sizes[-1]]
    print(f"\nratio of peak RSS, {sizes[-1]} runs / {sizes[0]} runs (1.00x: flat):")
    print(f"  worker: {ratio(large['worker'], small['worker'])}, sweep: {ratio(large['sweep'], small['sweep'])}")


if __name__ == "__main__":
    main()
