"""A bad parameter is fmiError, not fmiFatal, and its message reaches the host with logging off.

As the Modelica Reference FMUs do: error messages go to the host's logger callback whatever
the host's logging settings, and exactly once. The hosts are fresh interpreters (fmpy's logger
proxy is process-global), driving the shipped FMUs.
"""

import json
import subprocess
import sys
import textwrap

import pytest

from fmus.build import ensure_built

BAD_GAIN = "alpha1 must be > 0, received -1.0"  # the gain, the value received, the valid range

SIMULATE = textwrap.dedent("""
    import json, sys
    from fmpy import simulate_fmu
    from fmpy.fmi1 import FMICallException
    start = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {"alpha1": -1.0}
    try:
        simulate_fmu(sys.argv[1], stop_time=0.01, start_values=start, debug_logging=sys.argv[2] == "on")
    except FMICallException as exc:
        print("status", exc.status)
""")

CALLBACKS = textwrap.dedent("""
    import json, sys
    from fmpy import extract, read_model_description
    from fmpy import calloc, free
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
    path, logging, categories = sys.argv[1], sys.argv[2] == "on", sys.argv[3:]
    md = read_model_description(path)
    received = []
    logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message: received.append(
        [env, name.decode(), status, category.decode(), message.decode()]))
    callbacks = fmi2CallbackFunctions(logger=logger, allocateMemory=fmi2CallbackAllocateMemoryTYPE(calloc),
                                      freeMemory=fmi2CallbackFreeMemoryTYPE(free), componentEnvironment=1234)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="ctrl")
    fmu.instantiate(callbacks=callbacks, loggingOn=logging)
    if categories:
        fmu.setDebugLogging(True, categories)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu.setReal([vr["alpha1"]], [-1.0])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    try:
        fmu.exitInitializationMode()
    except FMICallException as exc:
        status = exc.status
    fmu.reset()  # allowed after fmi2Error: the instance is usable again
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 1e-3)
    fmu.terminate()
    fmu.freeInstance()
    print(json.dumps({"status": status, "received": received}))
""")


def host(code, *args):
    child = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True, timeout=120)
    assert child.returncode == 0, child.stderr[-3000:]
    return child.stdout


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
@pytest.mark.parametrize("logging", ["off", "on"])
def test_fmpy_shows_the_bad_gain_once_whether_or_not_logging_is_on(fmi_version, logging):
    out = host(SIMULATE, ensure_built("CartPendulumNSTSMC", fmi_version=fmi_version), logging)
    assert out.count(f"[ERROR] CartPendulumNSTSMC: {BAD_GAIN}") == 1, out  # fmpy's instance name
    assert out.splitlines()[-1] == "status 3"  # fmiError, not fmiFatal (4)


@pytest.mark.parametrize("name, value, words", [("rbf_nodes", 17, "in [1, 16]"), ("rbf_g_low", 0.0, "in (0, 1]")])
def test_a_bad_rbf_setting_is_refused_by_the_fmu_in_the_laws_words(name, value, words):
    # The FMU's own check, past the orchestrator's min/max: the words of RBFSettings(...) built in Python.
    out = host(SIMULATE, ensure_built("CartPendulumNSTSMC"), "off", json.dumps({"rbf_on": True, name: value}))
    assert out.count(f"[ERROR] CartPendulumNSTSMC: {name} must be {words}, received {value!r}") == 1, out
    assert out.splitlines()[-1] == "status 3"


def test_a_bad_signal_parameter_is_refused_by_the_signal_fmu():
    # The Signal FMU's one check (resolve over its parameters), past the orchestrator's min/max.
    out = host(SIMULATE, ensure_built("Signal"), "off", json.dumps({"period": 0.0}))
    assert out.count("[ERROR] Signal: period must be > 0, received 0.0") == 1, out
    assert out.splitlines()[-1] == "status 3"


@pytest.mark.parametrize("logging, categories", [
    ("off", []),
    ("on", []),  # all categories: pythonfmu passes it on
    ("on", ["logStatusWarning"]),  # the error's category is not asked for, yet errors reach the host
    ("on", ["logStatusError"]),
], ids=["logging-off", "logging-on", "other-category", "error-category"])
def test_the_error_reaches_the_logger_callback_once_with_the_hosts_environment(logging, categories):
    report = json.loads(host(CALLBACKS, ensure_built("CartPendulumNSTSMC"), logging, *categories).splitlines()[-1])
    assert report["status"] == 3
    ours = [entry for entry in report["received"] if BAD_GAIN in entry[4]]
    assert ours == [[1234, "ctrl", 3, "logStatusError", f"ctrl: {BAD_GAIN}"]]
