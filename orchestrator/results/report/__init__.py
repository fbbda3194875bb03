"""The report of a finished sweep (``orchestrate report results/<name>``): PNG plots and report.html.

Written into the results folder: ``plots/*.png`` and ``report.html``, the answer first: the
comparison of the runs by their key metrics (settling time and IAE of each tracked signal, peak,
energy and total variation of each effort signal; 4 significant digits, units in the headers, the
best run of each column marked), then the figures, then the detail tables (each metric's unit,
definition, target and band, best and worst run; every run with every metric), and last, collapsed,
what was run (instances, connections, settings, fixed and swept values). Units come from the
results manifest (:mod:`.units`), so the report needs no FMU. Plots:

- ``time_<signal>.png``: time history of each chosen signal (default: the metric signals),
  one line per run for up to :data:`MAX_LINES` runs, else the min-max envelope and the
  median of each group of runs (a group per value of the non-numeric axes, e.g. per system);
  a signal with a settling band gets a second panel, its error zoomed on the band.
- ``metrics_vs_<axis>.png``: every metric against each numeric axis, one colour per group;
  the axis is logarithmic when its values are positive and span two decades or more. Axes
  equal in every run share one plot, named after the first.
- ``metrics_by_<axis>.png``: every metric per value of each non-numeric axis (bars: the
  mean, whiskers: min and max over that value's runs, where it has several).
- ``heatmap_<metric>.png``: for a sweep with exactly two numeric axes, the headline metrics
  (settling time and IAE of each tracked signal, energy of each effort signal) over the
  two axes, one panel per group; failed or unsettled cells are grey.

Failed runs appear in the table only; the plots show the successful runs.

A tuning's folder (``orchestrate tune``) gets, instead of the time histories, heat maps and
bars over all of its runs:

- ``tune_<signal>.png``: the defaults against the tuned values, one panel per scenario
  (tuning and held-out).
- ``tune_convergence.png``: the objective of every feasible candidate in evaluation order,
  the best so far and the defaults' (infeasible candidates as ticks along the bottom).
- ``tune_pareto.png``: with ``pareto``, every feasible candidate in the plane of two metrics
  (three panels for three), the non-dominated ones joined.
- ``metrics_vs_<parameter>.png`` for each tuned parameter, one colour per scenario.

and report.html tables of the defaults against the tuned values, on the tuning and on the
held-out scenarios, and of every candidate.

One module per job: :mod:`.shape` (the tables, pandas), :mod:`.units`, :mod:`.plots`
(matplotlib) and :mod:`.page` (the HTML); this one puts the page together.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from ...errors import unknown_name
from ...paths import check_folder_target
from ..atomic import atomic_write
from ..folder import check_intact, read_run, read_summary
from ..schema import CANDIDATES, PLOTS, REPORT, TUNE_RESULT, Manifest
from . import page, plots, shape
from .plots import MAX_LINES
from .shape import best_and_worst, equal_axes
from .units import read_units

__all__ = ["MAX_LINES", "best_and_worst", "equal_axes", "read_units", "write_report"]

_HEADLINE = ("settling_time", "iae", "energy")  # the metrics of the heat maps


def write_report(folder: str | Path, signals: Sequence[str] | None = None) -> Path:
    """Write the plots and report.html of a finished sweep or tuning; return the path of report.html.

    Args:
        folder: the results folder.
        signals: the signals of the time histories (default: the metric signals, else the
            first four recorded signals).

    Raises:
        ConfigError: not a finished sweep's results folder, a damaged one (naming the
            damaged files), an unknown signal, or a folder that cannot be written.
    """
    folder = Path(folder)
    manifest = check_intact(folder)
    summary = read_summary(folder)
    check_folder_target(folder / PLOTS, "the report's folder", "make a copy of the results folder elsewhere")
    axes = list(manifest.axes)
    metrics = [c for c in manifest.metric_columns if c in summary.columns]
    recorded = [c for c in read_run(folder, int(summary["run"].iloc[0])).columns if c != "time"]
    if signals:
        for signal in signals:
            if signal not in recorded:
                raise unknown_name("signal", signal, recorded, f"in {folder}")
    else:
        signals = list(dict.fromkeys(m["signal"] for m in manifest.metrics)) or recorded[:4]
    (folder / PLOTS).mkdir(exist_ok=True)
    if manifest.is_tuning:
        text = _tune_page(folder, manifest, summary, signals, metrics)
    else:
        text = _sweep_page(folder, manifest, summary, signals, axes, metrics)
    path = folder / REPORT
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return path


def _tune_page(folder: Path, manifest: Manifest, summary: pd.DataFrame, signals: Sequence[str],
               metrics: Sequence[str]) -> str:
    result = json.loads((folder / TUNE_RESULT).read_text(encoding="utf-8"))
    candidates = pd.read_parquet(folder / CANDIDATES)
    best = result["best"]["candidate"]
    tuned = [p["key"] for p in manifest.tune["parameters"]]
    ok = summary[summary["status"] == "ok"]
    units = read_units(manifest).units
    histories = [plots.tune_history(folder, s, ok, best, units) for s in signals]
    search = [plots.convergence(folder, candidates, result["default"]["objective"] or math.nan)]
    if manifest.tune["pareto"]:
        search.append(plots.pareto(folder, candidates, manifest.tune["pareto"], best))
    against = [plots.against(folder, key, ok, tuned, metrics, ["scenario"], units) for key in tuned] if len(ok) else []
    table = candidates.to_html(index=False, na_rep="NaN", float_format=lambda v: f"{v:.6g}", border=0)
    return page.page(manifest, summary, folder, [("Defaults against tuned values", page.tune_comparison(manifest, result))],
                     [("Defaults and tuned values", histories), ("Search", search),
                      ("Metrics against the tuned parameters", against)], [("Candidates", table)])


def _sweep_page(folder: Path, manifest: Manifest, summary: pd.DataFrame, signals: Sequence[str], axes: Sequence[str],
                metrics: Sequence[str]) -> str:
    ok = summary[summary["status"] == "ok"]
    numeric, categorical = shape.split_axes(summary, axes)
    failed = len(summary) - len(ok)
    units, unreadable, recorded = read_units(manifest)
    bands = {s: [m for m in manifest.metrics if m["signal"] == s and m.get("band")] for s in signals}
    histories = [plots.time_history(folder, s, ok, axes, categorical, failed, bands[s], units)
                 for s in signals] if len(ok) else []
    # Axes swept together (equal in every run) get one plot, labelled with all of their names.
    together = shape.equal_axes(summary, numeric)
    against = [plots.against(folder, group, ok, axes, metrics, categorical, units)
               for group in together] if metrics and len(ok) else []
    by = [(f"Metrics by {a}", [plots.by(folder, a, ok, metrics, units)]) for a in categorical] \
        if metrics and len(ok) else []
    headline = [c for c in metrics if c.rsplit(".", 1)[1] in _HEADLINE]
    heat = [plots.heat_map(folder, m, summary, numeric[0], numeric[1], categorical, units) for m in headline] \
        if len(together) == 2 and len(numeric) == 2 and manifest.mode == "grid" else []
    run = page.what_was_run(manifest, summary, units)
    if not recorded:
        run += ("<p>" + html.escape("This folder's manifest was written before units were recorded: they were read "
                                    "from its FMU files" + (", and could not be from " + ", ".join(unreadable)
                                                            if unreadable else "")) + ".</p>")
    details = ([("Metrics", page.metrics_table(manifest, ok, metrics, units))] if metrics else []) + [
        ("Summary", page.runs_table(summary, metrics, units))]
    return page.page(manifest, summary, folder, [("Comparison", page.comparison(summary, axes, metrics, units))],
                     [("Time histories", histories), ("Metrics against the swept parameters", against), *by,
                      ("Heat maps", heat)], details, run)
