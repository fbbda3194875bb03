"""Sweep scaling: 1 vs 2 local workers, a Dask LocalCluster vs the local pool, and the time to first result.

One sweep of cart-pendulum NSTSMC runs (the initial angle swept), run by
:func:`orchestrator.execution.sweep.run_sweep` through its public API, each variant into a fresh
results folder, the variants interleaved over the rounds. Wall-clock time (several
processes run at once): the session's run time as ``run_sweep`` reports it (worker start-up
included), and the time from the call to the first finished run (start-up: worker
processes or the Dask cluster, the first FMU instantiation, the first run). The machine's
own ceiling comes alongside: the same runs in 1 and 2 plain processes (a Simulator each, no
sweep machinery, start-up included), since two processes on a shared 2-core machine rarely
get 2x. The worker processes' CPU seconds show why: the same runs cost more CPU time when
both cores are busy. "Cores kept busy" (the workers' CPU seconds over workers x wall
seconds, median of the rounds) is the part the sweep machinery decides, whatever the
machine's speed: how much of the cores it keeps running runs; "stolen by the host" (steal
time from /proc/stat over cores x wall seconds) is how much of the cores a virtual machine's
host gave to its other guests meanwhile. Dask's LocalCluster runs its
workers as threads of the sweep process, so its worker processes are children too. Targets
of issue 9 on 2 cores: 2 workers >= 1.8x one worker; Dask >= 0.9x the local pool.

    python benchmarks/sweep_scaling.py [--quick] [--repeats N]
"""

from __future__ import annotations

import io
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from common import options, print_table, ratio, rounds, sweep_axis, sweep_plan, sweep_values
import orchestrator.execution.executors  # noqa: F401  run_sweep imports it (and Dask) on first use: not on a variant's time
from orchestrator.execution.sweep import run_sweep

__all__ = ["main"]

_LOOP = "cart_pendulum_nstsmc"
_CORES = os.cpu_count() or 1
# What a sweep's worker process imports (the engine), not this folder's common (scipy, pandas...).
_PLAIN = ("import sys; from orchestrator.engine.simulator import Simulator; from orchestrator.system.loader import load_system; "
          "s = Simulator(load_system(sys.argv[1]).with_settings(stop_time=float(sys.argv[2]))); "
          "[s.run({sys.argv[3]: float(v)}) for v in sys.argv[4:]]")


class _FirstResult(io.StringIO):
    """A progress stream that notes when the first line (the first finished run) arrives."""

    def __init__(self) -> None:
        super().__init__()
        self.first: float | None = None

    def write(self, text: str) -> int:
        if self.first is None and text.strip():
            self.first = time.perf_counter()
        return super().write(text)


def _session(folder: Path, kind: str, workers: int, runs: int, stop: float) -> tuple[float, float]:
    """One fresh sweep session: (run_sweep's seconds, seconds from the call to the first result)."""
    plan = sweep_plan(folder, _LOOP, runs, stop, kind)
    stream = _FirstResult()
    start = time.perf_counter()
    outcome = run_sweep(plan, fresh=True, workers=workers, stream=stream)
    if outcome.ok != runs:
        raise RuntimeError(f"{kind} x {workers}: {outcome.failed} of {runs} runs failed:\n{stream.getvalue()}")
    return outcome.seconds, stream.first - start


def _plain(workers: int, runs: int, stop: float) -> float:
    """The sweep's runs split over ``workers`` plain processes: the wall seconds until the last one ends."""
    start = time.perf_counter()
    values = [str(v) for v in sweep_values(runs)]
    children = [subprocess.Popen([sys.executable, "-c", _PLAIN, _LOOP, str(stop), sweep_axis(_LOOP),
                                  *values[i::workers]]) for i in range(workers)]
    if any(child.wait() for child in children):
        raise RuntimeError("a plain process failed")
    return time.perf_counter() - start


def _steal() -> float:
    """Seconds of CPU time the hypervisor gave to other guests so far, summed over the cores (0 if unknown)."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
    except OSError:
        return 0.0
    return int(fields[8]) / os.sysconf("SC_CLK_TCK") if len(fields) > 8 else 0.0


def _children_cpu() -> float:
    """CPU seconds (user + system) of this process's reaped children so far: the worker processes."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main(argv: Sequence[str] | None = None) -> None:
    """Run the variants interleaved; print the table and the ratios."""
    args = options(__doc__.splitlines()[0], argv, repeats=3)
    runs, stop = (4, 0.2) if args.quick else (24, 10.0)
    variants = {"local, 1 worker": ("local", 1), "local, 2 workers": ("local", 2), "dask, 2 workers": ("dask", 2),
                "ceiling: 1 plain process": ("plain", 1), "ceiling: 2 plain processes": ("plain", 2)}
    seconds: dict[str, list[float]] = {name: [] for name in variants}
    first: dict[str, list[float]] = {name: [] for name in variants}
    cpu: dict[str, list[float]] = {name: [] for name in variants}
    steal: dict[str, list[float]] = {name: [] for name in variants}
    with tempfile.TemporaryDirectory(prefix="sweep-scaling-") as tmp:
        for name in rounds(list(variants), args.repeats):
            kind, workers = variants[name]
            before, stolen = _children_cpu(), _steal()
            if kind == "plain":
                seconds[name].append(_plain(workers, runs, stop))
            else:
                total, to_first = _session(Path(tmp), kind, workers, runs, stop)
                seconds[name].append(total)
                first[name].append(to_first)
            cpu[name].append(_children_cpu() - before)
            steal[name].append(_steal() - stolen)
    best = {name: min(values) for name, values in seconds.items()}
    one = best["local, 1 worker"]
    print_table(f"{_LOOP}: {runs} runs of {stop:g} s, best of {args.repeats} rounds (wall clock)",
                ("executor", "best [s]", "median [s]", "runs/s", "vs 1 worker", "first result [s]", "worker CPU [s]",
                 "cores kept busy", "stolen by the host"),
                [(name, best[name], statistics.median(seconds[name]), runs / best[name], ratio(one, best[name]),
                  min(first[name]) if first[name] else "-", min(cpu[name]),
                  f"{statistics.median(c / (variants[name][1] * w) for c, w in zip(cpu[name], seconds[name])):.1%}",
                  f"{statistics.median(t / (_CORES * w) for t, w in zip(steal[name], seconds[name])):.1%}")
                 for name in variants])
    ceiling = ratio(best["ceiling: 1 plain process"], best["ceiling: 2 plain processes"])
    print("\nratio of sweep times (speed-up):")
    print(f"  2 local workers vs 1: {ratio(one, best['local, 2 workers'])} (target >= 1.8x on 2 cores; "
          f"this machine's ceiling, 2 plain processes vs 1: {ceiling})")
    print(f"  2 local workers vs 2 plain processes: {ratio(best['ceiling: 2 plain processes'], best['local, 2 workers'])}"
          f" (1.00x: the sweep machinery costs nothing)")
    print(f"  dask vs local, 2 workers each: {ratio(best['local, 2 workers'], best['dask, 2 workers'])} "
          f"(target >= 0.9x)")
    print(f"  CPU seconds of the same runs, 2 plain processes vs 1: "
          f"{ratio(min(cpu['ceiling: 2 plain processes']), min(cpu['ceiling: 1 plain process']))} "
          f"(start-up included; above 1.00x the two cores slow each other down, which caps any 2-process speed-up at 2 / that)")


if __name__ == "__main__":
    main()
