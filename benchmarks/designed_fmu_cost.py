"""Designed FMUs' cost: the cart-pendulum FMUs `orchestrate design` builds against the hand-written ones.

The cart-pendulum description (controllers/design/examples/cart_pendulum.toml) is designed
into a temporary folder (fmus.design.design, no check run); then four closed loops run through
the engine (Gauss-Seidel (controller, plant), 1 ms step, regulation from (0.5 m, 0.3 rad)),
each plant FMU with each NSTSMC FMU, both at their default, the RBF estimator on. Swapping one FMU at a time gives the ratio of one FMU's do_step: the plant's
from the loops with the hand-written controller, the law's from those with the hand-written
plant. Interleaved rounds of CPU time (benchmarks/common.py); per communication step.

    python benchmarks/designed_fmu_cost.py [--quick] [--repeats N]
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

from common import interleaved, options, print_table, ratio
from fmus.build import ensure_built
from fmus.design import design
from orchestrator.engine.simulator import Simulator
from orchestrator.system.loader import load_system

__all__ = ["main"]

EXAMPLE = Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples" / "cart_pendulum.toml"
SYSTEM = '''[simulation]
stop_time = {stop}
step_size = 1e-3
output_interval = 1e-2
coupling = "gauss-seidel"
order = ["controller", "plant"]

[components.plant]
fmu = "{plant}"

[components.plant.start]
x0 = 0.5
theta0 = 0.3

[components.controller]
fmu = "{controller}"
''' + "".join(f'\n[[connections]]\nfrom = "plant.{s}"\nto = "controller.{s}"\n' for s in ("x", "v", "theta", "omega")) + '''
[[connections]]
from = "controller.F"
to = "plant.F"
'''


def main(argv: Sequence[str] | None = None) -> None:
    """Time the four loops and print the table and the ratios."""
    args = options(__doc__.splitlines()[0], argv)
    stop = 0.5 if args.quick else 5.0
    steps = round(stop / 1e-3)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        made = design(EXAMPLE, folder / "design")
        fmus = {"designed": {"plant": made.fmus[0], "law": made.fmus[1]},
                "hand-written": {"plant": ensure_built("CartPendulum"), "law": ensure_built("CartPendulumNSTSMC")}}
        simulators = {}
        for plant in fmus:
            for law in fmus:
                path = folder / f"{plant}-{law}.toml"
                path.write_text(SYSTEM.format(stop=stop, plant=fmus[plant]["plant"], controller=fmus[law]["law"]))
                simulators[f"{plant} plant, {law} law"] = Simulator(load_system(str(path)), ["plant.x", "controller.F"])
        finals = {name: s.run().final() for name, s in simulators.items()}
        reference = finals["hand-written plant, hand-written law"]
        for name, final in finals.items():  # the same loop: the designed FMUs are the hand-written ones' twins
            if abs(final["plant.x"] - reference["plant.x"]) > 1e-6:
                raise SystemExit(f"{name}: x(end) = {final['plant.x']!r}, expected {reference['plant.x']!r}")
        timings = interleaved({name: s.run for name, s in simulators.items()}, args.repeats)
        for simulator in simulators.values():
            simulator.close()
    per_step = {name: t.best / steps * 1e6 for name, t in timings.items()}
    print_table(f"Per communication step of {steps}, best of {args.repeats} rounds [us of CPU time]",
                ["loop", "best", "median"], [(name, per_step[name], timings[name].median / steps * 1e6)
                                             for name in timings])
    print()
    hand = per_step["hand-written plant, hand-written law"]
    print(f"ratio designed / hand-written plant FMU (loop): "
          f"{ratio(per_step['designed plant, hand-written law'], hand)}")
    print(f"ratio designed / hand-written law FMU (loop): {ratio(per_step['hand-written plant, designed law'], hand)}")
    print(f"ratio designed / hand-written both (loop): {ratio(per_step['designed plant, designed law'], hand)}")


if __name__ == "__main__":
    main()
