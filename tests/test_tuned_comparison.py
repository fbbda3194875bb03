"""Tuned against tuned (docs/paper-reproduction.md (f)): the files and the verdicts.

Every controller of a plant is tuned by `orchestrate tune sweeps/tune_<system>.toml` under one
objective, one set of constraints, one budget and one set of scenarios; the tune format has
no include, so the first tests hold those parts identical across a plant's files. The tuned
gains live in sweeps/tuned/<system>.toml, the built-in system with its controller's start
values set, which the held-out sweeps (sweeps/<plant>_heldout.toml) run against the
defaults. The verdict tests re-run single held-out scenarios through the public API and pin
each qualitative claim the page makes, with the tolerances named below.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import fmpy
import numpy as np
import pytest

import orchestrator as orc

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = ROOT / "sweeps"
PLANTS = {
    "cart_pendulum": ("nstsmc", "twisting", "smc", "lqr"),
    "quadcopter": ("nstsmc", "fosmc"),
}
OWN = ("name", "description", "system")  # the top-level keys that differ between a plant's tune files
SYSTEMS = [f"{plant}_{kind}" for plant, kinds in PLANTS.items() for kind in kinds]


def _toml(path: Path) -> dict:
    with path.open("rb") as handle:
        return tomllib.load(handle)


def _shared(system: str) -> dict:
    """A tune file without what is its own: name, description, system and the tuned parameters."""
    data = _toml(SWEEPS / f"tune_{system}.toml")
    for key in OWN:
        data.pop(key)
    data["tune"].pop("parameters")
    return data


@pytest.mark.parametrize("plant", PLANTS)
def test_a_plants_tune_files_share_objective_constraints_budget_and_scenarios(plant: str) -> None:
    first, *others = PLANTS[plant]
    reference = _shared(f"{plant}_{first}")
    assert {"objective", "constraints", "budget", "scenarios"} <= set(reference["tune"])
    for kind in others:
        assert _shared(f"{plant}_{kind}") == reference, f"tune_{plant}_{kind}.toml drifted from tune_{plant}_{first}.toml"


@pytest.mark.parametrize("system", SYSTEMS)
def test_each_tune_file_tunes_its_own_system(system: str, built) -> None:
    data = _toml(SWEEPS / f"tune_{system}.toml")
    assert (data["name"], data["system"]) == (f"tune_{system}", system)
    assert orc.read_tune(SWEEPS / f"tune_{system}.toml").defaults.keys() == data["tune"]["parameters"].keys()


@pytest.mark.parametrize("system", SYSTEMS)
def test_a_tuned_system_is_the_builtin_with_tuned_gains_inside_the_bounds(system: str, built) -> None:
    tuned, builtin = orc.load_system(SWEEPS / "tuned" / f"{system}.toml"), orc.load_system(system)
    assert (tuned.settings, tuned.connections) == (builtin.settings, builtin.connections)
    components = {c.name: c for c in builtin.components}
    bounds = _toml(SWEEPS / f"tune_{system}.toml")["tune"]["parameters"]
    for component in tuned.components:
        if component.name != "controller":
            assert component == components[component.name]
            continue
        assert component.fmu == components["controller"].fmu
        assert {f"controller.{k}" for k in component.start} == bounds.keys()
        for name, value in component.start.items():
            bound = bounds[f"controller.{name}"]
            assert bound["low"] <= value <= bound["high"], f"{system}: controller.{name} = {value} outside {bound}"


def _start_values(system: str) -> dict[str, float]:
    """Every numeric start value of a system's instances: the FMUs' own, then the system file's."""
    values = {}
    for component in orc.load_system(system).components:
        description = fmpy.read_model_description(str(component.fmu))
        values |= {f"{component.name}.{v.name}": float(v.start) for v in description.modelVariables
                   if v.causality == "parameter" and v.type in ("Real", "Integer") and v.start is not None}
        values |= {f"{component.name}.{k}": v for k, v in component.start.items()}
    return values


@pytest.mark.parametrize("plant", PLANTS)
def test_no_heldout_scenario_is_a_tuning_scenario(plant: str, built) -> None:
    axes = _shared(f"{plant}_{PLANTS[plant][0]}")["tune"]["scenarios"]["axes"]
    heldout = orc.read_sweep(SWEEPS / f"{plant}_heldout.toml")
    fixed = _toml(SWEEPS / f"{plant}_heldout.toml").get("parameters", {})
    defaults = _start_values(f"{plant}_{PLANTS[plant][0]}")
    # Every value either side sets, compared in full: a key one side leaves alone has its default there.
    keys = sorted(set(axes) | set(fixed) | {k for k in heldout.table.columns if k not in ("run", "system")})
    tuning = {tuple(float(values.get(key, defaults[key])) for key in keys)
              for values in (dict(zip(axes, point)) for point in zip(*(spec["values"] for spec in axes.values())))}
    scenarios = {tuple(float(row[key] if key in row else fixed.get(key, defaults[key])) for key in keys)
                 for _, row in heldout.table.iterrows()}
    assert len(tuning) == len(next(iter(axes.values()))["values"]) and len(scenarios) >= 3
    assert not scenarios & tuning, f"held-out scenarios the tuner saw: {scenarios & tuning}"


# --- The verdicts, on single held-out runs (the same start values and settings as the sweep's) ---

SETTLE_MARGIN = 0.5  # [s]: "settles sooner" means by at least this much (the gaps it is used for are 0.9-5.1 s)
CHATTER_RATIO = 20.0  # the twisting law's total variation of F over any smooth law's, tuned or not (page: >= 25)
F_LIMIT = 100.0  # [N]: the tuning constraint on peak |F|
BAND = 1e-3  # [m], [rad]: the cart's settling band
TAIL = 8.0  # [s]: from here to the end of the 10 s run, "still outside the band" is checked


class HeldOut:
    """Runs of one held-out sweep's table, one at a time, through orc.simulate."""

    def __init__(self, plant: str) -> None:
        self.path = SWEEPS / f"{plant}_heldout.toml"
        data = _toml(self.path)
        self.fixed, self.simulation = data.get("parameters", {}), data["simulation"]
        self.table = orc.read_sweep(self.path).table
        self._cache: dict[tuple, object] = {}

    def run(self, system: str, flight: int | None = None, **scenario: float):
        """The frame of the held-out run of ``system`` (a built-in name or tuned/<name>.toml).

        Args:
            flight: the run's place among the system's runs (zip mode: the flight), or
            scenario: its values of ``plant.<key>``.
        """
        rows = self.table[self.table.system == system]
        if flight is not None:
            rows = rows.iloc[[flight]]
        for key, value in scenario.items():
            rows = rows[np.isclose(rows[f"plant.{key}"], value)]
        assert len(rows) == 1, f"{system} {flight} {scenario}: expected one held-out run, found {len(rows)}"
        row = rows.iloc[0]
        # .item(): orc.simulate takes Python numbers; it refuses numpy's int64 for an Integer variable.
        values = self.fixed | {k: row[k].item() for k in row.index if k not in ("run", "system")}
        key = (system, tuple(sorted(values.items())))
        if key not in self._cache:
            target = system if system in orc.builtin_systems() else self.path.parent / system
            self._cache[key] = orc.simulate(target, values, stop_time=self.simulation["stop_time"],
                                            output_interval=self.simulation["output_interval"]).to_frame()
        return self._cache[key]


@pytest.fixture(scope="module")
def cart(built) -> HeldOut:
    return HeldOut("cart_pendulum")


def _settling(frame, signals: tuple[str, ...] = ("plant.x", "plant.theta")) -> float:
    """The latest settling time of ``signals`` [s], inf if one is outside the band at the end."""
    outside = np.logical_or.reduce([np.abs(frame[signal]) > BAND for signal in signals])
    if not outside.any():
        return 0.0
    last = int(np.flatnonzero(outside)[-1])
    return math.inf if last == len(frame) - 1 else float(frame.time.iloc[last + 1])


def _variation(frame, signal: str = "controller.F") -> float:
    return float(np.abs(np.diff(frame[signal])).sum())


WORST = {"x0": 1.0, "theta0": 0.45, "disturbance_amplitude": 0.0}  # the slowest held-out start for most laws
"""The held-out scenario of the cart verdicts: 1 m and 0.45 rad on the lighter cart with friction."""


@pytest.mark.parametrize("kind", ["nstsmc", "smc", "lqr"])
def test_tuned_smooth_laws_settle_sooner_than_their_defaults_on_a_heldout_start(cart: HeldOut, kind: str) -> None:
    default = _settling(cart.run(f"cart_pendulum_{kind}", **WORST))
    tuned = _settling(cart.run(f"tuned/cart_pendulum_{kind}.toml", **WORST))
    assert tuned <= default - SETTLE_MARGIN, f"{kind}: tuned {tuned} s, defaults {default} s"


CLOSE_MARGIN = 0.2  # [s]: the tuned linear SMC's lead on the tuned LQR at WORST (page: 0.42 s)


def test_the_tuned_linear_smc_settles_first(cart: HeldOut) -> None:
    tuned = {kind: _settling(cart.run(f"tuned/cart_pendulum_{kind}.toml", **WORST))
             for kind in ("nstsmc", "twisting", "smc", "lqr")}
    assert tuned["smc"] <= tuned["lqr"] - CLOSE_MARGIN, tuned
    assert tuned["smc"] <= min(tuned["nstsmc"], tuned["twisting"]) - SETTLE_MARGIN, tuned
    disturbed = {"x0": -0.3, "theta0": -0.25, "disturbance_amplitude": 0.25}
    smc = _settling(cart.run("tuned/cart_pendulum_smc.toml", **disturbed))
    assert smc <= _settling(cart.run("tuned/cart_pendulum_nstsmc.toml", **disturbed)) - SETTLE_MARGIN


def test_the_chattering_limit_slows_the_twisting_law_which_still_chatters(cart: HeldOut) -> None:
    default, tuned = cart.run("cart_pendulum_twisting", **WORST), cart.run("tuned/cart_pendulum_twisting.toml", **WORST)
    rod = ("plant.theta",)
    assert _settling(tuned, rod) >= _settling(default, rod) + SETTLE_MARGIN
    assert _settling(tuned) >= _settling(default) - SETTLE_MARGIN  # and the cart gains little
    smooth = max(_variation(cart.run(system, **WORST)) for kind in ("nstsmc", "smc", "lqr")
                 for system in (f"cart_pendulum_{kind}", f"tuned/cart_pendulum_{kind}.toml"))
    assert _variation(tuned) >= CHATTER_RATIO * smooth
    assert _variation(tuned) < _variation(default)  # the limit did cut it


def test_the_tuned_nstsmc_breaks_the_force_limit_it_was_tuned_under_and_the_tuned_smc_does_not(cart: HeldOut) -> None:
    start = {"x0": -0.3, "theta0": 0.45, "disturbance_amplitude": 0.0}
    assert np.abs(cart.run("tuned/cart_pendulum_nstsmc.toml", **start)["controller.F"]).max() > 2 * F_LIMIT
    assert np.abs(cart.run("tuned/cart_pendulum_smc.toml", **start)["controller.F"]).max() < F_LIMIT


@pytest.mark.parametrize("system", ["cart_pendulum_lqr", "tuned/cart_pendulum_lqr.toml"])
def test_the_lqr_leaves_the_disturbance_outside_the_band_and_the_sliding_laws_do_not(cart: HeldOut, system: str) -> None:
    start = {"x0": 1.0, "theta0": -0.25, "disturbance_amplitude": 0.25}
    tail = lambda frame: np.abs(frame.loc[frame.time >= TAIL, "plant.x"]).max()
    assert tail(cart.run(system, **start)) > 2 * BAND
    for sliding in ("tuned/cart_pendulum_nstsmc.toml", "tuned/cart_pendulum_smc.toml", "tuned/cart_pendulum_twisting.toml"):
        assert tail(cart.run(sliding, **start)) < BAND


def test_the_tuned_twisting_law_exceeds_its_chattering_limit_on_a_heldout_start(cart: HeldOut) -> None:
    tune = _toml(SWEEPS / "tune_cart_pendulum_twisting.toml")
    limit, horizon = tune["tune"]["constraints"]["controller.F.total_variation"]["max"], tune["simulation"]["stop_time"]
    frame = cart.run("tuned/cart_pendulum_twisting.toml", x0=1.0, theta0=-0.25, disturbance_amplitude=0.0)
    assert _variation(frame[frame.time <= horizon]) > limit  # over the tuning runs' 8 s, on the lighter cart


SMOOTHER = 1.5  # the NSTSMC's total variation of F over the LQR's and the linear SMC's, defaults (page: 1.7, 2.2)
SMOOTHER_TUNED = 1.2  # the same, tuned, on the held-out start WORST (page: 1.55, 2.05)
PAPER_START = {"plant.x0": 0.5, "plant.theta0": 0.3}  # docs/paper-reproduction.md (a), 10 s at 1 ms


def test_the_nstsmc_chatters_less_than_twisting_but_more_than_the_smooth_baselines(cart: HeldOut) -> None:
    variation = {kind: _variation(orc.simulate(f"cart_pendulum_{kind}", PAPER_START, "controller.F", stop_time=10.0,
                                               output_interval=1e-3).to_frame())
                 for kind in ("nstsmc", "twisting", "smc", "lqr")}
    assert variation["twisting"] > 100 * variation["nstsmc"]
    assert variation["nstsmc"] > SMOOTHER * max(variation["lqr"], variation["smc"]), variation
    tuned = {kind: _variation(cart.run(f"tuned/cart_pendulum_{kind}.toml", **WORST)) for kind in ("nstsmc", "smc", "lqr")}
    assert tuned["nstsmc"] > SMOOTHER_TUNED * max(tuned["lqr"], tuned["smc"]), tuned


LAG_TOLERANCE = 0.05  # relative: each doubling of the FOSMC's inner-loop gains halves IAE x (page: within 2 %)
DECADES = 1e3  # the 4x faster FOSMC's IAE x over the NSTSMC's, nominal helix (page: four decades)


def _iae(frame, axis: str) -> float:
    return float(np.trapezoid(np.abs(frame[f"plant.{axis}"] - frame[f"controller.{axis}_ref"]), frame.time))


@pytest.mark.benchmark  # a slow study (the suite's 15-minute budget): python -m pytest -m benchmark
def test_the_fosmc_error_is_the_inner_loops_lag(built) -> None:
    path = SWEEPS / "quadcopter_fosmc_lag.toml"
    simulation, table = _toml(path)["simulation"], orc.read_sweep(path).table
    run = lambda system, values: orc.simulate(system, values, ["plant.x", "controller.x_ref"], **simulation).to_frame()
    iae = [_iae(run("quadcopter_fosmc", {k: row[k] for k in row.index if k.startswith("controller.")}), "x")
           for _, row in table[table["controller.fo_alpha"] == 0.7].iterrows()]
    assert [table.loc[i, "controller.lambda_phi"] for i in range(3)] == [20.0, 40.0, 80.0]
    for slower, faster in zip(iae, iae[1:]):
        assert faster / slower == pytest.approx(0.5, rel=LAG_TOLERANCE)
    assert iae[-1] > DECADES * _iae(run("quadcopter_nstsmc", {}), "x")


# The quadcopter's held-out flights (sweeps/quadcopter_heldout.toml): 0 figure-eight from an
# offset on a lighter aircraft, 1 circle under matched and unmatched disturbances, 2 helix
# from an offset under K = 1.
BETTER = 0.15  # relative: "tracks better" means an IAE x + y + z + psi lower by at least this (page: 25-37 %)
CLAMP = 400.0  # [rad/s]: the controllers' w_max, where the FMUs clamp the rotors
ROTOR_LIMIT = 350.0  # [rad/s]: the tuning constraint on every rotor


@pytest.fixture(scope="module")
def quad(built) -> HeldOut:
    return HeldOut("quadcopter")


def _tracking(frame) -> float:
    """IAE x + IAE y + IAE z + IAE psi against the controller's reference outputs, the tuning objective."""
    return sum(_iae(frame, axis) for axis in ("x", "y", "z", "psi"))


def _peak_rotor(frame) -> float:
    return float(max(frame[f"controller.w{i}"].max() for i in range(1, 5)))


@pytest.mark.benchmark  # a slow study (the suite's 15-minute budget): python -m pytest -m benchmark
def test_tuned_the_fosmc_tracks_the_disturbed_circle_better_than_the_nstsmc(quad: HeldOut) -> None:
    fosmc = _tracking(quad.run("tuned/quadcopter_fosmc.toml", flight=1))
    assert fosmc <= (1 - BETTER) * _tracking(quad.run("tuned/quadcopter_nstsmc.toml", flight=1))
    assert fosmc <= (1 - BETTER) * _tracking(quad.run("quadcopter_fosmc", flight=1))  # and than its defaults
    # x and y decide it: z, which neither tuning touched, stays the NSTSMC's (page: 5 times less)
    assert _iae(quad.run("tuned/quadcopter_nstsmc.toml", flight=1), "z") < _iae(quad.run("tuned/quadcopter_fosmc.toml", flight=1), "z") / 2


@pytest.mark.benchmark  # a slow study (the suite's 15-minute budget): python -m pytest -m benchmark
def test_from_an_offset_the_fosmc_reaches_the_rotor_clamp_and_the_nstsmc_stays_under_the_limit(quad: HeldOut) -> None:
    for gains in ("quadcopter_fosmc", "tuned/quadcopter_fosmc.toml"):
        assert _peak_rotor(quad.run(gains, flight=0)) >= CLAMP - 1e-9, gains
    for gains in ("quadcopter_nstsmc", "tuned/quadcopter_nstsmc.toml"):
        assert _peak_rotor(quad.run(gains, flight=0)) < ROTOR_LIMIT, gains


@pytest.mark.benchmark  # a slow study (the suite's 15-minute budget): python -m pytest -m benchmark
def test_the_tuned_fosmc_recovers_from_an_offset_worse_than_its_defaults(quad: HeldOut) -> None:
    tuned, default = quad.run("tuned/quadcopter_fosmc.toml", flight=2), quad.run("quadcopter_fosmc", flight=2)
    assert _tracking(tuned) >= (1 + BETTER) * _tracking(default)
    assert _peak_rotor(tuned) >= CLAMP - 1e-9 > ROTOR_LIMIT > _peak_rotor(default)
