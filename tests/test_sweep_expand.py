"""Sweep expansion (orchestrator.plan.expand): every mode's count, order, bounds and seeding."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orchestrator.errors import ConfigError
from orchestrator.plan.expand import MAX_RUNS, Axis, SweepSettings, expand

ROUND_OFF = 1e-12  # linspace/geomspace end points and the inverse CDFs are exact up to round-off


def axis(key: str, kind: str, *spec: object) -> Axis:
    return Axis(key, kind, spec)


# -- grid and zip ----------------------------------------------------------------------------

def test_grid_is_the_product_in_file_order_last_axis_fastest() -> None:
    points = expand(SweepSettings("grid", (axis("a.x", "values", 1, 2, 3), axis("b.y", "linspace", 0.0, 1.0, 2))))
    assert points == [{"a.x": 1, "b.y": 0.0}, {"a.x": 1, "b.y": 1.0}, {"a.x": 2, "b.y": 0.0},
                      {"a.x": 2, "b.y": 1.0}, {"a.x": 3, "b.y": 0.0}, {"a.x": 3, "b.y": 1.0}]


def test_grid_without_axes_is_one_run() -> None:
    assert expand(SweepSettings()) == [{}]
    assert SweepSettings().n_runs == 1


def test_geomspace_spans_decades() -> None:
    values = axis("p.x0", "geomspace", 1e-3, 1.0, 4).grid_values()
    np.testing.assert_allclose(values, [1e-3, 1e-2, 1e-1, 1.0], rtol=ROUND_OFF)


def test_zip_pairs_the_ith_values() -> None:
    points = expand(SweepSettings("zip", (axis("a.x", "values", 1, 2), axis("b.y", "values", "u", "v"))))
    assert points == [{"a.x": 1, "b.y": "u"}, {"a.x": 2, "b.y": "v"}]


def test_zip_refuses_axes_of_different_lengths() -> None:
    with pytest.raises(ConfigError, match=r"mode 'zip' expects axes of one length, received a\.x has 2, b\.y has 3"):
        SweepSettings("zip", (axis("a.x", "values", 1, 2), axis("b.y", "linspace", 0.0, 1.0, 3)))


@pytest.mark.parametrize("name", ["samples", "seed"])
def test_grid_refuses_sampling_settings(name: str) -> None:
    with pytest.raises(ConfigError, match=f"{name} applies to modes random, lhs and sobol only"):
        SweepSettings("grid", (axis("a.x", "values", 1),), **{name: 4})


def test_grid_refuses_a_distribution() -> None:
    with pytest.raises(ConfigError, match=r"mode 'grid' expects one of values, linspace, geomspace, received uniform"):
        SweepSettings("grid", (axis("a.x", "uniform", 0.0, 1.0),))


# -- random, lhs, sobol ------------------------------------------------------------------------

SAMPLED = (axis("a.x", "uniform", -1.0, 3.0), axis("b.y", "loguniform", 1e-3, 10.0), axis("c.z", "values", 1, 2, 3))


@pytest.mark.parametrize("mode", ["random", "lhs", "sobol"])
def test_sampled_modes_give_samples_runs_within_bounds_deterministically(mode: str) -> None:
    sweep = SweepSettings(mode, SAMPLED, samples=16, seed=7)
    points = expand(sweep)
    assert len(points) == sweep.n_runs == 16
    assert all(-1.0 <= p["a.x"] < 3.0 and 1e-3 <= p["b.y"] < 10.0 and p["c.z"] in (1, 2, 3) for p in points)
    assert expand(SweepSettings(mode, SAMPLED, samples=16, seed=7)) == points  # bit for bit
    assert expand(SweepSettings(mode, SAMPLED, samples=16, seed=8)) != points


def test_lhs_puts_one_sample_in_each_stratum() -> None:
    points = expand(SweepSettings("lhs", (axis("a.x", "uniform", 0.0, 1.0),), samples=10, seed=3))
    strata = sorted(math.floor(p["a.x"] * 10) for p in points)
    assert strata == list(range(10))


def test_random_is_numpy_pcg64_with_the_seed() -> None:
    points = expand(SweepSettings("random", (axis("a.x", "uniform", 2.0, 4.0),), samples=5, seed=11))
    expected = 2.0 + 2.0 * np.random.default_rng(11).random((5, 1))[:, 0]
    np.testing.assert_allclose([p["a.x"] for p in points], expected, rtol=ROUND_OFF)


def test_sampled_seed_defaults_to_zero() -> None:
    assert SweepSettings("lhs", SAMPLED, samples=4).seed == 0


def test_sobol_refuses_a_count_that_is_not_a_power_of_two() -> None:
    with pytest.raises(ConfigError, match=r"mode 'sobol' expects a power of 2 .* received 12; e\.g\. 8 or 16"):
        SweepSettings("sobol", SAMPLED, samples=12)


def test_sampled_modes_need_samples_and_axes() -> None:
    with pytest.raises(ConfigError, match="samples is missing: mode 'random' expects the number of runs"):
        SweepSettings("random", SAMPLED)
    with pytest.raises(ConfigError, match=r"mode 'lhs' expects at least one axis in \[sweep.axes\]"):
        SweepSettings("lhs", (), samples=4)


def test_sampled_mode_refuses_a_grid_axis() -> None:
    with pytest.raises(ConfigError, match=r"expects one of values, uniform, loguniform, received linspace"):
        SweepSettings("random", (axis("a.x", "linspace", 0.0, 1.0, 3),), samples=3)


@pytest.mark.parametrize("mode", ["random", "lhs", "sobol"])
def test_paired_axes_give_every_arm_the_same_draws(mode: str) -> None:
    # Common random numbers: each draw of the sampled axes runs once per combination of the paired ones.
    arms = (axis("system", "values", "a", "b", "c"), axis("k.on", "values", True, False))
    sweep = SweepSettings(mode, (arms[0], *SAMPLED[:2], arms[1]), samples=8, seed=5, paired=("system", "k.on"))
    points = expand(sweep)
    assert len(points) == sweep.n_runs == 8 * 6
    assert list(points[0]) == ["system", "a.x", "b.y", "k.on"]  # file order
    for i in range(8):
        block = points[6 * i:6 * (i + 1)]
        assert [(p["system"], p["k.on"]) for p in block] == [(s, on) for s in "abc" for on in (True, False)]
        assert len({(p["a.x"], p["b.y"]) for p in block}) == 1  # one draw per block
    # The draws are those of the sampled axes alone, with the same seed.
    alone = expand(SweepSettings(mode, SAMPLED[:2], samples=8, seed=5))
    assert [{k: p[k] for k in ("a.x", "b.y")} for p in points[::6]] == alone


def test_paired_is_refused_where_it_means_nothing() -> None:
    arm = axis("system", "values", "a", "b")
    with pytest.raises(ConfigError, match=r"paired applies to modes random, lhs and sobol only"):
        SweepSettings("grid", (arm,), paired=("system",))
    with pytest.raises(ConfigError, match=r"paired: 'a.x' must be a values axis of \[sweep.axes\], received a uniform axis"):
        SweepSettings("lhs", (arm, *SAMPLED), samples=4, paired=("a.x",))
    with pytest.raises(ConfigError, match=r"paired: 'q.w' must be a values axis .* received no such axis"):
        SweepSettings("lhs", (arm, *SAMPLED), samples=4, paired=("q.w",))
    with pytest.raises(ConfigError, match=r"paired: every axis is paired, so nothing is drawn"):
        SweepSettings("lhs", (arm,), samples=4, paired=("system",))


# -- axis specs ------------------------------------------------------------------------------

@pytest.mark.parametrize(("kind", "spec", "message"), [
    ("values", (), r"values = a non-empty list .*: received an empty list"),
    ("values", (1, "a"), r"expected values of one type, received a mix of number, string"),
    ("values", (math.nan,), r"expected finite numbers, received nan"),
    ("linspace", (0.0, 1.0), r"linspace = \[start, stop, count\]"),
    ("linspace", (0.0, 1.0, 0), r"count: expected an integer >= 1, received 0"),
    ("geomspace", (0.0, 1.0, 3), r"geomspace = \[start, stop, count\] \(start and stop non-zero"),
    ("uniform", (2.0, 1.0), r"uniform = \[low, high\] with low < high: received \[2.0, 1.0\]"),
    ("loguniform", (0.0, 1.0), r"loguniform = \[low, high\] with 0 < low < high"),
    ("normal", (0.0, 1.0), r"unknown axis kind 'normal'"),
])
def test_bad_axis_specs_are_refused(kind: str, spec: tuple, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        Axis("a.x", kind, spec)


def test_too_many_runs_are_refused() -> None:
    big = (axis("a.x", "linspace", 0.0, 1.0, 1001), axis("b.y", "linspace", 0.0, 1.0, 1001))
    with pytest.raises(ConfigError, match=f"expands to 1002001 runs; expected at most {MAX_RUNS}"):
        SweepSettings("grid", big)


# -- properties ------------------------------------------------------------------------------

finite = st.floats(-1e6, 1e6, allow_nan=False)
grid_axes = st.lists(st.one_of(
    st.lists(st.one_of(st.integers(-5, 5), finite), min_size=1, max_size=4).map(lambda v: ("values", tuple(v))),
    st.tuples(finite, finite, st.integers(1, 4)).map(lambda s: ("linspace", s)),
), min_size=0, max_size=3)


@given(grid_axes)
def test_grid_count_is_the_product_and_every_value_comes_from_its_axis(specs: list) -> None:
    axes = tuple(Axis(f"i.v{j}", kind, spec) for j, (kind, spec) in enumerate(specs))
    points = expand(SweepSettings("grid", axes))
    assert len(points) == math.prod(a.length for a in axes)
    for a in axes:
        assert {p[a.key] for p in points} <= set(a.grid_values())


@given(st.integers(1, 5), st.lists(st.integers(1, 4), min_size=1, max_size=3))
def test_zip_accepts_equal_lengths_only(length: int, others: list) -> None:
    axes = (Axis("i.a", "linspace", (0.0, 1.0, length)),
            *(Axis(f"i.v{j}", "values", tuple(range(n))) for j, n in enumerate(others)))
    if all(n == length for n in others):
        assert len(expand(SweepSettings("zip", axes))) == length
    else:
        with pytest.raises(ConfigError, match="mode 'zip' expects axes of one length"):
            SweepSettings("zip", axes)


bounds = st.tuples(st.floats(1e-6, 1e3), st.floats(1.01, 1e3)).map(lambda t: (t[0], t[0] * t[1]))


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(["random", "lhs", "sobol"]), st.integers(0, 6), st.integers(0, 2**32 - 1), bounds,
       st.lists(st.integers(), min_size=1, max_size=5))
def test_sampled_points_stay_in_bounds_and_repeat_with_the_seed(mode: str, power: int, seed: int,
                                                               low_high: tuple, choices: list) -> None:
    low, high = low_high
    axes = (Axis("i.u", "uniform", (low, high)), Axis("i.l", "loguniform", (low, high)),
            Axis("i.c", "values", tuple(choices)))
    sweep = SweepSettings(mode, axes, samples=2**power, seed=seed)
    points = expand(sweep)
    assert len(points) == 2**power
    tolerance = ROUND_OFF * high
    assert all(low - tolerance <= p["i.u"] <= high + tolerance for p in points)
    assert all(low * (1 - ROUND_OFF) <= p["i.l"] <= high * (1 + ROUND_OFF) for p in points)
    assert all(p["i.c"] in choices for p in points)
    assert expand(sweep) == points
