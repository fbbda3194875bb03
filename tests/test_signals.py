"""Ctrl-C (SIGINT) and SIGTERM during a command: one line, the documented exit status, no temporary folder left.

Each command is signalled while it is in the middle of its work (a build's ``.build-*`` folder,
a container's ``.container-*`` folder, the report's ``plots/`` exist), the way a user's Ctrl-C
or a job scheduler's SIGTERM lands. A build killed outright (SIGKILL) leaves its temporary
folder; the next build into that folder removes it, and never a running build's.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from fmus.build import build_script
from orchestrator.cli import INTERRUPTED, TERMINATED, main

SOURCES = Path(__file__).parent / "fmus"
EXAMPLE = Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples" / "cart_pendulum.toml"
ORCHESTRATE = shutil.which("orchestrate", path=str(Path(sys.executable).parent)) or "orchestrate"
POLL = 0.005  # [s] between looks for the sign that a command is in the middle of its work
PATIENCE = 120.0  # [s] before a test gives up waiting for it
LINES = {signal.SIGINT: ("orchestrate: interrupted", INTERRUPTED),
         signal.SIGTERM: ("orchestrate: terminated (SIGTERM)", TERMINATED)}


def temporary(folder: Path) -> list[str]:
    """The temporary entries below ``folder``: build and container folders, files being written."""
    return sorted(p.name for p in folder.rglob(".*") if p.name.startswith((".build-", ".container-"))
                  or ".tmp-" in p.name or p.name.rsplit(".", 1)[-1].isdigit())


def signalled(args: list[str], cwd: Path, busy: Callable[[], bool], sig: signal.Signals) -> str:
    """Run ``orchestrate args``, send ``sig`` once ``busy()``; assert the one line and exit status; return stderr."""
    child = subprocess.Popen([ORCHESTRATE, *args], cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + PATIENCE
    while not busy() and child.poll() is None and time.monotonic() < deadline:
        time.sleep(POLL)
    assert child.poll() is None, f"the command ended before it was signalled: {child.stderr.read()}"
    child.send_signal(sig)
    _, err = child.communicate(timeout=PATIENCE)
    line, status = LINES[sig]
    own = [text for text in err.splitlines() if not text.startswith("orchestrate: building ")]
    assert child.returncode == status and own == [line] and "Traceback" not in err, (child.returncode, err)
    return err


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished sweep of the Faulty FMU in ``res``, with enough runs that its report takes a while."""
    folder = tmp_path_factory.mktemp("finished")
    fmu = build_script(SOURCES / "Faulty.py", folder)
    values = ", ".join(str(1.0 + i / 10) for i in range(12))
    (folder / "s.toml").write_text(f"""
name = "s"
[system.simulation]
stop_time = 1.0
step_size = 0.01
[system.components.f]
fmu = "{fmu}"
[sweep.axes]
"f.rate" = {{ values = [{values}] }}
[metrics]
"f.x" = {{ band = 0.5 }}
[executor]
workers = 1
""")
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        assert main(["s.toml", "--out", "res"]) == 0
    finally:
        os.chdir(cwd)
    return folder


SIGNALS = [signal.SIGINT, signal.SIGTERM]


@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_design_signalled_while_building_says_one_line_and_leaves_no_temporary_folder(sig: signal.Signals,
                                                                                        tmp_path: Path) -> None:
    out = tmp_path / "out"
    signalled(["design", str(EXAMPLE), "--out", str(out), "--quiet"], tmp_path,
              lambda: out.is_dir() and any(p.name.startswith(".build-") for p in out.iterdir()), sig)
    assert temporary(out) == []


@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_export_fmu_signalled_says_one_line_and_leaves_no_temporary_folder(sig: signal.Signals, tmp_path: Path) -> None:
    signalled(["export-fmu", "cart_pendulum_nstsmc", "x.fmu"], tmp_path,
              lambda: any(p.name.startswith(".container-") for p in tmp_path.iterdir()), sig)
    assert temporary(tmp_path) == [] and not (tmp_path / "x.fmu").exists()


@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_report_signalled_says_one_line_and_leaves_no_file_half_written(sig: signal.Signals, finished: Path,
                                                                       tmp_path: Path) -> None:
    shutil.copytree(finished / "res", tmp_path / "res")
    signalled(["report", "res"], tmp_path, lambda: (tmp_path / "res" / "plots").is_dir(), sig)
    assert temporary(tmp_path / "res") == []


def test_the_next_build_removes_what_a_killed_build_left_and_no_running_builds_folder(tmp_path: Path) -> None:
    # A build killed outright (SIGKILL: no cleanup can run) in the middle of its work ...
    code = f"from fmus.build import build_script; build_script({str(SOURCES / 'Faulty.py')!r}, {str(tmp_path)!r})"
    child = subprocess.Popen([sys.executable, "-c", code])
    deadline = time.monotonic() + PATIENCE
    while not any(p.name.startswith(".build-") for p in tmp_path.iterdir()) and time.monotonic() < deadline:
        assert child.poll() is None, "the build ended before it was killed"
        time.sleep(POLL)
    child.kill()
    child.wait()
    left = [p for p in tmp_path.iterdir() if p.name.startswith(".build-")]
    assert len(left) == 1 and left[0].name.startswith(f".build-{child.pid}-")
    # ... and the folder of a build still running (this process's, under its own id).
    running = tmp_path / f".build-{os.getpid()}-running"
    running.mkdir()
    build_script(SOURCES / "Faulty.py", tmp_path)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".build-")] == [running.name]
    assert (tmp_path / "Faulty.fmu").is_file()
