"""Designer cost: the generated cart-pendulum law and plant against the hand-written ones, per call.

The cart-pendulum description (controllers/design/examples/cart_pendulum.toml) is derived and
its modules generated into a temporary folder; then the hand-written NSTSMC and the generated
one run by the runtime (controllers/regular_form.py), both RBF off, and both plant functions each run over
the same states of one closed-loop run (regulation from (0.5 m, 0.3 rad), 1 ms step), in
interleaved rounds of CPU time (benchmarks/common.py). The generated plant carries the
friction terms the hand-written one also has; the generated law carries them too (W in E, and in d).

    python benchmarks/designer_cost.py [--quick] [--repeats N]
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

from common import interleaved, options, print_table, ratio
from controllers import regular_form
from controllers.cart_pendulum.params import cart_pendulum_law
from controllers.design import derive, import_generated, load, write_modules
from fmus.inprocess import simulate_closed_loop
from fmus.cart_pendulum.physics import CartPendulumParams, dynamics

__all__ = ["main"]

EXAMPLE = Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples" / "cart_pendulum.toml"


def main(argv: Sequence[str] | None = None) -> None:
    """Time the four variants and print the table and the ratios."""
    args = options(__doc__.splitlines()[0], argv)
    n_steps = 500 if args.quick else 5000
    plant = load(EXAMPLE)
    with tempfile.TemporaryDirectory() as out:
        plant_path, law_path = write_modules(derive(plant), out)
        gen_plant, laws = import_generated(plant_path), import_generated(law_path)
    hand = cart_pendulum_law("nstsmc", rbf_on=False)
    g = plant.gains
    generated = regular_form.nstsmc(laws, regular_form.model(laws), plant.reference, g.manifold, g.attractor,
                                    g.reaching)
    run = simulate_closed_loop(hand.step, lambda o: o.F, dynamics, CartPendulumParams(), plant.initial,
                               step_size=1e-3, n_steps=n_steps, max_substep=1e-3)
    samples = list(zip(run.time[:-1].tolist(), [tuple(s) for s in run.states[:-1].tolist()], run.inputs.tolist()))
    hand_params, gen_params = CartPendulumParams(), regular_form.parameter_type("Params", laws.PARAMETERS)()
    variants = {
        "hand-written law": lambda: [hand.step(t, s, 1e-3) for t, s, _ in samples],
        "generated law": lambda: [generated.step(t, s, 1e-3) for t, s, _ in samples],
        "hand-written plant": lambda: [dynamics(t, s, u, hand_params) for t, s, u in samples],
        "generated plant": lambda: [gen_plant.dynamics(t, s, u, gen_params) for t, s, u in samples],
    }
    timings = interleaved(variants, args.repeats)
    per_call = {name: t.best / len(samples) * 1e6 for name, t in timings.items()}
    print_table(f"Per call over {len(samples)} states, best of {args.repeats} rounds [us of CPU time]",
                ["variant", "best", "median"],
                [(name, per_call[name], timings[name].median / len(samples) * 1e6) for name in variants])
    print()
    print(f"ratio generated / hand-written law: {ratio(per_call['generated law'], per_call['hand-written law'])}")
    print(f"ratio generated / hand-written plant: {ratio(per_call['generated plant'], per_call['hand-written plant'])}")


if __name__ == "__main__":
    main()
