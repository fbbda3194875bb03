"""orchestrate export-fmu: the closed loop as one co-simulation FMU (fmpy's container FMU).

The container couples its FMUs with Jacobi (every component steps with the inputs of the step's
start, then the connections propagate; the initial outputs are propagated before the first
step), so it must reproduce the orchestrator's ``coupling = "jacobi"`` run bit for bit, here
driven by fmpy's simulate_fmu with a communication step of ten internal steps, and with its
parameters set from outside as a single block's parameters are.
"""

import zipfile
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from orchestrator.cli import main
from orchestrator.system.container import export_fmu
from orchestrator.engine.simulator import Simulator
from orchestrator.errors import ConfigError
from orchestrator.system.loader import load_system

CONTAINER_ATOL = 0.0  # container vs orchestrator Jacobi: the same coupling and arithmetic (measured 0)
STOP = 2.0  # [s]
SIGNALS = ("plant.x", "plant.v", "plant.theta", "plant.omega", "controller.F", "controller.f_hat")


@pytest.fixture(scope="module")
def system(built):
    return load_system("cart_pendulum_nstsmc").with_settings(stop_time=STOP, coupling="jacobi")


@pytest.fixture(scope="module")
def container(system, tmp_path_factory):
    path = tmp_path_factory.mktemp("container") / "loop.fmu"
    assert main(["export-fmu", "cart_pendulum_nstsmc", str(path)]) == 0
    return path


def test_the_container_is_a_valid_fmu_with_the_loops_interface(container):
    assert validate_fmu(str(container)) == []
    with zipfile.ZipFile(container) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    variables = {v.get("name"): v for v in root.find("ModelVariables")}
    assert variables["plant.x"].get("causality") == "output" and variables["controller.F"].get("causality") == "output"
    assert variables["plant.x0"].get("causality") == "parameter"
    assert variables["plant.x0"].find("Real").get("start") == "0.5"  # the system's start value
    # A closed loop: the one input no connection feeds is the controller's run-time reference
    # (used only with ref_shape = 3), exposed so the container stays drivable.
    assert [n for n, v in variables.items() if v.get("causality") == "input"] == ["controller.ref_input"]


@pytest.mark.parametrize("overrides", [{}, {"plant.x0": -1.0, "controller.rbf_on": False}], ids=["default", "set"])
def test_it_simulates_as_the_orchestrators_jacobi(system, container, overrides):
    theirs = simulate_fmu(str(container), stop_time=STOP, step_size=0.01, output_interval=0.01,
                          start_values=overrides, output=list(SIGNALS))
    with Simulator(system) as simulator:
        ours = simulator.run(overrides)
    assert len(theirs) == len(ours.time)
    np.testing.assert_array_equal(theirs["time"], ours.time)
    for name in SIGNALS:
        np.testing.assert_allclose(theirs[name], ours[name], rtol=0, atol=CONTAINER_ATOL, err_msg=name)


def test_an_output_file_must_be_an_fmu(system, tmp_path):
    with pytest.raises(ConfigError, match=r"expected a name ending in \.fmu, received 'loop\.zip'"):
        export_fmu(system, tmp_path / "loop.zip")
