"""Every shipped design example, every controller kind, holds its plant from the file's own initial state
with the file's default gains: what a newcomer meets running ``orchestrate design EXAMPLE`` and then
``orchestrate run EXAMPLE/<plant>_<kind>.toml``.

The criterion is the design check's (``orchestrate design``: fmus.design's bands), for all three
kinds rather than the NSTSMC alone: over the last second of the description's stop_time, |y - y*|
(the LQR's error q_1 - y*: the same at the equilibrium) and |z - z*| stay inside 1 % of their scales.
The runs use the native twins of the session's designs (tests/shared_designs.py): tests/test_native.py
holds them to the pythonfmu FMUs of the same design, within 1e-9 of each signal's peak.
"""

from __future__ import annotations

import numpy as np
import pytest

import orchestrator as orc
from fmus.design import SETTLED_FOR
from orchestrator.plan.metrics import tracking_metrics

EXAMPLES = ("cart_pendulum", "gantry_crane", "tora", "inertia_wheel_pendulum", "pendubot", "acrobot")
KINDS = ("nstsmc", "smc", "lqr")
TRACKING = {"nstsmc": "controller.xi1", "smc": "controller.xi1", "lqr": "controller.error"}


@pytest.mark.parametrize("example", EXAMPLES)
def test_every_kind_holds_the_plant_from_the_files_start_with_the_defaults(designs, example):
    made = designs[example]
    band_y, band_z = made.bands
    failed = []
    for kind in KINDS:
        system = made.folder / "native" / made.systems[kind].name
        result = orc.simulate(system, {}, [TRACKING[kind], made.unactuated])  # the file's start, its stop_time
        for signal, target, band in ((TRACKING[kind], 0.0, band_y), (made.unactuated, made.z_target, band_z)):
            settling = tracking_metrics(result.time, result[signal], target, band, hold=SETTLED_FOR)["settling_time"]
            tail = result.time >= result.time[-1] - SETTLED_FOR
            if not np.isfinite(settling):
                failed.append(f"{kind}: {signal} over the last {SETTLED_FOR:g} s "
                              f"max {float(np.max(np.abs(result[signal][tail] - target))):.3g}, band {band:.3g}")
    assert not failed, failed
