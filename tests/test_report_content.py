"""What the report says: units from the FMUs, metric definitions and bands, best and worst runs,
what was run, bands in the time histories, equal axes drawn once, bars without made-up whiskers."""

from __future__ import annotations

import json
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from fmpy import read_model_description
from matplotlib.colors import LogNorm
from matplotlib.container import ErrorbarContainer
from matplotlib.figure import Figure

from orchestrator.results import report
from orchestrator.results.report import plots
from orchestrator.cli import main
from orchestrator.results.folder import read_run

BAND = 1e-2  # rad and m: the settling band of both tracked signals below

# Runs 0 and 2 start at rest in the upright equilibrium: their errors never leave the band.
# x0 and theta0 are swept together (equal in every run): one plot for both.
SWEEP = f"""
name = "content"
record = ["plant.x", "plant.theta", "controller.F"]
[simulation]
stop_time = 1.0
[parameters]
"plant.omega0" = 0.0
[sweep]
mode = "zip"
[sweep.axes]
system = {{ values = ["cart_pendulum_nstsmc", "cart_pendulum_nstsmc", "cart_pendulum_lqr", "cart_pendulum_lqr"] }}
"plant.x0" = {{ values = [0.0, 0.2, 0.0, 0.2] }}
"plant.theta0" = {{ values = [0.0, 0.2, 0.0, 0.2] }}
[metrics]
"plant.theta" = {{ target = 0.0, band = {BAND} }}
"plant.x" = {{ target = 0.0, band = {BAND} }}
"controller.F" = {{ effort = true }}
"""


class _Tables(HTMLParser):
    """Every table of a page as rows of (text, class) cells, with the heading it follows."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: list[tuple[str, list[list[tuple[str, str]]]]] = []
        self.heading = ""
        self._text: list[str] | None = None
        self._class = ""
        self._in_heading = False

    def handle_starttag(self, tag: str, attrs: list) -> None:
        if tag == "h2":
            self._in_heading, self.heading = True, ""
        elif tag == "table":
            self.tables.append((self.heading, []))
        elif tag == "tr":
            self.tables[-1][1].append([])
        elif tag in ("td", "th"):
            self._text, self._class = [], dict(attrs).get("class", "")

    def handle_endtag(self, tag: str) -> None:
        if tag == "h2":
            self._in_heading = False
        elif tag in ("td", "th"):
            self.tables[-1][1][-1].append(("".join(self._text or []), self._class))
            self._text = None

    def handle_data(self, data: str) -> None:
        if self._in_heading:
            self.heading += data
        if self._text is not None:
            self._text.append(data)


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Figure], str]:
    """The sweep run and reported; the figures the report saved, by file name; the page."""
    folder = tmp_path_factory.mktemp("report")
    (folder / "content.toml").write_text(SWEEP)
    figures: dict[str, Figure] = {}
    save = plots._save

    def keep(figure: Figure, path: Path) -> None:
        figures[path.name] = figure
        save(figure, path)

    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(folder)
        assert main(["content.toml", "--workers", "1", "--out", "out"]) == 0
        patch.setattr(plots, "_save", keep)
        assert main(["report", "out"]) == 0
    return folder / "out", figures, (folder / "out" / "report.html").read_text(encoding="utf-8")


def _tables(page: str) -> dict[str, list[list[tuple[str, str]]]]:
    parser = _Tables()
    parser.feed(page)
    found: dict[str, list] = {}
    for heading, rows in parser.tables:
        found.setdefault(heading, []).append(rows)
    return found


def _summary_table(page: str) -> pd.DataFrame:
    (rows,) = _tables(page)["Summary"]
    return pd.DataFrame([[c[0] for c in r] for r in rows[1:]], columns=[c[0] for c in rows[0]])


def test_units_come_from_the_manifest_as_the_model_descriptions_give_them(written: tuple) -> None:
    folder, _, _ = written
    manifest = json.loads((folder / "manifest.json").read_text())
    units, unreadable, recorded = report.read_units(manifest)
    plant = next(c for c in manifest["systems"]["cart_pendulum_lqr"]["components"] if c["name"] == "plant")
    declared = {v.name: v.unit for v in read_model_description(plant["fmu"]).modelVariables if v.unit}
    assert recorded and unreadable == [] and units == manifest["units"]
    assert declared and all(units[f"plant.{name}"] == unit for name, unit in declared.items())
    assert (units["plant.theta"], units["plant.x"], units["controller.F"]) == ("rad", "m", "N")
    # A folder written before units were recorded: the same units, read from its FMU files.
    older = report.read_units({key: value for key, value in manifest.items() if key != "units"})
    assert older == (units, [], False)


def test_axis_labels_carry_units(written: tuple) -> None:
    _, figures, _ = written
    assert figures["time_plant.theta.png"].axes[0].get_ylabel() == "plant.theta [rad]"
    assert figures["time_controller.F.png"].axes[0].get_ylabel() == "controller.F [N]"
    labels = {ax.get_ylabel() for ax in figures["metrics_by_system.png"].axes if ax.get_visible()}
    assert {"plant.theta.settling_time [s]", "plant.theta.ise [rad²·s]", "plant.x.itae [m·s²]",
            "plant.x.overshoot [m]", "controller.F.energy [N²·s]", "controller.F.peak [N]",
            "controller.F.total_variation [N]"} <= labels
    assert len(labels) == 15  # 6 + 6 tracking metrics, 3 effort metrics


def test_equal_axes_are_plotted_once(written: tuple) -> None:
    folder, figures, page = written
    plots = sorted(p.name for p in (folder / "plots").glob("*.png"))
    assert plots == ["metrics_by_system.png", "metrics_vs_plant.x0.png", "time_controller.F.png",
                     "time_plant.theta.png", "time_plant.x.png"]
    assert figures["metrics_vs_plant.x0.png"].axes[0].get_xlabel() == "plant.x0 [m]\n= plant.theta0 [rad]"
    assert page.count('src="plots/metrics_vs_') == 1
    # One line per system (the other axis, equal to this one, does not split the runs).
    assert len(figures["metrics_vs_plant.x0.png"].axes[0].get_lines()) == 2


def test_equal_axes_groups_columns_equal_in_every_row() -> None:
    frame = pd.DataFrame({"a": [1.0, 2.0, 3.0], "b": [0.5, 0.5, 0.7], "c": [1.0, 2.0, 3.0], "d": [1.0, 2.0, 3.5]})
    assert report.equal_axes(frame, ["a", "b", "c", "d"]) == [["a", "c"], ["b"], ["d"]]


def test_bars_by_system_are_their_own_section(written: tuple) -> None:
    _, _, page = written
    against = page.split("<h2>Metrics against the swept parameters</h2>")[1].split("<h2>")[0]
    by = page.split("<h2>Metrics by system</h2>")[1].split("<h2>")[0]
    assert "metrics_by_system" not in against and 'src="plots/metrics_by_system.png"' in by


def test_single_run_bars_have_no_whiskers(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    figures: list[Figure] = []
    monkeypatch.setattr(plots, "_save", lambda figure, path: figures.append(figure))
    (tmp_path / "plots").mkdir()
    single = pd.DataFrame({"system": ["a", "b"], "u.peak": [1.0, 2.0]})
    plots.by(tmp_path, "system", single, ["u.peak"])
    mixed = pd.DataFrame({"system": ["a", "b", "b"], "u.peak": [1.0, 2.0, 4.0]})
    plots.by(tmp_path, "system", mixed, ["u.peak"])
    lone, several = (f.axes[0] for f in figures)
    assert not [c for c in lone.containers if isinstance(c, ErrorbarContainer)]
    (whiskers,) = [c for c in several.containers if isinstance(c, ErrorbarContainer)]
    # Only b has several runs: its whisker spans its min and max around the mean 3.
    (segment,) = whiskers.lines[2][0].get_segments()
    np.testing.assert_allclose(segment, [[1.0, 2.0], [1.0, 4.0]])


def test_metric_table_has_units_definitions_bands_best_and_worst(written: tuple) -> None:
    folder, _, page = written
    (rows,) = _tables(page)["Metrics"]
    header = [c[0] for c in rows[0]]
    table = pd.DataFrame([[c[0] for c in r] for r in rows[1:]], columns=header).set_index("metric")
    assert list(table.index) == [f"plant.{s}.{m}" for s in ("theta", "x") for m in
                                 ("settling_time", "overshoot", "iae", "ise", "itae", "final_error")] + [
        "controller.F.energy", "controller.F.peak", "controller.F.total_variation"]
    assert table.loc["plant.theta.ise", "unit"] == "rad²·s"
    assert table.loc["plant.theta.ise", "definition (e = signal - target, u = effort signal)"] == "integral of e^2 dt"
    assert table.loc["plant.x.iae", "target and band"] == f"target 0, band ±{BAND:g}"
    assert table.loc["controller.F.energy", "target and band"] == "effort"
    summary = pd.read_parquet(folder / "summary.parquet")
    moved = summary[summary["plant.x0"] > 0]  # the runs at rest have iae 0: best
    worst = int(moved["run"][moved["plant.theta.iae"].idxmax()])
    assert table.loc["plant.theta.iae", "best run"] == "runs 0, 2 (0)"
    assert table.loc["plant.theta.iae", "worst run"].startswith(f"run {worst} (")
    # The summary marks the same cells.
    (runs,) = _tables(page)["Summary"]
    column = [c[0] for c in runs[0]].index("plant.theta.iae [rad·s]")
    marks = {int(r[0][0]): r[column][1] for r in runs[1:]}
    assert marks == {0: "best", 1: "worst" if worst == 1 else "", 2: "best", 3: "worst" if worst == 3 else ""}


def test_settling_time_zero_is_explained(written: tuple) -> None:
    folder, _, page = written
    summary = pd.read_parquet(folder / "summary.parquet")
    for run in (0, 2):
        series = read_run(folder, run)
        assert np.abs(series["plant.theta"]).max() <= BAND  # never left the band: nothing to settle
        assert summary.loc[run, "plant.theta.settling_time"] == 0.0
    shown = _summary_table(page)
    assert list(shown["plant.theta.settling_time [s]"][[0, 2]]) == ["0 (never left the band)"] * 2
    assert float(shown["plant.theta.settling_time [s]"][1]) == pytest.approx(
        summary.loc[1, "plant.theta.settling_time"], rel=1e-5)
    assert ("plant.theta.settling_time is 0 in 2 runs of 4 (runs 0, 2): the error of plant.theta was inside "
            f"the band ±{BAND:g} from the first sample and never left it") in page


def test_time_histories_draw_the_band(written: tuple) -> None:
    _, figures, _ = written
    ax = figures["time_plant.theta.png"].axes[0]
    (band,) = [p for p in ax.patches if p.get_label() == f"settling band ±{BAND:g} rad"]
    low, high = band.get_y(), band.get_y() + band.get_height()
    assert (low, high) == pytest.approx((-BAND, BAND), abs=1e-12)
    # The error panel, zoomed on the band: the runs at rest lie inside it at every sample.
    zoom = figures["time_plant.theta.png"].axes[1]
    assert zoom.get_ylabel() == "e = plant.theta - 0 [rad]" and zoom.get_ylim() == pytest.approx((-10 * BAND, 10 * BAND))
    (inside,) = [p for p in zoom.patches if p.get_label().startswith("settling band")]
    assert (inside.get_y(), inside.get_y() + inside.get_height()) == pytest.approx((-BAND, BAND), abs=1e-12)
    at_rest = [line.get_ydata() for line in zoom.get_lines() if line.get_label().startswith(("run 0:", "run 2:"))]
    assert len(at_rest) == 2 and all(np.abs(y).max() <= BAND for y in at_rest)
    effort = figures["time_controller.F.png"].axes
    assert len(effort) == 1 and not effort[0].patches  # an effort signal has no band


def test_what_was_run(written: tuple) -> None:
    _, _, page = written
    tables = _tables(page)["What was run"]
    text = [[c[0] for c in row] for table in tables for row in table]
    # The two systems differ only in the controller's FMU: one description, a column each.
    assert "<h3>Systems cart_pendulum_nstsmc, cart_pendulum_lqr</h3>" in page
    plant = "CartPendulum.fmu; x0 = 0.5 m (swept below); theta0 = 0.3 rad (swept below)"
    assert ["plant", plant, plant] in text
    assert ["controller", "CartPendulumNSTSMC.fmu", "CartPendulumLQR.fmu"] in text
    assert ["controller.F", "plant.F", "N"] in text and ["plant.theta", "controller.theta", "rad"] in text
    assert ["plant.omega0", "0", "rad/s"] in text  # fixed
    assert ["plant.x0", "0, 0.2", "m"] in text and ["system", "cart_pendulum_nstsmc, cart_pendulum_lqr", ""] in text


def _cells(rows: list[list[tuple[str, str]]]) -> pd.DataFrame:
    return pd.DataFrame([[c[0] for c in r] for r in rows[1:]], columns=[c[0] for c in rows[0]])


def test_the_comparison_comes_first_with_key_metrics_units_and_the_best_marked(written: tuple) -> None:
    folder, _, page = written
    assert page.index("<h2>Comparison</h2>") < page.index("<h2>Time histories</h2>") < page.index(
        "<h2>Metrics</h2>") < page.index("<h2>Summary</h2>") < page.index("<details><summary><h2>What was run")
    (rows,) = _tables(page)["Comparison"]
    shown = _cells(rows)
    assert list(shown.columns) == ["run", "system", "plant.x0", "plant.theta0",
                                   "plant.thetasettling_time [s]", "plant.thetaiae [rad·s]",
                                   "plant.xsettling_time [s]", "plant.xiae [m·s]", "controller.Fenergy [N²·s]",
                                   "controller.Fpeak [N]", "controller.Ftotal_variation [N]"]
    summary = pd.read_parquet(folder / "summary.parquet")
    for k, column in enumerate(["plant.theta.iae", "controller.F.peak", "controller.F.energy"], start=5):
        header = shown.columns[[5, 9, 8][k - 5]]
        best, _ = report.best_and_worst(summary, column)
        marked = [int(r[0][0]) for r in rows[1:] if "best" in r[list(shown.columns).index(header)][1]]
        assert marked == best
        moved = summary[summary[column] != 0.0]
        for run in moved["run"]:  # 4 significant digits
            assert float(shown.loc[run, header].replace(",", "")) == pytest.approx(summary.loc[run, column], rel=5e-4)
            assert len(shown.loc[run, header].replace(",", "").replace(".", "").lstrip("0")) <= 4
    assert list(shown["plant.thetasettling_time [s]"][[0, 2]]) == ["0 \u2021"] * 2


def test_a_metric_spanning_more_than_100x_is_drawn_on_a_log_scale(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    figures: list[Figure] = []
    monkeypatch.setattr(plots, "_save", lambda figure, path: figures.append(figure))
    frame = pd.DataFrame({"system": ["nstsmc", "twisting", "smc", "lqr"],
                          "F.total_variation": [160.1, 72608.0, 72.56, 93.26],  # the paper comparison's
                          "F.peak": [60.3, 31.7, 28.4, 37.4]})
    plots.by(tmp_path, "system", frame, ["F.total_variation", "F.peak"])
    spread, narrow = figures[0].axes[:2]
    assert (spread.get_yscale(), narrow.get_yscale()) == ("log", "linear")
    assert plots.spans_decades([1.0, 100.0]) is False and plots.spans_decades([1.0, 100.1]) is True
    assert plots.spans_decades([0.0, 1e6]) is False  # a zero has no place on a log axis
    grid = pd.DataFrame({"a": [1.0, 1.0, 2.0, 2.0], "b": [1.0, 2.0, 1.0, 2.0], "F.total_variation": [160.1, 72608.0,
                                                                                                      72.56, 93.26]})
    plots.heat_map(tmp_path, "F.total_variation", grid, "a", "b", [], {})
    assert isinstance(figures[-1].axes[0].get_images()[0].norm, LogNorm)


@pytest.fixture(scope="module")
def moved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A two-run sweep of FMU files copied beside its system file, reported, then the copies deleted."""
    from fmus.build import ensure_built

    folder = tmp_path_factory.mktemp("moved")
    builtin = Path(__file__).parents[1] / "fmus" / "cart_pendulum" / "systems" / "cart_pendulum_lqr.toml"
    system = builtin.read_text(encoding="utf-8")
    for name in ("CartPendulum", "CartPendulumLQR"):
        (folder / f"{name}.fmu").write_bytes(Path(ensure_built(name)).read_bytes())
        system = system.replace(f'fmu = "{name}"', f'fmu = "{name}.fmu"')
    (folder / "lqr.toml").write_text(system, encoding="utf-8")
    (folder / "moved.toml").write_text('''name = "moved"
record = ["plant.theta", "controller.F"]
[simulation]
stop_time = 0.3
[sweep.axes]
system = { values = ["lqr.toml"] }
"plant.theta0" = { values = [0.1, 0.2] }
[metrics]
"plant.theta" = { target = 0.0, band = 1e-2 }
"controller.F" = { effort = true }
''', encoding="utf-8")
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(folder)
        assert main(["moved.toml", "--workers", "1", "--out", "out"]) == 0
        assert main(["report", "out"]) == 0
    return folder


def test_the_report_needs_no_fmu(moved: Path) -> None:
    before = (moved / "out" / "report.html").read_text(encoding="utf-8")
    for fmu in moved.glob("*.fmu"):
        fmu.unlink()
    assert main(["report", str(moved / "out")]) == 0
    after = (moved / "out" / "report.html").read_text(encoding="utf-8")
    assert after == before and "[rad]" in after and "peak [N]" in after
    # A folder written before units were recorded, whose FMUs are gone: reported without units, saying why.
    manifest = json.loads((moved / "out" / "manifest.json").read_text(encoding="utf-8"))
    del manifest["units"]
    (moved / "out" / "manifest.json").write_text(json.dumps(manifest), encoding="utf-8")
    assert main(["report", str(moved / "out")]) == 0
    older = (moved / "out" / "report.html").read_text(encoding="utf-8")
    assert "[rad]" not in older and "could not be from CartPendulum.fmu, CartPendulumLQR.fmu." in older


def test_a_fixed_value_says_whether_it_replaces_the_systems() -> None:
    # issue 28: "x0 = 0.5 m (replaced by the fixed value below)" was printed when the value was the same.
    from orchestrator.results.report.page import what_was_run
    from orchestrator.results.schema import Manifest

    system = {"components": [{"name": "plant", "fmu": "CartPendulum.fmu", "start": {"x0": 0.5, "theta0": 0.3}}],
              "connections": [], "settings": {"coupling": "gauss-seidel", "order": ["plant"], "start_time": 0.0,
                                              "stop_time": 1.0, "step_size": 1e-3, "output_interval": 1e-2}}
    manifest = Manifest(systems={"s": system}, fixed_parameters={"plant.x0": 0.5, "plant.theta0": 0.1})
    page = what_was_run(manifest, pd.DataFrame(), {"plant.x0": "m", "plant.theta0": "rad"})
    assert "x0 = 0.5 m (fixed below, the same value)" in page
    assert "theta0 = 0.3 rad (replaced by the fixed value below)" in page
