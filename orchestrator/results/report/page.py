"""The report's HTML: report.html, the answer first.

In page order: the comparison of runs by key metrics (:func:`comparison`; a tuning: the defaults
against the tuned values), the figures, the detail tables (the metrics' definitions, every run with
every metric), and what was run, collapsed. The style keeps the page within its window (1,400 px
without a horizontal scroll): tables wrap their headers at dots and underscores, and a table wider
than the page scrolls inside its own box.
"""

from __future__ import annotations

import html
import json
import math
import re
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from ...errors import counted
from ...plan.metrics import DEFINITIONS
from ..schema import REPORT_MARK, Manifest
from . import shape
from .units import column_unit, with_unit

__all__ = ["comparison", "tune_comparison", "what_was_run", "metrics_table", "runs_table", "page"]

_DIGITS = 4  # significant digits of the comparison
_NEVER_LEFT = "\u2021"  # marks a settling time of 0: the error never left the band

_STYLE = (
    "body{font-family:sans-serif;margin:1.5em 2em;max-width:1400px}"
    "img{max-width:100%;display:block;margin:1em 0}"
    ".figures{display:flex;flex-wrap:wrap;gap:0 1em} .figures img{max-width:min(100%,880px)}"
    ".box{max-width:100%;overflow-x:auto} .tall{max-height:70vh;overflow-y:auto}"
    "table{border-collapse:collapse;font-size:12px;margin:0.5em 0}"
    "td,th{border:1px solid #ccc;padding:2px 6px;vertical-align:top} th{background:#f4f4f4}"
    "#comparison td,#comparison th{font-size:14px;padding:4px 10px} #comparison td.number{text-align:right}"
    ".best{background:#c8f0c8;font-weight:bold} .worst{background:#f6c6c6} .note{background:#fff6d5;padding:4px}"
    "details{margin:1.5em 0} summary h2{display:inline}"
)


def _breakable(text: str) -> str:
    """``text`` escaped, with a line-break opportunity after every dot and underscore."""
    return re.sub(r"([._])", r"\1<wbr>", html.escape(text))


def _number(value: float | None) -> str:
    return "infeasible" if value is None else f"{value:.6g}"


def tune_comparison(manifest: Manifest, result: dict) -> str:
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
            values = shape.describe([key for key in scenario if key != "scenario"],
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
    head = "<tr>" + "".join(f"<th>{_breakable(h)}</th>" for h in header) + "</tr>"
    return "<table>" + head + "".join("<tr>" + "".join(cell(c) for c in row) + "</tr>" for row in rows) + "</table>"


def what_was_run(manifest: Manifest, summary: pd.DataFrame, units: dict[str, str]) -> str:
    """Each system's instances and connections, its settings, and the fixed and swept values."""
    parts = []
    fixed, axes = manifest.fixed_parameters, manifest.axes

    def start(instance: str, name: str, value: object) -> str:
        key = f"{instance}.{name}"
        unit = units.get(key)
        replaced = (" (swept below)" if key in axes else "" if key not in fixed
                    else " (fixed below, the same value)" if fixed[key] == value else " (replaced by the fixed value below)")
        return f"{name} = {shape.value(value)}{' ' + unit if unit else ''}{replaced}"

    # Systems of the same instances, connections and settings (e.g. one plant under several
    # controllers) share one description, a column per system.
    alike: dict[str, list[str]] = {}
    for label, system in manifest.systems.items():
        form = json.dumps([[c["name"] for c in system["components"]], system["connections"], system["settings"]])
        alike.setdefault(form, []).append(label)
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
    given = [(name, shape.value(value), units.get(name, "")) for name, value in fixed.items()]
    swept = [(name, shape.distinct_values(summary[name]), units.get(name, "")) for name in axes if name in summary]
    if given:
        parts.append("<h3>Fixed values</h3>" + _table(["parameter", "value", "unit"], given))
    if swept:
        parts.append(f"<h3>Swept values ({html.escape(manifest.mode)})</h3>"
                     + _table(["axis", "values", "unit"], swept))
    return "".join(parts)


def metrics_table(manifest: Manifest, ok: pd.DataFrame, metrics: Sequence[str], units: dict[str, str]) -> str:
    """Per metric column: unit, definition, target and band, the best and the worst run; notes on zero settling."""
    specs = {m["signal"]: m for m in manifest.metrics}
    rows, notes = [], []
    for column in metrics:
        signal, metric = column.rsplit(".", 1)
        spec = specs.get(signal, {})
        where = (f"target {shape.value(spec['target'])}, band ±{spec['band']:g}"
                 if metric not in ("energy", "peak", "total_variation") and spec.get("band") else "effort")
        best, worst = shape.best_and_worst(ok, column)
        same = f"all runs: {_cell(column, ok[column].iloc[0])}" if len(ok) else "no run succeeded"
        rows.append((column, column_unit(column, units) or "unknown", DEFINITIONS[metric], where,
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
    unknown = "" if all(column_unit(c, units) for c in metrics) else (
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
    return "NaN" if isinstance(value, float) and math.isnan(value) else shape.value(value)


def runs_table(summary: pd.DataFrame, metrics: Sequence[str], units: dict[str, str]) -> str:
    """One row per run, metric columns with their units; each metric's best cells green, worst red."""
    ok = summary[summary["status"] == "ok"]
    marks = {}
    for column in metrics:
        best, worst = shape.best_and_worst(ok, column)
        marks |= {(r, column): "best" for r in best} | {(r, column): "worst" for r in worst}
    header = [with_unit(c, column_unit(c, units)) if c in metrics else with_unit(c, units.get(c))
              for c in summary.columns]
    header = [h if h != "wall_time" else "wall_time [s]" for h in header]
    rows = [[(_cell(c, row[c]), marks.get((int(row["run"]), c), "")) for c in summary.columns]
            for _, row in summary.iterrows()]
    legend = '<p><span class="best">green</span>: best run on that metric, <span class="worst">red</span>: worst.</p>'
    return legend + _table(header, rows)




def _comparison_cell(column: str, number: object) -> str:
    if not isinstance(number, float) or math.isnan(number):
        return "not settled" if column.endswith(".settling_time") else "NaN"
    if column.endswith(".settling_time") and number == 0.0:
        return f"0 {_NEVER_LEFT}"
    return _significant(number)


def _significant(number: float) -> str:
    """``number`` to :data:`_DIGITS` significant digits, without an exponent up to 1e15 (72,610, not 7.261e+04)."""
    if not 1e3 <= abs(number) < 1e15:
        return f"{number:.{_DIGITS}g}"
    return f"{round(number, _DIGITS - 1 - math.floor(math.log10(abs(number)))):,.0f}"


def comparison(summary: pd.DataFrame, axes: Sequence[str], metrics: Sequence[str], units: dict[str, str]) -> str:
    """The answer: one row per run, the axes that vary and the key metrics, 4 significant digits, the
    unit in each header, the best run of each column marked; empty without key metrics."""
    columns = shape.key_columns(metrics)
    if not columns:
        return ""
    varying = [a for a in axes if a in summary and summary[a].nunique(dropna=False) > 1]
    ok = summary[summary["status"] == "ok"]
    best = {(run, column) for column in columns for run in shape.best_and_worst(ok, column)[0]}
    head = ["<th>run</th>"] + [f"<th>{_breakable(a)}</th>" for a in varying] + [
        "<th>{}<br>{}</th>".format(html.escape(c.rsplit(".", 1)[0]),
                                   _breakable(with_unit(c.rsplit(".", 1)[1], column_unit(c, units))))
        for c in columns]
    rows = []
    for _, row in summary.iterrows():
        run = int(row["run"])
        cells = [f"<td>{run}</td>"] + [f"<td>{html.escape(shape.value(row[a], _DIGITS))}</td>" for a in varying]
        if row["status"] != "ok":
            cells.append(f'<td colspan="{len(columns)}" class="worst">failed: {html.escape(str(row["error"]))}</td>')
        else:
            cells += [f'<td class="number{" best" if (run, c) in best else ""}">'
                      f"{html.escape(_comparison_cell(c, row[c]))}</td>" for c in columns]
        rows.append("<tr>" + "".join(cells) + "</tr>")
    notes = ['<span class="best">bold green</span>: the best run of that column (smaller is better).']
    if any(row[c] == 0.0 for _, row in ok.iterrows() for c in columns if c.endswith(".settling_time")):
        notes.append(f"{_NEVER_LEFT}: the error never left the band, so there was nothing to settle.")
    return (f'<div class="box tall"><table id="comparison"><tr>{"".join(head)}</tr>{"".join(rows)}</table></div>'
            f"<p>{' '.join(notes)}</p>")


def page(manifest: Manifest, summary: pd.DataFrame, folder: Path, answer: Sequence[tuple[str, str]],
         figures: Sequence[tuple[str, Sequence[Path]]], details: Sequence[tuple[str, str]], configuration: str = "") -> str:
    """report.html: the facts, ``answer`` (title, HTML), the ``figures`` by section, the ``details``
    tables, and ``configuration`` (what was run) collapsed at the end."""
    counts = summary["status"].value_counts().to_dict()
    facts = [f"{len(summary)} runs: {counts.get('ok', 0)} ok, {counts.get('failed', 0)} failed",
             f"mode {manifest.mode}" + (f", {manifest.samples} samples, seed {manifest.seed}"
                                           if manifest.samples else ""),
             "systems: " + ", ".join(manifest.systems),
             f"started {manifest.started}, finished {manifest.finished}"]
    parts = [f"<h1>{html.escape(manifest.name)}</h1>"]
    if manifest.description:
        parts.append(f"<p>{html.escape(manifest.description)}</p>")
    parts.append("<p>" + html.escape("; ".join(facts)) + "</p>")
    for title, table in answer:
        if table:
            parts.append(f"<h2>{html.escape(title)}</h2>")
            parts.append(table)
    for title, images in figures:
        if images:
            parts.append(f"<h2>{html.escape(title)}</h2>")
            parts.append('<div class="figures">' + "".join(
                f'<img src="{html.escape(p.relative_to(folder).as_posix())}" alt="{html.escape(p.stem)}">'
                for p in images) + "</div>")
    for title, table in details:
        parts.append(f"<h2>{html.escape(title)}</h2>")
        parts.append(f'<div class="box">{table}</div>')
    if configuration:
        parts.append(f"<details><summary><h2>What was run</h2></summary>{configuration}</details>")
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\">{REPORT_MARK}"
            f"<title>{html.escape(manifest.name)}</title><style>{_STYLE}</style></head><body>\n"
            + "\n".join(parts) + "\n</body></html>\n")
