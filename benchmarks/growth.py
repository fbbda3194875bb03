"""Growth: the cost of one engine run vs stop time and vs step size; it should be linear in steps.

For each closed loop, one sweep over the stop time at h = 1 ms and one over the step size
(1, 0.5, 0.25 ms: at most the plants' 1 ms RK4 substep, so each communication step is one
RK4 step whatever h) at a fixed stop time. The fit cost = c * steps^p over both sweeps gives
the exponent p (1: linear), and the straight line cost = a + b * steps the fixed cost of a
run (reset, initialization, the result) and the cost per step.

    python benchmarks/growth.py [--quick] [--repeats N]
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from common import LOOPS, closed_loop, fit_exponent, interleaved, options, print_table, ratio
from orchestrator.engine.simulator import Simulator

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> None:
    """Run both sweeps for each closed loop; print the tables and the fitted exponents."""
    args = options(__doc__.splitlines()[0], argv, repeats=3)
    stops = (0.25, 0.5, 1.0) if args.quick else (2.5, 5.0, 10.0, 20.0)
    steps_stop = stops[len(stops) // 2]  # the stop time of the step-size sweep
    summary = []
    for loop in LOOPS:
        configs = {f"stop {stop:g} s, h 1 ms": closed_loop(loop, stop) for stop in stops}
        configs |= {f"stop {steps_stop:g} s, h {h * 1e3:g} ms": closed_loop(loop, steps_stop, step_size=h)
                    for h in (5e-4, 2.5e-4)}
        simulators = {name: Simulator(system) for name, system in configs.items()}
        try:
            timings = interleaved({name: s.run for name, s in simulators.items()}, args.repeats)
        finally:
            for simulator in simulators.values():
                simulator.close()
        steps = np.array([s.settings.n_steps for s in configs.values()], dtype=float)
        cost = np.array([t.best for t in timings.values()])
        per_step, fixed = np.polyfit(steps, cost, 1)
        print_table(f"{loop}: cost of one run, best of {args.repeats} rounds",
                    ("run", "steps", "best [s]", "median [s]", "us/step"),
                    [(name, int(n), t.best, t.median, t.best / n * 1e6)
                     for (name, t), n in zip(timings.items(), steps)])
        best = {name: t.best for name, t in timings.items()}
        longest = ratio(best[f"stop {stops[-1]:g} s, h 1 ms"], best[f"stop {stops[0]:g} s, h 1 ms"])
        finest = ratio(best[f"stop {steps_stop:g} s, h 0.25 ms"], best[f"stop {steps_stop:g} s, h 1 ms"])
        summary.append((loop, fit_exponent(steps, cost), per_step * 1e6, fixed * 1e3, longest, finest))
    print("\nfitted exponent p of cost = c * steps^p (1: linear), and cost = a + b * steps:")
    for loop, exponent, per_step, fixed, _, _ in summary:
        print(f"  {loop}: p = {exponent:.3f}, b = {per_step:.1f} us/step, a = {fixed:.1f} ms")
    print(f"ratio of costs, stop {stops[-1]:g} s / {stops[0]:g} s ({stops[-1] / stops[0]:g}x the steps) "
          f"and h 0.25 ms / 1 ms (4x the steps):")
    for loop, _, _, _, longest, finest in summary:
        print(f"  {loop}: {longest} and {finest}")


if __name__ == "__main__":
    main()
