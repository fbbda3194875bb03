"""Running a tuning (``orchestrate tune FILE``): differential evolution with the co-simulation in the loop.

The search works in the unit cube, one coordinate per tuned parameter, mapped to its bounds
linearly or logarithmically (:class:`~orchestrator.plan.tune.TunedParameter`). scipy's
``differential_evolution`` gets a ``workers`` map that sends a whole generation, every
candidate on every scenario, to the executor as one batch (local worker processes or Dask,
:mod:`orchestrator.execution.executors`); the objective function then only reads the scores. The
defaults, when inside the bounds, are a member of the initial population. An optional
Nelder-Mead polish from the best candidate follows, one candidate at a time (its scenarios
in parallel).

Every run goes through the results folder (:class:`~orchestrator.results.folder.ResultsFolder`) as
a sweep's run does, with the values ``candidate``, ``scenario``, the tuned parameters and the
scenario's values. The search is a pure function of its seed and of the scores, and the
scores of the runs, which are the same bit for bit wherever they run; so a re-run asks for
the same candidates in the same order, their runs get the same ids, and the recorded ones
are read back instead of run again. That is how a tuning resumes after a kill, and why the
same file and seed give the same result (with a time budget, as far as the time allowed).

Order of the runs: the defaults on the tuning scenarios (candidate 0), the search, the
polish, then the defaults and the best candidate on the held-out scenarios. Besides the
sweep's files the folder gets ``candidates.parquet`` and ``candidates.csv`` (one row per
candidate, rewritten after every batch) and ``tune.json`` (the result, at the end).
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, TextIO

import numpy as np
import pandas as pd

from ..results.atomic import atomic_write
from ..results.schema import CANDIDATES, CANDIDATES_CSV, TUNE_RESULT
from ..plan.sweep import Run
from ..plan.tune import Score, TunePlan, pareto_front, score_candidate
from .session import Session, open_session, task

__all__ = ["Candidate", "TuneOutcome", "run_tune"]

_SIMPLEX = 0.05  # edge of the polish's first simplex, in unit coordinates: 5 % of each parameter's range
_UNBOUNDED = 1_000_000  # generations of a search that only a time budget stops
_SAME = 1e-12  # unit points this close to the defaults' are the defaults (scipy's scaling rounds them)


@dataclass(frozen=True)
class Candidate:
    """One evaluated point of the search.

    Attributes:
        id: position in evaluation order; 0 is the defaults.
        phase: ``default``, ``search`` or ``polish``.
        batch: the batch of runs it was evaluated in, from 1.
        unit: its unit coordinates (outside [0, 1] for defaults outside the bounds).
        values: the tuned parameters' values.
        runs: its run ids, one per tuning scenario.
        score: its score on the tuning scenarios.
    """

    id: int
    phase: str
    batch: int
    unit: tuple[float, ...]
    values: Mapping[str, float]
    runs: tuple[int, ...]
    score: Score


@dataclass(frozen=True)
class TuneOutcome:
    """What a tuning session found.

    Attributes:
        out: the results folder.
        best: the candidate with the lowest score (the first of equals).
        default: the defaults (candidate 0).
        holdout: ``{"default": Score, "tuned": Score}`` on the held-out scenarios (empty
            without them).
        candidates: candidates evaluated (this session and earlier ones).
        ran: runs executed in this session (the others were read from the folder).
        seconds: wall time of this session.
        message: how the search ended (scipy's message, and the polish's).
    """

    out: Path
    best: Candidate
    default: Candidate
    holdout: Mapping[str, Score]
    candidates: int
    ran: int
    seconds: float
    message: str


class _Spent(Exception):
    """The polish used its evaluations or the time budget ran out."""


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _plain(value: Any) -> Any:
    """A numpy scalar as the Python number that JSON can write."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} as JSON")


def _score_json(score: Score) -> dict[str, Any]:
    return {"objective": _finite(score.objective), "feasible": score.feasible, "score": score.score,
            "failed": score.failed, "excess": score.excess, "reason": score.reason,
            "per_scenario": [_finite(v) for v in score.per_scenario],
            "metrics": {k: _finite(v) for k, v in score.metrics.items()}}


class _Search:
    """One tuning's search: candidates evaluated through the session's results folder and executor."""

    def __init__(self, plan: TunePlan, session: Session, executor: Any, stream: TextIO) -> None:
        self.plan = plan
        self.settings = plan.spec.tune
        self.keys = tuple(p.key for p in self.settings.parameters)
        self.candidates: list[Candidate] = []
        self.phase = "default"
        self.ran = 0
        self.start = time.monotonic()
        self._session = session
        self._folder = session.folder
        self._executor = executor
        self._stream = stream
        self._by_point: dict[tuple[float, ...], Candidate] = {}
        self._batches = 0
        seconds = self.settings.budget.seconds
        self._deadline = None if seconds is None else self.start + seconds

    def out_of_time(self) -> bool:
        return self._deadline is not None and time.monotonic() > self._deadline

    def point(self, unit: Sequence[float]) -> tuple[float, ...]:
        if self.candidates and np.allclose(unit, self.candidates[0].unit, rtol=0.0, atol=_SAME):
            return tuple(self.candidates[0].values.values())
        return tuple(p.value(u) for p, u in zip(self.settings.parameters, unit))

    def known(self, point: tuple[float, ...]) -> bool:
        return point in self._by_point

    def best(self) -> Candidate:
        return min(self.candidates, key=lambda c: c.score.score)

    def _runs(self, candidate: int, values: Mapping[str, float], scenarios: Sequence[Run], prefix: str,
              first: int) -> list[Run]:
        return [Run(first + j, s.system, MappingProxyType({"candidate": candidate, "scenario": f"{prefix}-{j}",
                                                           **values, **s.values}),
                    MappingProxyType({**s.overrides, **values})) for j, s in enumerate(scenarios)]

    def _execute(self, runs: list[Run]) -> None:
        """Add ``runs`` to the folder and run the unrecorded ones as one batch: each then has a record."""
        pending = set(self._folder.extend(runs))
        tasks = [task(run) for run in runs if run.id in pending]
        for _ in self._session.record(self._executor, tasks):
            pass
        self.ran += len(tasks)
        self._batches += 1

    def evaluate(self, units: Sequence[Sequence[float]]) -> list[Candidate]:
        """The candidates at ``units`` (unit coordinates); the new ones are evaluated as one batch."""
        fresh: dict[tuple[float, ...], tuple[tuple[float, ...], list[Run]]] = {}
        first = len(self._folder.plan.runs)
        for unit in units:
            point = self.point(unit)
            if point not in self._by_point and point not in fresh:
                values = dict(zip(self.keys, point))
                runs = self._runs(len(self.candidates) + len(fresh), values, self.plan.scenarios, "tune", first)
                first += len(runs)
                fresh[point] = (tuple(float(u) for u in unit), runs)
        if fresh:
            self._add(fresh)
        return [self._by_point[self.point(unit)] for unit in units]

    def evaluate_defaults(self) -> Candidate:
        """Candidate 0: the defaults, exactly as the file gives them (even outside the bounds)."""
        values = dict(self.plan.defaults)
        runs = self._runs(0, values, self.plan.scenarios, "tune", len(self._folder.plan.runs))
        unit = tuple(p.unit(values[p.key]) for p in self.settings.parameters)
        self._add({tuple(values[k] for k in self.keys): (unit, runs)})
        return self.candidates[0]

    def _add(self, fresh: Mapping[tuple[float, ...], tuple[tuple[float, ...], list[Run]]]) -> None:
        self._execute([run for _, runs in fresh.values() for run in runs])
        labels = [f"tune-{j}" for j in range(len(self.plan.scenarios))]
        for point, (unit, runs) in fresh.items():
            score = score_candidate([self._folder.records[run.id] for run in runs], self.settings, labels)
            candidate = Candidate(len(self.candidates), self.phase, self._batches, unit,
                                  MappingProxyType(dict(zip(self.keys, point))), tuple(r.id for r in runs), score)
            self.candidates.append(candidate)
            self._by_point[point] = candidate
        self.write_candidates()
        best = self.best()
        print(f"{self.plan.spec.sweep.name}: batch {self._batches} ({self.phase}, {len(fresh)} new) | "
              f"{len(self.candidates)} candidates, {sum(c.score.feasible for c in self.candidates)} feasible | best: "
              f"candidate {best.id}, score {best.score.score:.6g} | runs: {self.ran} run, "
              f"{len(self._folder.records) - self.ran} read back | {time.monotonic() - self.start:.0f} s",
              file=self._stream, flush=True)

    def holdout(self, candidates: Sequence[Candidate]) -> list[Score]:
        """Score ``candidates`` on the held-out scenarios, all runs in one batch."""
        first = len(self._folder.plan.runs)
        scenarios = self.plan.holdout
        runs = [self._runs(c.id, c.values, scenarios, "holdout", first + i * len(scenarios))
                for i, c in enumerate(candidates)]
        self._execute([run for group in runs for run in group])
        labels = [f"holdout-{j}" for j in range(len(scenarios))]
        return [score_candidate([self._folder.records[r.id] for r in group], self.settings, labels) for group in runs]

    def table(self) -> pd.DataFrame:
        """One row per candidate: its values, score, the aggregated metrics and, with ``pareto``, the front."""
        metrics = list(self.candidates[0].score.metrics)
        rows = [{"candidate": c.id, "phase": c.phase, "batch": c.batch, **c.values, "feasible": c.score.feasible,
                 "objective": c.score.objective, "score": c.score.score, "failed": c.score.failed,
                 "excess": c.score.excess, "reason": c.score.reason, **c.score.metrics}
                for c in self.candidates]
        frame = pd.DataFrame(rows, columns=["candidate", "phase", "batch", *self.keys, "feasible", "objective",
                                            "score", "failed", "excess", "reason", *metrics])
        if self.settings.pareto:
            points = frame[list(self.settings.pareto)].to_numpy(dtype=np.float64, copy=True)
            points[~frame["feasible"].to_numpy(dtype=bool)] = np.nan
            frame["pareto"] = pareto_front(points)
        return frame

    def write_candidates(self) -> pd.DataFrame:
        frame = self.table()
        out = self.plan.out
        atomic_write(out / CANDIDATES, lambda tmp: frame.to_parquet(tmp, index=False))
        atomic_write(out / CANDIDATES_CSV, lambda tmp: frame.to_csv(tmp, index=False))
        return frame


def _search(session: _Search) -> str:
    """Differential evolution from the seed; return scipy's message."""
    from scipy.optimize import differential_evolution  # imported when needed: it costs about a second

    settings = session.settings
    n = len(settings.parameters)

    def objective(unit: np.ndarray) -> float:
        return session.evaluate([unit])[0].score.score

    def generation(func: Any, population: Any) -> list[float]:
        population = list(population)
        session.evaluate(population)  # the whole generation in one batch; func then only reads the scores
        return [func(unit) for unit in population]

    def stop(intermediate_result: Any) -> bool:
        return session.out_of_time()

    default = session.candidates[0].unit
    inside = all(0.0 <= u <= 1.0 for u in default)
    generations = settings.generations
    result = differential_evolution(
        objective, [(0.0, 1.0)] * n, maxiter=_UNBOUNDED if generations is None else generations,
        popsize=settings.popsize, tol=settings.tol, rng=settings.seed, polish=False, init="latinhypercube",
        updating="deferred", workers=generation, x0=np.array(default) if inside else None, callback=stop)
    return str(result.message)


def _polish(session: _Search) -> str:
    """Nelder-Mead from the best candidate, within ``polish`` new evaluations; say how it ended."""
    from scipy.optimize import minimize

    settings = session.settings
    n = len(settings.parameters)
    start = np.clip(np.array(session.best().unit), 0.0, 1.0)
    # Each vertex steps one coordinate towards the middle of the cube, so that it stays inside.
    simplex = np.vstack([start] + [start + np.where(np.arange(n) == i, _SIMPLEX if start[i] <= 0.5 else -_SIMPLEX, 0.0)
                                   for i in range(n)])
    limit = len(session.candidates) + settings.polish

    def objective(unit: np.ndarray) -> float:
        if not session.known(session.point(unit)) and (len(session.candidates) >= limit or session.out_of_time()):
            raise _Spent
        return session.evaluate([unit])[0].score.score

    try:
        result = minimize(objective, start, method="Nelder-Mead", bounds=[(0.0, 1.0)] * n,
                          options={"initial_simplex": simplex, "maxfev": settings.polish})
    except _Spent:
        return "polish: stopped by the budget"
    return f"polish: {result.message}"


def run_tune(plan: TunePlan, *, fresh: bool = False, workers: int | None = None,
             stream: TextIO | None = None) -> TuneOutcome:
    """Run a tuning, re-using the runs recorded in its results folder, and write its results.

    Args:
        plan: the prepared tuning (see :func:`orchestrator.plan.tune.prepare_tune`).
        fresh: delete the folder's earlier results and start over.
        workers: number of worker processes; None means the file's ``[executor] workers``,
            else every core.
        stream: where progress goes (default: stderr), one line per batch of runs.

    Raises:
        ConfigError: the folder holds another sweep or tuning or is in use (nothing is run).
        KeyboardInterrupt: interrupted; every run finished so far is kept.
    """
    stream = sys.stderr if stream is None else stream
    spec = plan.spec
    tune = spec.tune
    manifest = {"mode": "tune", "samples": None, "seed": tune.seed, "tune": {
        **tune.describe(), "defaults": dict(plan.defaults),
        "scenarios": [{"scenario": f"tune-{j}", **run.values} for j, run in enumerate(plan.scenarios)],
        "holdout": [{"scenario": f"holdout-{j}", **run.values} for j, run in enumerate(plan.holdout)]}}
    with open_session(plan.base, spec.sweep.executor, workers, fresh=fresh, manifest=manifest) as opened, \
            opened.executor() as executor:
        folder = opened.folder
        session = _Search(plan, opened, executor, stream)
        default = session.evaluate_defaults()
        session.phase = "search"
        messages = [_search(session)]
        if tune.polish:
            session.phase = "polish"
            messages.append(_polish(session))
        best = session.best()
        holdout = {}
        if plan.holdout:
            pair = [default] if best.id == default.id else [default, best]
            scores = session.holdout(pair)
            holdout = {"default": scores[0], "tuned": scores[-1]}
        folder.write_summary()
        frame = session.write_candidates()
        result = {
            "best": {"candidate": best.id, "phase": best.phase, "values": dict(best.values), **_score_json(best.score)},
            "default": {"candidate": 0, "values": dict(default.values), **_score_json(default.score)},
            "holdout": {name: _score_json(score) for name, score in holdout.items()},
            "search": {"message": "; ".join(messages), "candidates": len(session.candidates),
                       "by_phase": frame["phase"].value_counts().to_dict(), "runs": len(folder.records)},
            "pareto": {"metrics": list(tune.pareto), "front": frame.loc[frame["pareto"], [
                "candidate", *session.keys, *tune.pareto]].to_dict("records")} if tune.pareto else None,
        }
        text = json.dumps(result, indent=1, default=_plain)
        atomic_write(plan.out / TUNE_RESULT, lambda tmp: tmp.write_text(text, encoding="utf-8"))
        seconds = time.monotonic() - session.start
    return TuneOutcome(plan.out, best, default, MappingProxyType(holdout), len(session.candidates), session.ran,
                       seconds, "; ".join(messages))
