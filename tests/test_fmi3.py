"""FMI 3.0: the cart-pendulum controller and plant built with pythonfmu3 run in the orchestrator.

The FMI 3.0 FMUs wrap the same adapters and laws as the FMI 2.0 ones, so the closed loop must
give the same numbers whatever the mix of versions: the same Python computes them.
"""

import xml.etree.ElementTree as ET
import zipfile
from importlib import resources

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from fmus.build import available, ensure_built
from orchestrator.engine.simulator import Simulator
from orchestrator.engine.result import SimulationError
from orchestrator.errors import ConfigError
from orchestrator.system.loader import load_system
from orchestrator.system.model import Component, System

VERSIONS_ATOL = 0.0  # FMI 3.0 vs FMI 2.0 closed loop: the same arithmetic in the same Python (measured 0)
STOP = 2.0  # [s]

FMI3_FMUS = available(fmi_version="3.0")


@pytest.fixture(scope="module")
def reference():
    with Simulator(load_system("cart_pendulum_nstsmc").with_settings(stop_time=STOP)) as simulator:
        return simulator.run()


def with_versions(versions):
    """The built-in NSTSMC loop with each component's FMU taken from the given FMI version."""
    system = load_system("cart_pendulum_nstsmc").with_settings(stop_time=STOP)
    components = tuple(Component(c.name, ensure_built(c.fmu.stem, fmi_version=versions[c.name]), c.start)
                       for c in system.components)
    return System(components, system.connections, system.settings, system.name)


def test_the_cart_pendulum_pair_has_fmi3_builds():
    assert {"CartPendulumNSTSMC", "CartPendulum"} <= set(FMI3_FMUS)


@pytest.mark.parametrize("name", FMI3_FMUS)
def test_fmi3_builds_validate_and_declare_state(name):
    path = ensure_built(name, fmi_version="3.0")
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    assert root.get("fmiVersion") == "3.0"
    assert root.find("CoSimulation").get("canGetAndSetFMUState") == "true"


@pytest.mark.parametrize("versions", [{"controller": "3.0", "plant": "3.0"}, {"controller": "3.0", "plant": "2.0"},
                                      {"controller": "2.0", "plant": "3.0"}], ids=["3+3", "3+2", "2+3"])
def test_closed_loop_matches_fmi2(reference, versions):
    with Simulator(with_versions(versions)) as simulator:
        result = simulator.run()
        again = simulator.run()  # reset and re-run
    assert result.names == reference.names
    for name in reference.names:
        np.testing.assert_allclose(result[name], reference[name], rtol=0, atol=VERSIONS_ATOL, err_msg=name)
        np.testing.assert_array_equal(again[name], result[name], err_msg=name)


def test_fmi_version_key_of_a_system_file(tmp_path, reference):
    text = (resources.files("fmus") / "cart_pendulum" / "systems" / "cart_pendulum_nstsmc.toml").read_text()
    text = text.replace('fmu = "CartPendulumNSTSMC"', 'fmu = "CartPendulumNSTSMC"\nfmi_version = "3.0"')
    (tmp_path / "fmi3.toml").write_text(text)
    system = load_system(tmp_path / "fmi3.toml", {"stop_time": STOP})
    assert system.component("controller").fmu.parent.name == "fmi3"
    with Simulator(system) as simulator:
        np.testing.assert_allclose(simulator.run()["plant.theta"], reference["plant.theta"], rtol=0, atol=VERSIONS_ATOL)
    bad = text.replace('fmi_version = "3.0"', 'fmi_version = "3"')
    (tmp_path / "bad.toml").write_text(bad)
    with pytest.raises(ConfigError, match=r"unknown FMI version '3' of project FMU 'CartPendulumNSTSMC'"):
        load_system(tmp_path / "bad.toml")
    path = text.replace('fmu = "CartPendulumNSTSMC"', f'fmu = "{ensure_built("CartPendulumNSTSMC")}"')
    (tmp_path / "path.toml").write_text(path)
    with pytest.raises(ConfigError, match=r"fmi_version of .*CartPendulumNSTSMC\.fmu': expected none for an FMU file"):
        load_system(tmp_path / "path.toml")


def test_fmi3_bad_parameter_is_reported_and_the_instance_stays_resettable():
    # The orchestrator refuses it first (the model description's min); a host that does not:
    # fmi3Error when initialization ends, the message naming the gain, and reset works.
    with Simulator(with_versions({"controller": "3.0", "plant": "3.0"})) as simulator:
        with pytest.raises(ConfigError, match=r"controller\.alpha1 \(Real\): expected a value in \(0\.0, inf\)"):
            simulator.run({"controller.alpha1": -1.0})
        assert simulator.run().complete
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi3 import FMU3Slave

    path = ensure_built("CartPendulumNSTSMC", fmi_version="3.0")
    md = read_model_description(path)
    messages = []
    slave = FMU3Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="it")
    slave.instantiate(logMessage=lambda env, status, category, text: messages.append(text.decode()))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave.setFloat64([vr["alpha1"]], [-1.0])
    slave.enterInitializationMode()
    with pytest.raises(FMICallException) as failed:
        slave.exitInitializationMode()
    assert failed.value.status == 3  # fmi3Error
    assert any("alpha1 must be > 0, received -1.0" in m for m in messages), messages
    slave.reset()
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 1e-3)
    slave.terminate()
    slave.freeInstance()
