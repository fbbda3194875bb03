"""The FMI price: a closed loop through its FMUs (the engine) vs the same pure functions in one Python loop.

The in-process route (:mod:`fmus.inprocess`) runs the law's ``step`` and the plant's RK4 with
the same sampled-data timing and no FMI at all, so the difference is what FMI costs: the
ctypes calls, pythonfmu's C++ layer and our adapters around the same arithmetic. Both
routes must end in the same state (checked before timing).

    python benchmarks/fmi_price.py [--quick] [--repeats N]
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from common import LOOPS, PURE, closed_loop, in_process, interleaved, options, print_table, ratio
from orchestrator.engine import Simulator

__all__ = ["main"]

_AGREE = 1e-9  # relative: the routes do the same arithmetic (tests: round-off only)


def main(argv: Sequence[str] | None = None) -> None:
    """Time both routes for each closed loop; print the table and the ratios."""
    args = options(__doc__.splitlines()[0], argv)
    stop = 1.0 if args.quick else 20.0
    summary = []
    for loop in LOOPS:
        system = closed_loop(loop, stop)
        states = PURE[system.component("controller").fmu.stem].states
        plain = in_process(system)
        with Simulator(system) as simulator:  # the default record: every output, as users run it
            through_fmus = simulator.run()
            end = np.array([through_fmus[f"plant.{s}"][-1] for s in states])
            reference = plain().states[-1]
            if not np.allclose(end, reference, rtol=_AGREE, atol=_AGREE):
                raise RuntimeError(f"{loop}: the routes disagree: FMUs end at {end}, in-process at {reference}")
            timings = interleaved({"through the FMUs (engine)": simulator.run, "in-process (no FMI)": plain},
                                  args.repeats)
        steps = system.settings.n_steps
        fmi, pure = timings["through the FMUs (engine)"].best, timings["in-process (no FMI)"].best
        print_table(f"{loop}: {stop:g} s, {steps} steps, {args.repeats} rounds",
                    ("route", "best [s]", "median [s]", "us/step", "vs in-process"),
                    [(name, t.best, t.median, t.best / steps * 1e6, ratio(t.best, pure)) for name, t in timings.items()])
        summary.append((loop, ratio(fmi, pure), (fmi - pure) / steps * 1e6))
    print("\nratio FMUs / in-process (the FMI price):")
    for loop, price, per_step in summary:
        print(f"  {loop}: {price} ({per_step:.1f} us per step)")


if __name__ == "__main__":
    main()
