"""Reference shaping's cost: building the shaped y* once, and one y* sample, against the closed-form y*.

With ``ref_target`` = 0 the cart-pendulum controllers solve the rod's zero dynamics when the
law is built (controllers/shaping.py) and sum a Fourier series of -psi(theta*) at every sample;
with ``ref_target`` = 1 a sample is the closed-form jet alone. Both are timed over the same
samples of a 15 s run at 1 ms (every ``stride``-th one with --quick), for the 0.3 m, 5 s sine and
the 1 m, 3 s smooth step of tests/test_cart_pendulum_tracking.py; building is timed on its own.

    python benchmarks/shaping_cost.py [--quick] [--repeats N]
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from common import interleaved, options, print_table, ratio
from controllers import Reference, Shape
from controllers.cart_pendulum import CartPendulumModel
from controllers.shaping import shape_reference

__all__ = ["REFERENCES", "main"]

REFERENCES = {
    "sine 0.3 m, 5 s": Reference(0.0, Shape.SINE, 0.3, 5.0),
    "smooth step 1 m in 3 s": Reference(0.0, Shape.SMOOTH_STEP, 1.0, 3.0, start=1.0),
}
STOP, STEP = 15.0, 1e-3  # [s] the run the samples come from


def main(argv: Sequence[str] | None = None) -> None:
    args = options(__doc__.splitlines()[0], argv)
    times = np.arange(0.0, STOP, STEP)[:: 50 if args.quick else 1].tolist()
    dynamics = CartPendulumModel().zero_dynamics()
    rows, ratios = [], []
    for name, reference in REFERENCES.items():
        shaped = shape_reference(reference, dynamics)
        build = interleaved({"build": lambda reference=reference: shape_reference(reference, dynamics)}, args.repeats)
        sample = interleaved({
            "closed form": lambda reference=reference: [reference.derivatives(t) for t in times],
            "shaped": lambda shaped=shaped: [shaped.derivatives(t) for t in times],
        }, args.repeats)
        per_sample = {k: v.best / len(times) * 1e6 for k, v in sample.items()}
        rows.append((name, shaped.points, build["build"].best * 1e3, per_sample["closed form"], per_sample["shaped"]))
        ratios.append((name, ratio(per_sample["shaped"], per_sample["closed form"])))
    print_table("reference shaping (CPU time, best of the rounds)",
                ["reference", "points", "build [ms]", "closed-form sample [us]", "shaped sample [us]"], rows)
    for name, value in ratios:
        print(f"ratio shaped / closed-form sample, {name}: {value}")


if __name__ == "__main__":
    main()
