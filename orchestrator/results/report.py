"""The report of a finished sweep (``orchestrate report results/<name>``): PNG plots and report.html.

Written into the results folder: ``plots/*.png`` and ``report.html``, which shows them after
what was run (instances, connections, settings, fixed and swept values) and the metric table
(unit, definition, target and band, best and worst run), before the summary table. Units come
from the FMUs' model descriptions (the files the manifest names). Plots:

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

Length: the plots and the HTML page of one folder are read by one reader, section by
section in page order; each function draws or writes one piece, so splitting the module
would split the page, not a concern.
"""

from __future__ import annotations

import html
import json
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.figure import Figure

from fmpy import read_model_description

from ..errors import counted, unknown_name
from ..paths import check_folder_target
from ..study.metrics import DEFINITIONS, metric_unit
from .atomic import atomic_write
from .folder import check_intact, read_run, read_summary
from .schema import CANDIDATES, PLOTS, REPORT, REPORT_MARK, TUNE_RESULT, Manifest

__all__ = ["MAX_LINES", "best_and_worst", "equal_axes", "read_units", "write_report"]

MAX_LINES = 10
"""Most runs drawn one line each in a time history; more are drawn as envelopes."""
_LOG_SPAN = 100.0  # positive axis values spanning this ratio or more get a log scale
_HEADLINE = ("settling_time", "iae", "energy")
_COLUMNS = 3  # subplots per row
_ZOOM = 10.0  # the error panel of a time history shows +-_ZOOM band widths


def _file_name(name: str) -> str:
    return re.sub(r"[^\w.-]", "_", name)


def _save(figure: Figure, path: Path) -> None:
    figure.tight_layout()
    atomic_write(path, lambda tmp: figure.savefig(tmp, format="png", dpi=110))


def _grid(count: int, size: tuple[float, float] = (4.2, 3.0)) -> tuple[Figure, list]:
    rows = -(-count // _COLUMNS)
    columns = min(count, _COLUMNS)
    figure = Figure(figsize=(size[0] * columns, size[1] * rows))
    axes = figure.subplots(rows, columns, squeeze=False).ravel()
    for extra in axes[count:]:
        extra.set_visible(False)
    return figure, list(axes[:count])


def _describe(keys: Sequence[str], values: Sequence[object]) -> str:
    return ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in zip(keys, values))


def _label(row: pd.Series, keys: Sequence[str]) -> str:
    values = _describe(keys, [row[k] for k in keys])
    return f"run {row['run']}" + (f": {values}" if values else "")


def _groups(frame: pd.DataFrame, keys: Sequence[str]) -> list[tuple[str, pd.DataFrame]]:
    """The rows grouped by the values of ``keys``, each with a label ('' for one group of all)."""
    if not keys:
        return [("", frame)]
    grouped = frame.groupby(list(keys), sort=False)
    return [(_describe(keys, key if isinstance(key, tuple) else (key,)), part) for key, part in grouped]


def read_units(manifest: Manifest | Mapping[str, Any]) -> tuple[dict[str, str], list[str]]:
    """The unit of every variable of the folder's systems, by ``instance.variable``, from the FMUs' model descriptions.

    ``manifest`` is the folder's manifest, typed or as its JSON object.

    Returns:
        the units, and the FMU files that could not be read (moved or deleted since the sweep):
        their variables have no unit in the report.
    """
    if not isinstance(manifest, Manifest):
        manifest = Manifest.from_json(manifest)
    units: dict[str, str] = {}
    unreadable: list[str] = []
    for system in manifest.systems.values():
        for component in system["components"]:
            try:
                description = read_model_description(component["fmu"])
            except Exception:  # noqa: BLE001 - any unreadable file only costs the units
                unreadable.append(component["fmu"])
                continue
            for variable in description.modelVariables:
                declared = getattr(variable, "declaredType", None)
                unit = getattr(variable, "unit", None) or getattr(declared, "unit", None)
                if unit:
                    units.setdefault(f"{component['name']}.{variable.name}", unit)
    return units, list(dict.fromkeys(unreadable))


def _with_unit(name: str, unit: str | None) -> str:
    return f"{name} [{unit}]" if unit else name


def _column_unit(column: str, units: dict[str, str]) -> str | None:
    """The unit of a summary metric column ``instance.variable.metric``."""
    signal, metric = column.rsplit(".", 1)
    return metric_unit(metric, units.get(signal))


def _metric_axis(ax: object, metric: str, values: pd.Series, units: dict[str, str]) -> None:
    ax.set_ylabel(_with_unit(metric, _column_unit(metric, units)), fontsize=8)
    ax.grid(True, alpha=0.3)
    if values.isna().all():  # e.g. a settling time when no run settled within the stop time
        ax.text(0.5, 0.5, "no finite value", transform=ax.transAxes, ha="center", va="center", color="grey")


def _curves(ax: object, curves: Sequence[tuple[str, np.ndarray, np.ndarray]], envelopes: bool) -> None:
    """One line per (label, time, values), or for ``envelopes`` values of shape (runs, samples): the
    median and the min-max band."""
    for (label, time, values), color in zip(curves, colormaps["tab10"].colors * 10):
        if envelopes:
            ax.fill_between(time, values.min(axis=0), values.max(axis=0), color=color, alpha=0.25, linewidth=0)
            ax.plot(time, np.median(values, axis=0), color=color, linewidth=1.5, label=label)
        else:
            ax.plot(time, values, color=color, linewidth=1.2, label=label)


def _time_history(folder: Path, signal: str, ok: pd.DataFrame, axes: Sequence[str], categorical: Sequence[str],
                  failed: int, bands: Sequence[dict], units: dict[str, str]) -> Path:
    """The time history of ``signal``; with a settling band (``bands``: the signal's manifest metric
    entries), a second panel of the error e = signal - target zoomed on the band, the band drawn in."""
    unit = units.get(signal)
    spec = bands[0] if bands else None
    envelopes = len(ok) > MAX_LINES
    if envelopes:
        parts = [(f"{name + ': ' if name else ''}median and min-max of {len(part)} runs", list(part["run"]))
                 for name, part in _groups(ok, categorical)]
    else:
        parts = [(_label(row, axes), [row["run"]]) for _, row in ok.iterrows()]
    curves, errors = [], []
    for label, runs in parts:
        series = [read_run(folder, int(r)) for r in runs]
        values = np.vstack([r[signal].to_numpy(dtype=np.float64) for r in series])
        time = series[0]["time"].to_numpy()
        curves.append((label, time, values if envelopes else values[0]))
        if spec is not None:
            target = (np.vstack([r[spec["target"]].to_numpy(dtype=np.float64) for r in series])
                      if isinstance(spec["target"], str) else float(spec["target"]))
            error = values - target
            errors.append((label, time, error if envelopes else error[0]))
    figure = Figure(figsize=(8, 6.5 if spec else 4.5))
    ax, *zoom = figure.subplots(2 if spec else 1, 1, squeeze=False, sharex=True,
                                gridspec_kw={"height_ratios": [2, 1.2]} if spec else None).ravel()
    _curves(ax, curves, envelopes)
    if spec is not None:
        band = spec["band"]
        label = f"settling band \u00b1{band:g}{' ' + unit if unit else ''}"
        if isinstance(spec["target"], str):
            label += f" around {spec['target']}"
        else:
            ax.axhspan(spec["target"] - band, spec["target"] + band, color="tab:green", alpha=0.3, linewidth=0,
                       label=label)
        (zoom,) = zoom
        zoom.axhspan(-band, band, color="tab:green", alpha=0.3, linewidth=0, label=label)
        _curves(zoom, errors, envelopes)
        zoom.set_ylim(-_ZOOM * band, _ZOOM * band)
        zoom.set_ylabel(_with_unit(f"e = {signal} - {_value(spec['target'])}", unit), fontsize=8)
        zoom.set_title(f"error, zoomed on the band (\u00b1{_ZOOM:g} band widths)", fontsize=8)
        zoom.grid(True, alpha=0.3)
        zoom.set_xlabel("time [s]")
        zoom.legend(handles=zoom.patches[:1], fontsize=7, loc="upper right")
    else:
        ax.set_xlabel("time [s]")
    ax.set_ylabel(_with_unit(signal, unit))
    ax.grid(True, alpha=0.3)
    ax.set_title(signal + (f" ({failed} failed runs not shown)" if failed else ""))
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="best")
    path = folder / PLOTS / f"time_{_file_name(signal)}.png"
    _save(figure, path)
    return path


def equal_axes(frame: pd.DataFrame, axes: Sequence[str]) -> list[list[str]]:
    """``axes`` grouped by equal columns of ``frame`` (e.g. four gains swept together), in order."""
    groups: list[list[str]] = []
    for axis in axes:
        same = next((g for g in groups if frame[g[0]].equals(frame[axis])), None)
        if same is None:
            groups.append([axis])
        else:
            same.append(axis)
    return groups


def _against(folder: Path, axis: str | Sequence[str], ok: pd.DataFrame, axes: Sequence[str], metrics: Sequence[str],
             categorical: Sequence[str], units: dict[str, str] | None = None) -> Path:
    """Every metric against ``axis``, or against a group of axes that are equal in every run (one plot for all)."""
    units = units or {}
    together = [axis] if isinstance(axis, str) else list(axis)
    axis = together[0]
    figure, panels = _grid(len(metrics))
    values = ok[axis].to_numpy(dtype=np.float64)
    logarithmic = len(values) and values.min() > 0 and values.max() / values.min() >= _LOG_SPAN
    # A line per combination of the other axes where that makes a few lines; else points per group.
    groups = _groups(ok, [a for a in axes if a not in together])
    lines = len(groups) <= MAX_LINES and all(len(part) > 1 for _, part in groups)
    if not lines:
        groups = _groups(ok, [c for c in categorical if c != axis])
    for metric, ax in zip(metrics, panels):
        for name, part in groups:
            order = part.sort_values(axis)
            ax.plot(order[axis], order[metric], marker="o", markersize=3, linewidth=0.8,
                    linestyle="-" if lines else "none", label=name or None)
        ax.set_xscale("log" if logarithmic else "linear")
        ax.set_xlabel("\n= ".join(_with_unit(a, units.get(a)) for a in together), fontsize=8)  # a name a line: fits its panel
        _metric_axis(ax, metric, ok[metric], units)
    if panels and panels[0].get_legend_handles_labels()[0]:
        panels[0].legend(fontsize=7)
    path = folder / PLOTS / f"metrics_vs_{_file_name(axis)}.png"
    _save(figure, path)
    return path


def _by(folder: Path, axis: str, ok: pd.DataFrame, metrics: Sequence[str], units: dict[str, str] | None = None) -> Path:
    """Every metric per value of ``axis``: the mean, with min-max whiskers where a value has several runs."""
    figure, panels = _grid(len(metrics))
    stats = ok.groupby(axis, sort=False)[list(metrics)].agg(["mean", "min", "max", "count"])
    names = [str(v) for v in stats.index]
    positions = np.arange(len(names))
    for metric, ax in zip(metrics, panels):
        mean, low, high = (stats[(metric, s)].to_numpy() for s in ("mean", "min", "max"))
        # The mean of equal values can land an ulp outside [min, max]; matplotlib refuses negative yerr.
        spread = np.clip(np.vstack([mean - low, high - mean]), 0.0, None)
        # A bar of one run is its value: a whisker would claim a spread there is none of.
        several = stats[(metric, "count")].to_numpy() > 1
        ax.bar(positions, mean, color="tab:blue", alpha=0.8)
        if several.any():
            ax.errorbar(positions[several], mean[several], yerr=spread[:, several], fmt="none", ecolor="black",
                        capsize=3, linewidth=1)
        ax.set_xticks(positions, names, rotation=30, ha="right", fontsize=7)
        ax.set_xlabel(axis, fontsize=8)
        _metric_axis(ax, metric, ok[metric], units or {})
    path = folder / PLOTS / f"metrics_by_{_file_name(axis)}.png"
    _save(figure, path)
    return path


def _heat_map(folder: Path, metric: str, frame: pd.DataFrame, rows: str, columns: str,
              categorical: Sequence[str], units: dict[str, str]) -> Path:
    groups = _groups(frame, categorical)
    figure, panels = _grid(len(groups), size=(5.0, 4.2))
    for (name, part), ax in zip(groups, panels):
        table = part.pivot_table(index=rows, columns=columns, values=metric, aggfunc="mean", dropna=False)
        image = ax.imshow(np.ma.masked_invalid(table.to_numpy(dtype=np.float64)), origin="lower", aspect="auto",
                          cmap=colormaps["viridis"].with_extremes(bad="lightgrey"))
        ax.set_xticks(range(len(table.columns)), [f"{v:.3g}" for v in table.columns], rotation=45, fontsize=7)
        ax.set_yticks(range(len(table.index)), [f"{v:.3g}" for v in table.index], fontsize=7)
        ax.set_xlabel(_with_unit(columns, units.get(columns)))
        ax.set_ylabel(_with_unit(rows, units.get(rows)))
        ax.set_title(f"{metric}" + (f" ({name})" if name else ""), fontsize=9)
        figure.colorbar(image, ax=ax, label=_column_unit(metric, units) or "")
    path = folder / PLOTS / f"heatmap_{_file_name(metric)}.png"
    _save(figure, path)
    return path


def _tune_history(folder: Path, signal: str, summary: pd.DataFrame, best: int, units: dict[str, str]) -> Path:
    scenarios = list(dict.fromkeys(summary["scenario"]))
    figure, panels = _grid(len(scenarios))
    for scenario, ax in zip(scenarios, panels):
        for candidate, label, style in ((0, "defaults", "--"), (best, f"tuned (candidate {best})", "-")):
            rows = summary[(summary["candidate"] == candidate) & (summary["scenario"] == scenario)]
            if len(rows):
                series = read_run(folder, int(rows["run"].iloc[0]))
                ax.plot(series["time"], series[signal], style, linewidth=1.1, label=label)
        ax.set_title(scenario, fontsize=9)
        ax.set_xlabel("time [s]", fontsize=8)
        ax.set_ylabel(_with_unit(signal, units.get(signal)), fontsize=8)
        ax.grid(True, alpha=0.3)
    panels[0].legend(fontsize=7)
    path = folder / PLOTS / f"tune_{_file_name(signal)}.png"
    _save(figure, path)
    return path


def _convergence(folder: Path, candidates: pd.DataFrame, default: float) -> Path:
    figure = Figure(figsize=(8, 4.5))
    ax = figure.subplots()
    feasible = candidates[candidates["feasible"]]
    ax.plot(feasible["candidate"], feasible["objective"], "o", markersize=3, alpha=0.6, label="feasible candidates")
    best = candidates["objective"].where(candidates["feasible"]).cummin().ffill()
    ax.step(candidates["candidate"], best, where="post", color="tab:red", label="best so far")
    if math.isfinite(default):
        ax.axhline(default, color="black", linestyle="--", linewidth=1, label="defaults")
    infeasible = candidates[~candidates["feasible"]]
    if len(infeasible):
        ax.plot(infeasible["candidate"], np.zeros(len(infeasible)), "|", color="tab:grey", markersize=8,
                transform=ax.get_xaxis_transform(), label=f"infeasible ({len(infeasible)})")
    ax.set_xlabel("candidate (evaluation order)")
    ax.set_ylabel("objective")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    path = folder / PLOTS / "tune_convergence.png"
    _save(figure, path)
    return path


def _pareto(folder: Path, candidates: pd.DataFrame, metrics: Sequence[str], best: int) -> Path:
    pairs = [(0, 1)] if len(metrics) == 2 else [(0, 1), (0, 2), (1, 2)]
    figure, panels = _grid(len(pairs), size=(5.0, 4.2))
    feasible = candidates[candidates["feasible"]]
    front = feasible[feasible["pareto"]]
    for (i, j), ax in zip(pairs, panels):
        x, y = metrics[i], metrics[j]
        ax.plot(feasible[x], feasible[y], "o", color="tab:grey", markersize=3, alpha=0.5, label="feasible candidates")
        ordered = front.sort_values([x, y])
        ax.plot(ordered[x], ordered[y], "o-" if len(pairs) == 1 else "o", color="tab:red", markersize=4,
                linewidth=1, label=f"non-dominated ({len(front)})")
        for candidate, marker, label in ((0, "s", "defaults"), (best, "*", "tuned")):
            row = feasible[feasible["candidate"] == candidate]
            if len(row):
                ax.plot(row[x], row[y], marker, color="black", markersize=9, label=label)
        ax.set_xlabel(x, fontsize=8)
        ax.set_ylabel(y, fontsize=8)
        ax.grid(True, alpha=0.3)
    panels[0].legend(fontsize=7)
    path = folder / PLOTS / "tune_pareto.png"
    _save(figure, path)
    return path


def _number(value: float | None) -> str:
    return "infeasible" if value is None else f"{value:.6g}"


def _comparison(manifest: Manifest, result: dict) -> str:
    """The defaults against the tuned values: objectives, each scenario's J_s, the parameters."""
    tune = manifest.tune
    rows = [("", "defaults", f"tuned (candidate {result['best']['candidate']})")]
    groups = [("tuning", result["default"], result["best"], tune["scenarios"])]
    if result["holdout"]:
        groups.append(("held-out", result["holdout"]["default"], result["holdout"]["tuned"], tune["holdout"]))
    for name, default, tuned, scenarios in groups:
        rows.append((f"objective on the {name} scenarios ({tune['aggregate']})", _number(default["objective"]),
                     _number(tuned["objective"])))
        for k, scenario in enumerate(scenarios):
            values = _describe([key for key in scenario if key != "scenario"],
                               [value for key, value in scenario.items() if key != "scenario"])
            rows.append((f"{scenario['scenario']}: {values}", _number(default["per_scenario"][k]),
                         _number(tuned["per_scenario"][k])))
    rows += [(key, f"{result['default']['values'][key]:.6g}", f"{result['best']['values'][key]:.6g}")
             for key in result["best"]["values"]]
    cells = ["<tr>" + "".join(f"<{'th' if i == 0 else 'td'}>{html.escape(c)}</{'th' if i == 0 else 'td'}>"
                              for c in row) + "</tr>" for i, row in enumerate(rows)]
    notes = [f"{name} defaults: {score['reason']}" for name, score in
             (("tuning", result["default"]), ("held-out", result["holdout"].get("default", {})))
             if score.get("reason")]
    return "<table>" + "".join(cells) + "</table>" + "".join(f"<p>{html.escape(n)}</p>" for n in notes)


def _table(header: Sequence[str], rows: Sequence[Sequence[str | tuple[str, str]]]) -> str:
    """An HTML table; a cell is its text, or (text, CSS class)."""
    def cell(value: str | tuple[str, str]) -> str:
        text, css = value if isinstance(value, tuple) else (value, "")
        return f"<td class=\"{css}\">{html.escape(text)}</td>" if css else f"<td>{html.escape(text)}</td>"
    head = "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>"
    return "<table>" + head + "".join("<tr>" + "".join(cell(c) for c in row) + "</tr>" for row in rows) + "</table>"


def _value(value: object) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def _values(column: pd.Series) -> str:
    """The distinct values of a swept axis, all of them if few, else their count and range."""
    distinct = list(dict.fromkeys(column.tolist()))
    if len(distinct) <= 8 or not pd.api.types.is_numeric_dtype(column):
        return ", ".join(_value(v) for v in distinct)
    return f"{len(distinct)} values from {_value(min(distinct))} to {_value(max(distinct))}"


def _what_was_run(manifest: Manifest, summary: pd.DataFrame, units: dict[str, str]) -> str:
    """Each system's instances and connections, its settings, and the fixed and swept values."""
    parts = []
    fixed, axes = manifest.fixed_parameters, manifest.axes

    def start(instance: str, name: str, value: object) -> str:
        key = f"{instance}.{name}"
        unit = units.get(key)
        replaced = " (swept below)" if key in axes else " (replaced by the fixed value below)" if key in fixed else ""
        return f"{name} = {_value(value)}{' ' + unit if unit else ''}{replaced}"

    # Systems of the same instances, connections and settings (e.g. one plant under several
    # controllers) share one description, a column per system.
    alike: dict[str, list[str]] = {}
    for label, system in manifest.systems.items():
        shape = json.dumps([[c["name"] for c in system["components"]], system["connections"], system["settings"]])
        alike.setdefault(shape, []).append(label)
    for labels in alike.values():
        systems = [manifest.systems[label] for label in labels]
        settings = systems[0]["settings"]
        parts.append(f"<h3>{'System' if len(labels) == 1 else 'Systems'} {html.escape(', '.join(labels))}</h3>")
        parts.append(f"<p>{html.escape(settings['coupling'])} coupling, order {html.escape(' → '.join(settings['order']))}, "
                     f"t = {settings['start_time']:g} to {settings['stop_time']:g} s, step {settings['step_size']:g} s, "
                     f"recorded every {settings['output_interval']:g} s</p>")
        parts.append(_table(["instance", *(f"FMU and start values ({label})" for label in labels)], [
            (c["name"], *("; ".join([Path(s["components"][i]["fmu"]).name] + [
                start(c["name"], k, v) for k, v in s["components"][i]["start"].items()]) for s in systems))
            for i, c in enumerate(systems[0]["components"])]))
        parts.append(_table(["from", "to", "unit"], [(source, target, units.get(source, ""))
                                                      for source, target in systems[0]["connections"]]))
    given = [(name, _value(value), units.get(name, "")) for name, value in fixed.items()]
    swept = [(name, _values(summary[name]), units.get(name, "")) for name in axes if name in summary]
    if given:
        parts.append("<h3>Fixed values</h3>" + _table(["parameter", "value", "unit"], given))
    if swept:
        parts.append(f"<h3>Swept values ({html.escape(manifest.mode)})</h3>"
                     + _table(["axis", "values", "unit"], swept))
    return "".join(parts)


def _ranking(ok: pd.DataFrame, column: str) -> pd.Series:
    """What makes a run better on a metric column: smaller is better; the size of a signed error; an
    unsettled run (NaN settling time) is the worst."""
    metric = column.rsplit(".", 1)[1]
    values = ok[column].astype(np.float64)
    if metric == "final_error":
        return values.abs()
    if metric == "settling_time":
        return values.fillna(math.inf)
    return values


def best_and_worst(ok: pd.DataFrame, column: str) -> tuple[list[int], list[int]]:
    """The runs best and worst on ``column`` (ties: all of them); none when every run scores the same."""
    rank = _ranking(ok, column)
    finite = rank.dropna()
    if finite.nunique() < 2:
        return [], []
    return ([int(r) for r in ok["run"][rank == finite.min()]], [int(r) for r in ok["run"][rank == finite.max()]])


def _metrics_table(manifest: Manifest, ok: pd.DataFrame, metrics: Sequence[str], units: dict[str, str]) -> str:
    """Per metric column: unit, definition, target and band, the best and the worst run; notes on zero settling."""
    specs = {m["signal"]: m for m in manifest.metrics}
    rows, notes = [], []
    for column in metrics:
        signal, metric = column.rsplit(".", 1)
        spec = specs.get(signal, {})
        where = (f"target {_value(spec['target'])}, band ±{spec['band']:g}"
                 if metric not in ("energy", "peak", "total_variation") and spec.get("band") else "effort")
        best, worst = best_and_worst(ok, column)
        same = f"all runs: {_cell(column, ok[column].iloc[0])}" if len(ok) else "no run succeeded"
        rows.append((column, _column_unit(column, units) or "unknown", DEFINITIONS[metric], where,
                     _runs(ok, column, best) or same, _runs(ok, column, worst) or same))
        if metric == "settling_time":
            zero = ok["run"][ok[column] == 0.0].astype(int).tolist()
            if zero:
                notes.append(f"{column} is 0 in {counted(len(zero), 'run')} of {len(ok)} ({_list(zero)}): the error of "
                             f"{signal} was inside the band ±{spec['band']:g} from the first sample and never left "
                             f"it, so there was nothing to settle. A 0 there means \"never left the band\", not a fast "
                             f"settling; compare those runs by their iae, ise or overshoot instead.")
            never = ok["run"][ok[column].isna()].astype(int).tolist()
            if never:
                notes.append(f"{column} is NaN in {counted(len(never), 'run')} ({_list(never)}): the last sample "
                             f"was outside the band, so the run did not settle within the stop time.")
    table = _table(["metric", "unit", "definition (e = signal - target, u = effort signal)", "target and band",
                    "best run", "worst run"], rows)
    unknown = "" if all(_column_unit(c, units) for c in metrics) else (
        "<p>unknown unit: the FMU's model description gives none, or its file could not be read.</p>")
    return table + unknown + "".join(f'<p class="note">{html.escape(n)}</p>' for n in notes)


def _list(runs: Sequence[int]) -> str:
    shown = ", ".join(str(r) for r in runs[:10])
    return ("run " if len(runs) == 1 else "runs ") + shown + (f" and {len(runs) - 10} more" if len(runs) > 10 else "")


def _runs(ok: pd.DataFrame, column: str, runs: Sequence[int]) -> str:
    if not runs:
        return ""
    value = ok[column][ok["run"] == runs[0]].iloc[0]
    return f"{_list(runs)} ({_cell(column, value)})"


def _cell(column: str, value: object) -> str:
    if column.endswith(".settling_time") and value == 0.0:
        return "0 (never left the band)"
    return "NaN" if isinstance(value, float) and math.isnan(value) else _value(value)


def _runs_table(summary: pd.DataFrame, metrics: Sequence[str], units: dict[str, str]) -> str:
    """One row per run, metric columns with their units; each metric's best cells green, worst red."""
    ok = summary[summary["status"] == "ok"]
    marks = {}
    for column in metrics:
        best, worst = best_and_worst(ok, column)
        marks |= {(r, column): "best" for r in best} | {(r, column): "worst" for r in worst}
    header = [_with_unit(c, _column_unit(c, units)) if c in metrics else _with_unit(c, units.get(c))
              for c in summary.columns]
    header = [h if h != "wall_time" else "wall_time [s]" for h in header]
    rows = [[(_cell(c, row[c]), marks.get((int(row["run"]), c), "")) for c in summary.columns]
            for _, row in summary.iterrows()]
    legend = '<p><span class="best">green</span>: best run on that metric, <span class="worst">red</span>: worst.</p>'
    return legend + _table(header, rows)


def _html(manifest: Manifest, summary: pd.DataFrame, sections: list[tuple[str, list[Path]]], folder: Path,
          tables: Sequence[tuple[str, str]] = (), runs: str | None = None,
          first: Sequence[tuple[str, str]] = ()) -> str:
    counts = summary["status"].value_counts().to_dict()
    facts = [f"{len(summary)} runs: {counts.get('ok', 0)} ok, {counts.get('failed', 0)} failed",
             f"mode {manifest.mode}" + (f", {manifest.samples} samples, seed {manifest.seed}"
                                           if manifest.samples else ""),
             "systems: " + ", ".join(manifest.systems),
             f"started {manifest.started}, finished {manifest.finished}"]
    parts = [f"<h1>{html.escape(manifest.name)}</h1>"]
    if manifest.description:
        parts.append(f"<p>{html.escape(manifest.description)}</p>")
    parts.append("<ul>" + "".join(f"<li>{html.escape(f)}</li>" for f in facts) + "</ul>")
    for title, table in first:
        parts.append(f"<h2>{html.escape(title)}</h2>")
        parts.append(table)
    for title, images in sections:
        if images:
            parts.append(f"<h2>{html.escape(title)}</h2>")
            parts += [f'<img src="{html.escape(p.relative_to(folder).as_posix())}" alt="{html.escape(p.stem)}">'
                      for p in images]
    for title, table in tables:
        parts.append(f"<h2>{html.escape(title)}</h2>")
        parts.append(table)
    parts.append("<h2>Summary</h2>")
    parts.append(runs if runs is not None else
                 summary.to_html(index=False, na_rep="NaN", float_format=lambda v: f"{v:.6g}", border=0))
    style = ("body{font-family:sans-serif;margin:2em} img{max-width:100%;display:block;margin:1em 0}"
             "table{border-collapse:collapse;font-size:12px;margin:0.5em 0} td,th{border:1px solid #ccc;padding:2px 6px}"
             ".best{background:#c8f0c8} .worst{background:#f6c6c6} .note{background:#fff6d5;padding:4px}")
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\">{REPORT_MARK}"
            f"<title>{html.escape(manifest.name)}</title><style>{style}</style></head><body>\n"
            + "\n".join(parts) + "\n</body></html>\n")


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
        page = _tune_page(folder, manifest, summary, signals, metrics)
    else:
        page = _sweep_page(folder, manifest, summary, signals, axes, metrics)
    path = folder / REPORT
    atomic_write(path, lambda tmp: tmp.write_text(page, encoding="utf-8"))
    return path


def _tune_page(folder: Path, manifest: Manifest, summary: pd.DataFrame, signals: Sequence[str],
               metrics: Sequence[str]) -> str:
    result = json.loads((folder / TUNE_RESULT).read_text(encoding="utf-8"))
    candidates = pd.read_parquet(folder / CANDIDATES)
    best = result["best"]["candidate"]
    tuned = [p["key"] for p in manifest.tune["parameters"]]
    ok = summary[summary["status"] == "ok"]
    units, _ = read_units(manifest)
    histories = [_tune_history(folder, s, ok, best, units) for s in signals]
    search = [_convergence(folder, candidates, result["default"]["objective"] or math.nan)]
    if manifest.tune["pareto"]:
        search.append(_pareto(folder, candidates, manifest.tune["pareto"], best))
    against = [_against(folder, key, ok, tuned, metrics, ["scenario"], units) for key in tuned] if len(ok) else []
    table = candidates.to_html(index=False, na_rep="NaN", float_format=lambda v: f"{v:.6g}", border=0)
    return _html(manifest, summary, [("Defaults and tuned values", histories), ("Search", search),
                                     ("Metrics against the tuned parameters", against)], folder,
                 [("Defaults against tuned values", _comparison(manifest, result)), ("Candidates", table)])


def _sweep_page(folder: Path, manifest: Manifest, summary: pd.DataFrame, signals: Sequence[str], axes: Sequence[str],
                metrics: Sequence[str]) -> str:
    ok = summary[summary["status"] == "ok"]
    types = pd.api.types
    numeric = [a for a in axes if types.is_numeric_dtype(summary[a]) and not types.is_bool_dtype(summary[a])]
    categorical = [a for a in axes if a not in numeric]
    failed = len(summary) - len(ok)
    units, unreadable = read_units(manifest)
    bands = {s: [m for m in manifest.metrics if m["signal"] == s and m.get("band")] for s in signals}
    histories = [_time_history(folder, s, ok, axes, categorical, failed, bands[s], units)
                 for s in signals] if len(ok) else []
    # Axes swept together (equal in every run) get one plot, labelled with all of their names.
    together = equal_axes(summary, numeric)
    against = [_against(folder, group, ok, axes, metrics, categorical, units)
               for group in together] if metrics and len(ok) else []
    by = [(f"Metrics by {a}", [_by(folder, a, ok, metrics, units)]) for a in categorical] if metrics and len(ok) else []
    headline = [c for c in metrics if c.rsplit(".", 1)[1] in _HEADLINE]
    heat = [_heat_map(folder, m, summary, numeric[0], numeric[1], categorical, units) for m in headline] \
        if len(together) == 2 and len(numeric) == 2 and manifest.mode == "grid" else []
    run = _what_was_run(manifest, summary, units)
    if unreadable:
        run += "<p>" + html.escape("units unknown: could not read " + ", ".join(unreadable)) + "</p>"
    first = [("What was run", run)] + ([("Metrics", _metrics_table(manifest, ok, metrics, units))] if metrics else [])
    return _html(manifest, summary, [("Time histories", histories), ("Metrics against the swept parameters", against),
                                     *by, ("Heat maps", heat)], folder,
                 runs=_runs_table(summary, metrics, units), first=first)
