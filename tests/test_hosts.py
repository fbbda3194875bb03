"""The FMUs in hosts other than our package: a Python without it, and a C host (issue 6).

- A Python started with ``-I -S`` (no site-packages, no PYTHONPATH, no current folder) that
  sees only the folder holding numpy and fmpy imports and runs the controller and plant FMUs:
  everything of ours comes from inside the FMUs.
- tests/hosts/cosim_host.c, built here with the system C compiler, dlopens the FMU binaries
  (RTLD_NOW | RTLD_LOCAL, as C/C++ tools do) and steps CartPendulumNSTSMC + CartPendulum
  with Gauss-Seidel (controller, plant); its result must equal the orchestrator's. The host
  environment is the documented one (docs/fmu-hosts.md): PYTHONHOME = the Python that
  provides libpython, PYTHONPATH = a folder with numpy; no LD_LIBRARY_PATH, no LD_PRELOAD.
- Without the build's libpython link the host cannot even load the binary ("undefined
  symbol"); preloading libpython, the documented workaround, makes it run. Without numpy the
  FMU says which interpreter it runs and what to set.
"""

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description

from fmus.build import build, ensure_built
from orchestrator.engine.simulator import Simulator
from orchestrator.system.loader import load_system

HOST_ATOL = 0.0  # C host vs orchestrator, same Gauss-Seidel loop over the same FMUs: bit-identical (measured 0)
STEPS = 2000  # 2 s at h = 1 ms: the transient of the default start (x0, theta0) = (0.5 m, 0.3 rad)
STEP = 1e-3
STATES = ("x", "v", "theta", "omega")
SOURCE = Path(__file__).parent / "hosts" / "cosim_host.c"
NUMPY_SITE = str(Path(np.__file__).resolve().parents[1])
CC = shutil.which("cc") or shutil.which("gcc")


def host_environment(**extra):
    """What docs/fmu-hosts.md asks of a host's environment, and nothing from this process."""
    return {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "PYTHONHOME": sys.base_prefix,
            "PYTHONPATH": NUMPY_SITE, **extra}


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    if CC is None:
        pytest.skip("no C compiler (cc or gcc) on PATH")
    exe = tmp_path_factory.mktemp("host") / "cosim_host"
    headers = Path(fmpy.__file__).parent / "c-code"  # the FMI 2.0 headers fmpy ships
    subprocess.run([CC, "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-D_POSIX_C_SOURCE=200809L",
                    f"-I{headers}", "-o", str(exe), str(SOURCE), "-ldl"], check=True, capture_output=True)
    return exe


def run_host(exe, controller, plant, tmp_path, steps, env):
    """Run cosim_host on two FMU files; return (completed process, rows of t, x, v, theta, omega, F)."""
    args = [str(exe)]
    variables = {}
    for role, path in (("controller", controller), ("plant", plant)):
        md = read_model_description(str(path))
        args += [str(extract(str(path), unzipdir=str(tmp_path / role))), md.coSimulation.modelIdentifier, md.guid]
        variables[role] = {v.name: v.valueReference for v in md.modelVariables}
    cv, pv = variables["controller"], variables["plant"]
    args += [repr(STEP), str(steps), ",".join(str(pv[n]) for n in STATES), ",".join(str(cv[n]) for n in STATES),
             str(cv["F"]), str(pv["F"]), f"{pv['x0']}=0.5", f"{pv['theta0']}=0.3"]
    child = subprocess.run(args, capture_output=True, text=True, timeout=300, env=env)
    rows = np.loadtxt(child.stdout.splitlines(), delimiter=",", ndmin=2) if child.returncode == 0 else None
    return child, rows


def test_fmus_need_nothing_of_ours_installed(tmp_path):
    child_code = textwrap.dedent("""
        import importlib.util, sys
        sys.path.append(sys.argv[1])  # numpy and fmpy only: -S processed no .pth, so no editable install
        assert importlib.util.find_spec("controllers") is None and importlib.util.find_spec("fmus") is None, sys.path
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        fmus, folders = {}, []
        for role, path in (("controller", sys.argv[2]), ("plant", sys.argv[3])):
            md = read_model_description(path)
            folders.append(str(extract(path)))
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=folders[-1], modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName=role)
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            fmus[role] = (fmu, {v.name: v.valueReference for v in md.modelVariables})
        (ctrl, cv), (plant, pv) = fmus["controller"], fmus["plant"]
        states = ["x", "v", "theta", "omega"]
        for k in range(10):
            ctrl.setReal([cv[n] for n in states], plant.getReal([pv[n] for n in states]))
            ctrl.doStep(k * 1e-3, 1e-3)
            plant.setReal([pv["F"]], ctrl.getReal([cv["F"]]))
            plant.doStep(k * 1e-3, 1e-3)
        assert not {"controllers", "fmus", "pythonfmu"} & set(sys.modules)
        for folder in folders:  # each FMU's packages come from its own folder
            tag = open(folder + "/resources/slavemodule.txt").read().rsplit("_", 1)[1]
            for name, module in sorted(sys.modules.items()):
                if name.startswith(f"_nstsmc_{tag}."):
                    print(folder, module.__file__)
    """)
    controller, plant = ensure_built("CartPendulumNSTSMC"), ensure_built("CartPendulum")
    child = subprocess.run([sys.executable, "-I", "-S", "-c", child_code, NUMPY_SITE, str(controller), str(plant)],
                           capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert child.returncode == 0, child.stderr[-3000:]
    pairs = [line.split() for line in child.stdout.splitlines()]
    assert len({folder for folder, _ in pairs}) == 2
    assert {Path(file).relative_to(folder).parts[2] for folder, file in pairs} == {"controllers", "fmus", "pythonfmu"}
    for folder, file in pairs:
        assert Path(file).is_relative_to(Path(folder) / "resources"), (file, folder)


def test_c_host_runs_the_closed_loop_as_the_orchestrator(host, tmp_path):
    controller, plant = ensure_built("CartPendulumNSTSMC"), ensure_built("CartPendulum")
    child, rows = run_host(host, controller, plant, tmp_path, STEPS, host_environment())
    assert child.returncode == 0, child.stderr[-3000:]
    system = load_system("cart_pendulum_nstsmc").with_settings(stop_time=STEPS * STEP, output_interval=STEP)
    with Simulator(system) as simulator:
        result = simulator.run()
    expected = np.column_stack([result.time] + [result[f"plant.{n}"] for n in STATES] + [result["controller.F"]])
    assert rows.shape == expected.shape
    np.testing.assert_allclose(rows, expected, rtol=0, atol=HOST_ATOL)


def test_without_the_libpython_link_the_host_fails_and_preloading_fixes_it(host, tmp_path):
    unlinked = tmp_path / "unlinked"
    controller = build("CartPendulumNSTSMC", unlinked, link_python=False)
    plant = build("CartPendulum", unlinked, link_python=False)
    child, _ = run_host(host, controller, plant, tmp_path / "run", 10, host_environment())
    assert child.returncode == 2 and "undefined symbol" in child.stderr, child.stderr[-3000:]
    libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
    preloaded, rows = run_host(host, controller, plant, tmp_path / "preloaded", 10,
                               host_environment(LD_PRELOAD=str(libpython)))
    assert preloaded.returncode == 0, preloaded.stderr[-3000:]
    linked, expected = run_host(host, ensure_built("CartPendulumNSTSMC"), ensure_built("CartPendulum"),
                                tmp_path / "linked", 10, host_environment())
    np.testing.assert_allclose(rows, expected, rtol=0, atol=HOST_ATOL)


def test_a_python_without_numpy_is_explained(host, tmp_path):
    fake = tmp_path / "no-numpy" / "numpy"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('no numpy here (test stand-in)')\n")
    child, _ = run_host(host, ensure_built("CartPendulumNSTSMC"), ensure_built("CartPendulum"), tmp_path, 10,
                        host_environment(PYTHONPATH=str(fake.parent)))
    assert child.returncode == 1
    assert "this FMU needs numpy in the Python that runs it" in child.stderr
    # The message names the Python the host embedded (which is this one's base or, when the
    # venv's site-packages is on PYTHONPATH, may resolve to the venv) and the fix.
    named = re.search(r"sys\.prefix '([^']+)'", child.stderr)
    assert named and Path(named.group(1)).resolve() in {Path(sys.prefix).resolve(), Path(sys.base_prefix).resolve()}
    assert "set PYTHONPATH" in child.stderr
