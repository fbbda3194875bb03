"""Several instances in one process, reset and re-run, and FMU state roll-back (issue 6).

The roll-back drives the closed loop CartPendulumNSTSMC + CartPendulum through fmpy's FMI
calls (fmi2GetFMUstate / fmi2SetFMUstate, and FMI 3.0's fmi3GetFMUState / fmi3SetFMUState):
save both instances at t1, run to t2, restore, rerun to t2. The rerun must be bit-identical,
twice in a row (a restored state must not be consumed by the run that follows it), and the
controller's RBF estimate f_hat, which lives in the law's weights, is compared too. With the
reference arriving as the controller's input (ref_shape = 3), the filter that makes its jet
(controllers.causal_shaping.InputShapedReference) is rolled back with the law.
"""

import dataclasses
import math
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from fmus.build import available, ensure_built
from orchestrator.engine.simulator import Simulator
from orchestrator.system.loader import load_system
from orchestrator.system.model import Component, Connection, System

STEP = 1e-3  # [s]
SAVE_AT = 300  # steps: t1 = 0.3 s
RUN_TO = 600  # steps: t2 = 0.6 s
STATES = ("x", "v", "theta", "omega")
PLANT_START = {"x0": 0.5, "theta0": 0.3}


class Loop:
    """Gauss-Seidel (controller, plant) through fmpy's high-level calls of one FMI version."""

    def __init__(self, fmi_version, tmp_path, controller_start=None, reference=None):
        self.fmi3 = fmi_version == "3.0"
        self.reference = reference  # t -> the controller's ref_input at t, or None: not connected
        self.fmus = {}
        for role, name in (("controller", "CartPendulumNSTSMC"), ("plant", "CartPendulum")):
            path = ensure_built(name, fmi_version=fmi_version)
            md = read_model_description(str(path))
            cls = FMU3Slave if self.fmi3 else FMU2Slave
            fmu = cls(guid=md.guid, unzipDirectory=extract(str(path), unzipdir=str(tmp_path / role)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=role)
            fmu.instantiate()
            self.fmus[role] = (fmu, {v.name: v.valueReference for v in md.modelVariables})
        for role, (fmu, vrs) in self.fmus.items():
            if self.fmi3:
                fmu.enterInitializationMode(startTime=0.0)
            else:
                fmu.setupExperiment(startTime=0.0)
                fmu.enterInitializationMode()
            if role == "plant":
                self._set(fmu, [vrs[n] for n in PLANT_START], list(PLANT_START.values()))
            for name, value in (controller_start or {}).items() if role == "controller" else ():
                (fmu.setInt32 if self.fmi3 else fmu.setInteger)([vrs[name]], [value])
            fmu.exitInitializationMode()

    def _get(self, fmu, vrs):
        return (fmu.getFloat64 if self.fmi3 else fmu.getReal)(vrs)

    def _set(self, fmu, vrs, values):
        (fmu.setFloat64 if self.fmi3 else fmu.setReal)(vrs, values)

    def run(self, first, last):
        """Steps first..last-1; rows of x, v, theta, omega, F, f_hat after each step."""
        (ctrl, cv), (plant, pv) = self.fmus["controller"], self.fmus["plant"]
        rows = []
        for k in range(first, last):
            self._set(ctrl, [cv[n] for n in STATES], self._get(plant, [pv[n] for n in STATES]))
            if self.reference is not None:
                self._set(ctrl, [cv["ref_input"]], [self.reference(k * STEP)])
            ctrl.doStep(k * STEP, STEP)
            self._set(plant, [pv["F"]], self._get(ctrl, [cv["F"]]))
            plant.doStep(k * STEP, STEP)
            rows.append(self._get(plant, [pv[n] for n in STATES]) + self._get(ctrl, [cv["F"], cv["f_hat"]]))
        return np.array(rows)

    def save(self):
        return {role: (fmu.getFMUState if self.fmi3 else fmu.getFMUstate)() for role, (fmu, _) in self.fmus.items()}

    def restore(self, states):
        for role, (fmu, _) in self.fmus.items():
            (fmu.setFMUState if self.fmi3 else fmu.setFMUstate)(states[role])

    def free(self, states):
        for role, (fmu, _) in self.fmus.items():
            (fmu.freeFMUState if self.fmi3 else fmu.freeFMUstate)(states[role])
            fmu.terminate()
            fmu.freeInstance()


def rerun(loop, times):
    """Run to SAVE_AT, save, run to RUN_TO; then ``times`` times: restore, run to RUN_TO again. All the runs."""
    loop.run(0, SAVE_AT)
    saved = loop.save()
    runs = [loop.run(SAVE_AT, RUN_TO)]
    for _ in range(times):
        loop.restore(saved)
        runs.append(loop.run(SAVE_AT, RUN_TO))
    loop.free(saved)
    return runs


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_roll_back_reruns_bit_identical(fmi_version, tmp_path):
    first, second, third = rerun(Loop(fmi_version, tmp_path), 2)
    assert np.abs(first[:, 5]).max() > 0  # the RBF weights moved: their state was part of the roll-back
    np.testing.assert_array_equal(second, first)
    np.testing.assert_array_equal(third, first)


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_roll_back_with_the_reference_as_an_input_reruns_bit_identical(fmi_version, tmp_path):
    sine = lambda t: 0.3 * math.sin(2.0 * math.pi * t / 5.0)  # noqa: E731
    first, second = rerun(Loop(fmi_version, tmp_path, {"ref_shape": 3}, sine), 1)
    # The input was read: fed 0 in its place, the cart runs elsewhere.
    other, = rerun(Loop(fmi_version, tmp_path / "unfed", {"ref_shape": 3}, lambda t: 0.0), 0)
    assert np.abs(first[:, 0] - other[:, 0]).max() > 1e-3
    np.testing.assert_array_equal(second, first)


@pytest.mark.parametrize("name", available())
def test_project_fmus_declare_get_and_set_state(built, name):
    with zipfile.ZipFile(built(name)) as archive:
        cosim = ET.fromstring(archive.read("modelDescription.xml")).find("CoSimulation")
    assert cosim.get("canGetAndSetFMUstate") == "true"
    assert cosim.get("canSerializeFMUstate") == "false"  # our states hold numpy arrays: not serialised


def test_two_loops_in_one_simulator_match_one_loop_each_and_rerun_identically(built):
    """Two controller and two plant instances in one process, each pair as if alone; reset and re-run."""
    single = load_system("cart_pendulum_nstsmc").with_settings(stop_time=1.0)
    starts = {"a": {"x0": 0.5, "theta0": 0.3}, "b": {"x0": -1.0, "theta0": -0.2}}
    components, connections = [], []
    for tag, start in starts.items():
        components += [Component(f"plant_{tag}", built("CartPendulum"), start),
                       Component(f"controller_{tag}", built("CartPendulumNSTSMC"))]
        connections += [Connection(f"plant_{tag}.{n}", f"controller_{tag}.{n}") for n in STATES]
        connections.append(Connection(f"controller_{tag}.F", f"plant_{tag}.F"))
    order = ("controller_a", "plant_a", "controller_b", "plant_b")
    double = System(tuple(components), tuple(connections), dataclasses.replace(single.settings, order=order), "two loops")
    with Simulator(double) as simulator:
        together = simulator.run()
        again = simulator.run()
    for tag, start in starts.items():
        with Simulator(single) as simulator:
            alone = simulator.run({f"plant.{k}": v for k, v in start.items()})
        for name in (*STATES, "F"):
            owner = "controller" if name == "F" else "plant"
            np.testing.assert_array_equal(together[f"{owner}_{tag}.{name}"], alone[f"{owner}.{name}"])
            np.testing.assert_array_equal(again[f"{owner}_{tag}.{name}"], alone[f"{owner}.{name}"])


def test_a_designed_controllers_roll_back_reruns_bit_identical(designs, tmp_path):
    """The designed crane's NSTSMC (pythonfmu) with its RBF estimator on: the restored state is the law's,
    its adapted weights included (a run from the saved point without the restore differs), not its generated module."""
    path = designs["gantry_crane"].fmus[1]
    md = read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), unzipdir=str(tmp_path)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="controller")
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setBoolean([vrs["rbf_on"]], [True])
    fmu.exitInitializationMode()
    inputs, output = [vrs[n] for n in STATES], vrs[md.outputs[0].variable.name]

    def run(first, last):  # a swinging load fed in open loop: the estimator's weights adapt along it
        out = []
        for k in range(first, last):
            t = k * STEP
            fmu.setReal(inputs, [0.1 * math.sin(t), 0.1 * math.cos(t), 0.2 * math.cos(3.0 * t), -0.6 * math.sin(3.0 * t)])
            fmu.doStep(t, STEP)
            out.append(fmu.getReal([output])[0])
        return np.array(out)

    run(0, SAVE_AT)
    saved = fmu.getFMUstate()
    first = run(SAVE_AT, RUN_TO)
    unrestored = run(SAVE_AT, RUN_TO)  # the same inputs and times from the weights run() left behind
    fmu.setFMUstate(saved)
    second = run(SAVE_AT, RUN_TO)
    fmu.freeFMUstate(saved)
    fmu.terminate()
    fmu.freeInstance()
    assert not np.array_equal(unrestored, first)  # the law has a state that the roll-back must bring back
    np.testing.assert_array_equal(second, first)
