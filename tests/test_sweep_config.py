"""Sweep files: typed loading, and a corpus of malformed files refused before any run.

Every malformed file goes through the CLI (``orchestrate FILE.toml``) in a fresh folder and
must exit with status 2, print one message that names the place and the fix, and leave the
folder exactly as it was (no results folder, no lock, nothing executed).
"""

from __future__ import annotations

import math
import re
import shutil
import tempfile
import zipfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orchestrator.cli import COMMANDS, main
from orchestrator.errors import ConfigError
from orchestrator.plan.expand import SweepSettings
from orchestrator.plan.sweep import load_sweep, parse_sweep, prepare


def doc(top: str = 'name = "ok"\nsystem = "cart_pendulum_nstsmc"', simulation: str = "stop_time = 0.1",
        parameters: str = '"plant.theta0" = 0.3', sweep: str = 'mode = "grid"',
        axes: str = '"plant.x0" = { values = [0.5, 1.0] }', metrics: str = '"plant.theta" = { band = 1e-3 }',
        executor: str = "workers = 1", extra: str = "") -> str:
    """A small valid sweep file, with any part replaced."""
    return (f"{top}\n\n[simulation]\n{simulation}\n\n[parameters]\n{parameters}\n\n[sweep]\n{sweep}\n\n"
            f"[sweep.axes]\n{axes}\n\n[metrics]\n{metrics}\n\n[executor]\n{executor}\n{extra}\n")


def table_system(fmu: str) -> str:
    """A [system] table with the given plant FMU, closed by the NSTSMC."""
    links = "".join(f'[[system.connections]]\nfrom = "plant.{v}"\nto = "controller.{v}"\n'
                    for v in ("x", "v", "theta", "omega"))
    return (f'[system.components.plant]\nfmu = "{fmu}"\n[system.components.controller]\nfmu = "CartPendulumNSTSMC"\n'
            f'{links}[[system.connections]]\nfrom = "controller.F"\nto = "plant.F"\n')


TABLE = 'name = "ok"'
CODE = "__import__('os').system('touch PWNED')"
SIMULATION = r"\[simulation\] \(applied to the system's settings\): "

# (case id, file text, expected message as a regex); all refused with status 2.
CORPUS = [
    ("syntax error", 'name = "unterminated\n',
     r"invalid TOML: Illegal character .* \(at line 1, column 21\); fix the syntax there"),
    ("duplicate key", 'name = "a"\nname = "b"\n', r"invalid TOML: Cannot overwrite a value"),
    ("unknown top-level key", 'sweeep = 1\n' + doc(),
     r"unknown key 'sweeep' at the top level; did you mean 'sweep'\? \(valid keys: name, description, system"),
    ("unknown [sweep] key", doc(sweep='mdoe = "grid"'), r"unknown key 'mdoe' in \[sweep\]; did you mean 'mode'\?"),
    ("unknown [executor] key", doc(executor="worker = 2"),
     r"unknown key 'worker' in \[executor\]; did you mean 'workers'\? \(valid keys: kind, workers, address, timeout\)"),
    ("unknown [simulation] key", doc(simulation="stop = 1.0"),
     r"unknown key 'stop' in \[simulation\]; did you mean 'stop_time'\?"),
    ("unknown axis kind", doc(axes='"plant.x0" = { linspce = [0.0, 1.0, 3] }'),
     r"unknown key 'linspce' in \[sweep.axes\] 'plant.x0'; did you mean 'linspace' or 'geomspace'\? \(valid keys"),
    ("unknown metric key", doc(metrics='"plant.theta" = { bnd = 1e-3 }'),
     r"unknown key 'bnd' in \[metrics\] 'plant.theta'; did you mean 'band'\?"),
    ("name with ..", doc(top='name = "../escape"\nsystem = "cart_pendulum_nstsmc"'),
     r"name: expected 1 to 100 letters, digits.* must stay inside results/\), received '../escape'"),
    ("absolute name", doc(top='name = "/tmp/escape"\nsystem = "cart_pendulum_nstsmc"'),
     r"name: expected .* '/tmp/escape'"),
    ("name not a string", doc(top='name = 3\nsystem = "cart_pendulum_nstsmc"'), r"name: expected .*, received 3"),
    ("description not a string", doc(top='description = 5\nsystem = "cart_pendulum_nstsmc"'),
     r"description: expected a string, received 5 \(int\)"),
    ("system missing", doc(top='name = "ok"'), r"system is missing: expected system = "),
    ("system not a string", doc(top="system = 3"), r"system: expected a built-in system name, a .toml path or a "
                                                   r"\[system\] table, received 3 \(int\)"),
    ("unknown built-in system", doc(top='system = "cart_pendulum_nstmc"'),
     r"unknown built-in system 'cart_pendulum_nstmc' .*did you mean 'cart_pendulum_nstsmc'"),
    ("missing system file", doc(top='system = "nowhere/system.toml"'),
     r"cannot read the system file .*nowhere/system.toml"),
    ("system file that is code", doc(top='system = "evil/payload.py"'),
     r"expected a built-in system \(.*\) or a .toml system file, received 'evil/payload.py'"),
    ("system given twice", doc(axes='system = { values = ["cart_pendulum_smc"] }'),
     r"system is given both at the top level and as an axis in \[sweep.axes\]; expected one of them"),
    ("system axis of numbers", doc(top=TABLE, axes="system = { values = [1, 2] }"),
     r"\[sweep.axes\] 'system': expected values = \[system names or .toml paths\], received values = \[1, 2\]"),
    ("stop before start", doc(simulation="stop_time = -1.0"),
     SIMULATION + r"stop_time must be > start_time = 0.0, received -1.0"),
    ("negative step", doc(simulation="stop_time = 0.1\nstep_size = -1e-3"),
     SIMULATION + r"step_size must be > 0, received -0.001"),
    ("output interval not a multiple", doc(simulation="stop_time = 0.1\nstep_size = 1e-3\noutput_interval = 1.5e-3"),
     SIMULATION + r"output_interval must be an integer multiple of step_size = 0.001, received 0.0015"),
    ("stop time a string", doc(simulation='stop_time = "10"'),
     SIMULATION + r"stop_time: expected a number, received '10' \(str\)"),
    ("unknown mode", doc(sweep='mode = "grd"'), r"unknown mode 'grd'; did you mean 'grid'\?"),
    ("zip lengths differ", doc(sweep='mode = "zip"', axes='"plant.x0" = { values = [0.5, 1.0] }\n'
                                                         '"plant.v0" = { values = [0.0, 0.1, 0.2] }'),
     r"mode 'zip' expects axes of one length, received plant.x0 has 2, plant.v0 has 3"),
    ("empty values", doc(axes='"plant.x0" = { values = [] }'),
     r"\[sweep.axes\] 'plant.x0': values = a non-empty list .*: received an empty list"),
    ("linspace of two", doc(axes='"plant.x0" = { linspace = [0.0, 1.0] }'),
     r"\[sweep.axes\] 'plant.x0': linspace = \[start, stop, count\]"),
    ("two specs for one axis", doc(axes='"plant.x0" = { values = [1.0], linspace = [0.0, 1.0, 2] }'),
     r"\[sweep.axes\] 'plant.x0': expected exactly one of values, linspace, geomspace, uniform, loguniform, "
     r"received 2"),
    ("axis not a table", doc(axes='"plant.x0" = [0.5, 1.0]'),
     r"\[sweep.axes\] 'plant.x0' \(expected e.g. \{ values = \[1.0, 2.0\] \}\): expected a table, "
     r"received \[0.5, 1.0\]"),
    ("distribution in a grid", doc(axes='"plant.x0" = { uniform = [0.0, 1.0] }'),
     r"axis 'plant.x0': mode 'grid' expects one of values, linspace, geomspace, received uniform"),
    ("lhs without samples", doc(sweep='mode = "lhs"', axes='"plant.x0" = { uniform = [0.0, 1.0] }'),
     r"samples is missing: mode 'lhs' expects the number of runs"),
    ("sobol of 12", doc(sweep='mode = "sobol"\nsamples = 12', axes='"plant.x0" = { uniform = [0.0, 1.0] }'),
     r"samples: mode 'sobol' expects a power of 2 .*received 12; e.g. 8 or 16"),
    ("zero samples", doc(sweep='mode = "random"\nsamples = 0', axes='"plant.x0" = { uniform = [0.0, 1.0] }'),
     r"samples: expected an integer >= 1, received 0"),
    ("seed a string", doc(sweep='mode = "random"\nsamples = 2\nseed = "one"',
                          axes='"plant.x0" = { uniform = [0.0, 1.0] }'),
     r"\[sweep\] seed: expected an integer, received 'one' \(str\)"),
    ("unknown instance", doc(axes='"plnt.x0" = { values = [0.5] }'),
     r"unknown instance 'plnt' in \[sweep.axes\] 'plnt.x0'; did you mean 'plant'\?"),
    ("unknown variable", doc(axes='"plant.x00" = { values = [0.5] }'),
     r"unknown variable of plant \(CartPendulum.fmu\) 'x00' in \[sweep.axes\] 'plant.x00'; did you mean 'x0'"),
    ("key without instance", doc(axes='x0 = { values = [0.5] }'),
     r"\[sweep.axes\] 'x0': expected a key 'instance.variable' \(e.g. \"plant.x0\"\), received 'x0'"),
    ("output swept", doc(axes='"plant.x" = { values = [0.5] }'),
     r"plant.x cannot be given a start value: expected a parameter, an input or initial='exact'/'approx', "
     r"received causality='output'"),
    ("string for a Real", doc(axes='"plant.x0" = { values = ["abc"] }'),
     r"\[sweep.axes\] 'plant.x0': plant.x0 is Real; expected a number, received the string 'abc'"),
    ("code as a value", doc(axes=f'"plant.x0" = {{ values = ["{CODE}"] }}'),
     r"plant.x0 is Real; expected a number, received the string \"__import__"),
    ("fraction for an Integer", doc(axes='"controller.rbf_nodes" = { values = [2.5] }'),
     r"start value of controller.rbf_nodes \(Integer\): expected an integer, received 2.5"),
    ("NaN parameter", doc(parameters='"plant.theta0" = nan'),
     r"\[parameters\] 'plant.theta0': expected a finite number, a boolean or a string, received nan"),
    ("parameter also swept", doc(parameters='"plant.x0" = 0.3'),
     r"\[parameters\] 'plant.x0' is also an axis in \[sweep.axes\]; expected it in one place only"),
    ("gain missing from one system", doc(top=TABLE, parameters='"controller.beta1" = 0.5',
                                         axes='system = { values = ["cart_pendulum_nstsmc", '
                                              '"cart_pendulum_twisting"] }'),
     r"unknown variable of controller \(CartPendulumTwisting.fmu\) 'beta1' in \[parameters\] 'controller.beta1' "
     r"\(system 'cart_pendulum_twisting'\)"),
    ("unknown metric signal", doc(metrics='"plant.thta" = { band = 1e-3 }'),
     r"unknown variable of plant \(CartPendulum.fmu\) 'thta' in \[metrics\] 'plant.thta'; did you mean 'theta'"),
    ("unknown metric target", doc(metrics='"plant.x" = { target = "controller.x_rf", band = 1e-3 }'),
     r"unknown variable of controller \(CartPendulumNSTSMC.fmu\) 'x_rf' in \[metrics\] 'plant.x'; "
     r"did you mean 'x_ref'"),
    ("negative band", doc(metrics='"plant.theta" = { band = -1e-3 }'),
     r"\[metrics\] 'plant.theta': band: expected a number > 0, received -0.001"),
    ("metric asking for nothing", doc(metrics='"plant.theta" = { target = 0.0 }'),
     r"\[metrics\] 'plant.theta': expected band = <half-width> .* and/or effort = true"),
    ("unknown executor", doc(executor='kind = "slurm"'),
     r"unknown executor kind 'slurm'; expected one of 'dask', 'local'"),
    ("zero workers", doc(executor="workers = 0"), r"\[executor\]: workers: expected an integer >= 1, received 0"),
    ("negative timeout", doc(executor="timeout = -1.0"), r"timeout: expected a number of seconds > 0, received -1.0"),
    ("address without dask", doc(executor='address = "tcp://127.0.0.1:8786"'),
     r"address applies to kind = \"dask\" only, received kind = 'local'"),
    ("record unknown name", 'record = ["plant.thta"]\n' + doc(),
     r"unknown variable of plant \(CartPendulum.fmu\) 'thta' in record; did you mean 'theta'"),
    ("record a string", 'record = "plant.x"\n' + doc(),
     r"record: expected a list of strings, received 'plant.x' \(str\)"),
]

TABLE_SIMULATION = "stop_time = 0.1\nstep_size = 1e-3"
FILE_CASES = [  # need the files made by the fixture fmu_files
    ("missing FMU", doc(top=TABLE, simulation=TABLE_SIMULATION, extra=table_system("absent/CartPendulum.fmu")),
     r"\[system\]: FMU file .*absent/CartPendulum.fmu \(FMU of component 'plant'\) does not exist"),
    ("FMU not a zip", doc(top=TABLE, simulation=TABLE_SIMULATION, extra=table_system("text.fmu")),
     r"\[system\]: .*text.fmu \(FMU of component 'plant'\) is not an FMU: expected a zip archive"),
    ("FMU without a connected variable", doc(top=TABLE, simulation=TABLE_SIMULATION, extra=table_system("NoForce.fmu")),
     r"unknown variable of plant \(NoForce.fmu\) 'F' in connection controller.F -> plant.F; "
     r"expected one of .*'F_gone'"),
    ("zip-slip FMU", doc(top=TABLE, simulation=TABLE_SIMULATION, extra=table_system("Slip.fmu")),
     r"Slip.fmu \(FMU of component 'plant'\): archive member '../../escaped.txt' would be extracted outside "
     r"the FMU's folder"),
]


@pytest.fixture(scope="module")
def fmu_files(built, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A text file named .fmu, a plant whose input F is renamed, and a plant with a zip-slip member."""
    folder = tmp_path_factory.mktemp("bad_fmus")
    (folder / "text.fmu").write_text("not a zip")
    source = built("CartPendulum")
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(folder / "NoForce.fmu", "w") as rename, \
            zipfile.ZipFile(folder / "Slip.fmu", "w") as slip:
        for info in zin.infolist():
            data = zin.read(info)
            slip.writestr(info.filename, data)
            if info.filename == "modelDescription.xml":
                data = data.replace(b'name="F"', b'name="F_gone"')
            rename.writestr(info.filename, data)
        slip.writestr("../../escaped.txt", "outside")
    return folder


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def refused(folder: Path, text: str, capsys: pytest.CaptureFixture, *options: str) -> str:
    """Run the sweep file ``text`` from ``folder``; assert status 2 and nothing written; return stderr."""
    path = folder / "case.toml"
    path.write_text(text, encoding="utf-8")
    before = snapshot(folder)
    status = main([str(path), *options])
    err = capsys.readouterr().err
    assert status == 2, err
    assert snapshot(folder) == before
    assert not (folder / "results").exists() and not (folder / "PWNED").exists()
    assert err.startswith("orchestrate: error: ") and err.count("\n") == 1  # one message, one line
    return err


@pytest.mark.parametrize(("text", "message"), [c[1:] for c in CORPUS], ids=[c[0] for c in CORPUS])
def test_malformed_file_is_refused_before_any_run(text: str, message: str, tmp_path: Path, monkeypatch,
                                                 capsys: pytest.CaptureFixture) -> None:
    monkeypatch.chdir(tmp_path)
    err = refused(tmp_path, text, capsys)
    assert str(tmp_path / "case.toml") in err  # the message names the file ...
    assert len(re.findall(message, err)) == 1, err  # ... and the place and the fix


@pytest.mark.parametrize(("text", "message"), [c[1:] for c in FILE_CASES], ids=[c[0] for c in FILE_CASES])
def test_bad_fmu_is_refused_before_any_run(text: str, message: str, fmu_files: Path, tmp_path: Path, monkeypatch,
                                           capsys: pytest.CaptureFixture) -> None:
    for name in ("text.fmu", "NoForce.fmu", "Slip.fmu"):
        shutil.copy(fmu_files / name, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    assert re.search(message, refused(tmp_path, text, capsys))
    assert not (tmp_path.parent / "escaped.txt").exists()


def test_zip_slip_fmu_is_refused_by_a_single_run_too(fmu_files: Path, tmp_path: Path, monkeypatch,
                                                    capsys: pytest.CaptureFixture) -> None:
    # `orchestrate run` reads the FMUs through the same model reader as a sweep, not only the sweep's checks.
    shutil.copy(fmu_files / "Slip.fmu", tmp_path / "Slip.fmu")
    (tmp_path / "slip.toml").write_text(f'[simulation]\n{TABLE_SIMULATION}\n' + table_system("Slip.fmu").replace("system.", ""))
    monkeypatch.chdir(tmp_path)
    assert main(["run", "slip.toml"]) == 2
    assert "archive member '../../escaped.txt' would be extracted outside the FMU's folder" in capsys.readouterr().err
    assert not (tmp_path.parent / "escaped.txt").exists()


def test_corpus_is_large_enough() -> None:
    assert len(CORPUS) + len(FILE_CASES) + 4 >= 30  # + the results-folder and option cases below


def test_results_folder_that_is_a_file(tmp_path: Path, monkeypatch, capsys: pytest.CaptureFixture) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "taken").write_text("a file")
    err = refused(tmp_path, doc(), capsys, "--out", "taken")
    assert "results folder taken is a file; expected a folder (remove the file or give --out DIR)" in err


def test_results_folder_with_foreign_files(tmp_path: Path, monkeypatch, capsys: pytest.CaptureFixture) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("precious")
    err = refused(tmp_path, doc(), capsys, "--out", "mine")
    assert "results folder mine is not empty and holds no manifest.json" in err


def test_zero_workers_on_the_command_line(tmp_path: Path, monkeypatch, capsys: pytest.CaptureFixture) -> None:
    monkeypatch.chdir(tmp_path)
    assert "--workers: expected an integer >= 1, received 0" in refused(tmp_path, doc(), capsys, "--workers", "0")


def test_not_utf8_and_not_a_command(tmp_path: Path, monkeypatch, capsys: pytest.CaptureFixture) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "latin.toml").write_bytes('name = "caf\xe9"'.encode("latin-1"))
    assert main(["latin.toml"]) == 2
    assert "latin.toml: the sweep file is not UTF-8 text (invalid continuation byte" in capsys.readouterr().err
    assert main(["buidl"]) == 2
    assert f"'buidl' is neither a command ({', '.join(COMMANDS)}) nor a sweep file" in capsys.readouterr().err
    assert snapshot(tmp_path) == {"latin.toml": 'name = "caf\xe9"'.encode("latin-1")}


# -- typed loading ---------------------------------------------------------------------------

def test_a_valid_file_loads_into_typed_objects(tmp_path: Path) -> None:
    path = tmp_path / "good.toml"
    path.write_text(doc(sweep='mode = "lhs"\nsamples = 4\nseed = 9',
                        axes='"plant.m" = { uniform = [0.2, 0.3] }\n"plant.x0" = { values = [0.5, 1.0] }',
                        metrics='"plant.theta" = { band = 1e-3 }\n"controller.F" = { effort = true }',
                        executor='kind = "dask"\nworkers = 2\ntimeout = 30'))
    spec = load_sweep(path)
    assert (spec.name, spec.system, dict(spec.simulation), dict(spec.parameters)) == (
        "ok", "cart_pendulum_nstsmc", {"stop_time": 0.1}, {"plant.theta0": 0.3})
    assert (spec.sweep.mode, spec.sweep.samples, spec.sweep.seed, [a.key for a in spec.sweep.axes]) == (
        "lhs", 4, 9, ["plant.m", "plant.x0"])
    assert [(m.signal, m.band, m.effort) for m in spec.metrics] == [("plant.theta", 1e-3, False),
                                                                    ("controller.F", None, True)]
    assert (spec.executor.kind, spec.executor.workers, spec.executor.timeout) == ("dask", 2, 30.0)
    assert spec.record == ("*",)
    plan = prepare(spec, tmp_path / "out")
    assert len(plan.runs) == 4 and not (tmp_path / "out").exists()
    assert all(run.overrides["plant.theta0"] == 0.3 and 0.2 <= run.overrides["plant.m"] < 0.3 for run in plan.runs)
    assert plan.record == ("*", "plant.theta", "controller.F")


def test_the_name_defaults_to_the_file_stem(tmp_path: Path) -> None:
    path = tmp_path / "my-sweep.toml"
    path.write_text(doc(top='system = "cart_pendulum_nstsmc"'))
    assert load_sweep(path).name == "my-sweep"


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner, max_size=3),
    max_leaves=12)
keys = st.sampled_from(["name", "description", "system", "simulation", "parameters", "record", "sweep", "metrics",
                        "executor", "axes", "mode", "samples", "seed", "values", "plant.x0", "band", "effort"])
tables = st.dictionaries(keys | st.text(max_size=6), json_values, max_size=6)


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(keys, json_values | tables | st.dictionaries(keys, tables, max_size=3), max_size=7))
def test_any_table_either_loads_or_is_refused_with_a_config_error(data: dict) -> None:
    try:
        spec = parse_sweep(data, Path("fuzz.toml"))
    except ConfigError:
        return
    assert isinstance(spec.sweep, SweepSettings) and spec.sweep.n_runs >= 1


@pytest.fixture(scope="module")
def scratch() -> Path:
    with tempfile.TemporaryDirectory() as folder:
        yield Path(folder)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.text(max_size=200))
def test_any_text_either_loads_or_is_refused_with_a_config_error(scratch: Path, text: str) -> None:
    path = scratch / "fuzz.toml"
    path.write_text(text, encoding="utf-8")
    try:
        load_sweep(path)
    except ConfigError as exc:
        assert str(path) in str(exc)


axis_texts = st.one_of(
    st.lists(st.integers(-9, 9), min_size=1, max_size=4).map(lambda v: (f"{{ values = {v} }}", len(v))),
    st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.integers(1, 4)).map(
        lambda s: (f"{{ linspace = [{s[0]!r}, {s[1]!r}, {s[2]}] }}", s[2])),
)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(axis_texts, max_size=3))
def test_generated_grid_files_expand_to_the_product(scratch: Path, axes: list) -> None:
    lines = "\n".join(f'"i.v{j}" = {text}' for j, (text, _) in enumerate(axes))
    path = scratch / "grid.toml"
    path.write_text(doc(axes=lines), encoding="utf-8")
    assert load_sweep(path).sweep.n_runs == math.prod(n for _, n in axes)


EXAMPLES = Path(__file__).parent.parent / "sweeps"


@pytest.mark.parametrize(("example", "runs"), [
    ("cart_pendulum_paper", 4), ("quadcopter_paper", 4), ("cart_pendulum_gains", 16),
    ("cart_pendulum_disturbance", 10), ("cart_pendulum_unmatched", 20), ("cart_pendulum_mass_mismatch", 16), ("cart_pendulum_initial_conditions", 20)])
def test_the_example_sweeps_are_valid(example: str, runs: int, tmp_path: Path) -> None:
    plan = prepare(load_sweep(EXAMPLES / f"{example}.toml"), tmp_path / "out")
    assert (plan.spec.name, len(plan.runs)) == (example, runs)
    assert not (tmp_path / "out").exists()
