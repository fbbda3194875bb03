"""Run metrics (orchestrator.plan.metrics) against values computed by hand on synthetic signals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.errors import ConfigError
from orchestrator.plan.metrics import (
    EFFORT,
    TRACKING,
    MetricSpec,
    effort_metrics,
    metric_columns,
    score,
    tracking_metrics,
)

EXACT = 1e-15  # a handful of trapezoids on short decimals: round-off only
QUADRATURE = 1e-6  # trapezoidal rule on 20001 samples of a smooth signal over 2 pi: O(h^2) ~ 1e-8 relative


def test_tracking_metrics_of_a_decaying_signal() -> None:
    # e = y = [1, -0.5, 0.2, 0.05, 0]; |e| > 0.1 last at t = 2, so it settles at t = 3.
    values = tracking_metrics(np.array([0.0, 1.0, 2.0, 3.0, 4.0]), np.array([1.0, -0.5, 0.2, 0.05, 0.0]), 0.0, 0.1)
    expected = {
        "settling_time": 3.0,
        "overshoot": 0.5,  # past the target on the side opposite to e_0 > 0
        "iae": 0.75 + 0.35 + 0.125 + 0.025,
        "ise": 0.625 + 0.145 + 0.02125 + 0.00125,
        "itae": 0.25 + 0.45 + 0.275 + 0.075,  # (t |e|) = [0, 0.5, 0.4, 0.15, 0]
        "final_error": 0.0,
    }
    assert values == pytest.approx(expected, rel=EXACT, abs=EXACT)


def test_tracking_metrics_from_below_a_nonzero_target() -> None:
    # e = [-1, 0.2, -0.1, 0]: outside the band 0.15 last at t = 0.5.
    values = tracking_metrics(np.array([0.0, 0.5, 1.0, 1.5]), np.array([0.0, 1.2, 0.9, 1.0]), 1.0, 0.15)
    assert values["settling_time"] == 1.0
    assert values["overshoot"] == pytest.approx(0.2, rel=EXACT)
    assert values["final_error"] == 0.0


def test_times_count_from_the_first_sample() -> None:
    values = tracking_metrics(np.array([2.0, 3.0, 4.0]), np.array([1.0, 1.0, 0.0]), 0.0, 0.5)
    assert values["settling_time"] == 2.0
    assert values["itae"] == pytest.approx(0.5 + 0.5, rel=EXACT)  # (t - t0)|e| = [0, 1, 0]


def test_settling_time_when_never_outside_and_never_settled() -> None:
    time = np.linspace(0.0, 1.0, 5)
    assert tracking_metrics(time, np.full(5, 0.01), 0.0, 0.1)["settling_time"] == 0.0
    assert math.isnan(tracking_metrics(time, np.array([0.0, 0.0, 0.0, 0.0, 0.2]), 0.0, 0.1)["settling_time"])


def test_overshoot_from_the_target_is_the_peak_deviation() -> None:
    values = tracking_metrics(np.array([0.0, 1.0, 2.0]), np.array([0.0, -0.3, 0.1]), 0.0, 0.05)
    assert values["overshoot"] == pytest.approx(0.3, rel=EXACT)


def test_a_reference_signal_as_target() -> None:
    # e = y - r = [0, 0.5, -0.5]: outside the band 0.4 at the last sample, so no settling.
    values = tracking_metrics(np.array([0.0, 1.0, 2.0]), np.array([1.0, 2.0, 3.0]), np.array([1.0, 1.5, 3.5]), 0.4)
    assert math.isnan(values["settling_time"])
    assert values["iae"] == pytest.approx(0.25 + 0.5, rel=EXACT)
    assert values["final_error"] == pytest.approx(-0.5, rel=EXACT)


def test_integrals_of_a_sine_match_their_closed_forms() -> None:
    t = np.linspace(0.0, 2 * math.pi, 20001)
    values = tracking_metrics(t, np.sin(t), 0.0, 1e-3)
    assert values["iae"] == pytest.approx(4.0, rel=QUADRATURE)  # int |sin| over a period
    assert values["ise"] == pytest.approx(math.pi, rel=QUADRATURE)  # int sin^2
    assert values["itae"] == pytest.approx(4 * math.pi, rel=QUADRATURE)  # int t |sin t| = 4 pi over [0, 2 pi]
    assert values["overshoot"] == pytest.approx(1.0, rel=QUADRATURE)  # e_0 = 0: the peak


def test_effort_metrics() -> None:
    values = effort_metrics(np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.0, 2.0, -2.0, 1.0]))
    # u^2 = [0, 4, 4, 1]: 2 + 4 + 2.5; |du| = 2 + 4 + 3.
    assert values == pytest.approx({"energy": 8.5, "peak": 2.0, "total_variation": 9.0}, rel=EXACT)


def test_empty_signals_give_nan() -> None:
    empty = np.empty(0)
    assert all(math.isnan(v) for v in tracking_metrics(empty, empty, 0.0, 1.0).values())
    assert all(math.isnan(v) for v in effort_metrics(empty, empty).values())


def test_score_names_columns_instance_variable_metric() -> None:
    specs = [MetricSpec("plant.x", band=0.5), MetricSpec("controller.F", effort=True),
             MetricSpec("plant.y", target="plant.r", band=0.1, effort=True)]
    time = np.array([0.0, 1.0])
    signals = {"plant.x": np.array([1.0, 0.0]), "controller.F": np.array([1.0, -1.0]),
               "plant.y": np.array([1.0, 1.0]), "plant.r": np.array([1.0, 1.0])}
    columns = score(time, signals, specs)
    assert list(columns) == metric_columns(specs) == (
        [f"plant.x.{m}" for m in TRACKING] + [f"controller.F.{m}" for m in EFFORT]
        + [f"plant.y.{m}" for m in TRACKING + EFFORT])
    assert columns["plant.x.iae"] == pytest.approx(0.5, rel=EXACT)
    assert columns["controller.F.total_variation"] == 2.0
    assert columns["plant.y.iae"] == 0.0


def test_a_spec_asks_for_something() -> None:
    with pytest.raises(ConfigError, match=r"expected band = <half-width> .* and/or effort = true .*, received neither"):
        MetricSpec("plant.x")
    with pytest.raises(ConfigError, match=r"band: expected a number > 0, received -0.1"):
        MetricSpec("plant.x", band=-0.1)


def test_hold_asks_the_signal_to_stay_in_the_band_before_the_run_ends() -> None:
    time = np.linspace(0.0, 1.0, 11)  # 0.1 s apart
    late = np.array([1.0] * 8 + [0.0] * 3)  # inside from t = 0.8 s: 0.2 s before the end
    assert tracking_metrics(time, late, 0.0, 0.5)["settling_time"] == pytest.approx(0.8, rel=EXACT)
    assert tracking_metrics(time, late, 0.0, 0.5, hold=0.2)["settling_time"] == pytest.approx(0.8, rel=EXACT)
    assert math.isnan(tracking_metrics(time, late, 0.0, 0.5, hold=0.25)["settling_time"])
    last = np.array([1.0] * 10 + [0.0])  # inside at the last sample only: settled at 1.0 s without hold
    assert tracking_metrics(time, last, 0.0, 0.5)["settling_time"] == 1.0
    assert math.isnan(tracking_metrics(time, last, 0.0, 0.5, hold=1e-9)["settling_time"])
    never = np.zeros(11)  # never outside: the whole run is inside, 1 s
    assert tracking_metrics(time, never, 0.0, 0.5, hold=1.0)["settling_time"] == 0.0
    columns = score(time, {"plant.x": last}, [MetricSpec("plant.x", band=0.5, hold=0.5)])
    assert math.isnan(columns["plant.x.settling_time"])


def test_hold_is_seconds_beside_a_band() -> None:
    with pytest.raises(ConfigError, match=r"hold: expected a finite number of seconds >= 0, received -1.0"):
        MetricSpec("plant.x", band=0.1, hold=-1.0)
    with pytest.raises(ConfigError, match=r"hold: expected band = <half-width> beside it .*received no band"):
        MetricSpec("controller.F", effort=True, hold=1.0)
