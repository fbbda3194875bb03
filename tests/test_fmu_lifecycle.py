"""Every project FMU survives being instantiated, freed and instantiated again in one process.

Run in a child process: the failure this guards against (pythonfmu 0.7 with a subclassed
slave class) is a crash in the garbage collector, which would take the test runner down. Its
cause (fmus/declared.py): pythonfmu 0.7 releases a reference to the script module's dict at
each instantiation that only the functions of the script's class make up for; the child
checks that the dict's reference count never falls.
"""

import subprocess
import sys
import textwrap

import pytest

from fmus.build import available

CHILD = textwrap.dedent("""
    import gc, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    path, name = sys.argv[1], sys.argv[2]
    md = read_model_description(path)
    directory = extract(path)
    module = open(f"{directory}/resources/slavemodule.txt").read().strip()
    counts = []
    for i in range(3):
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=directory, modelIdentifier=name, instanceName=f"i{i}")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.doStep(0.0, 1e-3)
        fmu.reset()
        fmu.freeInstance()
        gc.collect()
        counts.append(sys.getrefcount(sys.modules[module].__dict__))
    assert counts == sorted(counts), counts
    print("survived")
""")


@pytest.mark.parametrize("name", available())
def test_instantiate_free_instantiate(built, name):
    path = built(name)
    child = subprocess.run([sys.executable, "-c", CHILD, str(path), name], capture_output=True, text=True, timeout=120)
    assert child.returncode == 0 and "survived" in child.stdout, child.stderr[-2000:]
