"""Peer: the orchestrator vs fmpy's ``simulate_ssp`` on the same exported SSP archive and step.

Each closed loop is exported with ``orchestrator.system.ssp.export_ssp`` (as ``orchestrate
export-ssp`` does) and run from that archive by both. fmpy's master is a Jacobi loop that
records every connector at every step and extracts and instantiates the FMUs on every call,
so the orchestrator runs the archive the same way: Jacobi, every output recorded at every
step, a one-shot ``simulate`` (extraction and instantiation included); a reused
``Simulator`` (reset between runs, as a sweep's worker runs) is shown too. Both must end in
nearly the same state: fmpy starts every connector at 0, so the controller's first sample
differs from the built-in start (tests/test_ssp.py, SSP_FIRST_SAMPLE_ATOL).

    python benchmarks/peer_ssp.py [--quick] [--repeats N]
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssv

from common import LOOPS, PURE, closed_loop, interleaved, options, print_table, ratio
from orchestrator.engine.simulator import Simulator, simulate
from orchestrator.system.ssp import export_ssp, read_ssp

__all__ = ["main"]

_AGREE = 5e-3  # [m, rad, ...] fmpy's zero first sample vs the plant's start (tests/test_ssp.py)


def main(argv: Sequence[str] | None = None) -> None:
    """Time both masters on each exported closed loop; print the table and the ratios."""
    args = options(__doc__.splitlines()[0], argv, repeats=3)
    stop = 1.0 if args.quick else 20.0
    summary = []
    with tempfile.TemporaryDirectory(prefix="peer-ssp-") as tmp:
        for loop in LOOPS:
            built_in = closed_loop(loop, stop)
            h = built_in.settings.step_size
            archive = export_ssp(built_in, Path(tmp) / f"{loop}.ssp")
            system = read_ssp(archive).with_settings(coupling="jacobi", output_interval=h)
            parameters = read_ssv(str(archive), resource="resources/parameters.ssv")

            def fmpy_run(archive: Path = archive, h: float = h, parameters: object = parameters) -> np.ndarray:
                return simulate_ssp(str(archive), stop_time=stop, step_size=h, parameter_set=parameters)

            states = [f"plant.{s}" for s in PURE[system.component("controller").fmu.stem].states]
            theirs, ours = fmpy_run(), simulate(system)
            # fmpy's row k holds the values after the step from t_k: the orchestrator's row k + 1.
            n = len(ours.time) - 1
            gap = max(abs(theirs[s][n - 1] - ours[s][n]) for s in states)
            if not gap <= _AGREE:
                raise RuntimeError(f"{loop}: fmpy and the orchestrator end {gap:.3g} apart")
            with Simulator(system) as reused:
                timings = interleaved({"fmpy.ssp.simulate_ssp": fmpy_run,
                                       "orchestrator, simulate() per run": lambda system=system: simulate(system),
                                       "orchestrator, Simulator reused": reused.run}, args.repeats)
            steps = system.settings.n_steps
            fmpy = timings["fmpy.ssp.simulate_ssp"].best
            print_table(f"{loop} from its SSP archive: {stop:g} s, h = {h:g} s, Jacobi, every step recorded, "
                        f"best of {args.repeats} rounds",
                        ("master", "best [s]", "median [s]", "us/step", "fmpy / this"),
                        [(name, t.best, t.median, t.best / steps * 1e6, ratio(fmpy, t.best))
                         for name, t in timings.items()])
            summary.append((loop, ratio(fmpy, timings["orchestrator, simulate() per run"].best),
                            ratio(fmpy, timings["orchestrator, Simulator reused"].best)))
    print("\nratio fmpy.ssp.simulate_ssp / orchestrator (how many times faster the orchestrator is):")
    for loop, one_shot, reused in summary:
        print(f"  {loop}: {one_shot} one-shot, {reused} with a reused Simulator")


if __name__ == "__main__":
    main()
