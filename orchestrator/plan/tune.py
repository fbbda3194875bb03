"""Tune files: typed loading (:func:`load_tune`), the checked plan (:func:`prepare_tune`), scoring.

A tune file is a sweep file whose ``[tune]`` table replaces ``[sweep]``: which parameters to
search and within which bounds, the objective (a weighted sum of metric columns of
``[metrics]``), constraints, a budget and a seed; its scenarios (``[tune.scenarios]``, the
keys of ``[sweep]``) are the runs that score one candidate, its held-out scenarios
(``[tune.holdout]``) the runs that compare the defaults and the tuned values afterwards.
Loading reads no FMU; preparing checks every name against the FMUs' model descriptions and
writes nothing. :mod:`orchestrator.execution.tune` runs the search.

Scoring a candidate on its scenarios (one run each): J_s = sum of weight * metric on
scenario s; the objective is max_s J_s (``aggregate = "worst"``) or the mean. A scenario
fails when its run failed or a metric that the objective or a constraint uses is NaN (a
signal that did not settle); a candidate is feasible when no scenario fails and every
constraint holds on every scenario. The search minimizes the score: the objective of a
feasible candidate, else ``penalty * (1 + failed scenarios) + the constraints' excess``, so
that infeasible candidates rank by how far they are from feasible.

Length: the file's typed tables, their check against the FMUs and the scoring they define
belong together (a scoring rule and the key that sets it change as one); the search that
uses them is :mod:`orchestrator.execution.tune`.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ..errors import ConfigError, unknown_name
from ..system.check import models_of
from ..system.values import check_start, typed_start
from ..tables import as_table, build, check_keys, qualified, read_toml, typed
from .expand import SweepSettings
from .metrics import metric_columns
from .sweep import SYSTEM_AXIS, Run, SweepPlan, SweepSpec, find_variable, parse_sweep, prepare, read_axes

__all__ = [
    "SCALES",
    "AGGREGATES",
    "TunedParameter",
    "Constraint",
    "Budget",
    "TuneSettings",
    "TuneSpec",
    "TunePlan",
    "Score",
    "parse_tune",
    "load_tune",
    "prepare_tune",
    "score_candidate",
    "pareto_front",
]

SCALES = ("linear", "log")
AGGREGATES = ("worst", "mean")
_MIN_POPULATION = 5  # scipy's differential_evolution uses at least 5 members


@dataclass(frozen=True)
class TunedParameter:
    """One searched parameter: ``instance.variable`` within [low, high].

    Attributes:
        key: the parameter, ``instance.variable`` (a Real parameter or input).
        low: the lower bound.
        high: the upper bound, > low.
        scale: ``linear`` (uniform search between the bounds) or ``log`` (uniform in the
            logarithm, for gains spanning decades; 0 < low).
    """

    key: str
    low: float
    high: float
    scale: str = "linear"

    def __post_init__(self) -> None:
        if self.scale not in SCALES:
            raise unknown_name("scale", str(self.scale), SCALES)
        if not self.low < self.high:
            raise ConfigError(f"expected low < high, received low = {self.low!r}, high = {self.high!r}")
        if self.scale == "log" and not self.low > 0:
            raise ConfigError(f"scale = \"log\" expects 0 < low, received low = {self.low!r}")

    def value(self, u: float) -> float:
        """The parameter value at the unit coordinate ``u`` in [0, 1]."""
        u = min(max(float(u), 0.0), 1.0)
        if self.scale == "log":
            value = math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        else:
            value = self.low + u * (self.high - self.low)
        # Inside the checked bounds, also where rounding would step an ulp over one: the
        # workers set the value unchecked (the bounds were checked, design.md).
        return min(max(value, self.low), self.high)

    def unit(self, value: float) -> float:
        """The unit coordinate of ``value`` (outside [0, 1] when the value is outside the bounds)."""
        if self.scale == "log":
            return (math.log(value) - math.log(self.low)) / (math.log(self.high) - math.log(self.low)) \
                if value > 0 else -math.inf
        return (value - self.low) / (self.high - self.low)


@dataclass(frozen=True)
class Constraint:
    """A bound on one metric column, on every scenario.

    Attributes:
        metric: the column, ``<instance.variable>.<metric>``.
        max: the largest allowed value, or None.
        min: the smallest allowed value, or None.
    """

    metric: str
    max: float | None = None
    min: float | None = None

    def __post_init__(self) -> None:
        if self.max is None and self.min is None:
            raise ConfigError("expected max = <limit> and/or min = <limit>, received neither")
        if self.max is not None and self.min is not None and not self.min <= self.max:
            raise ConfigError(f"expected min <= max, received min = {self.min!r}, max = {self.max!r}")

    def excess(self, value: float) -> float:
        """How far ``value`` lies beyond the bounds (0 inside them)."""
        above = value - self.max if self.max is not None else 0.0
        below = self.min - value if self.min is not None else 0.0
        return max(0.0, above, below)


@dataclass(frozen=True)
class Budget:
    """When the search stops (at the first limit reached).

    Attributes:
        evaluations: candidates evaluated by the search and the polish, at most; the search
            gets whole generations of what the polish leaves.
        seconds: wall time of this session's search and polish; checked after each batch of
            runs, so a batch in flight finishes.
    """

    evaluations: int | None = None
    seconds: float | None = None

    def __post_init__(self) -> None:
        if self.evaluations is None and self.seconds is None:
            raise ConfigError("expected evaluations = <count> and/or seconds = <wall time>, received neither")
        if self.evaluations is not None and self.evaluations < 1:
            raise ConfigError(f"evaluations: expected an integer >= 1, received {self.evaluations!r}")
        if self.seconds is not None and not self.seconds > 0:
            raise ConfigError(f"seconds: expected a number > 0, received {self.seconds!r}")


@dataclass(frozen=True)
class TuneSettings:
    """The ``[tune]`` table.

    Attributes:
        parameters: the searched parameters, in file order.
        objective: metric column -> weight; the objective of a scenario is the weighted sum.
        budget: when the search stops.
        constraints: bounds on metric columns, on every scenario.
        seed: seed of the search (the same file and seed give the same result).
        penalty: score of an infeasible candidate (see the module docstring); larger than any
            feasible objective.
        aggregate: ``worst`` (the largest value over the scenarios) or ``mean``.
        popsize: population of differential evolution per parameter (scipy's ``popsize``).
        tol: relative convergence tolerance of differential evolution (scipy's ``tol``).
        polish: evaluations of a Nelder-Mead polish from the best candidate after the
            search; 0 means none, else at least one more than the number of parameters.
        pareto: 2 or 3 metric columns whose non-dominated set over every feasible candidate
            is reported; empty means none.
        scenarios: the runs that score a candidate (the keys of ``[sweep]``); no axes means
            one run with the file's fixed parameters.
        holdout: the held-out scenarios on which the defaults and the tuned values are
            compared after the search, or None.
    """

    parameters: tuple[TunedParameter, ...]
    objective: Mapping[str, float]
    budget: Budget
    constraints: tuple[Constraint, ...] = ()
    seed: int = 0
    penalty: float = 1e6
    aggregate: str = "worst"
    popsize: int = 15
    tol: float = 0.01
    polish: int = 0
    pareto: tuple[str, ...] = ()
    scenarios: SweepSettings = field(default_factory=SweepSettings)
    holdout: SweepSettings | None = None

    def __post_init__(self) -> None:
        # Messages name the key only: the loader prefixes the table.
        if not self.parameters:
            raise ConfigError("parameters: expected at least one entry in [tune.parameters], received none")
        if not self.objective:
            raise ConfigError("objective: expected at least one \"<instance.variable>.<metric>\" = weight in "
                              "[tune.objective], received none")
        if self.aggregate not in AGGREGATES:
            raise unknown_name("aggregate", str(self.aggregate), AGGREGATES)
        for name, value, low in (("seed", self.seed, 0), ("popsize", self.popsize, 1), ("polish", self.polish, 0)):
            if value < low:
                raise ConfigError(f"{name}: expected an integer >= {low}, received {value!r}")
        if not self.penalty > 0:
            raise ConfigError(f"penalty: expected a number > 0, received {self.penalty!r}")
        if not self.tol >= 0:
            raise ConfigError(f"tol: expected a number >= 0, received {self.tol!r}")
        n = len(self.parameters)
        if 0 < self.polish <= n:
            raise ConfigError(f"polish: expected 0 (none) or at least {n + 1} evaluations (a simplex of "
                              f"{n} parameters has {n + 1} points), received {self.polish}")
        if self.pareto and not 2 <= len(self.pareto) <= 3:
            raise ConfigError(f"pareto: expected 2 or 3 metric columns, received {len(self.pareto)}")
        if self.budget.evaluations is not None and self.budget.evaluations < self.population + self.polish:
            raise ConfigError(
                f"budget evaluations: expected at least {self.population + self.polish} (one population of "
                f"max(5, popsize {self.popsize} x {n} parameters) = {self.population}"
                + (f" + polish {self.polish}" if self.polish else "") + f"), received {self.budget.evaluations}")

    @property
    def population(self) -> int:
        """Candidates per generation of differential evolution."""
        return max(_MIN_POPULATION, self.popsize * len(self.parameters))

    @property
    def generations(self) -> int | None:
        """Generations after the initial population that the evaluation budget allows (None: no such budget)."""
        if self.budget.evaluations is None:
            return None
        return (self.budget.evaluations - self.polish) // self.population - 1

    @property
    def used_metrics(self) -> tuple[str, ...]:
        """The metric columns that decide a candidate's feasibility: the objective's and the constraints'."""
        return tuple(dict.fromkeys([*self.objective, *(c.metric for c in self.constraints)]))

    def describe(self) -> dict[str, Any]:
        """The settings as plain data (manifest and fingerprint); the scenarios are described by their runs."""
        return {
            "parameters": [{"key": p.key, "low": p.low, "high": p.high, "scale": p.scale} for p in self.parameters],
            "objective": dict(self.objective),
            "constraints": [{"metric": c.metric, "max": c.max, "min": c.min} for c in self.constraints],
            "budget": {"evaluations": self.budget.evaluations, "seconds": self.budget.seconds},
            "seed": self.seed, "penalty": self.penalty, "aggregate": self.aggregate, "popsize": self.popsize,
            "tol": self.tol, "polish": self.polish, "pareto": list(self.pareto),
        }


@dataclass(frozen=True)
class TuneSpec:
    """A tune file as typed values; nothing in it is checked against FMUs yet.

    Attributes:
        sweep: the file without ``[tune]``, as a sweep whose runs are the tuning scenarios.
        tune: the ``[tune]`` table.
    """

    sweep: SweepSpec
    tune: TuneSettings


@dataclass(frozen=True)
class TunePlan:
    """A tuning checked against its FMUs: everything needed to run it.

    Attributes:
        spec: the loaded file.
        base: the results folder's plan: systems, FMUs, what is recorded, the summary's columns
            and the fingerprint of the whole tuning; it has no runs, the search adds them.
        scenarios: the tuning scenarios, their overrides being the fixed parameters and the
            scenario's values.
        holdout: the held-out scenarios (empty without ``[tune.holdout]``).
        defaults: the tuned parameters' values without tuning: from ``[parameters]``, else the
            system's start values, else the FMU's.
    """

    spec: TuneSpec
    base: SweepPlan
    scenarios: tuple[Run, ...]
    holdout: tuple[Run, ...]
    defaults: Mapping[str, float]

    @property
    def out(self) -> Path:
        """The results folder."""
        return self.base.out


@dataclass(frozen=True)
class Score:
    """A candidate's score on a set of scenarios (see the module docstring).

    Attributes:
        objective: the aggregated weighted sum (NaN unless feasible).
        score: what the search minimizes.
        feasible: no scenario failed and every constraint holds.
        failed: number of failed scenarios.
        excess: the constraints' excess summed over the scenarios.
        reason: why the candidate is infeasible ('' if feasible).
        per_scenario: J_s of each scenario (NaN where it failed).
        metrics: each objective, constraint and Pareto metric aggregated over the scenarios.
    """

    objective: float
    score: float
    feasible: bool
    failed: int
    excess: float
    reason: str
    per_scenario: tuple[float, ...]
    metrics: Mapping[str, float]


# -- typed loading ---------------------------------------------------------------------------

def _numbers(table: Mapping[str, Any], where: str) -> dict[str, float]:
    return {key: typed(value, float, f"{where} {key!r}") for key, value in table.items()}


def _scenarios(value: object, where: str) -> SweepSettings:
    table = dict(as_table(value, where))
    axes = read_axes(as_table(table.pop("axes", {}), f"[{where[1:-1]}.axes]"), f"[{where[1:-1]}.axes]")
    if any(axis.key == SYSTEM_AXIS for axis in axes):
        raise ConfigError(f"[{where[1:-1]}.axes] {SYSTEM_AXIS!r}: expected 'instance.variable' keys (a tuning tunes "
                          f"the top-level system), received a system axis")
    return build(SweepSettings, table, where, axes=axes)


def _known_metric(name: str, columns: Sequence[str], where: str) -> None:
    if name not in columns:
        error = unknown_name("metric column", name, columns, f"in {where}")
        raise ConfigError(f"{error} (the [metrics] table makes the columns '<instance.variable>.<metric>')")


def parse_tune(data: Mapping[str, Any], path: Path, text: str = "") -> TuneSpec:
    """Build a :class:`TuneSpec` from a parsed tune file (no FMU is read).

    Args:
        data: the parsed TOML.
        path: the file (its stem is the default name; relative paths are relative to its folder).
        text: the file's text, kept in the manifest.

    Raises:
        ConfigError: an unknown key (listing the valid ones), a wrong type, an inconsistent
            value or an unknown metric column, with its place.
    """
    data = dict(data)
    if "sweep" in data:
        raise ConfigError("[sweep]: a tune file gives its scenarios in [tune.scenarios] (the keys of [sweep]); "
                          "expected no [sweep] table")
    if "tune" not in data:
        raise ConfigError("[tune] is missing: expected a [tune] table with [tune.parameters], [tune.objective] and "
                          "[tune.budget]")
    table = dict(as_table(data.pop("tune"), "[tune]"))
    sweep = parse_sweep(data, path, text)
    check_keys(table, tuple(f.name for f in fields(TuneSettings)), "in [tune]")
    for name in ("parameters", "objective", "budget"):
        if name not in table:
            raise ConfigError(f"[tune.{name}] is missing: expected it in [tune]")
    parameters = []
    for key, entry in as_table(table.pop("parameters"), "[tune.parameters]").items():
        where = f"[tune.parameters] {key!r}"
        qualified(key, where)
        parameters.append(build(TunedParameter, as_table(entry, f"{where} (expected e.g. {{ low = 0.1, high = 1.0 }})"),
                                 where, key=key))
    objective = _numbers(as_table(table.pop("objective"), "[tune.objective]"), "[tune.objective]")
    budget = build(Budget, as_table(table.pop("budget"), "[tune.budget]"), "[tune.budget]")
    constraints = tuple(build(Constraint, as_table(entry, f"[tune.constraints] {metric!r}"),
                               f"[tune.constraints] {metric!r}", metric=metric)
                        for metric, entry in as_table(table.pop("constraints", {}), "[tune.constraints]").items())
    scenarios = _scenarios(table.pop("scenarios", {}), "[tune.scenarios]")
    holdout = _scenarios(table.pop("holdout"), "[tune.holdout]") if "holdout" in table else None
    tune = build(TuneSettings, table, "[tune]", parameters=tuple(parameters), objective=MappingProxyType(objective),
                  budget=budget, constraints=constraints, scenarios=scenarios, holdout=holdout)

    columns = metric_columns(sweep.metrics)
    for name in objective:
        _known_metric(name, columns, "[tune.objective]")
    for constraint in constraints:
        _known_metric(constraint.metric, columns, "[tune.constraints]")
    for name in tune.pareto:
        _known_metric(name, columns, "[tune] pareto")
    tuned = [p.key for p in parameters]
    for settings, where in ((scenarios, "[tune.scenarios.axes]"), (holdout, "[tune.holdout.axes]")):
        for axis in settings.axes if settings else ():
            if axis.key in tuned:
                raise ConfigError(f"{where} {axis.key!r} is also in [tune.parameters]; expected a tuned parameter "
                                  f"or a scenario value, not both")
            if axis.key in sweep.parameters:
                raise ConfigError(f"[parameters] {axis.key!r} is also an axis in {where}; expected it in one "
                                  f"place only")
    return TuneSpec(replace(sweep, sweep=scenarios), tune)


def load_tune(path: str | Path) -> TuneSpec:
    """Read and type-check a tune file (see :func:`parse_tune`); every error names the file."""
    path, text, data = read_toml(path, "tune file")
    try:
        return parse_tune(data, path, text)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


# -- checks against the FMUs -----------------------------------------------------------------

def _defaults(spec: TuneSpec, plan: SweepPlan) -> dict[str, float]:
    """Check the tuned parameters against the FMUs; return their values without tuning."""
    (system,) = plan.systems.values()
    models = models_of(system)  # prepare checked it
    defaults = {}
    for parameter in spec.tune.parameters:
        where = f"[tune.parameters] {parameter.key!r}"
        instance, model, name = find_variable(models, parameter.key, where)
        variable = model.variables[name]
        if variable.type != "Real":
            raise ConfigError(f"{where}: {parameter.key} is {variable.type}; expected a Real variable (the search "
                              f"moves continuously between the bounds)")
        for bound, value in (("low", parameter.low), ("high", parameter.high)):
            try:
                check_start(model, instance, name, value, f"in {where}")
            except ConfigError as exc:
                raise ConfigError(f"{where} {bound}: {exc}") from None
        value = spec.sweep.parameters.get(parameter.key, system.component(instance).start.get(name))
        if value is not None:  # from [parameters] (checked by prepare) or the system (checked on loading)
            defaults[parameter.key] = typed_start(model, name, value)[1]
            continue
        if variable.start is None:
            raise ConfigError(f"{where}: {parameter.key} has no start value; expected one in [parameters] (the "
                              f"defaults are scored against the tuned values)")
        try:  # the FMU's own start value, checked here where it comes in
            defaults[parameter.key] = check_start(model, instance, name, variable.start, f"in {where}")[1]
        except ConfigError as exc:
            raise ConfigError(f"{where} (its default, from [parameters] or the FMU): {exc}") from None
    return defaults


def prepare_tune(spec: TuneSpec, out: Path | None = None, *, cwd: Path | None = None) -> TunePlan:
    """Check a loaded tune file against its FMUs and expand its scenarios; write nothing.

    Args:
        spec: the loaded tune file.
        out: the results folder; None means ``<cwd>/results/<name>``.
        cwd: the folder that the default results folder is relative to (default: the
            current directory).

    Raises:
        ConfigError: an unknown instance or variable (with the closest names), a tuned
            parameter that is not a Real parameter, a value of the wrong type, an unsafe FMU
            archive, or a results folder that cannot be used.
    """
    plan = prepare(spec.sweep, out, cwd=cwd, axes_table="[tune.scenarios.axes]")
    holdout = () if spec.tune.holdout is None else prepare(
        replace(spec.sweep, sweep=spec.tune.holdout), plan.out, axes_table="[tune.holdout.axes]",
        checked=plan.systems).runs
    try:
        defaults = _defaults(spec, plan)
    except ConfigError as exc:
        raise ConfigError(f"{spec.sweep.path}: {exc}") from None
    tuned = tuple(p.key for p in spec.tune.parameters)
    scenario_keys = [a.key for s in (spec.tune.scenarios, spec.tune.holdout) if s for a in s.axes]
    fingerprint = hashlib.sha256(json.dumps({
        "scenarios": plan.fingerprint,
        "holdout": [dict(run.overrides) for run in holdout],
        "tune": spec.tune.describe(),
        "defaults": defaults,
    }, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()).hexdigest()
    base = replace(plan, runs=(), fingerprint=fingerprint,
                   axes=("candidate", "scenario", *tuned, *dict.fromkeys(scenario_keys)))
    return TunePlan(spec, base, plan.runs, holdout, MappingProxyType(defaults))


# -- scoring -----------------------------------------------------------------------------------

def _aggregate(values: Sequence[float], how: str) -> float:
    """The worst (largest) value or the mean; NaN if any value is NaN."""
    return float(np.max(values) if how == "worst" else np.mean(values))


def score_candidate(records: Sequence[Mapping[str, Any]], settings: TuneSettings,
                    labels: Sequence[str] | None = None) -> Score:
    """Score one candidate from its runs' records (``status``, ``error``, ``metrics``), one per scenario.

    Args:
        records: the run records, in scenario order.
        settings: the objective, constraints, penalty and aggregate.
        labels: the scenarios' names for the reason (default: their positions).
    """
    labels = list(labels) if labels is not None else [str(i) for i in range(len(records))]
    reasons, failed, excess, per_scenario = [], 0, 0.0, []
    for label, record in zip(labels, records):
        metrics = record["metrics"]
        if record["status"] != "ok":
            problem = record["error"] or "the run failed"
        else:
            missing = [m for m in settings.used_metrics if not math.isfinite(metrics.get(m, math.nan))]
            problem = f"{', '.join(missing)} {'is' if len(missing) == 1 else 'are'} NaN (e.g. a signal that did not " \
                "settle)" if missing else ""
        if problem:
            failed += 1
            reasons.append(f"scenario {label}: {problem}")
            per_scenario.append(math.nan)
            continue
        for constraint in settings.constraints:
            value = metrics[constraint.metric]
            if constraint.excess(value) > 0:
                excess += constraint.excess(value)
                side = f"> max {constraint.max:g}" if constraint.max is not None and value > constraint.max \
                    else f"< min {constraint.min:g}"
                reasons.append(f"scenario {label}: {constraint.metric} = {value:.6g} {side}")
        per_scenario.append(math.fsum(w * metrics[m] for m, w in settings.objective.items()))
    names = dict.fromkeys([*settings.used_metrics, *settings.pareto])
    metrics = {name: _aggregate([r["metrics"].get(name, math.nan) for r in records], settings.aggregate)
               for name in names}
    feasible = not reasons
    objective = _aggregate(per_scenario, settings.aggregate) if feasible else math.nan
    score = objective if feasible else settings.penalty * (1 + failed) + excess
    return Score(objective, score, feasible, failed, excess, "; ".join(reasons), tuple(per_scenario),
                 MappingProxyType(metrics))


def pareto_front(points: np.ndarray) -> np.ndarray:
    """The non-dominated rows of ``points`` (n x k, every column minimized), as a boolean mask.

    Row i is dominated when some row is <= in every column and < in one; rows with a NaN are
    never on the front. Equal rows do not dominate each other.
    """
    points = np.asarray(points, dtype=np.float64)
    valid = ~np.isnan(points).any(axis=1)
    front = valid.copy()
    for i in np.flatnonzero(valid):
        others = points[valid]
        dominated = np.all(others <= points[i], axis=1) & np.any(others < points[i], axis=1)
        front[i] = not dominated.any()
    return front
