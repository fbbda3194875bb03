"""Tuning (``orchestrate tune FILE``) on the Quadratic test FMU, whose optimum is known in closed form.

y = 1 + weight ((a - a_opt)^2 + (log10 b - log10 b_opt)^2) is constant in time, so the
metric ``q.y.peak`` is exactly y and the objective is an analytic function of (a, b).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from fmus.build import build_script
from orchestrator.cli import main
from orchestrator.results.schema import read_manifest
from orchestrator.plan.tune import (
    Budget,
    Constraint,
    TunedParameter,
    TuneSettings,
    load_tune,
    pareto_front,
    prepare_tune,
    score_candidate,
)

SOURCES = Path(__file__).parent / "fmus"
EXAMPLE = Path(__file__).parent.parent / "sweeps" / "tune_cart_pendulum.toml"
ORCHESTRATE = [sys.executable, "-m", "orchestrator.cli"]
OPTIMUM_TOL = 2e-3  # |a - a*| and |log10 b - log10 b*| after DE and a Nelder-Mead polish of 30 evaluations
OBJECTIVE_TOL = 1e-5  # the bowl's value above its minimum 1 at that distance: about OPTIMUM_TOL^2
CONSTRAINED_TOL = 2e-3  # objective above the constrained minimum: the penalty's cliff at the boundary stalls the
#                         polish, and the bowl is flat along the boundary (1e-3 in the objective is 0.03 in log10 b)
BOUNDARY_TOL = 5e-3  # how far inside a + b <= 0.2 the best feasible candidate may stay
POLL = 0.01  # s between looks at a running tuning's folder
PATIENCE = 120.0  # s before a test gives up waiting for a tuning


def quadratic(*, tune: str = "", extra: str = "", seed: int = 3, evaluations: int = 150, polish: int = 30,
              name: str = "q", parameters: str = "", scenarios: str = "") -> str:
    """A tune file for the Quadratic FMU: (a, b) in [-1, 1] x [1e-4, 1] (log), minimum at (0.3, 0.01)."""
    parameters = parameters or '"q.a" = { low = -1.0, high = 1.0 }\n"q.b" = { low = 1e-4, high = 1.0, scale = "log" }'
    return f"""
name = "{name}"
[system.simulation]
stop_time = 0.01
step_size = 0.01
[system.components.q]
fmu = "Quadratic.fmu"
[metrics]
"q.y" = {{ effort = true }}
"q.s" = {{ effort = true }}
[executor]
workers = 2
{extra}
[tune]
seed = {seed}
popsize = 10
polish = {polish}
pareto = ["q.y.peak", "q.s.peak"]
{tune}
[tune.parameters]
{parameters}
[tune.objective]
"q.y.peak" = 1.0
[tune.budget]
evaluations = {evaluations}
{scenarios}
"""


def orchestrate(*args: str, cwd: Path, check: int = 0) -> str:
    """Run the CLI in this process; assert its exit status; return what it printed to stdout."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(list(args))
    assert status == check, err.getvalue()
    return out.getvalue()


def tune(work: Path, text: str, out: str, *options: str, check: int = 0) -> tuple[dict, pd.DataFrame, str]:
    """Write ``text`` as a tune file, tune it into ``out``: tune.json, the candidates, stdout."""
    path = work / f"{out}.toml"
    path.write_text(text, encoding="utf-8")
    printed = orchestrate("tune", path.name, "--out", out, *options, cwd=work, check=check)
    result = json.loads((work / out / "tune.json").read_text(encoding="utf-8"))
    return result, pd.read_parquet(work / out / "candidates.parquet"), printed


def distance(values: dict, a: float, b: float) -> float:
    """Distance of a candidate from (a, b) in the search's own coordinates (a, log10 b)."""
    return math.hypot(values["q.a"] - a, math.log10(values["q.b"]) - math.log10(b))


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with the Quadratic test FMU."""
    folder = tmp_path_factory.mktemp("tune")
    build_script(SOURCES / "Quadratic.py", folder)
    return folder


@pytest.fixture(scope="module")
def reference(work: Path) -> tuple[dict, pd.DataFrame, str]:
    """The plain tuning, two local workers."""
    return tune(work, quadratic(), "reference")


# -- the search ----------------------------------------------------------------------------------

def test_finds_the_known_optimum(reference: tuple[dict, pd.DataFrame, str], work: Path) -> None:
    result, candidates, printed = reference
    best = result["best"]
    assert distance(best["values"], 0.3, 0.01) < OPTIMUM_TOL, best
    assert best["feasible"] and 1.0 <= best["objective"] < 1.0 + OBJECTIVE_TOL
    assert result["default"]["values"] == {"q.a": 0.0, "q.b": 1.0}
    assert result["default"]["objective"] == pytest.approx(1 + 0.3 ** 2 + 2.0 ** 2, rel=1e-12)
    # Budget: the defaults, 150 - 30 evaluations in generations of 20, then at most 30 polish evaluations.
    phases = candidates["phase"].value_counts().to_dict()
    assert phases["default"] == 1 and phases["search"] <= 120 and 0 < phases["polish"] <= 30
    assert candidates["score"].idxmin() == best["candidate"]
    assert f"best: candidate {best['candidate']}: q.a = " in printed and "(defaults: 5.09)" in printed
    summary = pd.read_parquet(work / "reference" / "summary.parquet")
    assert list(summary.columns[:5]) == ["run", "candidate", "scenario", "q.a", "q.b"]
    assert len(summary) == len(candidates) == len(list((work / "reference" / "runs").glob("run-*.json")))
    row = summary.iloc[best["candidate"]]
    assert row["q.y.peak"] == best["objective"] and row["q.a"] == best["values"]["q.a"]
    manifest = read_manifest(work / "reference")
    assert manifest["status"] == "complete" and manifest["mode"] == "tune" and manifest["tune"]["seed"] == 3


def test_the_pareto_column_is_the_non_dominated_set(reference: tuple[dict, pd.DataFrame, str]) -> None:
    result, candidates, _ = reference
    points = candidates[["q.y.peak", "q.s.peak"]].to_numpy(copy=True)
    points[~candidates["feasible"].to_numpy()] = np.nan
    np.testing.assert_array_equal(candidates["pareto"].to_numpy(), pareto_front(points))
    assert [row["candidate"] for row in result["pareto"]["front"]] == \
        candidates.loc[candidates["pareto"], "candidate"].tolist()
    assert 1 < len(result["pareto"]["front"]) < len(candidates)


def test_same_seed_same_result_bit_for_bit(reference: tuple[dict, pd.DataFrame, str], work: Path) -> None:
    result, candidates, _ = reference
    again, again_candidates, _ = tune(work, quadratic(), "again", "--workers", "1")
    assert again == result
    pd.testing.assert_frame_equal(again_candidates, candidates, check_exact=True)
    ours, theirs = (pd.read_parquet(work / name / "summary.parquet").drop(columns="wall_time")
                    for name in ("again", "reference"))
    pd.testing.assert_frame_equal(ours, theirs, check_exact=True)
    # A smaller budget follows the same path as far as it goes; another seed starts elsewhere.
    _, short, _ = tune(work, quadratic(evaluations=20, polish=0), "short")
    pd.testing.assert_frame_equal(short.drop(columns="pareto"), candidates.iloc[:len(short)].drop(columns="pareto"),
                                  check_exact=True)
    _, other, _ = tune(work, quadratic(seed=4, evaluations=20, polish=0), "other-seed")
    assert len(other) == len(short) and not np.isin(other["q.a"].iloc[1:], short["q.a"]).any()


def test_dask_gives_the_local_result(work: Path) -> None:
    text = quadratic(parameters='"q.a" = { low = -1.0, high = 1.0 }', evaluations=20, polish=0)
    local, local_candidates, _ = tune(work, text, "local")
    dask, dask_candidates, _ = tune(work, text.replace("[executor]\n", '[executor]\nkind = "dask"\n'), "dask")
    assert dask == local and read_manifest(work / "dask")["sessions"][-1]["executor"]["kind"] == "dask"
    pd.testing.assert_frame_equal(dask_candidates, local_candidates, check_exact=True)


def test_failed_evaluations_are_infeasible_and_the_search_goes_on(work: Path) -> None:
    # The FMU fails for a > 0.6: a fifth of the box, away from the optimum.
    text = quadratic(tune='penalty = 100.0', scenarios='[tune.scenarios.axes]\n"q.fail_above" = { values = [0.6] }')
    result, candidates, _ = tune(work, text, "failing")
    failed = candidates[candidates["q.a"] > 0.6]
    assert len(failed) > 0 and not failed["feasible"].any()
    assert (failed["score"] == 100.0 * 2).all() and (failed["failed"] == 1).all()
    assert failed["reason"].str.fullmatch(r"scenario tune-0: q at t = 0.0: fmi2DoStep returned discard; FMU log: "
                                          r"quadratic: a = [0-9.]+ > fail_above = 0.6").all(), failed["reason"].iloc[0]
    assert candidates.loc[candidates["q.a"] <= 0.6, "feasible"].all()
    summary = pd.read_parquet(work / "failing" / "summary.parquet")
    assert (summary["status"] == "failed").sum() == len(failed) and summary.loc[summary["status"] == "failed",
                                                                                  "q.y.peak"].isna().all()
    assert distance(result["best"]["values"], 0.3, 0.01) < OPTIMUM_TOL


def test_a_constraint_moves_the_optimum_to_its_boundary(work: Path) -> None:
    # s = a + b <= 0.2 cuts off (0.3, 0.01): the optimum lies on a + b = 0.2, here by quadrature in b.
    text = quadratic(tune='[tune.constraints]\n"q.s.peak" = { max = 0.2 }', evaluations=200, polish=40)
    result, candidates, _ = tune(work, text, "constrained")
    bowl = lambda b: 1 + (0.2 - b - 0.3) ** 2 + (math.log10(b) + 2.0) ** 2  # noqa: E731
    least = minimize_scalar(bowl, bounds=(1e-4, 0.2), method="bounded", options={"xatol": 1e-12}).fun
    best = result["best"]
    assert best["feasible"] and best["metrics"]["q.s.peak"] <= 0.2
    assert least <= best["objective"] < least + CONSTRAINED_TOL, (best, least)  # no feasible point is below it
    assert 0.2 - BOUNDARY_TOL < best["values"]["q.a"] + best["values"]["q.b"] <= 0.2
    violated = candidates[candidates["q.s.peak"] > 0.2]
    assert len(violated) and not violated["feasible"].any()
    np.testing.assert_array_equal(violated["score"], 1e6 + (violated["q.s.peak"] - 0.2))


@pytest.mark.parametrize(("aggregate", "optimum"), [("worst", (0.3 * 1 + 0.6 * 2) / (1 + 2)),
                                                     ("mean", (0.3 * 1 + 0.6 * 4) / (1 + 4))])
def test_robust_tuning_over_scenarios(aggregate: str, optimum: float, work: Path) -> None:
    # Scenario bowls weight (a - a_opt)^2 with (1, 0.3) and (4, 0.6): the worst case is least where
    # the two are equal, a = (sqrt(1) 0.3 + sqrt(4) 0.6) / 3; the mean at (0.3 + 4 * 0.6) / 5.
    scenarios = ('[tune.scenarios]\nmode = "zip"\n[tune.scenarios.axes]\n"q.weight" = { values = [1.0, 4.0] }\n'
                 '"q.a_opt" = { values = [0.3, 0.6] }\n[tune.holdout.axes]\n"q.a_opt" = { values = [0.45, 0.0] }')
    text = quadratic(tune=f'aggregate = "{aggregate}"', parameters='"q.a" = { low = -1.0, high = 1.0 }',
                     extra='[parameters]\n"q.b" = 0.01', evaluations=60, polish=10, scenarios=scenarios)
    result, candidates, printed = tune(work, text, f"robust-{aggregate}")
    a = result["best"]["values"]["q.a"]
    assert abs(a - optimum) < OPTIMUM_TOL, a
    bowls = [1 + (a - 0.3) ** 2, 1 + 4 * (a - 0.6) ** 2]
    assert result["best"]["objective"] == pytest.approx(max(bowls) if aggregate == "worst" else np.mean(bowls),
                                                        rel=1e-12)
    # Held out: unit weight, a_opt = 0.45 and 0.0, scored for the defaults (a = 0) and the tuned a.
    held = [1 + (a - 0.45) ** 2, 1 + a ** 2]
    defaults = [1 + 0.45 ** 2, 1.0]
    assert result["holdout"]["tuned"]["per_scenario"] == pytest.approx(held, rel=1e-12)
    assert result["holdout"]["default"]["per_scenario"] == pytest.approx(defaults, rel=1e-12)
    assert f"held-out scenarios: objective {result['holdout']['tuned']['objective']:.6g}" in printed
    summary = pd.read_parquet(work / f"robust-{aggregate}" / "summary.parquet")
    assert len(summary) == 2 * len(candidates) + 4  # every candidate on both scenarios, then two on the held-out two
    assert set(summary["scenario"]) == {"tune-0", "tune-1", "holdout-0", "holdout-1"}


def test_a_time_budget_stops_the_search(work: Path) -> None:
    text = quadratic(evaluations=1_000_000, polish=0).replace("evaluations = 1000000", "seconds = 0.5")
    result, candidates, _ = tune(work, text, "timed")
    assert "callback function requested stop early" in result["search"]["message"]
    assert len(candidates) < 1_000


# -- resume ---------------------------------------------------------------------------------------

def test_kill_then_rerun_reuses_the_recorded_runs(reference: tuple[dict, pd.DataFrame, str], work: Path) -> None:
    result, candidates, _ = reference
    (work / "killed.toml").write_text(quadratic(), encoding="utf-8")
    stop_after = random.randint(5, 100)
    child = subprocess.Popen([*ORCHESTRATE, "tune", "killed.toml", "--out", "killed"], cwd=work,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs = work / "killed" / "runs"
    deadline = time.monotonic() + PATIENCE
    while (not runs.is_dir() or len(list(runs.glob("*.json"))) < stop_after) and child.poll() is None \
            and time.monotonic() < deadline:
        time.sleep(POLL)
    child.send_signal(signal.SIGKILL)
    child.wait()
    recorded = len(list(runs.glob("*.json")))
    assert not (work / "killed" / "tune.json").exists(), f"killed after {recorded} runs"
    printed = orchestrate("tune", "killed.toml", "--out", "killed", cwd=work)
    ran = int(re.search(r"\((\d+) runs? now", printed).group(1))
    assert ran <= len(candidates) - recorded + 2  # only the runs in flight at the kill are redone
    assert json.loads((work / "killed" / "tune.json").read_text()) == result
    pd.testing.assert_frame_equal(pd.read_parquet(work / "killed" / "candidates.parquet"), candidates,
                                  check_exact=True)
    manifest = read_manifest(work / "killed")
    assert len(manifest["sessions"]) == 2 and manifest["status"] == "complete"
    assert not [p for p in (work / "killed").rglob(".*") if p.name != ".lock"]  # no temporary file left


def test_report_of_a_tuning(reference: tuple[dict, pd.DataFrame, str], work: Path) -> None:
    orchestrate("report", str(work / "reference"), cwd=work)
    plots = sorted(p.name for p in (work / "reference" / "plots").glob("*.png"))
    assert plots == ["metrics_vs_q.a.png", "metrics_vs_q.b.png", "tune_convergence.png", "tune_pareto.png",
                     "tune_q.s.png", "tune_q.y.png"]
    page = (work / "reference" / "report.html").read_text()
    assert "<h2>Defaults against tuned values</h2>" in page and "objective on the tuning scenarios (worst)" in page
    assert f"<td>{reference[0]['best']['objective']:.6g}</td>" in page


# -- scoring and the Pareto front, by hand ---------------------------------------------------------

def test_pareto_front_of_a_hand_made_table() -> None:
    points = np.array([[1.0, 5.0], [2.0, 3.0], [3.0, 4.0], [4.0, 1.0], [2.0, 3.0], [5.0, 5.0], [np.nan, 0.0],
                       [1.0, 6.0], [0.5, 7.0]])
    # [3, 4] and [5, 5] are dominated by [2, 3]; [1, 6] by [1, 5] (equal, then worse); NaN is never on it;
    # the two equal rows [2, 3] do not dominate each other.
    np.testing.assert_array_equal(pareto_front(points), [True, True, False, True, True, False, False, False, True])
    three = np.array([[1.0, 1.0, 9.0], [1.0, 9.0, 1.0], [9.0, 1.0, 1.0], [2.0, 2.0, 9.0], [1.0, 1.0, 1.0]])
    np.testing.assert_array_equal(pareto_front(three), [False, False, False, False, True])
    np.testing.assert_array_equal(pareto_front(three[:4]), [True, True, True, False])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(*[st.integers(0, 4)] * 3), min_size=1, max_size=25))
def test_pareto_front_is_exactly_the_non_dominated_rows(rows: list) -> None:
    points = np.array(rows, dtype=float)
    dominated = [any(all(q <= p) and any(q < p) for q in points) for p in points]
    np.testing.assert_array_equal(pareto_front(points), np.logical_not(dominated))


def test_score_of_hand_made_records() -> None:
    tune = TuneSettings((TunedParameter("c.k", 0.1, 1.0),), {"s.x.iae": 1.0, "c.u.energy": 0.5}, Budget(seconds=1.0),
                        constraints=(Constraint("c.u.peak", max=10.0),), penalty=1000.0, aggregate="worst")
    ok = {"status": "ok", "error": "", "metrics": {"s.x.iae": 2.0, "c.u.energy": 4.0, "c.u.peak": 9.0}}
    worse = {"status": "ok", "error": "", "metrics": {"s.x.iae": 3.0, "c.u.energy": 1.0, "c.u.peak": 12.5}}
    failed = {"status": "failed", "error": "c at t = 0.2: boom", "metrics": dict.fromkeys(ok["metrics"], math.nan)}
    both = score_candidate([ok, ok], tune)
    assert (both.objective, both.score, both.feasible, both.per_scenario) == (4.0, 4.0, True, (4.0, 4.0))
    violated = score_candidate([ok, worse], tune)
    assert not violated.feasible and violated.score == 1000.0 + 2.5 and math.isnan(violated.objective)
    assert violated.reason == "scenario 1: c.u.peak = 12.5 > max 10" and violated.per_scenario == (4.0, 3.5)
    assert violated.metrics == {"s.x.iae": 3.0, "c.u.energy": 4.0, "c.u.peak": 12.5}  # the worst of each
    broken = score_candidate([failed, worse], tune, ["a", "b"])
    assert broken.score == 1000.0 * 2 + 2.5 and broken.failed == 1
    assert broken.reason == "scenario a: c at t = 0.2: boom; scenario b: c.u.peak = 12.5 > max 10"
    mean = score_candidate([ok, {**ok, "metrics": {**ok["metrics"], "s.x.iae": 6.0}}],
                           TuneSettings(tune.parameters, tune.objective, tune.budget, aggregate="mean"))
    assert mean.objective == 6.0 and mean.metrics["s.x.iae"] == 4.0


# -- bad [tune] tables ------------------------------------------------------------------------------

BAD = [
    ("unknown [tune] key", quadratic(tune="sed = 1"),
     r"unknown key 'sed' in \[tune\]; did you mean 'seed'\? \(valid keys: parameters, objective, budget, "
     r"constraints, seed, penalty, aggregate, popsize, tol, polish, pareto, scenarios, holdout\)"),
    ("unknown parameter key", quadratic(parameters='"q.a" = { low = -1.0, hihg = 1.0 }'),
     r"unknown key 'hihg' in \[tune.parameters\] 'q.a'; did you mean 'high'\? \(valid keys: low, high, scale\)"),
    ("bounds reversed", quadratic(parameters='"q.a" = { low = 1.0, high = -1.0 }'),
     r"\[tune.parameters\] 'q.a': expected low < high, received low = 1.0, high = -1.0"),
    ("log scale from 0", quadratic(parameters='"q.b" = { low = 0.0, high = 1.0, scale = "log" }'),
     r"\[tune.parameters\] 'q.b': scale = \"log\" expects 0 < low, received low = 0.0"),
    ("unknown scale", quadratic(parameters='"q.b" = { low = 0.1, high = 1.0, scale = "logarithmic" }'),
     r"\[tune.parameters\] 'q.b': unknown scale 'logarithmic'; expected one of 'linear', 'log'"),
    ("bound not a number", quadratic(parameters='"q.a" = { low = "zero", high = 1.0 }'),
     r"\[tune.parameters\] 'q.a' low: expected a finite number, received 'zero' \(str\)"),
    ("unknown variable", quadratic(parameters='"q.aa" = { low = 0.0, high = 1.0 }'),
     r"unknown variable of q \(Quadratic.fmu\) 'aa' in \[tune.parameters\] 'q.aa'; did you mean 'a'"),
    ("unknown instance", quadratic(parameters='"p.a" = { low = 0.0, high = 1.0 }'),
     r"unknown instance 'p' in \[tune.parameters\] 'p.a'; expected one of 'q'"),
    ("an output is not a parameter", quadratic(parameters='"q.y" = { low = 0.0, high = 1.0 }'),
     r"q.y cannot be given a start value: expected a parameter, an input"),
    ("unknown objective metric", quadratic().replace('"q.y.peak" = 1.0', '"q.y.peek" = 1.0'),
     r"unknown metric column 'q.y.peek' in \[tune.objective\]; did you mean 'q.y.peak'.*\(the \[metrics\] table "
     r"makes the columns '<instance.variable>.<metric>'\)"),
    ("objective weight not a number", quadratic().replace('"q.y.peak" = 1.0', '"q.y.peak" = "high"'),
     r"\[tune.objective\] 'q.y.peak': expected a finite number, received 'high' \(str\)"),
    ("unknown constraint key", quadratic(tune='[tune.constraints]\n"q.s.peak" = { limit = 1.0 }'),
     r"unknown key 'limit' in \[tune.constraints\] 'q.s.peak'; did you mean 'min'\? \(valid keys: max, min\)"),
    ("constraint without a bound", quadratic(tune='[tune.constraints]\n"q.s.peak" = {}'),
     r"\[tune.constraints\] 'q.s.peak': expected max = <limit> and/or min = <limit>, received neither"),
    ("constraint bounds reversed", quadratic(tune='[tune.constraints]\n"q.s.peak" = { min = 2.0, max = 1.0 }'),
     r"\[tune.constraints\] 'q.s.peak': expected min <= max, received min = 2.0, max = 1.0"),
    ("constraint on an unknown metric", quadratic(tune='[tune.constraints]\n"q.s.energie" = { max = 1.0 }'),
     r"unknown metric column 'q.s.energie' in \[tune.constraints\]; did you mean 'q.s.energy' or "),
    ("budget missing", quadratic().replace("[tune.budget]\nevaluations = 150", ""),
     r"\[tune.budget\] is missing: expected it in \[tune\]"),
    ("empty budget", quadratic().replace("evaluations = 150", ""),
     r"\[tune.budget\]: expected evaluations = <count> and/or seconds = <wall time>, received neither"),
    ("budget below one population", quadratic(evaluations=40),
     r"\[tune\]: budget evaluations: expected at least 50 \(one population of max\(5, popsize 10 x 2 parameters\) = "
     r"20 \+ polish 30\), received 40"),
    ("pareto of one metric", quadratic().replace('pareto = ["q.y.peak", "q.s.peak"]', 'pareto = ["q.y.peak"]'),
     r"\[tune\]: pareto: expected 2 or 3 metric columns, received 1"),
    ("unknown aggregate", quadratic(tune='aggregate = "median"'),
     r"\[tune\]: unknown aggregate 'median'; did you mean 'mean'\?"),
    ("polish smaller than a simplex", quadratic(polish=2),
     r"\[tune\]: polish: expected 0 \(none\) or at least 3 evaluations \(a simplex of 2 parameters has 3 points\)"),
    ("seed not an integer", quadratic().replace("seed = 3", 'seed = "one"'),
     r"\[tune\] seed: expected an integer, received 'one' \(str\)"),
    ("scenario axis that is also tuned", quadratic(scenarios='[tune.scenarios.axes]\n"q.a" = { values = [0.1] }'),
     r"\[tune.scenarios.axes\] 'q.a' is also in \[tune.parameters\]; expected a tuned parameter or a scenario value"),
    ("unknown scenario variable", quadratic(scenarios='[tune.scenarios.axes]\n"q.wieght" = { values = [1.0] }'),
     r"unknown variable of q \(Quadratic.fmu\) 'wieght' in \[tune.scenarios.axes\] 'q.wieght'; did you mean "
     r"'weight'\?"),
    ("unknown holdout key", quadratic(scenarios='[tune.holdout]\nmdoe = "zip"'),
     r"unknown key 'mdoe' in \[tune.holdout\]; did you mean 'mode'\?"),
    ("a [sweep] table", quadratic(extra='[sweep]\nmode = "grid"'),
     r"\[sweep\]: a tune file gives its scenarios in \[tune.scenarios\] \(the keys of \[sweep\]\); expected no "
     r"\[sweep\] table"),
    ("no [tune] table", quadratic().split("[tune]")[0],
     r"\[tune\] is missing: expected a \[tune\] table with \[tune.parameters\], \[tune.objective\] and "
     r"\[tune.budget\]"),
]


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize(("text", "message"), [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_tune_tables_are_refused_before_any_run(text: str, message: str, work: Path,
                                                    capsys: pytest.CaptureFixture) -> None:
    path = work / "bad.toml"
    path.write_text(text, encoding="utf-8")
    before = snapshot(work)
    status = main(["tune", str(path), "--out", str(work / "bad")])
    err = capsys.readouterr().err
    assert status == 2, err
    assert err.startswith(f"orchestrate: error: {path}: ") and err.count("\n") == 1, err
    assert len(re.findall(message, err)) == 1, err
    assert snapshot(work) == before and not (work / "bad").exists()


def test_a_tune_file_is_not_a_sweep_file(work: Path, capsys: pytest.CaptureFixture) -> None:
    (work / "as-sweep.toml").write_text(quadratic(), encoding="utf-8")
    assert main([str(work / "as-sweep.toml")]) == 2
    assert ("[tune]: a file with a [tune] table is a tuning; expected orchestrate tune FILE (or a sweep file "
            "without [tune])") in capsys.readouterr().err


def test_the_example_is_valid(tmp_path: Path) -> None:
    plan = prepare_tune(load_tune(EXAMPLE), tmp_path / "out")
    assert plan.spec.sweep.name == "tune_cart_pendulum" and (len(plan.scenarios), len(plan.holdout)) == (2, 4)
    assert dict(plan.defaults) == {"controller.alpha1": 0.3, "controller.beta1": 0.3, "controller.alpha_bar": 3.0,
                                   "controller.beta_bar": 3.0}
    assert plan.spec.tune.generations == 4 and not (tmp_path / "out").exists()
