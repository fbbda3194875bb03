"""The report's figures: each function draws one PNG into the folder's ``plots/`` and returns its path.

A metric axis is logarithmic where the metric's positive values span more than :data:`LOG_SPAN`
(e.g. the twisting SMC's total variation against the others'), so that no bar or line is
flattened to nothing by another; an axis of swept values likewise.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from ..atomic import atomic_write
from ..folder import read_run
from ..schema import PLOTS
from . import shape
from .units import column_unit, with_unit

__all__ = ["MAX_LINES", "LOG_SPAN", "file_name", "spans_decades", "time_history", "against", "by", "heat_map",
           "tune_history", "convergence", "pareto"]

MAX_LINES = 10
"""Most runs drawn one line each in a time history; more are drawn as envelopes."""
LOG_SPAN = 100.0
"""Positive values spanning more than this ratio get a logarithmic axis."""
_COLUMNS = 3  # subplots per row
_ZOOM = 10.0  # the error panel of a time history shows +-_ZOOM band widths
_BAND_COLOUR = "0.55"  # the settling band: a grey outside the curves' colour cycle, so no envelope looks like it


def file_name(name: str) -> str:
    """``name`` as a file name (anything but word characters, dots and dashes replaced)."""
    return re.sub(r"[^\w.-]", "_", name)


def spans_decades(values: object) -> bool:
    """Whether the finite ``values`` are all positive and span more than :data:`LOG_SPAN`."""
    finite = np.asarray(values, dtype=np.float64)
    finite = finite[np.isfinite(finite)]
    return bool(len(finite) and finite.min() > 0 and finite.max() / finite.min() > LOG_SPAN)


def _metric_axis(ax: object, metric: str, values: pd.Series, units: dict[str, str]) -> None:
    if spans_decades(values):
        ax.set_yscale("log")
    ax.set_ylabel(with_unit(metric, column_unit(metric, units)), fontsize=8)
    ax.grid(True, alpha=0.3)
    if values.isna().all():  # e.g. a settling time when no run settled within the stop time
        ax.text(0.5, 0.5, "no finite value", transform=ax.transAxes, ha="center", va="center", color="grey")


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


def _curves(ax: object, curves: Sequence[tuple[str, np.ndarray, np.ndarray]], envelopes: bool) -> None:
    """One line per (label, time, values), or for ``envelopes`` values of shape (runs, samples): the
    median and the min-max band."""
    for (label, time, values), color in zip(curves, colormaps["tab10"].colors * 10):
        if envelopes:
            ax.fill_between(time, values.min(axis=0), values.max(axis=0), color=color, alpha=0.25, linewidth=0)
            ax.plot(time, np.median(values, axis=0), color=color, linewidth=1.5, label=label)
        else:
            ax.plot(time, values, color=color, linewidth=1.2, label=label)


def time_history(folder: Path, signal: str, ok: pd.DataFrame, axes: Sequence[str], categorical: Sequence[str],
                  failed: int, bands: Sequence[dict], units: dict[str, str]) -> Path:
    """The time history of ``signal``; with a settling band (``bands``: the signal's manifest metric
    entries), a second panel of the error e = signal - target zoomed on the band, the band drawn in."""
    unit = units.get(signal)
    spec = bands[0] if bands else None
    envelopes = len(ok) > MAX_LINES
    if envelopes:
        parts = [(f"{name + ': ' if name else ''}median and min-max of {len(part)} runs", list(part["run"]))
                 for name, part in shape.groups(ok, categorical)]
    else:
        parts = [(shape.label(row, axes), [row["run"]]) for _, row in ok.iterrows()]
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
            ax.axhspan(spec["target"] - band, spec["target"] + band, color=_BAND_COLOUR, alpha=0.3, linewidth=0,
                       label=label)
        (zoom,) = zoom
        zoom.axhspan(-band, band, color=_BAND_COLOUR, alpha=0.3, linewidth=0, label=label)
        _curves(zoom, errors, envelopes)
        zoom.set_ylim(-_ZOOM * band, _ZOOM * band)
        zoom.set_ylabel(with_unit(f"e = {signal} - {shape.value(spec['target'])}", unit), fontsize=8)
        zoom.set_title(f"error, zoomed on the band (\u00b1{_ZOOM:g} band widths)", fontsize=8)
        zoom.grid(True, alpha=0.3)
        zoom.set_xlabel("time [s]")
        zoom.legend(handles=zoom.patches[:1], fontsize=7, loc="upper right")
    else:
        ax.set_xlabel("time [s]")
    ax.set_ylabel(with_unit(signal, unit))
    ax.grid(True, alpha=0.3)
    ax.set_title(signal + (f" ({failed} failed runs not shown)" if failed else ""))
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="best")
    path = folder / PLOTS / f"time_{file_name(signal)}.png"
    _save(figure, path)
    return path


def against(folder: Path, axis: str | Sequence[str], ok: pd.DataFrame, axes: Sequence[str], metrics: Sequence[str],
             categorical: Sequence[str], units: dict[str, str] | None = None) -> Path:
    """Every metric against ``axis``, or against a group of axes that are equal in every run (one plot for all)."""
    units = units or {}
    together = [axis] if isinstance(axis, str) else list(axis)
    axis = together[0]
    figure, panels = _grid(len(metrics))
    values = ok[axis].to_numpy(dtype=np.float64)
    logarithmic = len(values) and values.min() > 0 and values.max() / values.min() >= LOG_SPAN
    # A line per combination of the other axes where that makes a few lines; else points per group.
    groups = shape.groups(ok, [a for a in axes if a not in together])
    lines = len(groups) <= MAX_LINES and all(len(part) > 1 for _, part in groups)
    if not lines:
        groups = shape.groups(ok, [c for c in categorical if c != axis])
    for metric, ax in zip(metrics, panels):
        for name, part in groups:
            order = part.sort_values(axis)
            ax.plot(order[axis], order[metric], marker="o", markersize=3, linewidth=0.8,
                    linestyle="-" if lines else "none", label=name or None)
        ax.set_xscale("log" if logarithmic else "linear")
        ax.set_xlabel("\n= ".join(with_unit(a, units.get(a)) for a in together), fontsize=8)  # a name a line: fits its panel
        _metric_axis(ax, metric, ok[metric], units)
    if panels and panels[0].get_legend_handles_labels()[0]:
        panels[0].legend(fontsize=7)
    path = folder / PLOTS / f"metrics_vs_{file_name(axis)}.png"
    _save(figure, path)
    return path


def by(folder: Path, axis: str, ok: pd.DataFrame, metrics: Sequence[str], units: dict[str, str] | None = None) -> Path:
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
    path = folder / PLOTS / f"metrics_by_{file_name(axis)}.png"
    _save(figure, path)
    return path


def heat_map(folder: Path, metric: str, frame: pd.DataFrame, rows: str, columns: str,
              categorical: Sequence[str], units: dict[str, str]) -> Path:
    groups = shape.groups(frame, categorical)
    figure, panels = _grid(len(groups), size=(5.0, 4.2))
    for (name, part), ax in zip(groups, panels):
        table = part.pivot_table(index=rows, columns=columns, values=metric, aggfunc="mean", dropna=False)
        cells = table.to_numpy(dtype=np.float64)
        image = ax.imshow(np.ma.masked_invalid(cells), origin="lower", aspect="auto",
                          cmap=colormaps["viridis"].with_extremes(bad="lightgrey"),
                          norm=LogNorm() if spans_decades(cells) else None)
        ax.set_xticks(range(len(table.columns)), [f"{v:.3g}" for v in table.columns], rotation=45, fontsize=7)
        ax.set_yticks(range(len(table.index)), [f"{v:.3g}" for v in table.index], fontsize=7)
        ax.set_xlabel(with_unit(columns, units.get(columns)))
        ax.set_ylabel(with_unit(rows, units.get(rows)))
        ax.set_title(f"{metric}" + (f" ({name})" if name else ""), fontsize=9)
        figure.colorbar(image, ax=ax, label=column_unit(metric, units) or "")
    path = folder / PLOTS / f"heatmap_{file_name(metric)}.png"
    _save(figure, path)
    return path


def tune_history(folder: Path, signal: str, summary: pd.DataFrame, best: int, units: dict[str, str]) -> Path:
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
        ax.set_ylabel(with_unit(signal, units.get(signal)), fontsize=8)
        ax.grid(True, alpha=0.3)
    panels[0].legend(fontsize=7)
    path = folder / PLOTS / f"tune_{file_name(signal)}.png"
    _save(figure, path)
    return path


def convergence(folder: Path, candidates: pd.DataFrame, default: float) -> Path:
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


def pareto(folder: Path, candidates: pd.DataFrame, metrics: Sequence[str], best: int) -> Path:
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
