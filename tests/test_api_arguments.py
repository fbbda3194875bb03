"""The Python API names the bad argument: TypeError for a wrong type, ValueError (ConfigError) for a bad value.

Each is raised where the argument enters, before anything runs or is written, not from deep
inside the project (issue 29, part 5).
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import pytest

import orchestrator as orc
from fmus.build import build_script
from orchestrator.errors import ConfigError

SOURCES = Path(__file__).parent / "fmus"


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A sweep file of the Faulty FMU (``s.toml``) and its finished results (``res``)."""
    work = tmp_path_factory.mktemp("api")
    fmu = build_script(SOURCES / "Faulty.py", work)
    (work / "s.toml").write_text(f"""
name = "s"
[system.simulation]
stop_time = 0.1
step_size = 0.01
[system.components.f]
fmu = "{fmu}"
[sweep.axes]
"f.rate" = {{ values = [1.0, 2.0] }}
[metrics]
"f.x" = {{ band = 0.5 }}
""")
    (work / "sys.toml").write_text(f'[simulation]\nstop_time = 0.1\nstep_size = 0.01\n[components.f]\nfmu = "{fmu}"\n')
    orc.read_sweep(work / "s.toml", work / "res").run(workers=1, progress=False)
    return work


SWEEP_RUN = {
    # case: (keyword arguments, error, message)
    "workers as a string": ({"workers": "2"}, TypeError,
                            r"^workers: expected a whole number of processes or None, received str '2'$"),
    "workers as a float": ({"workers": 2.0}, TypeError, r"^workers: expected a whole number .* received float 2\.0$"),
    "workers as a bool": ({"workers": True}, TypeError, r"^workers: expected a whole number .* received bool True$"),
    "no workers": ({"workers": 0}, ConfigError, r"^workers: expected at least 1 worker process, received 0$"),
    "fresh as a string": ({"fresh": "yes"}, TypeError, r"^fresh: expected True or False, received str 'yes'$"),
    "progress as a number": ({"progress": 1}, TypeError, r"^progress: expected True or False, received int 1$"),
}


@pytest.mark.parametrize("case", SWEEP_RUN)
def test_sweep_and_tuning_run_name_a_bad_argument(case: str, folder: Path, tmp_path: Path) -> None:
    kwargs, error, message = SWEEP_RUN[case]
    sweep = orc.read_sweep(folder / "s.toml", tmp_path / "res")
    with pytest.raises(error, match=message):
        sweep.run(**kwargs)
    assert not (tmp_path / "res").exists()  # nothing ran, nothing was written


SIMULATE = {
    "start_values as a list": ({"start_values": ["f.rate=2"]}, TypeError,
                               r"^start_values: expected a mapping 'instance\.variable' -> value or None, received "
                               r"list \['f\.rate=2'\]$"),
    "start_values with a number for a name": ({"start_values": {1: 2.0}}, TypeError,
                                              r"^start_values: expected 'instance\.variable' strings as keys"),
    "record as a number": ({"record": 5}, TypeError,
                           r"^record: expected a name or a sequence of names \(strings\), received int 5$"),
    "record with a number": ({"record": ["f.x", 5]}, TypeError, r"^record: expected a name or a sequence of names"),
    "stop_time as a string": ({"stop_time": "5"}, TypeError,
                              r"^stop_time: expected a number of seconds or None, received str '5'$"),
    "step_size infinite": ({"step_size": float("inf")}, ConfigError,
                           r"^step_size: expected a finite number of seconds, received inf$"),
    "start_time as a bool": ({"start_time": False}, TypeError, r"^start_time: expected a number of seconds"),
}


@pytest.mark.parametrize("case", SIMULATE)
def test_simulate_names_a_bad_argument(case: str, folder: Path) -> None:
    kwargs, error, message = SIMULATE[case]
    with pytest.raises(error, match=message):
        orc.simulate(folder / "sys.toml", **kwargs)


def test_simulate_refuses_a_system_that_is_no_path() -> None:
    with pytest.raises(TypeError, match=r"^system: expected a path \(str or os\.PathLike\), received int 5$"):
        orc.simulate(5)


@pytest.mark.parametrize("signals, message", [(5, r"received int 5$"), ([1, 2], r"received list \[1, 2\]$"),
                                              ({"a": 1}.values(), r"received dict_values")])
def test_report_names_bad_signals(signals: object, message: str, folder: Path) -> None:
    results = orc.read_results(folder / "res")
    with pytest.raises(TypeError, match=rf"^signals: expected a name or a sequence of names \(strings\), {message}"):
        results.report(signals=signals)
    assert not (folder / "res" / "report.html").exists()


@pytest.mark.parametrize("call, message", [
    (lambda: orc.read_sweep(5), r"^path: expected a path \(str or os\.PathLike\), received int 5$"),
    (lambda: orc.read_sweep("s.toml", out=3), r"^out: expected a path \(str or os\.PathLike\) or None, received int 3$"),
    (lambda: orc.read_tune(None), r"^path: expected a path .* received NoneType None$"),
    (lambda: orc.read_results(["res"]), r"^folder: expected a path .* received list \['res'\]$"),
], ids=["read_sweep path", "read_sweep out", "read_tune path", "read_results folder"])
def test_the_readers_name_a_path_of_the_wrong_type(call, message: str, folder: Path) -> None:
    with contextlib.chdir(folder), pytest.raises(TypeError, match=message):
        call()


def test_a_numpy_integer_is_a_whole_number_of_workers(folder: Path, tmp_path: Path) -> None:
    np = pytest.importorskip("numpy")
    results = orc.read_sweep(folder / "s.toml", tmp_path / "res").run(workers=np.int64(1), progress=False)
    assert results.manifest["counts"] == {"ok": 2, "failed": 0, "missing": 0}
    assert os.listdir(tmp_path / "res")
