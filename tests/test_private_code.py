"""Any set of project FMUs runs in one host process, each on the code it carries (issue 15).

Each FMU carries our packages and pythonfmu under a namespace of its own (fmus.build). The
hosts here are fresh interpreters without this project on their path (``-I -S``, numpy and
fmpy from site-packages only). Every FMU runs first in a process of its own, the reference;
then all of them in one process, one after another with ``fmpy.simulate_fmu`` (which deletes
each extracted folder afterwards) and then side by side, stepped in one loop. Every value must
equal its reference bit for bit: an FMU that ran another FMU's or the host's code would give
other values or fail to load.
"""

import json
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmus import build

SITE = str(Path(np.__file__).resolve().parents[1])  # numpy and fmpy; no .pth runs under -S
STEPS, STEP = 40, 1e-3

HOST = textwrap.dedent("""
    import json, sys
    sys.path.append(sys.argv[1])
    lookalikes, mode, paths = sys.argv[2], sys.argv[3], sys.argv[4:]
    if lookalikes:
        sys.path.insert(0, lookalikes)
        import controllers, fmus, orchestrator, pythonfmu, pythonfmu3  # the host's own, all poisoned
    else:
        import importlib.util
        assert not any(importlib.util.find_spec(name) for name in ("controllers", "fmus", "orchestrator")), sys.path
    from fmpy import extract, read_model_description, simulate_fmu
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    STEPS, STEP = {steps}, {step}

    def inputs(md):
        # Every Real input set, so that each output depends on the FMU's code.
        reals = [v for v in md.modelVariables if v.causality == "input" and v.type in ("Real", "Float64")]
        return {{v.name: 0.1 * (i + 1) for i, v in enumerate(reals)}}

    def outputs(md):
        return [v for v in md.modelVariables if v.causality == "output" and v.type in ("Real", "Float64")]

    def sequential(path):
        md = read_model_description(path)
        result = simulate_fmu(path, stop_time=STEPS * STEP, step_size=STEP, output_interval=STEP,
                              start_values=inputs(md), output=[v.name for v in outputs(md)])
        return {{v.name: result[v.name].tolist() for v in outputs(md)}}

    def side_by_side(paths):
        slaves = []
        for i, path in enumerate(paths):
            md = read_model_description(path)
            fmi3 = md.fmiVersion == "3.0"
            fmu = (FMU3Slave if fmi3 else FMU2Slave)(guid=md.guid, unzipDirectory=extract(path),
                                                       modelIdentifier=md.coSimulation.modelIdentifier,
                                                       instanceName=f"i{{i}}")
            refs = {{v.name: v.valueReference for v in md.modelVariables}}
            fmu.instantiate()
            if not fmi3:
                fmu.setupExperiment(startTime=0.0)
            start = inputs(md)
            (fmu.setFloat64 if fmi3 else fmu.setReal)([refs[n] for n in start], list(start.values()))
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            read = [refs[v.name] for v in outputs(md)]
            get = fmu.getFloat64 if fmi3 else fmu.getReal
            slaves.append((path, fmu, read, get, {{v.name: [] for v in outputs(md)}}))
        for k in range(STEPS + 1):
            for path, fmu, read, get, rows in slaves:
                for name, value in zip(rows, get(read)):
                    rows[name].append(value)
                if k < STEPS:
                    fmu.doStep(currentCommunicationPoint=k * STEP, communicationStepSize=STEP)
        for _, fmu, *_ in slaves:
            fmu.terminate()
            fmu.freeInstance()
        return {{path: rows for path, _, _, _, rows in slaves}}

    if mode == "own":
        (path,) = paths
        print(json.dumps({{"sequential": {{path: sequential(path)}}, "side_by_side": side_by_side([path])}}))
    else:
        runs = {{path: sequential(path) for path in paths}}
        print(json.dumps({{"sequential": runs, "side_by_side": side_by_side(paths)}}))
""").format(steps=STEPS, step=STEP)

POISON = '''"""A look-alike of a package the FMUs carry: any use of it fails."""
__path__ = []  # no submodule can be imported from here


def __getattr__(name):
    raise RuntimeError(f"an FMU used the host's {__name__}.{name}, not its own copy")
'''


def host(paths, mode, lookalikes=""):
    """Run HOST in a fresh interpreter on ``paths``; its results by route, then FMU path."""
    child = subprocess.run([sys.executable, "-I", "-S", "-c", HOST, SITE, str(lookalikes), mode, *map(str, paths)],
                           capture_output=True, text=True, timeout=300)
    assert child.returncode == 0, child.stderr[-4000:]
    return json.loads(child.stdout.splitlines()[-1])


def project_fmus():
    return [build.ensure_built(name, fmi_version=version)
            for version in build.FMI_VERSIONS for name in build.available(fmi_version=version)]


@pytest.fixture(scope="module")
def references():
    """Each project FMU's values, from a process of its own."""
    paths = project_fmus()
    runs = {"sequential": {}, "side_by_side": {}}
    for path in paths:
        for route, values in host([path], "own").items():
            runs[route].update(values)
    return paths, runs


def poisoned(folder: Path) -> Path:
    for name in ("controllers", "fmus", "orchestrator", "pythonfmu", "pythonfmu3"):
        (folder / name).mkdir()
        (folder / name / "__init__.py").write_text(POISON)
    return folder


@pytest.mark.parametrize("lookalikes", [False, True], ids=["plain-host", "host-with-look-alike-packages"])
def test_every_fmu_runs_in_one_process_one_after_another_and_side_by_side(references, lookalikes, tmp_path):
    paths, expected = references
    assert len(paths) == len(build.available()) + len(build.available(fmi_version="3.0")) == 12
    shared = host(paths, "shared", poisoned(tmp_path) if lookalikes else "")
    for route in ("sequential", "side_by_side"):
        for path in map(str, paths):
            mine, theirs = shared[route][path], expected[route][path]
            assert mine.keys() == theirs.keys()
            for name in mine:
                assert len(mine[name]) == STEPS + 1
                # json round-trips floats exactly: equality is bit for bit.
                assert mine[name] == theirs[name], (route, path, name)
    # The values move: a copy of another FMU's code would not pass by chance.
    nstsmc = expected["sequential"][str(build.dist() / "CartPendulumNSTSMC.fmu")]["F"]
    assert len(set(nstsmc)) > STEPS // 2


def test_two_builds_of_one_controller_each_run_their_own_code(references, tmp_path):
    paths, expected = references
    shipped = build.dist() / "CartPendulumNSTSMC.fmu"
    root = tmp_path / "variant"
    for package in ("controllers", "fmus"):
        shutil.copytree(build.ROOT / package, root / package, ignore=shutil.ignore_patterns("dist", "__pycache__"))
    params = root / "controllers" / "cart_pendulum" / "params.py"
    text = params.read_text()
    gain = '"M_nom": Parameter(2.5, "kg"'  # one default of the controller's model
    assert text.count(gain) == 1
    params.write_text(text.replace(gain, '"M_nom": Parameter(3.0, "kg"'))
    variant = build.ensure_built("CartPendulumNSTSMC", root=root)
    with zipfile.ZipFile(variant) as one, zipfile.ZipFile(shipped) as other:
        assert one.read("resources/slavemodule.txt") != other.read("resources/slavemodule.txt")
    alone = host([variant], "own")
    together = host([shipped, variant], "shared")
    for route in ("sequential", "side_by_side"):
        assert together[route][str(shipped)] == expected[route][str(shipped)]
        assert together[route][str(variant)] == alone[route][str(variant)]
        shipped_force, variant_force = expected[route][str(shipped)]["F"], alone[route][str(variant)]["F"]
        # M_nom enters the law's nominal model (42): the force differs from the first step on.
        assert shipped_force[1] != variant_force[1]
