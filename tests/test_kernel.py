"""The compiled loop (orchestrator/engine/kernel.c) gives the Python loop's numbers bit for bit.

Every built-in system, both couplings, FMI 2.0 and 3.0, the test FMUs with Integer and
Boolean values, and the failures (a failing call, a NaN) with their messages and partial
results: the same arrays, compared with ``array_equal``, and the same error text. Also: the
choice of loop, its build cache, and Ctrl-C.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from fmus.build import DIST, build_script, ensure_built
from fmus.native.build import build_model
from orchestrator import Component, Connection, MasterSettings, SimulationError, Simulator, System, builtin_systems
from orchestrator.engine import kernel
from orchestrator.errors import ConfigError
from orchestrator.system.loader import load_system

SOURCES = Path(__file__).parent / "fmus"
STOP = 0.3  # [s] of each built-in system: 300 steps through every connection and record
INTERRUPT_WITHIN = 1.0  # [s] from SIGINT to KeyboardInterrupt (the bound)

pytestmark = pytest.mark.skipif(kernel.choose("auto") != "compiled", reason=kernel.describe("auto"))


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    dest = tmp_path_factory.mktemp("fmus")
    for name in ("Integrator", "Gain", "Probe"):
        build_script(SOURCES / f"{name}.py", dest)
    return dest


def both(system: System, record: list[str] | None = None, overrides: dict | None = None):
    """The results (or SimulationErrors) of ``system`` on the Python and on the compiled loop, each run twice."""
    outcomes = []
    for engine in ("python", "compiled"):
        with Simulator(system, record, engine=engine) as simulator:
            assert simulator.engine == engine
            runs = []
            for _ in range(2):  # the second run after a reset
                try:
                    runs.append(simulator.run(overrides))
                except SimulationError as error:
                    runs.append(error)
            outcomes.append(runs)
    return outcomes


def assert_identical(python, compiled) -> None:
    """The same signals bit for bit, or the same failure: message, instance, time, partial result, log."""
    assert type(python) is type(compiled)
    if isinstance(python, SimulationError):
        assert str(compiled) == str(python)
        assert (compiled.instance, compiled.time, compiled.log) == (python.instance, python.time, python.log)
        python, compiled = python.result, compiled.result
    assert compiled.complete == python.complete
    np.testing.assert_array_equal(compiled.time, python.time)
    assert compiled.names == python.names
    for name in python.names:
        assert compiled[name].dtype == python[name].dtype, name
        np.testing.assert_array_equal(compiled[name], python[name], err_msg=name)
    assert compiled.log == python.log


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("name", builtin_systems())
def test_every_builtin_system_gives_the_same_numbers(name: str, coupling: str) -> None:
    system = load_system(name).with_settings(stop_time=STOP, coupling=coupling)
    (python, python_again), (compiled, compiled_again) = both(system)
    assert python.complete and len(python.time) > 1
    assert_identical(python, compiled)
    assert_identical(python_again, compiled_again)


NATIVE = ("cart_pendulum_nstsmc", "cart_pendulum_lqr")  # the native twins' systems (orchestrate build --native)


@pytest.fixture(scope="module")
def native_dist() -> Path:
    """fmus/dist/native/, built as ``orchestrate build --native`` does (about 15 s once, then kept by its key)."""
    from fmus.design import native_dist as build  # the designer (sympy): only for these tests

    build()
    return DIST / "native"


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("name", NATIVE)
def test_the_native_twins_give_the_same_numbers(native_dist: Path, name: str, coupling: str) -> None:
    system = load_system(native_dist / f"{name}.toml").with_settings(stop_time=1.0, coupling=coupling)
    (python, python_again), (compiled, compiled_again) = both(system)
    assert python.complete
    assert_identical(python, compiled)
    assert_identical(python_again, compiled_again)


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_the_native_trivial_pair_gives_the_same_numbers(tmp_path: Path, coupling: str) -> None:
    """The pass-through and the integrator on the native runtime (tests/fmus/native/), x' = -k x."""
    fmus = [build_model(SOURCES / "native" / name, tmp_path) for name in ("NativeGain", "NativeIntegrator")]
    k, h = 2.0, 1e-3
    system = System((Component("gain", fmus[0], {"k": k}), Component("integ", fmus[1], {"x0": 1.0})),
                    (Connection("integ.x", "gain.u"), Connection("gain.y", "integ.u")),
                    MasterSettings(stop_time=1.0, step_size=h, output_interval=1e-2, coupling=coupling), "pair")
    (python, python_again), (compiled, compiled_again) = both(system)
    assert python.complete
    assert_identical(python, compiled)
    assert_identical(python_again, compiled_again)
    # explicit Euler through the gain's sampled output y_n: Gauss-Seidel (gain first) y_n = -k x_n;
    # Jacobi y_n = -k x_{n-1}, y_0 = 0 (its start)
    x, y = [1.0], 0.0
    for _ in range(round(1.0 / h)):
        if coupling == "gauss-seidel":
            y = -k * x[-1]
        x.append(x[-1] + h * y)
        if coupling == "jacobi":
            y = -k * x[-2]
    assert python.final()["integ.x"] == pytest.approx(x[-1], rel=1e-12)


@pytest.mark.parametrize("versions", [("3.0", "3.0"), ("3.0", "2.0"), ("2.0", "3.0")], ids=["3+3", "3+2", "2+3"])
@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_fmi3_gives_the_same_numbers(versions: tuple[str, str], coupling: str) -> None:
    system = load_system("cart_pendulum_nstsmc").with_settings(stop_time=STOP, coupling=coupling)
    components = tuple(Component(c.name, ensure_built(c.fmu.stem, fmi_version=version), c.start)
                       for c, version in zip(system.components, versions))
    (python, _), (compiled, _) = both(System(components, system.connections, system.settings, system.name))
    assert_identical(python, compiled)


def probes(fmu_dir: Path, coupling: str, **start: object) -> System:
    """Probe -> Integrator -> a second Probe, which takes an Integer from the first too (the test FMUs have no Boolean input)."""
    return System(
        (Component("probe", fmu_dir / "Probe.fmu", {"enabled": True, **start}),
         Component("integ", fmu_dir / "Integrator.fmu"),
         Component("echo", fmu_dir / "Probe.fmu")),
        (Connection("probe.y", "integ.u"), Connection("probe.count", "echo.j"),
         Connection("integ.x", "echo.u")),
        MasterSettings(stop_time=0.1, step_size=1e-3, output_interval=3e-3, coupling=coupling),
    )


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("start", [
    {"u": 0.25, "j": 2},
    {"mode": 1, "fail_time": 0.0255},  # a failing doStep, with the FMU's log
    {"mode": 2, "fail_time": 0.0385},  # NaN on a grid step
    {"mode": 2, "fail_time": 0.0305},  # NaN between grid steps
    {"mode": 3},  # an error during initialization
], ids=["ok", "error", "nan-on-grid", "nan", "init"])
def test_the_test_fmus_and_their_failures_give_the_same_outcome(fmu_dir: Path, coupling: str, start: dict) -> None:
    system = probes(fmu_dir, coupling, **start)
    record = ["probe.*", "integ.x", "echo.*", "echo.j"]
    (python, python_again), (compiled, compiled_again) = both(system, record)
    assert_identical(python, compiled)
    assert_identical(python_again, compiled_again)
    if start.get("mode"):
        assert isinstance(compiled, SimulationError)


def test_an_unknown_engine_is_refused(fmu_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    system = probes(fmu_dir, "gauss-seidel")
    with pytest.raises(ConfigError, match=r"engine: expected one of auto, python, compiled, received 'fast'"):
        Simulator(system, engine="fast")
    monkeypatch.setenv(kernel.ENGINE_VARIABLE, "C")
    with pytest.raises(ConfigError, match=r"\$ORCHESTRATE_ENGINE: expected one of .*received 'C'"):
        Simulator(system)
    monkeypatch.setenv(kernel.ENGINE_VARIABLE, "python")
    with Simulator(system) as simulator:
        assert simulator.engine == "python"


def test_without_a_system_compiler_zig_builds_the_kernel(fmu_dir: Path, tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setattr(kernel.shutil, "which", lambda name: None)
    monkeypatch.setenv("ORCHESTRATE_CACHE", str(tmp_path))
    kernel._library.cache_clear()
    try:
        assert "zig cc (the ziglang package)" in kernel.describe("compiled")
        (python, _), (compiled, _) = both(probes(fmu_dir, "gauss-seidel", u=0.25, j=2))
    finally:
        kernel._library.cache_clear()  # the other tests' kernel again
    assert_identical(python, compiled)


_BUILD = """
import sys
from orchestrator.engine import kernel
print(kernel.describe("compiled"))
"""


def test_parallel_first_builds_share_one_cached_kernel(tmp_path: Path) -> None:
    environment = {**os.environ, "ORCHESTRATE_CACHE": str(tmp_path)}
    builds = [subprocess.Popen([sys.executable, "-c", _BUILD], env=environment, stdout=subprocess.PIPE, text=True)
              for _ in range(3)]
    said = [build.communicate(timeout=120)[0] for build in builds]
    assert all(build.returncode == 0 for build in builds), said
    assert all(f"{tmp_path}{os.sep}kernel{os.sep}ck-" in line for line in said), said
    assert len([p for p in (tmp_path / "kernel").iterdir()]) == 1  # no temporary left behind


@pytest.fixture
def ctrl_c_raises():
    """SIGINT raises KeyboardInterrupt here, as in a terminal: ``pytest &`` inherits an ignored SIGINT."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_ctrl_c_interrupts_a_run_within_a_second_and_the_next_run_completes(engine: str, ctrl_c_raises) -> None:
    # 30 s of the LQR loop take over a second here on either loop: the signal comes mid-run.
    system = load_system("cart_pendulum_lqr").with_settings(stop_time=30.0)
    with Simulator(system, engine=engine) as simulator:
        sent = []

        def interrupt() -> None:
            time.sleep(0.2)
            sent.append(time.perf_counter())
            os.kill(os.getpid(), signal.SIGINT)

        thread = threading.Thread(target=interrupt)
        thread.start()
        with pytest.raises(KeyboardInterrupt):  # not the FMU's fatal error: the loop held the signal
            simulator.run()
        latency = time.perf_counter() - sent[0]
        thread.join()
        assert latency < INTERRUPT_WITHIN
        again = simulator.run()
    assert again.complete and again.time[-1] == 30.0
