"""Every failure ends in a clear message: no traceback, no silently wrong value, no lost data.

One parametrised test per class of failure. Each case asserts the exit status, the message
(a regex) and that nothing in the case's folder was written, changed or deleted; the cases
that the orchestrator refuses run nothing. The FMUs are the Faulty test FMU and copies of it
damaged or changed on purpose (declared bounds, no binary for this platform, a member that
fails its checksum).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shutil
import socket
import subprocess
import threading
import time
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path

import pandas as pd
import pytest

from fmus.build import build_script
from orchestrator.results import folder as results
from orchestrator.cli import main

SOURCES = Path(__file__).parent / "fmus"
INT32 = r"expected an integer in \[-2147483648, 2147483647\] \(FMI Integer values are 32-bit\)"
BOUNDED_RATE = r"f\.rate \(Real\): expected a value in \[0\.5, 10\.0\] \(its declared min and max\)"
DASK_PATIENCE = 10.0  # [s] within which an unusable Dask address must be refused


# -- helpers -------------------------------------------------------------------------------

def cli(*args: str, cwd: Path) -> tuple[int, str, str]:
    """Run ``orchestrate`` in this process from ``cwd``: exit status, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(list(args))
    return status, out.getvalue(), err.getvalue()


def snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    """Every entry below ``folder``: size and modification time of files, (-1, 0) for folders."""
    entries = {}
    for path in sorted(folder.rglob("*")):
        info = path.lstat()
        entries[path.relative_to(folder).as_posix()] = (info.st_size, info.st_mtime_ns) if path.is_file() else (-1, 0)
    return entries


def refused(args: tuple[str, ...], cwd: Path, pattern: str, status: int = 2) -> str:
    """Run the CLI; assert ``status``, one message matching ``pattern``, no traceback, nothing written; return it."""
    before = snapshot(cwd)
    code, out, err = cli(*args, cwd=cwd)
    assert code == status, (code, out, err)
    assert re.search(pattern, err), err
    assert "Traceback" not in err and err.count("orchestrate: ") == 1, err
    assert snapshot(cwd) == before
    return err


@contextlib.contextmanager
def read_only(folder: Path) -> Iterator[None]:
    """``folder`` refuses new entries meanwhile, also for root (who ignores mode bits: chattr +i then)."""
    if os.geteuid() == 0:
        if subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode:
            pytest.skip("running as root where chattr +i is not available: no folder can be made read-only")
        try:
            yield
        finally:
            subprocess.run(["chattr", "-i", str(folder)], check=True)
    else:
        mode = folder.stat().st_mode
        folder.chmod(0o555)
        try:
            yield
        finally:
            folder.chmod(mode)


def rewrite_fmu(source: Path, target: Path, change: Callable[[str, bytes], bytes | None]) -> Path:
    """A copy of an FMU with its members changed (``change`` returns None to drop one), stored uncompressed."""
    with zipfile.ZipFile(source) as original, zipfile.ZipFile(target, "w", zipfile.ZIP_STORED) as copy:
        for info in original.infolist():
            data = change(info.filename, original.read(info))
            if data is not None:
                copy.writestr(info.filename, data)
    return target


def corrupt(fmu: Path, target: Path, old: bytes, new: bytes) -> Path:
    """A copy of an (uncompressed) FMU with bytes changed in place, so that a member fails its CRC."""
    data = fmu.read_bytes()
    assert data.count(old) == 1 and len(old) == len(new)
    target.write_bytes(data.replace(old, new))
    return target


def truncated(source: Path, target: Path) -> Path:
    """The first half of ``source``, as a download cut short leaves it."""
    target.write_bytes(source.read_bytes()[: source.stat().st_size // 2])
    return target


def sweep(fmu: Path, *, parameters: str = "", axes: str = '"f.rate" = { values = [1.0, 2.0] }', top: str = "",
          simulation: str = "", extra: str = "", name: str = "s") -> str:
    """A sweep file of one Faulty-like FMU ``f``."""
    return f"""
name = "{name}"
{top}
[system.simulation]
stop_time = 0.1
step_size = 0.01
{simulation}
[system.components.f]
fmu = "{fmu}"
[parameters]
{parameters}
[sweep.axes]
{axes}
[metrics]
"f.x" = {{ band = 0.5 }}
[executor]
workers = 1
{extra}
"""


def system(fmu: Path, start: str = "", simulation: str = "") -> str:
    """A system file of one Faulty-like FMU ``f``."""
    return f"""
[simulation]
stop_time = 0.1
step_size = 0.01
{simulation}
[components.f]
fmu = "{fmu}"
[components.f.start]
{start}
"""


def tune(fmu: Path, *, parameters: str = "", bounds: str = "low = 1.0, high = 5.0", scenarios: str = "",
         executor: str = "") -> str:
    """A tune file over the decay rate of a Faulty-like FMU ``f``."""
    return f"""
name = "t"
[system.simulation]
stop_time = 0.1
step_size = 0.01
[system.components.f]
fmu = "{fmu}"
[parameters]
{parameters}
[metrics]
"f.x" = {{ effort = true }}
[executor]
workers = 1
{executor}
[tune]
seed = 1
popsize = 5
polish = 0
[tune.parameters]
"f.rate" = {{ {bounds} }}
[tune.objective]
"f.x.peak" = 1.0
[tune.budget]
evaluations = 10
{scenarios}
"""


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The Faulty FMU and its changed copies, by name."""
    folder = tmp_path_factory.mktemp("fmus")
    faulty = build_script(SOURCES / "Faulty.py", folder)

    def bounds(name: str, data: bytes) -> bytes:
        if name != "modelDescription.xml":
            return data
        text = data.decode()
        text = re.sub(r'(name="rate"[^>]*>\s*<Real start="1")', r'\1 min="0.5" max="10"', text)
        text = re.sub(r'(name="mode"[^>]*>\s*<Integer start="0")', r'\1 min="0" max="4"', text)
        assert text.count('min="') == 2
        return text.encode()

    stored = rewrite_fmu(faulty, folder / "Stored.fmu", lambda name, data: data)
    return {
        "faulty": faulty,
        "bounded": rewrite_fmu(faulty, folder / "Bounded.fmu", bounds),
        "no_linux": rewrite_fmu(faulty, folder / "NoLinux.fmu",
                                lambda name, data: None if name.startswith("binaries/linux64/") else data),
        "no_binaries": rewrite_fmu(faulty, folder / "NoBinaries.fmu",
                                   lambda name, data: None if name.startswith("binaries/") else data),
        "bad_description": corrupt(stored, folder / "BadDescription.fmu", b'generationTool="PythonFMU',
                                   b'generationTool="PYTHONFMU'),
        "bad_resource": corrupt(stored, folder / "BadResource.fmu", b"Exponential decay that fails on demand",
                                b"EXPONENTIAL decay that fails on demand"),
        "truncated": truncated(faulty, folder / "Truncated.fmu"),
    }


@pytest.fixture(scope="module")
def finished(fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished three-run sweep (its file ``s.toml`` beside it, results in ``res``), without report."""
    folder = tmp_path_factory.mktemp("finished")
    (folder / "s.toml").write_text(sweep(fmus["faulty"], axes='"f.rate" = { values = [1.0, 2.0, 3.0] }'))
    status, _, err = cli("s.toml", "--out", "res", cwd=folder)
    assert status == 0, err
    return folder


def copy_of(finished: Path, tmp_path: Path) -> Path:
    """The finished sweep's file and results folder, copied into ``tmp_path``."""
    shutil.copy(finished / "s.toml", tmp_path / "s.toml")
    shutil.copytree(finished / "res", tmp_path / "res")
    return tmp_path / "res"


# -- silently wrong values -----------------------------------------------------------------

RANGES = {
    # case: (FMU, {file name: text(fmu)}, arguments, message)
    "sweep parameter beyond 32 bits": (
        "faulty", {"s.toml": lambda f: sweep(f, parameters='"f.mode" = 4294967299')}, ("s.toml",),
        rf"\[parameters\] 'f\.mode'.*f\.mode \(Integer\): {INT32}, received 4294967299"),
    "sweep axis below -2^31": (
        "faulty", {"s.toml": lambda f: sweep(f, axes='"f.mode" = { values = [0, -2147483649] }')}, ("s.toml",),
        rf"f\.mode \(Integer\): {INT32}, received -2147483649"),
    "sweep axis above declared max": (
        "bounded", {"s.toml": lambda f: sweep(f, axes='"f.rate" = { values = [1.0, 12.0] }')}, ("s.toml",),
        rf"{BOUNDED_RATE}, received 12\.0"),
    "sweep linspace below declared min": (
        "bounded", {"s.toml": lambda f: sweep(f, axes='"f.rate" = { linspace = [0.0, 1.0, 3] }')}, ("s.toml",),
        rf"{BOUNDED_RATE}, received 0\.0"),
    "sweep Integer above declared max": (
        "bounded", {"s.toml": lambda f: sweep(f, parameters='"f.mode" = 5')}, ("s.toml",),
        r"f\.mode \(Integer\): expected a value in \[0, 4\] \(its declared min and max\), received 5"),
    "system file start beyond 32 bits": (
        "faulty", {"sys.toml": lambda f: system(f, "mode = 2147483648")}, ("run", "sys.toml"),
        rf"sys\.toml: .*f\.mode \(Integer\): {INT32}, received 2147483648"),
    "system file start below declared min": (
        "bounded", {"sys.toml": lambda f: system(f, "rate = 0.1")}, ("run", "sys.toml"),
        rf"sys\.toml: .*{BOUNDED_RATE}, received 0\.1"),
    "sweep's system file start beyond 32 bits": (
        "faulty", {"sys.toml": lambda f: system(f, "mode = -4294967299"),
                   "s.toml": lambda f: 'system = "sys.toml"\n[sweep.axes]\n"f.rate" = { values = [1.0] }\n'},
        ("s.toml",), rf"f\.mode \(Integer\): {INT32}, received -4294967299"),
    "--set beyond 32 bits": (
        "faulty", {"sys.toml": lambda f: system(f)}, ("run", "sys.toml", "--set", "f.mode=4294967299"),
        rf"f\.mode \(Integer\): {INT32}, received 4294967299"),
    "--set inf": (
        "faulty", {"sys.toml": lambda f: system(f)}, ("run", "sys.toml", "--set", "f.rate=inf"),
        r"f\.rate \(Real\): expected a finite number, received inf"),
    "--set nan": (
        "faulty", {"sys.toml": lambda f: system(f)}, ("run", "sys.toml", "--set", "f.x0=nan"),
        r"f\.x0 \(Real\): expected a finite number, received nan"),
    "--set overflowing float": (
        "faulty", {"sys.toml": lambda f: system(f)}, ("run", "sys.toml", "--set", "f.rate=1e999"),
        r"f\.rate \(Real\): expected a finite number, received inf"),
    "--set above declared max": (
        "bounded", {"sys.toml": lambda f: system(f)}, ("run", "sys.toml", "--set", "f.rate=100"),
        rf"{BOUNDED_RATE}, received 100\.0"),
    "tune bound below declared min": (
        "bounded", {"t.toml": lambda f: tune(f, bounds="low = 0.1, high = 5.0")}, ("tune", "t.toml"),
        rf"\[tune\.parameters\] 'f\.rate' low: start value of {BOUNDED_RATE}, received 0\.1"),
    "tune default above declared max": (
        "bounded", {"t.toml": lambda f: tune(f, parameters='"f.rate" = 20.0')}, ("tune", "t.toml"),
        rf"{BOUNDED_RATE}, received 20\.0"),
    "tune scenario beyond 32 bits": (
        "faulty",
        {"t.toml": lambda f: tune(f, scenarios='[tune.scenarios.axes]\n"f.mode" = { values = [2147483648] }')},
        ("tune", "t.toml"), rf"f\.mode \(Integer\): {INT32}, received 2147483648"),
}


@pytest.mark.parametrize("case", RANGES)
def test_a_value_out_of_range_is_refused_before_the_first_run(case: str, fmus: dict[str, Path],
                                                              tmp_path: Path) -> None:
    fmu, files, args, pattern = RANGES[case]
    for name, text in files.items():
        (tmp_path / name).write_text(text(fmus[fmu]))
    refused(args, tmp_path, pattern)


def test_the_issue_case_rbf_nodes_beyond_32_bits_is_refused(tmp_path: Path) -> None:
    refused(("run", "cart_pendulum_nstsmc", "--stop-time", "0.01", "--set", "controller.rbf_nodes=4294967299"),
            tmp_path, rf"controller\.rbf_nodes \(Integer\): {INT32}, received 4294967299")


# -- --fresh deletes only what a sweep wrote -------------------------------------------------

def _write(relative: str, data: bytes | str) -> Callable[[Path], None]:
    def add(res: Path) -> None:
        path = res / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data if isinstance(data, bytes) else data.encode())
    return add


def _foreign_manifest(data: str) -> Callable[[Path], None]:
    def replace(res: Path) -> None:
        shutil.rmtree(res)
        res.mkdir()
        (res / "manifest.json").write_text(data)
    return replace


def _linked_plots(res: Path) -> None:
    elsewhere = res.parent / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "time_f.x.png").write_bytes(b"someone's figure")
    (res / "plots").symlink_to(elsewhere, target_is_directory=True)


FOREIGN = r"--fresh deletes only what a sweep wrote, but results folder .*res also holds {}; expected a folder " \
          r"with a sweep's files only: move those away, or give --out DIR"
NOT_OURS = r"holds a manifest\.json that no sweep wrote .* give --out DIR$"
FRESH = {
    # case: (change to the finished folder, extra arguments, message)
    "someone's report.html": (_write("report.html", "<html>my notes</html>"), ("--fresh",),
                              FOREIGN.format(r"report\.html")),
    "a figure in plots/": (_write("plots/figure.png", b"\x89PNG"), ("--fresh",), FOREIGN.format(r"plots/figure\.png")),
    "a file at the top": (_write("notes.txt", "mine"), ("--fresh",), FOREIGN.format(r"notes\.txt")),
    "a file in runs/": (_write("runs/keep.txt", "mine"), ("--fresh",), FOREIGN.format(r"runs/keep\.txt")),
    "a foreign .mat file": (_write("mat/data.mat", b"MATLAB"), ("--fresh",), FOREIGN.format(r"mat/data\.mat")),
    "a foreign subfolder": (_write("extra/a.txt", "mine"), ("--fresh",), FOREIGN.format("extra")),
    "plots/ a link elsewhere": (_linked_plots, ("--fresh",), FOREIGN.format("plots")),
    "a foreign manifest.json, --fresh": (_foreign_manifest('{"name": "mine"}'), ("--fresh",), NOT_OURS),
    "a manifest.json that is no JSON": (_foreign_manifest("not json"), (), NOT_OURS),
    "another sweep beside foreign files": (
        lambda res: (_write("notes.txt", "mine")(res), (res.parent / "s.toml").write_text(
            (res.parent / "s.toml").read_text().replace("stop_time = 0.1", "stop_time = 0.2"))), (),
        r"holds a different sweep .*: give --out DIR \(--fresh is refused here: the folder also holds notes\.txt\)"),
}


@pytest.mark.parametrize("case", FRESH)
def test_fresh_never_deletes_what_no_sweep_wrote(case: str, finished: Path, tmp_path: Path) -> None:
    change, options, pattern = FRESH[case]
    change(copy_of(finished, tmp_path))
    err = refused(("s.toml", "--out", "res", *options), tmp_path, pattern)
    assert "give --fresh" not in err


@pytest.mark.parametrize("marked", [True, False], ids=["report", "report written before the mark"])
def test_fresh_starts_over_in_a_folder_of_ours(marked: bool, finished: Path, tmp_path: Path) -> None:
    res = copy_of(finished, tmp_path)
    assert cli("report", "res", cwd=tmp_path)[0] == 0
    page = (res / "report.html").read_text()
    assert page.count(results.REPORT_MARK) == 1
    if not marked:  # the head of a report written before it carried the mark (and before its layout changed)
        (res / "report.html").write_text('<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>s</title><style>'
                                         'body{font-family:sans-serif;margin:2em} img{max-width:100%;display:block;'
                                         'margin:1em 0}</style></head><body>\n<h1>s</h1>\n</body></html>\n')
    status, out, err = cli("s.toml", "--out", "res", "--fresh", cwd=tmp_path)
    assert status == 0 and "(3 runs now" in out, err
    assert not (res / "report.html").exists() and not (res / "plots").exists()
    assert sorted(p.name for p in (res / "runs").iterdir()) == [f"run-00000{i}.{e}" for i in range(3)
                                                                for e in ("json", "parquet")]


# -- text files that are not UTF-8 -----------------------------------------------------------

def _bom(text: str) -> bytes:
    return b"\xef\xbb\xbf" + text.encode()


TEXTS = {
    # case: (file name, bytes(fmu), other files, arguments, message)
    "system file with a UTF-8 BOM": (
        "sys.toml", lambda f: _bom(system(f)), {}, ("run", "sys.toml"),
        r"sys\.toml: the system file starts with a UTF-8 byte-order mark; expected UTF-8 text without a "
        r"byte-order mark"),
    "system file in UTF-16": (
        "sys.toml", lambda f: system(f).encode("utf-16"), {}, ("run", "sys.toml"),
        r"the system file starts with a UTF-16 byte-order mark \(the file is UTF-16\); expected UTF-8"),
    "system file in UTF-32": (
        "sys.toml", lambda f: system(f).encode("utf-32"), {}, ("run", "sys.toml"),
        r"the system file starts with a UTF-32 byte-order mark \(the file is UTF-32\)"),
    "system file in Latin-1": (
        "sys.toml", lambda f: (system(f) + '# café\n').encode("latin-1"), {}, ("run", "sys.toml"),
        r"sys\.toml: the system file is not UTF-8 text \(invalid continuation byte at byte \d+\)"),
    "sweep's system file with a BOM": (
        "sys.toml", lambda f: _bom(system(f)),
        {"s.toml": 'system = "sys.toml"\n[sweep.axes]\n"f.rate" = { values = [1.0] }\n'}, ("s.toml",),
        r"sys\.toml: the system file starts with a UTF-8 byte-order mark"),
    "sweep file with a BOM": (
        "s.toml", lambda f: _bom(sweep(f)), {}, ("s.toml",),
        r"s\.toml: the sweep file starts with a UTF-8 byte-order mark"),
    "tune file with a BOM": (
        "t.toml", lambda f: _bom(tune(f)), {}, ("tune", "t.toml"),
        r"t\.toml: the tune file starts with a UTF-8 byte-order mark"),
}


@pytest.mark.parametrize("case", TEXTS)
def test_a_file_that_is_not_utf8_is_named_with_the_cause(case: str, fmus: dict[str, Path], tmp_path: Path) -> None:
    name, data, others, args, pattern = TEXTS[case]
    (tmp_path / name).write_bytes(data(fmus["faulty"]))
    for other, text in others.items():
        (tmp_path / other).write_text(text)
    refused(args, tmp_path, pattern)


# -- FMUs that cannot run here ---------------------------------------------------------------

UNRUNNABLE = {
    # case: (FMU, file name, text(fmu), arguments, message)
    "modelDescription.xml fails its checksum": (
        "bad_description", "s.toml", sweep, ("s.toml",),
        r"BadDescription\.fmu: archive member 'modelDescription\.xml' is damaged \(Bad CRC-32 .*\); expected an "
        r"intact FMU"),
    "a resource fails its checksum": (
        "bad_resource", "sys.toml", system, ("run", "sys.toml"),
        r"BadResource\.fmu: archive member 'resources/Faulty_[0-9a-f]{16}\.py' is damaged \(Bad CRC-32"),
    "a damaged member, in a tuning": (
        "bad_resource", "t.toml", tune, ("tune", "t.toml"),
        r"archive member 'resources/Faulty_[0-9a-f]{16}\.py' is damaged"),  # the script's private name (fmus.build)
    "no binary for this platform": (
        "no_linux", "s.toml", sweep, ("s.toml",),
        r"NoLinux\.fmu \(FMU of component 'f'\): no binary for this platform \(linux64\): expected "
        r"binaries/linux64/Faulty\.so in the archive, but it has binaries for win64 only"),
    "no binaries at all": (
        "no_binaries", "sys.toml", system, ("run", "sys.toml"), r"no binary for this platform .*no binaries at all"),
    "no binary, in a tuning": (
        "no_linux", "t.toml", tune, ("tune", "t.toml"), r"no binary for this platform \(linux64\)"),
    "a truncated archive": (
        "truncated", "s.toml", sweep, ("s.toml",), r"Truncated\.fmu \(FMU of component 'f'\) is not an FMU"),
}


@pytest.mark.parametrize("case", UNRUNNABLE)
def test_an_fmu_that_cannot_run_here_is_refused_before_the_first_run(case: str, fmus: dict[str, Path],
                                                                     tmp_path: Path) -> None:
    fmu, name, text, args, pattern = UNRUNNABLE[case]
    (tmp_path / name).write_text(text(fmus[fmu]))
    refused(args, tmp_path, pattern)


# -- output locations that cannot be used ----------------------------------------------------

def _file(name: str) -> Callable[[Path], None]:
    return lambda case: (case / name).write_text("a file")


def _folder(name: str) -> Callable[[Path], None]:
    return lambda case: (case / name).mkdir()


def _dangling(name: str) -> Callable[[Path], None]:
    return lambda case: (case / name).symlink_to(case / "nowhere")


OUTPUTS = {
    # case: (preparation, read-only folder or None, arguments, message)
    "sweep --out under a file": (
        _file("file.txt"), None, ("s.toml", "--out", "file.txt/res"),
        r"results folder file\.txt/res cannot be created: .*file\.txt is a file, not a folder; expected a folder "
        r"there \(give --out DIR\)"),
    "sweep --out is a file": (
        _file("taken"), None, ("s.toml", "--out", "taken"),
        r"results folder taken is a file; expected a folder \(remove the file or give --out DIR\)"),
    "a file named results": (
        _file("results"), None, ("s.toml",), r"results folder .*results/s cannot be created: .*results is a file"),
    "sweep --out in a read-only folder": (
        _folder("locked"), "locked", ("s.toml", "--out", "locked/res"),
        r"results folder locked/res cannot be written: .*locked is read-only for this user"),
    "tune --out under a file": (
        _file("file.txt"), None, ("tune", "t.toml", "--out", "file.txt/res"),
        r"results folder file\.txt/res cannot be created: .*file\.txt is a file"),
    "run --out in a missing folder": (
        lambda case: None, None, ("run", "sys.toml", "--out", "missing/r.csv"),
        r"--out missing/r\.csv: the folder .*missing does not exist; expected an existing folder \(create it first\)"),
    "run --out is a folder": (
        _folder("folder"), None, ("run", "sys.toml", "--out", "folder"),
        r"--out folder is a folder; expected a file name, e\.g\. folder/result\.csv"),
    "run --out under a file": (
        _file("file.txt"), None, ("run", "sys.toml", "--out", "file.txt/r.csv"),
        r"--out file\.txt/r\.csv cannot be created: .*file\.txt is a file, not a folder"),
    "run --out in a read-only folder": (
        _folder("locked"), "locked", ("run", "sys.toml", "--out", "locked/r.csv"),
        r"--out locked/r\.csv cannot be written: .*locked is read-only for this user"),
    "export-ssp into a missing folder": (
        lambda case: None, None, ("export-ssp", "sys.toml", "missing/x.ssp"),
        r"OUT\.ssp missing/x\.ssp: the folder .*missing does not exist"),
    "export-fmu onto a folder": (
        _folder("folder"), None, ("export-fmu", "sys.toml", "folder"),
        r"OUT\.fmu folder is a folder; expected a file name, e\.g\. folder/system\.fmu"),
    # the empty string, a dangling link, a virtual file system: each refused before the run (issue 29, part 2)
    **{f"{command[0]} {option} the empty string": (lambda case: None, None, (*command, option, ""),
                                                   rf"{re.escape(shown)}: received an empty path; expected a file or "
                                                   rf"folder name")
       for command, option, shown in ((("s.toml",), "--out", "--out"), (("tune", "t.toml"), "--out", "--out"),
                                      (("run", "sys.toml"), "--out", "--out"))},
    "export-fmu onto the empty string": (lambda case: None, None, ("export-fmu", "sys.toml", ""),
                                         r"OUT\.fmu: received an empty path"),
    "sweep --out a dangling link": (_dangling("gone"), None, ("s.toml", "--out", "gone"),
                                    r"--out gone: gone is a symbolic link to .*nowhere, which does not exist"),
    "sweep --out under a dangling link": (_dangling("gone"), None, ("s.toml", "--out", "gone/res"),
                                          r"--out gone/res: gone is a symbolic link to .*nowhere, which does not exist"),
    "run --out a dangling link": (_dangling("r.csv"), None, ("run", "sys.toml", "--out", "r.csv"),
                                  r"--out r\.csv: r\.csv is a symbolic link to .*nowhere, which does not exist"),
    "export-ssp onto a dangling link": (_dangling("x.ssp"), None, ("export-ssp", "sys.toml", "x.ssp"),
                                        r"OUT\.ssp x\.ssp: x\.ssp is a symbolic link to .*nowhere"),
    "sweep --out on procfs": (lambda case: None, None, ("s.toml", "--out", "/proc/res"),
                              r"results folder /proc/res cannot be written: /proc is on the kernel's virtual file "
                              r"system proc; expected a folder on a disk"),
    "run --out on sysfs": (lambda case: None, None, ("run", "sys.toml", "--out", "/sys/kernel/r.csv"),
                           r"--out /sys/kernel/r\.csv cannot be written: /sys/kernel is on the kernel's virtual file "
                           r"system sysfs"),
    "export-fmu into procfs": (lambda case: None, None, ("export-fmu", "sys.toml", "/proc/self/x.fmu"),
                               r"OUT\.fmu /proc/self/x\.fmu cannot be written: .* virtual file system proc"),
}


@pytest.mark.parametrize("case", OUTPUTS)
def test_an_unusable_output_location_is_refused_before_simulating(case: str, fmus: dict[str, Path],
                                                                  tmp_path: Path) -> None:
    prepare, locked, args, pattern = OUTPUTS[case]
    (tmp_path / "s.toml").write_text(sweep(fmus["faulty"]))
    (tmp_path / "t.toml").write_text(tune(fmus["faulty"]))
    (tmp_path / "sys.toml").write_text(system(fmus["faulty"]))
    prepare(tmp_path)
    with read_only(tmp_path / locked) if locked else contextlib.nullcontext():
        refused(args, tmp_path, pattern)


OVERWRITES = {
    # case: (arguments, the input named in the message); the system file sys.toml runs the FMU f.fmu
    "run --out the system file": (("run", "sys.toml", "--out", "sys.toml"), "sys.toml"),
    "run --out the component's FMU": (("run", "sys.toml", "--out", "f.fmu"), "f.fmu"),
    "run --out a hard link to the FMU": (("run", "sys.toml", "--out", "hard.csv"), "f.fmu"),
    "run --out a symbolic link to the FMU": (("run", "sys.toml", "--out", "soft.csv"), "f.fmu"),
    "export-fmu onto its component": (("export-fmu", "sys.toml", "f.fmu"), "f.fmu"),
    "export-fmu onto the system file": (("export-fmu", "sys.toml", "sys.toml"), "sys.toml"),
    "export-ssp onto its source": (("export-ssp", "sys.toml", "sys.toml"), "sys.toml"),
}


@pytest.mark.parametrize("case", OVERWRITES)
def test_no_command_overwrites_its_own_inputs(case: str, fmus: dict[str, Path], tmp_path: Path) -> None:
    args, victim = OVERWRITES[case]
    shutil.copy(fmus["faulty"], tmp_path / "f.fmu")
    os.link(tmp_path / "f.fmu", tmp_path / "hard.csv")
    (tmp_path / "soft.csv").symlink_to("f.fmu")
    (tmp_path / "sys.toml").write_text(system(Path("f.fmu")))
    refused(args, tmp_path, rf"would overwrite the input .*{re.escape(victim)}; expected an output apart from the "
                            rf"command's inputs")


@pytest.mark.parametrize("command", [("report", "res"), ("export", "res", "--mat")], ids=["report", "export"])
def test_report_and_export_refuse_a_read_only_results_folder(command: tuple[str, ...], finished: Path,
                                                             tmp_path: Path) -> None:
    res = copy_of(finished, tmp_path)
    with read_only(res):
        refused(command, tmp_path, r"the (report|export)'s folder .*res/(plots|mat) cannot be written: .*res is "
                                   r"read-only for this user")


# -- Dask addresses ---------------------------------------------------------------------------

@contextlib.contextmanager
def not_a_scheduler() -> Iterator[int]:
    """A TCP port where something that is no Dask scheduler accepts connections and closes them."""
    server = socket.create_server(("127.0.0.1", 0))
    stop = threading.Event()

    def serve() -> None:
        server.settimeout(0.1)
        while not stop.is_set():
            with contextlib.suppress(TimeoutError, OSError):
                connection, _ = server.accept()
                connection.sendall(b"HTTP/1.0 400 Bad Request\r\n\r\n")
                connection.close()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield server.getsockname()[1]
    finally:
        stop.set()
        thread.join()
        server.close()


def _free_port() -> int:
    with socket.create_server(("127.0.0.1", 0)) as probe:
        return probe.getsockname()[1]  # closed again: nothing listens there


MALFORMED = r"address: expected a Dask scheduler address such as \"tcp://HOST:PORT\" \(tcp, tls, ws or wss; PORT 1 " \
            r"to 65535\), received {}"
DASK = {
    # case: (file, address, message); an address "{port}" gets a port where nothing or no scheduler listens
    "a host without a port": ("s.toml", "localhost", MALFORMED.format("'localhost'")),
    "a URL without a port": ("s.toml", "tcp://127.0.0.1", MALFORMED.format(r"'tcp://127\.0\.0\.1'")),
    "a port beyond 65535": ("s.toml", "tcp://127.0.0.1:99999", MALFORMED.format(r"'tcp://127\.0\.0\.1:99999'")),
    "an http URL": ("s.toml", "http://127.0.0.1:8786", MALFORMED.format(r"'http://127\.0\.0\.1:8786'")),
    "no host": ("s.toml", "tcp://:8786", MALFORMED.format(r"'tcp://:8786'")),
    "a malformed address, in a tuning": ("t.toml", "127.0.0.1:port", MALFORMED.format(r"'127\.0\.0\.1:port'")),
    "nothing listens": (
        "s.toml", "tcp://127.0.0.1:{free}",
        r"\[executor\] address 'tcp://127\.0\.0\.1:\d+': no Dask scheduler reachable \(tried a TCP connection to "
        r"127\.0\.0\.1 port \d+ for up to 4 s: Connection refused\); expected a running Dask scheduler there"),
    "nothing listens, in a tuning": (
        "t.toml", "tcp://127.0.0.1:{free}", r"no Dask scheduler reachable .*Connection refused"),
    "a host that does not resolve": (
        "s.toml", "tcp://no-such-host.invalid:8786",
        r"address 'tcp://no-such-host\.invalid:8786': no Dask scheduler reachable \(tried a TCP connection to "
        r"no-such-host\.invalid port 8786"),
    "something else listens": (
        "s.toml", "tcp://127.0.0.1:{other}",
        r"address 'tcp://127\.0\.0\.1:\d+': 127\.0\.0\.1 port \d+ accepts connections, but no Dask scheduler "
        r"answered within 4 s"),
}


@pytest.mark.parametrize("case", DASK)
def test_an_unusable_dask_address_is_refused_within_10_s_and_writes_nothing(case: str, fmus: dict[str, Path],
                                                                             tmp_path: Path) -> None:
    name, address, pattern = DASK[case]
    with not_a_scheduler() as other:
        executor = f'kind = "dask"\naddress = "{address.format(free=_free_port(), other=other)}"'
        text = tune(fmus["faulty"], executor=executor) if name == "t.toml" else sweep(fmus["faulty"]).replace(
            "[executor]\n", f"[executor]\n{executor}\n")
        (tmp_path / name).write_text(text)
        start = time.monotonic()
        refused(("tune", name) if name == "t.toml" else (name,), tmp_path, pattern)
        assert time.monotonic() - start < DASK_PATIENCE
    assert not (tmp_path / "results").exists()


# -- a results folder turned read-only mid-sweep ---------------------------------------------

MID_SWEEP = {
    # case: (file, arguments, runs recorded before the folder turns read-only, which folder, message)
    "runs/ of a sweep": (
        "s.toml", ("s.toml", "--out", "res"), 2, "res/runs",
        r"run 2 could not be recorded: cannot write .*res/runs/run-000002\.parquet: Operation not permitted; the "
        r"finished runs are kept in res: make it writable \(or free space\) and run the same command again to "
        r"finish the sweep"),
    "the summary of a sweep": (
        "s.toml", ("s.toml", "--out", "res"), 4, "res",
        r"cannot write .*res/summary\.parquet: Operation not permitted; the finished runs are kept in res"),
    "runs/ of a tuning": (
        "t.toml", ("tune", "t.toml", "--out", "res"), 2, "res/runs",
        r"run \d+ could not be recorded: cannot write .*: Operation not permitted; the finished runs are kept in "
        r"res: make it writable \(or free space\) and run the same command again to resume the tuning"),
}


@pytest.mark.parametrize("case", MID_SWEEP)
def test_a_folder_turned_read_only_mid_sweep_ends_it_with_a_message_and_keeps_every_run(
        case: str, fmus: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    name, args, after, locked, pattern = MID_SWEEP[case]
    text = sweep(fmus["faulty"], axes='"f.rate" = { values = [1.0, 2.0, 3.0, 4.0] }') if name == "s.toml" \
        else tune(fmus["faulty"])
    (tmp_path / name).write_text(text)
    if os.geteuid() == 0 and subprocess.run(["chattr", "-i", str(tmp_path)], capture_output=True).returncode:
        pytest.skip("running as root where chattr is not available: no folder can be made read-only")
    add = results.ResultsFolder.add
    stack = contextlib.ExitStack()

    def add_then_lock(self: results.ResultsFolder, outcome: object) -> dict:
        record = add(self, outcome)
        if len(self.records) == after:
            stack.enter_context(read_only(tmp_path / locked))
        return record

    monkeypatch.setattr(results.ResultsFolder, "add", add_then_lock)
    with stack:
        status, out, err = cli(*args, cwd=tmp_path)
        kept = snapshot(tmp_path / "res" / "runs")
    monkeypatch.undo()
    assert status == 1 and re.search(pattern, err), (status, out, err)
    assert "Traceback" not in err and err.count("orchestrate: ") == 1, err
    assert len([n for n in kept if n.endswith(".json")]) == after
    assert not [n for n in kept if results._TEMPORARY.fullmatch(n.rsplit("/", 1)[-1])]
    status, out, err = cli(*args, cwd=tmp_path)  # writable again: the same command finishes the rest
    assert status == 0, err
    assert all(snapshot(tmp_path / "res" / "runs")[n] == kept[n] for n in kept)  # what was kept stays as it was


# -- report and export of damaged results folders --------------------------------------------

def _truncate(relative: str) -> Callable[[Path], None]:
    def cut(res: Path) -> None:
        path = res / relative
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    return cut


def _edit_manifest(field: str, value: object) -> Callable[[Path], None]:
    def edit(res: Path) -> None:
        manifest = json.loads((res / "manifest.json").read_text())
        (res / "manifest.json").write_text(json.dumps({**manifest, field: value}))
    return edit


def _delete(*relative: str) -> Callable[[Path], None]:
    def delete(res: Path) -> None:
        for name in relative:
            (res / name).unlink()
    return delete


DAMAGED = r"results folder res is damaged: {}; intact: manifest\.json{} and {} of 3 runs \(record and time series\); " \
          r"expected intact files: run orchestrate .*s\.toml --out res again to redo the damaged runs and rewrite " \
          r"the summary"
DAMAGES = {
    # case: (damage, message)
    "a missing time series": (_delete("runs/run-000001.parquet"),
                              DAMAGED.format(r"runs/run-000001\.parquet is missing", r", summary\.parquet", 2)),
    "a truncated time series": (_truncate("runs/run-000002.parquet"), DAMAGED.format(
        r"runs/run-000002\.parquet is unreadable: .*", r", summary\.parquet", 2)),
    "a truncated summary": (_truncate("summary.parquet"),
                            DAMAGED.format(r"summary\.parquet is unreadable: .*", "", 3)),
    "a missing record": (_delete("runs/run-000000.json"),
                         DAMAGED.format(r"runs/run-000000\.json is missing", r", summary\.parquet", 2)),
    "a record that is no JSON": (_write("runs/run-000001.json", "{"),
                                 DAMAGED.format(r"runs/run-000001\.json is unreadable: .*", r", summary\.parquet", 2)),
    "two missing time series": (_delete("runs/run-000000.parquet", "runs/run-000002.parquet"),
                                DAMAGED.format(r"runs/run-000000\.parquet is missing and 1 more damaged file",
                                               r", summary\.parquet", 1)),
    "a manifest.json cut short": (_truncate("manifest.json"),
                                  r"res: no readable manifest\.json \(.*\); expected a sweep's results folder"),
    "a manifest.json of something else": (_write("manifest.json", '{"table": []}'),
                                          r"res: its manifest\.json was not written by a sweep \(expected a JSON "
                                          r"object with format 1 and a fingerprint\)"),
    # a manifest of ours with a field of the wrong shape: the manifest and the field are named (issue 29, part 6)
    **{f"the manifest's {field} as {kind}": (_edit_manifest(field, value), rf"res/manifest\.json is damaged: its field "
                                             rf"'{field}' is {kind} .*; expected {expected} \(run the sweep again with "
                                             rf"--fresh to start over\)")
       for field, value, kind, expected in (
           ("axes", "f.rate", "str", "a list of strings"),
           ("metrics", {"f.x": {"band": 0.5}}, "dict", "a list of objects, each with a signal"),
           ("metrics", [{"band": 0.5}], "list", "a list of objects, each with a signal"),
           ("table", [{"run": "0", "system": "s"}], "list", "a list of objects, each with an integer run and a system"),
           ("counts", {"ok": "3"}, "dict", "an object with integer ok, failed and missing"),
           ("metric_columns", None, "NoneType", "a list of strings"),
           ("systems", [], "list", "an object"),
           ("name", 5, "int", "a string"),
           ("tune", "yes", "str", "an object"))},
}


@pytest.mark.parametrize("command", [("report", "res"), ("export", "res", "--mat")], ids=["report", "export"])
@pytest.mark.parametrize("case", DAMAGES)
def test_report_and_export_name_the_damaged_files_and_what_is_intact(case: str, command: tuple[str, ...],
                                                                     finished: Path, tmp_path: Path) -> None:
    damage, pattern = DAMAGES[case]
    damage(copy_of(finished, tmp_path))
    refused(command, tmp_path, pattern)


def test_running_the_sweep_again_repairs_a_damaged_folder(finished: Path, tmp_path: Path) -> None:
    res = copy_of(finished, tmp_path)
    for damage in (_truncate("runs/run-000002.parquet"), _delete("runs/run-000001.parquet"),
                   _truncate("summary.parquet")):
        damage(res)
    status, out, err = cli("s.toml", "--out", "res", cwd=tmp_path)
    assert status == 0 and "(2 runs now" in out, err  # the two damaged runs again, the intact one kept
    assert cli("report", "res", cwd=tmp_path)[0] == 0
    for run in range(3):  # the same numbers bit for bit as before the damage
        pd.testing.assert_frame_equal(results.read_run(res, run), results.read_run(finished / "res", run),
                                      check_exact=True)
    pd.testing.assert_frame_equal(results.read_summary(res).drop(columns="wall_time"),
                                  results.read_summary(finished / "res").drop(columns="wall_time"), check_exact=True)


# -- misleading messages ---------------------------------------------------------------------

ORDERS = {
    # case: (file name, text(fmu), arguments, message)
    "a string in a sweep's [simulation]": (
        "s.toml", lambda f: sweep(f, simulation='order = "f"'), ("s.toml",),
        r"order: expected a list of instance names, received 'f'"),
    "a number in a sweep's [simulation]": (
        "s.toml", lambda f: sweep(f, simulation="order = 3"), ("s.toml",),
        r"order: expected a list of instance names, received 3"),
    "a string in a system file": (
        "sys.toml", lambda f: system(f, simulation='order = "f"'), ("run", "sys.toml"),
        r"sys\.toml: \[simulation\] order: expected a list of instance names, received 'f'"),
    "a string applied to a built-in system": (
        "s.toml", lambda f: 'system = "cart_pendulum_nstsmc"\n[simulation]\norder = "controller"\n'
                            '[sweep.axes]\n"plant.x0" = { values = [0.5] }\n', ("s.toml",),
        r"\[simulation\] \(applied to the system's settings\): order: expected a list of instance names, received "
        r"'controller'"),
}


@pytest.mark.parametrize("case", ORDERS)
def test_an_order_that_is_not_a_list_says_a_list_is_expected(case: str, fmus: dict[str, Path],
                                                             tmp_path: Path) -> None:
    name, text, args, pattern = ORDERS[case]
    (tmp_path / name).write_text(text(fmus["faulty"]))
    err = refused(args, tmp_path, pattern)
    assert "unknown instance" not in err


@pytest.fixture(scope="module")
def tuned(fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished tuning (its file ``t.toml`` beside it, results in ``res``), without report."""
    folder = tmp_path_factory.mktemp("tuned")
    (folder / "t.toml").write_text(tune(fmus["faulty"]))
    status, _, err = cli("tune", "t.toml", "--out", "res", cwd=folder)
    assert status == 0, err
    return folder


TUNE_DAMAGES = {
    "tune.json missing": (_delete("tune.json"), r"results folder res is damaged: tune\.json is missing; intact: "
                                                r"manifest\.json, summary\.parquet, candidates\.parquet and (\d+) of "
                                                r"\1 runs .* run orchestrate tune .*t\.toml --out res again"),
    "candidates.parquet cut short": (_truncate("candidates.parquet"),
                                     r"is damaged: candidates\.parquet is unreadable: .*; intact: manifest\.json, "
                                     r"summary\.parquet, tune\.json and"),
}


@pytest.mark.parametrize("case", TUNE_DAMAGES)
def test_report_names_the_damaged_files_of_a_tuning(case: str, tuned: Path, tmp_path: Path) -> None:
    damage, pattern = TUNE_DAMAGES[case]
    shutil.copytree(tuned / "res", tmp_path / "res")
    damage(tmp_path / "res")
    refused(("report", "res"), tmp_path, pattern)


def test_a_damaged_manifest_stops_a_resume_and_fresh_starts_over(finished: Path, tmp_path: Path) -> None:
    res = copy_of(finished, tmp_path)
    _edit_manifest("axes", "f.rate")(res)
    refused(("s.toml", "--out", "res"), tmp_path, r"res/manifest\.json is damaged: its field 'axes' is str 'f\.rate'; "
                                                  r"expected a list of strings")
    status, out, err = cli("s.toml", "--out", "res", "--fresh", cwd=tmp_path)
    assert status == 0 and "3 runs, 3 ok, 0 failed (3 runs now" in out, (out, err)
    assert json.loads((res / "manifest.json").read_text())["axes"] == ["f.rate"]
