"""Native twins (issue 23): the C FMUs of ``orchestrate design`` against their pythonfmu FMUs.

The twins are built from the same declarations and the same sympy expressions (fmus/native);
these tests hold them to that: the same closed loops through orchestrate, the same model
variables, self-contained binaries, refusals worded as the Python FMU's, FMU state that
round-trips bit for bit, and a C host without Python that closes the loop.
"""

from __future__ import annotations

import ctypes
import functools
import math
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

import orchestrator as orc
from fmus import design as designer
from fmus.native.build import NativeBuildError, build_model, host_platform
from fmus.native.ccode import ROLES

EXAMPLES = Path(designer.__file__).resolve().parents[1] / "controllers" / "design" / "examples"
RUNTIME = Path(designer.__file__).resolve().parent / "native" / "runtime"
# of each signal's peak over the run (issue 23). Measured after the C stages took the Python laws' per-stage
# cse and the build -fno-builtin-pow (fmus/native/build.py): every NSTSMC and SMC twin 0 (bit for bit, 10 s and
# 40 s, gcc on linux64); the LQRs, since both gains end in Newton's steps to the Riccati solution (ns_numeric.c),
# 6.3e-16 (cart), 2.1e-15 (crane), 1.5e-13 (pendubot; 4.0e-9 before), 2.5e-13 (acrobot), 6.4e-16 (TORA) and
# 2.8e-16 (inertia wheel), each from its file's start with its file's gains.
AGREEMENT = 1e-9
# With ref_target 0 and a moving x* the twin's y* is shaped by ns_shaping.c, whose FFT is not numpy's: the shaped
# jets agree to round-off (tests/test_native_shaping.py), not bit for bit. Measured, native vs pythonfmu: at most
# 3.2e-9 (the crane's NSTSMC on a sine); the Python law against itself with shaping's grid doubled (an equally
# valid solution): 1.2e-8 to 3.9e-8 on the same sines. This bound is below that floor of the method itself.
SHAPED_AGREEMENT = 1e-8
STOP = 10.0  # [s]


def _run(system: Path, start: dict) -> orc.Result:
    return orc.simulate(system, start, ["plant.*", "controller.*"], stop_time=STOP)


def _outcome(system: Path, start: dict) -> tuple[orc.Result, float | None]:
    """The run's result, and the time it failed at (None: it did not); a failed run's rows up to then."""
    from orchestrator.engine.result import SimulationError

    try:
        return _run(system, start), None
    except SimulationError as err:  # a diverging loop: both must fail alike
        return err.result, err.time


def _agree(design, kind: str, start: dict, holds: bool = False) -> float:
    """Worst |native - pythonfmu| over the run, relative to each signal's peak; both fail at one step or neither
    (``holds``: neither)."""
    python, failed = _outcome(design.systems[kind], start)
    native, native_failed = _outcome(design.folder / "native" / design.systems[kind].name, start)
    assert not holds or failed is None, f"the loop failed at t = {failed} s"
    if failed is not None:
        # A loop that diverges amplifies any round-off exponentially: both must fail, the twin no
        # later (it checks its domain at every step, ns_core.c, and may refuse before the plant
        # overflows); values are not compared.
        assert native_failed is not None and native_failed <= failed
        return 0.0
    assert native_failed is None
    assert python.names == native.names
    assert np.array_equal(python.time, native.time)
    worst = 0.0
    for name in python.names:
        a, b = np.asarray(native[name]), np.asarray(python[name])
        peak = np.max(np.abs(b))
        if peak > 0.0:
            worst = max(worst, float(np.max(np.abs(a - b)) / peak))
        else:
            assert np.max(np.abs(a)) == 0.0, name
    return worst


SINE = {"controller.ref_shape": 1, "controller.ref_amplitude": 0.3, "controller.ref_period": 5.0}
STEP = {"controller.ref_shape": 2, "controller.ref_amplitude": 1.0, "controller.ref_period": 3.0}
CART_CASES = {
    "nstsmc, RBF off": ("nstsmc", {}),
    "nstsmc, RBF on": ("nstsmc", {"controller.rbf_on": True}),
    "nstsmc, RBF on, force saturating at 20 N": ("nstsmc", {"controller.rbf_on": True, "controller.F_max": 20.0}),
    "nstsmc, RBF on, x* sine": ("nstsmc", {"controller.rbf_on": True, "controller.ref_target": 0, **SINE}),
    "nstsmc, x* smooth step": ("nstsmc", {"controller.ref_target": 0, **STEP}),
    "nstsmc, y* smooth step": ("nstsmc", {"controller.ref_target": 1, **STEP}),
    "smc, x* sine": ("smc", {"controller.ref_target": 0, **SINE}),
    "smc, x* smooth step": ("smc", {"controller.ref_target": 0, **STEP}),
    "lqr": ("lqr", {}),
}


def _tolerance(start: dict) -> float:
    """SHAPED_AGREEMENT for a shaped y* (ref_target 0, a moving x*), else AGREEMENT."""
    shaped = start.get("controller.ref_target") == 0 and start.get("controller.ref_shape", 0) != 0
    return SHAPED_AGREEMENT if shaped else AGREEMENT


@pytest.mark.parametrize("case", CART_CASES)
def test_cart_twin_follows_the_pythonfmu_fmu(designs, case):
    kind, start = CART_CASES[case]
    assert _agree(designs["cart_pendulum"], kind, start) <= _tolerance(start)


def test_crane_twin_shapes_the_trolleys_sine_as_the_pythonfmu_fmu(designs):
    """The gantry crane's zero dynamics are a centre (the hanging load): shaped on a sine (its step: forward, below)."""
    start = {"controller.ref_target": 0, **SINE}
    assert _agree(designs["gantry_crane"], "nstsmc", start) <= _tolerance(start)


# A centre's step is shaped forward in time (ns_shaping.c ns_forward_jet, shaping.py ForwardShapedReference): the
# same RK4 on the same grid, the same generated zero dynamics and psi jet, no FFT, so round-off at most. Measured,
# native vs pythonfmu over 10 s (gcc, linux64): 0 (bit for bit) on this step and on the 1 m one, FMI 2.0 and 3.0.
FORWARD_AGREEMENT = 1e-12
# The description's own step with half its height, 0.5 m in 4 s from ref_start = 1 s: the trolley's error after it
# is the law's residual, cubic in the height (tests/test_design_shaping.py: 1.95 mm for 1 m).
CRANE_STEP = {"controller.ref_target": 0, "controller.ref_shape": 2, "controller.ref_amplitude": 0.5,
              "controller.ref_period": 4.0}
AFTER_CRANE_STEP = 5.0  # [s]: ref_start + ref_period
TROLLEY = 1e-3  # [m]: issue 25's bound on |x - x*| after the step


@functools.cache
def crane_step_python(system: Path) -> orc.Result:
    """The crane's pythonfmu loop on CRANE_STEP, once per session (test_native_fmi3 holds its FMI 3.0 twin to it)."""
    return _run(system, CRANE_STEP)


def worst_relative(a: orc.Result, b: orc.Result) -> float:
    """max |a - b| over the run, relative to each signal's peak in b (the same names and times)."""
    assert a.names == b.names and np.array_equal(a.time, b.time)
    return max(float(np.max(np.abs(np.asarray(a[n]) - np.asarray(b[n]))) / max(np.max(np.abs(np.asarray(b[n]))), 1e-300))
               for n in b.names)


def test_crane_twin_shapes_the_trolleys_step_forward_as_the_pythonfmu_fmu(designs):
    """ref_target 0 on the crane's smooth step: the twin's loop is the pythonfmu FMU's to FORWARD_AGREEMENT, and its
    trolley is on x* within TROLLEY after the step (the load keeps the swing the step leaves it)."""
    d = designs["gantry_crane"]
    python = crane_step_python(d.systems["nstsmc"])
    native = _run(d.folder / "native" / d.systems["nstsmc"].name, CRANE_STEP)
    assert worst_relative(native, python) <= FORWARD_AGREEMENT
    after = np.asarray(native.time) >= AFTER_CRANE_STEP
    assert np.max(np.abs(np.asarray(native["plant.x"])[after] - CRANE_STEP["controller.ref_amplitude"])) < TROLLEY
    assert np.max(np.abs(np.asarray(native["plant.theta"])[after])) > 0.02  # held on x*, the load swings: shaped


def test_the_forward_shaped_y_star_is_a_function_of_time_alone(designs, tmp_path):
    """The memo only caches: y* at t (seen in xi1 = y - y*, the state held) is the same bit for bit whether t is
    asked first, after a later t (the grid restarts from the step's start) or again; and an FMU state of the step
    set into an instance shaped for a sine (a series) continues as the instance it came from (ns_restored)."""
    fmu = designs["gantry_crane"].folder / "native" / "GantryCraneNSTSMC.fmu"
    (a, av), (b, _), (c, _) = (_open(fmu, name, None, tmp_path / name) for name in ("a", "b", "c"))
    values = {k.removeprefix("controller."): v for k, v in CRANE_STEP.items()} | {"rbf_on": False}
    _initialise(a, av, **values)
    _initialise(b, av, **values)
    _initialise(c, av, **values | {"ref_shape": 1, "ref_amplitude": 0.3, "ref_period": 5.0})
    states, outputs = ([av[s].valueReference for s in names] for names in (("x", "v", "theta", "omega"), ("xi1", "F")))

    def at(f, t: float):
        f.setReal(states, [0.2, 0.1, 0.05, -0.1])
        f.doStep(t, 1e-3)
        return f.getReal(outputs)

    times = (3.2, 7.3001, 2.0, 0.5, 7.3001, 12.0)
    first = {t: at(a, t) for t in sorted(set(times))}
    assert [at(b, t) for t in times] == [first[t] for t in times]
    assert first[0.5] != first[2.0]  # before the step y* is x* (0), inside it shaped
    c.setFMUstate(c.deSerializeFMUstate(a.serializeFMUstate(a.getFMUstate())))
    assert [at(c, 12.0 + 0.01 * k) for k in range(50)] == [at(a, 12.0 + 0.01 * k) for k in range(50)]
    for f in (a, b, c):
        f.freeInstance()


def test_saturating_case_saturates(designs):
    """The saturating case above is one: |F| sits at its limit for a while, with the weights held."""
    result = _run(designs["cart_pendulum"].folder / "native" / "cart_pendulum_nstsmc.toml",
                  {"controller.rbf_on": True, "controller.F_max": 20.0})
    force = np.abs(np.asarray(result["controller.F"]))
    assert np.count_nonzero(force == 20.0) >= 10


@pytest.mark.parametrize("example", ["gantry_crane", "tora", "inertia_wheel_pendulum", "pendubot", "acrobot"])
@pytest.mark.parametrize("kind", ["nstsmc", "smc", "lqr"])
def test_every_example_twin_follows_its_pythonfmu_fmu(designs, example, kind):
    assert _agree(designs[example], kind, {}, holds=True) <= AGREEMENT  # each holds its plant (test_design_examples.py)


def _variables(fmu: Path):
    md = read_model_description(str(fmu))
    return md, [(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.start, v.unit,
                 v.declaredType and v.declaredType.name, v.min, v.max, v.description) for v in md.modelVariables]


def test_model_descriptions_match_the_pythonfmu_twins(designs):
    d = designs["cart_pendulum"]
    for fmu, twin in zip(d.fmus, d.native):
        assert twin.name == fmu.name
        python_md, python_vars = _variables(fmu)
        native_md, native_vars = _variables(twin)
        assert native_vars == python_vars
        assert ("ref_target" in [v[0] for v in python_vars]) == (fmu.stem != "CartPendulum")
        assert native_md.guid != python_md.guid
        cs = native_md.coSimulation
        assert cs.modelIdentifier == python_md.coSimulation.modelIdentifier
        assert (cs.canGetAndSetFMUstate, cs.canSerializeFMUstate, cs.needsExecutionTool,
                cs.canBeInstantiatedOnlyOncePerProcess) == (True, True, False, False)
        with zipfile.ZipFile(twin) as z:
            root = ElementTree.fromstring(z.read("modelDescription.xml"))
            listed = [f.get("name") for f in root.find("CoSimulation/SourceFiles")]
            assert listed == ["model.c", "ns_core.c", "ns_numeric.c", "ns_shaping.c", "ns_state.c", "ns_fmi2.c"]
            assert all(f"sources/{name}" in z.namelist() for name in listed)


def test_fmpy_validate_is_clean(designs):
    from fmpy.validation import validate_fmu

    for twin in designs["cart_pendulum"].native:
        assert validate_fmu(str(twin)) == [], twin.name


def test_self_contained(designs):
    """No .py inside; the linux64 binary needs libc and libm only."""
    from elftools.elf.dynamic import DynamicSection
    from elftools.elf.elffile import ELFFile

    for twin in designs["cart_pendulum"].native:
        with zipfile.ZipFile(twin) as z:
            names = z.namelist()
            assert not [n for n in names if n.endswith(".py")]
            binary = [n for n in names if n.startswith("binaries/linux64/")]
            assert binary == [f"binaries/linux64/{twin.stem}.so"]
            import io

            elf = ELFFile(io.BytesIO(z.read(binary[0])))
            needed = {tag.needed for section in elf.iter_sections() if isinstance(section, DynamicSection)
                      for tag in section.iter_tags() if tag.entry.d_tag == "DT_NEEDED"}
            assert needed <= {"libc.so.6", "libm.so.6"}, needed


def test_roles_are_the_runtime_enum():
    """The generator's role list is enum ns_role of the runtime header, in its order."""
    header = (RUNTIME / "ns_runtime.h").read_text()
    body = header[header.index("enum ns_role {"):header.index("NS_ROLES\n};")]
    assert tuple(re.findall(r"NS_[A-Z0-9_]+", body)[:]) == ROLES


def test_the_rbf_storage_is_the_declared_range_of_rbf_nodes():
    """The twins' fixed RBF storage holds exactly the declared max of rbf_nodes (the generated check refuses more)."""
    from controllers.parameters import RBF_NODES

    header = (RUNTIME / "ns_runtime.h").read_text()
    assert int(re.search(r"#define NS_RBF_MAX_NODES (\d+)", header).group(1)) == RBF_NODES.bounds(integer=True)[1]


# ---- one process, many instances, bad values ----

class _Log:
    def __init__(self):
        self.messages = []

    def __call__(self, env, name, status, category, message):
        self.messages.append((name.decode(), status, message.decode()))


def _open(fmu: Path, name: str, log: _Log | None = None, where: Path | None = None):
    md = read_model_description(str(fmu))
    unzipped = extract(str(fmu), str(where) if where else None)
    f = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    f.instantiate(loggingOn=False, callbacks=None if log is None else _callbacks(log))
    return f, {v.name: v for v in md.modelVariables}


def _callbacks(log):
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, \
        fmi2CallbackFreeMemoryTYPE, calloc, free

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    log._keep = callbacks
    return callbacks


def _set(f, variables, **values):
    for name, value in values.items():
        v = variables[name]
        if v.type == "Boolean":
            f.setBoolean([v.valueReference], [bool(value)])
        elif v.type == "Integer":
            f.setInteger([v.valueReference], [int(value)])
        else:
            f.setReal([v.valueReference], [float(value)])


def _initialise(f, variables, **values):
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    _set(f, variables, **values)
    f.exitInitializationMode()


BAD = {  # FMU, parameter, value -> what the Python FMU logs (controllers.parameters.check_value, fmus/validation.py)
    ("CartPendulum", "M", -1.0): "M must be > 0, received -1.0",
    ("CartPendulum", "friction_cart", math.nan): "friction_cart must be >= 0, received nan",
    ("CartPendulum", "theta0", math.inf): "theta0 must be finite, received inf",
    ("CartPendulum", "max_substep", 0.0): "max_substep must be > 0, received 0.0",
    ("CartPendulumNSTSMC", "sample_period", -1e-3): "sample_period must be >= 0 and finite (0: every step), "
                                                    "received -0.001",
    ("CartPendulumNSTSMC", "alpha1", -1.0): "alpha1 must be > 0, received -1.0",
    ("CartPendulumNSTSMC", "eta2", 1.5): "eta2 must be in (0, 1), received 1.5",
    ("CartPendulumNSTSMC", "m_nom", -0.23): "m_nom must be > 0, received -0.23",
    ("CartPendulumNSTSMC", "F_max", math.nan): "F_max must be >= 0, received nan",
    ("CartPendulumNSTSMC", "ref_shape", 3): "ref_shape must be in [0, 2], received 3",
    ("CartPendulumNSTSMC", "ref_target", 2): "ref_target must be in [0, 1], received 2",
    ("CartPendulumNSTSMC", "rbf_g_low", 1.5): "rbf_g_low must be in (0, 1], received 1.5",
    ("CartPendulumSMC", "k", 0.0): "k must be > 0, received 0.0",
    ("CartPendulumLQR", "q_v", -1.0): "q_v must be >= 0, received -1.0",
    ("CartPendulumLQR", "r_F", -2.0): "r_F must be > 0, received -2.0",
}


def _python_message(fmu: Path, name: str, value: float) -> str:
    """What the pythonfmu FMU logs for the same refusal."""
    log = _Log()
    f, variables = _open(fmu, "py", log)
    with pytest.raises(FMICallException):
        _initialise(f, variables, **{name: value})
    f.freeInstance()
    return [m for _, status, m in log.messages if status >= 3][0]


@pytest.mark.parametrize("case", BAD, ids=[f"{a}.{b}={c}" for a, b, c in BAD])
def test_bad_values_are_refused_as_the_python_fmu_refuses_them(designs, case, tmp_path):
    fmu_name, name, value = case
    d = designs["cart_pendulum"]
    twin = d.folder / "native" / f"{fmu_name}.fmu"
    log = _Log()
    bad, variables = _open(twin, "bad", log, tmp_path / "a")
    good, _ = _open(twin, "good", None, tmp_path / "b")  # a second instance in the same process
    with pytest.raises(FMICallException, match=r"status 3 \(error\)"):
        _initialise(bad, variables, **{name: value})
    errors = [m for _, status, m in log.messages if status == 3]
    assert errors == [f"bad: {BAD[case]}"]
    assert _python_message(d.folder / f"{fmu_name}.fmu", name, value) == f"py: {BAD[case]}"
    _initialise(good, variables)
    good.doStep(0.0, 1e-3)  # raises unless fmi2OK
    bad.reset()  # the refused instance is usable again
    _initialise(bad, variables)
    bad.doStep(0.0, 1e-3)
    bad.freeInstance()
    good.freeInstance()


def _refused_step(fmu: Path, instance: str, where: Path, **inputs: float) -> list[str]:
    """The errors an initialised controller FMU logs for one step from ``inputs``; the step must be discarded."""
    log = _Log()
    f, variables = _open(fmu, instance, log, where)
    _initialise(f, variables)
    _set(f, variables, **inputs)
    with pytest.raises(FMICallException, match=r"status 2 \(discard\)"):
        f.doStep(0.5, 1e-3)
    _set(f, variables, **{name: 0.1 for name in inputs})
    f.doStep(0.5, 1e-3)  # the instance stays usable (raises unless fmi2OK)
    f.freeInstance()
    return [m for _, s, m in log.messages if s == 3]


DOMAIN = {  # input, value -> the range the message names: theta's declared [-1.2, 1.2]; omega has none (finite)
    ("theta", math.nan): "[-1.2, 1.2]", ("theta", math.inf): "[-1.2, 1.2]", ("theta", 1.3): "[-1.2, 1.2]",
    ("omega", -math.inf): "(-inf, inf)",
}


@pytest.mark.parametrize("case", DOMAIN, ids=[f"{n}={v}" for n, v in DOMAIN])
def test_inputs_outside_the_domain_discard_the_step_as_the_python_fmu_does(designs, case, tmp_path):
    """Both FMUs of the designed NSTSMC (fmus/designed_adapter.py: laws.DOMAIN) refuse the step with one message."""
    name, value = case
    d = designs["cart_pendulum"]
    native = _refused_step(d.folder / "native" / "CartPendulumNSTSMC.fmu", "ctl", tmp_path / "c", **{name: value})
    python = _refused_step(d.folder / "CartPendulumNSTSMC.fmu", "ctl", tmp_path / "py", **{name: value})
    assert native == python == [f"ctl: {name} = {value!r} at t = 0.5 s is outside the controller's domain {DOMAIN[case]}"]


SHAPING_REFUSED = {  # example, FMU, what -> (parameters, words of the refusal: shaping.py, regular_form.zero_dynamics)
    ("cart_pendulum", "CartPendulumSMC", "a lean too large"): (
        {"ref_target": 0, "ref_shape": 1, "ref_amplitude": 3.0, "ref_period": 2.0}, "the chord iteration diverges"),
    ("tora", "ToraNSTSMC", "refused by the designer"): ({"ref_target": 0}, "ref_target = 0 (the reference is"),
}


@pytest.mark.parametrize("case", SHAPING_REFUSED, ids=[c[2] for c in SHAPING_REFUSED])
def test_shaping_refusals_are_the_python_fmus(designs, case, tmp_path):
    """ref_target 0 where shaping cannot hold q_1 on x*: fmi2Error at exitInitializationMode, Python's message."""
    example, fmu_name, _ = case
    values, words = SHAPING_REFUSED[case]
    d = designs[example]
    messages = []
    for fmu in (d.folder / "native" / f"{fmu_name}.fmu", d.folder / f"{fmu_name}.fmu"):
        log = _Log()
        f, variables = _open(fmu, "ctl", log, tmp_path / fmu.parent.name)
        with pytest.raises(FMICallException, match=r"status 3 \(error\)"):
            _initialise(f, variables, **values)
        f.freeInstance()
        messages.append([m for _, s, m in log.messages if s == 3])
    assert messages[0] == messages[1] and len(messages[0]) == 1, messages
    assert words in messages[0][0]


def test_a_shaped_fmu_state_set_into_other_parameters_shapes_again(designs, tmp_path):
    """An FMU state carries the reference's parameters, not its shaped series: set into an instance shaped for
    another x*, the instance shapes again (ns_restored) and continues as the one the state came from."""
    fmu = designs["cart_pendulum"].folder / "native" / "CartPendulumNSTSMC.fmu"
    (a, av), (b, _) = (_open(fmu, name, None, tmp_path / name) for name in ("a", "b"))
    _initialise(a, av, ref_target=0, ref_shape=1, ref_amplitude=0.3, ref_period=5.0)
    _initialise(b, av, ref_target=0, ref_shape=2, ref_amplitude=1.0, ref_period=3.0)
    states = [av[s].valueReference for s in ("x", "v", "theta", "omega")]

    def steps(f, k0: int, n: int):
        rows = []
        for k in range(k0, k0 + n):
            f.setReal(states, [0.01 * math.sin(1e-3 * k), 0.0, 0.0, 0.0])
            f.doStep(k * 1e-3, 1e-3)
            rows.append(f.getReal([av["F"].valueReference, av["xi1"].valueReference]))
        return rows

    steps(a, 0, 1000)
    b.setFMUstate(b.deSerializeFMUstate(a.serializeFMUstate(a.getFMUstate())))
    assert steps(b, 1000, 200) == steps(a, 1000, 200)
    a.freeInstance()
    b.freeInstance()


def test_fmu_state_round_trips_bit_for_bit(designs, tmp_path):
    """Get, serialise, deserialise, set: the rolled-back instance reruns the same steps exactly (RBF weights too)."""
    d = designs["cart_pendulum"]
    plant, pv = _open(d.folder / "native" / "CartPendulum.fmu", "plant", None, tmp_path / "p")
    ctl, cv = _open(d.folder / "native" / "CartPendulumNSTSMC.fmu", "ctl", None, tmp_path / "c")
    _initialise(plant, pv, x0=0.5, theta0=0.3)
    _initialise(ctl, cv, rbf_on=True)
    states = ["x", "v", "theta", "omega"]

    def steps(k0: int, n: int):
        rows = []
        for k in range(k0, k0 + n):
            t = k * 1e-3
            x = plant.getReal([pv[s].valueReference for s in states])
            ctl.setReal([cv[s].valueReference for s in states], x)
            ctl.doStep(t, 1e-3)
            u = ctl.getReal([cv["F"].valueReference, cv["f_hat"].valueReference])
            plant.setReal([pv["F"].valueReference], u[:1])
            plant.doStep(t, 1e-3)
            rows.append((*x, *u))
        return rows

    steps(0, 300)
    saved = [f.deSerializeFMUstate(f.serializeFMUstate(f.getFMUstate())) for f in (plant, ctl)]
    first = steps(300, 300)
    for f, s in zip((plant, ctl), saved):
        f.setFMUstate(s)
    assert steps(300, 300) == first
    plant.freeInstance()
    ctl.freeInstance()


# ---- the sources inside rebuild, and a C host without Python closes the loop ----

from test_hosts import STATES, STEP, host, run_host  # noqa: E402,F401  (host: the C host, a fixture)


def _rebuilt(fmu: Path, out: Path, cc: str) -> Path:
    """``fmu`` with its linux64 binary compiled again from the sources it carries, with plain cc."""
    src = out / f"{fmu.stem}-sources"
    src.mkdir()
    with zipfile.ZipFile(fmu) as z:
        members = {n: z.read(n) for n in z.namelist()}
    for name, data in members.items():
        if name.startswith("sources/"):
            (src / Path(name).name).write_bytes(data)
    library = out / f"{fmu.stem}.so"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-shared", "-fPIC", "-o", str(library),
                    *map(str, sorted(src.glob("*.c"))), "-lm"], check=True, capture_output=True, text=True)
    members[f"binaries/linux64/{fmu.stem}.so"] = library.read_bytes()
    rebuilt = out / fmu.name
    with zipfile.ZipFile(rebuilt, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    return rebuilt


def test_sources_rebuild_with_cc_and_a_c_host_closes_the_loop(designs, host, tmp_path):
    """The FMUs' own sources, compiled with plain cc, run plant + NSTSMC in the C host under env -i
    exactly (bit for bit) as orchestrate runs the shipped binaries."""
    cc = shutil.which("cc") or shutil.which("gcc")
    native = designs["cart_pendulum"].folder / "native"
    controller = _rebuilt(native / "CartPendulumNSTSMC.fmu", tmp_path, cc)
    plant = _rebuilt(native / "CartPendulum.fmu", tmp_path, cc)
    steps = 2000
    child, rows = run_host(host, controller, plant, tmp_path, steps, {})  # env -i: an empty environment
    assert child.returncode == 0, child.stderr[-3000:]
    result = orc.simulate(native / "cart_pendulum_nstsmc.toml", None, ["plant.*", "controller.F"],
                          stop_time=steps * STEP, output_interval=STEP)
    expected = np.column_stack([result.time] + [result[f"plant.{n}"] for n in STATES] + [result["controller.F"]])
    assert rows.shape == expected.shape
    assert np.array_equal(rows, expected)


# ---- other platforms (zig): slow the first time (zig builds a Windows libc, ~140 s), so a benchmark ----

_EXPORTS = ("fmi2Instantiate", "fmi2DoStep", "fmi2GetReal", "fmi2SetReal", "fmi2GetFMUstate", "fmi2SerializeFMUstate")


def _elf_exports(data: bytes) -> set[str]:
    """The global functions an ELF shared library defines (its dynamic symbol table)."""
    import io

    from elftools.elf.elffile import ELFFile

    symbols = ELFFile(io.BytesIO(data)).get_section_by_name(".dynsym")
    return {s.name for s in symbols.iter_symbols() if s["st_info"]["bind"] == "STB_GLOBAL"
            and s["st_info"]["type"] == "STT_FUNC" and s["st_shndx"] != "SHN_UNDEF"}


def _pe_exports(data: bytes) -> set[str]:
    """The names in an x86-64 DLL's export directory (lief)."""
    import lief

    dll = lief.PE.parse(list(data))
    assert dll is not None and dll.header.machine == lief.PE.Header.MACHINE_TYPES.AMD64
    assert dll.header.has_characteristic(lief.PE.Header.CHARACTERISTICS.DLL) and dll.has_exports
    return {entry.name for entry in dll.get_export().entries}


def _macho_exports(data: bytes, cpu: str = "X86_64") -> set[str]:
    """The names in a dylib's export trie (LC_DYLD_INFO or LC_DYLD_EXPORTS_TRIE; lief), without the C underscore;
    ``cpu``: lief's CPU_TYPE name (X86_64, ARM64)."""
    import lief

    dylib = lief.MachO.parse(list(data)).at(0)
    assert dylib.header.file_type == lief.MachO.Header.FILE_TYPE.DYLIB
    assert dylib.header.cpu_type == getattr(lief.MachO.Header.CPU_TYPE, cpu)
    trie = dylib.dyld_info if dylib.has_dyld_info else dylib.dyld_exports_trie
    names = {export.symbol.name for export in trie.exports}
    return {name[1:] for name in names if name.startswith("_")}


@pytest.mark.benchmark
def test_cross_compiled_binaries_are_libraries_exporting_the_fmi_functions(tmp_path):
    """The win64 DLL and the darwin64 dylib export, in their formats' export tables, the FMI functions
    the linux64 library exports (at least those a host cannot do without)."""
    made = designer.design(EXAMPLES / "cart_pendulum.toml", tmp_path / "cart", platforms=("win64", "darwin64"))
    for twin in made.native:
        with zipfile.ZipFile(twin) as z:
            linux = {n for n in _elf_exports(z.read(f"binaries/linux64/{twin.stem}.so")) if n.startswith("fmi2")}
            dll = _pe_exports(z.read(f"binaries/win64/{twin.stem}.dll"))
            dylib = _macho_exports(z.read(f"binaries/darwin64/{twin.stem}.dylib"))
        assert set(_EXPORTS) <= linux
        assert {n for n in dll if n.startswith("fmi2")} == linux, twin.name
        assert {n for n in dylib if n.startswith("fmi2")} == linux, twin.name


def test_messages_print_floats_as_python_repr(tmp_path):
    """ns_repr (the runtime's numbers in messages) is Python's repr, on edge cases and random doubles."""
    import random
    import struct

    cc = shutil.which("cc") or shutil.which("gcc")
    main = tmp_path / "main.c"
    main.write_text('#include <stdio.h>\n#include <stdlib.h>\n#include "ns_runtime.h"\nconst ns_model NS_MODEL;\n'
                    "int main(int argc, char **argv) { char b[64]; int i; for (i = 1; i < argc; i++) "
                    '{ ns_repr(strtod(argv[i], NULL), b, sizeof b); printf("%s\\n", b); } return 0; }\n')
    exe = tmp_path / "repr"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", f"-I{RUNTIME}", "-o", str(exe), str(main),
                    str(RUNTIME / "ns_numeric.c"), "-lm"], check=True, capture_output=True)
    rng = random.Random(1)
    values = [0.5, -1.0, 1e-5, 1e-4, 0.0001234, 1e16, 1e15, 123456789012345.0, 1.5e300, -2.5e-300, 5e-324, 0.1,
              1 / 3, 2.0**53, 9.81, -0.23, 1e22, 0.0, -0.0, math.inf, -math.inf, math.nan]
    values += [v for v in (struct.unpack("d", struct.pack("Q", rng.getrandbits(64)))[0] for _ in range(300))
               if math.isfinite(v)]
    printed = subprocess.run([str(exe), *map(repr, values)], capture_output=True, text=True, check=True).stdout.split()
    assert printed == [repr(v) for v in values]


# of max |K|: each route's LQR gain vs the Riccati solution to 50 digits; measured at most 7.1e-14 on the arms,
# 6.8e-13 on the inertia wheel pendulum (its P's condition number 1.2e9), before: the C gain 3.3e-9 and 9.5e-7 off on the arms
GAIN_AGREEMENT = 1e-11


@pytest.fixture(scope="module")
def lqr_harness(tmp_path_factory):
    """A program: n, A (row-major), B, diag Q, r on the command line -> ns_lqr_gain's K, or "refused"."""
    folder = tmp_path_factory.mktemp("lqr")
    main = folder / "main.c"
    main.write_text('#include <stdio.h>\n#include <stdlib.h>\n#include "ns_runtime.h"\nconst ns_model NS_MODEL;\n'
                    "int main(int argc, char **argv) { double v[96], k[8]; int i, n = atoi(argv[1]); "
                    "for (i = 2; i < argc; i++) v[i - 2] = strtod(argv[i], NULL); "
                    'if (!ns_lqr_gain(v, v + n * n, v + n * n + n, v[n * n + 2 * n], n, k)) { printf("refused\\n"); '
                    'return 0; } for (i = 0; i < n; i++) printf("%.17g\\n", k[i]); return 0; }\n')
    exe = folder / "lqr"
    subprocess.run([shutil.which("cc") or shutil.which("gcc"), "-std=c99", "-Wall", "-Wextra", "-Werror", f"-I{RUNTIME}",
                    "-o", str(exe), str(main), str(RUNTIME / "ns_numeric.c"), "-lm"], check=True, capture_output=True)

    def gain(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: float) -> np.ndarray | None:
        values = (*a.ravel(), *b.ravel(), *q, r)
        out = subprocess.run([str(exe), str(len(q)), *(repr(float(v)) for v in values)], capture_output=True, text=True,
                             check=True).stdout.split()
        return None if out == ["refused"] else np.array([float(v) for v in out])
    return gain


def _riccati_gain(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: float, start: np.ndarray) -> np.ndarray:
    """K from Newton's steps on the Riccati equation in 50-digit arithmetic (mpmath), from P = ``start``."""
    import mpmath

    n = len(q)
    with mpmath.workdps(50):
        A, B, Q, p = mpmath.matrix(a.tolist()), mpmath.matrix(b.reshape(n, 1).tolist()), mpmath.diag(q.tolist()), \
            mpmath.matrix(start.tolist())
        r = mpmath.mpf(float(r))
        for _ in range(8):  # quadratic from a start good to 1e-8: far past 50 digits
            k = (B.T * p) / r
            closed = A - B * k
            lyapunov = mpmath.zeros(n * n, n * n)  # closed' X + X closed = -(Q + r k'k), X row-major
            for i in range(n):
                for j in range(n):
                    for m in range(n):
                        lyapunov[i * n + j, m * n + j] += closed[m, i]
                        lyapunov[i * n + j, i * n + m] += closed[m, j]
            rhs = -(Q + r * k.T * k)
            x = mpmath.lu_solve(lyapunov, mpmath.matrix([rhs[i, j] for i in range(n) for j in range(n)]))
            p = mpmath.matrix([[x[i * n + j] for j in range(n)] for i in range(n)])
        return np.array([float(v) for v in (B.T * p) / r])


@pytest.mark.parametrize("example", ["cart_pendulum", "gantry_crane", "tora", "inertia_wheel_pendulum", "pendubot",
                                     "acrobot"])
def test_the_c_and_python_lqr_gains_are_the_riccati_solution(designs, lqr_harness, example):
    """On each example's linearisation with its default weights, ns_lqr_gain (sign function, QR, Newton) and
    controllers.blocks.lqr_gain (eigenvectors, Newton) give the 50-digit Riccati solution's gain to round-off."""
    from scipy.linalg import solve_continuous_are

    from controllers import regular_form as rf
    from controllers.design import import_generated

    made = designs[example]
    laws = import_generated(next((made.folder / "src" / "controllers" / "designed").glob("*/law.py")))
    p = rf.resolve(rf.tables(laws), "lqr", {})
    a, b, _ = laws.linearisation(rf.model(laws, **{name: p[f"{name}_nom"] for name in laws.PARAMETERS}))
    a, b = np.array(a, dtype=float).reshape(4, 4), np.array(b, dtype=float).reshape(4, 1)
    q = np.array([p[f"q_{name}"] for c in laws.COORDINATES for name in c[:2]])
    r = p[f"r_{laws.INPUT[0]}"]
    exact = _riccati_gain(a, b, q, r, solve_continuous_are(a, b, np.diag(q), np.array([[r]])))
    python = rf.law(laws, "lqr").gain
    native = lqr_harness(a, b, q, r)
    scale = np.max(np.abs(exact))
    assert np.max(np.abs(np.array(python) - exact)) <= GAIN_AGREEMENT * scale
    assert np.max(np.abs(native - exact)) <= GAIN_AGREEMENT * scale


def test_both_lqr_gains_refuse_a_nearly_uncontrollable_pair(lqr_harness):
    """An unstable mode the input barely reaches (b = 1e-9): no gain from either route, not a wrong one."""
    from controllers.blocks import lqr_gain

    a, b = np.array([[0.0, 1.0], [2.0, 0.0]]), np.array([[0.0], [1e-9]])
    with pytest.raises(ValueError, match=r"LQR: Newton's steps on the Riccati equation diverge \(is \(A, B\) "
                                         r"stabilisable and Q >= 0\?\)"):
        lqr_gain(a, b, np.eye(2), np.eye(1))
    assert lqr_harness(a, b, np.ones(2), 1.0) is None


@pytest.mark.parametrize("fmu_name", ["CartPendulum", "CartPendulumNSTSMC", "CartPendulumSMC", "CartPendulumLQR"])
def test_every_declared_bound_is_the_twins_check(designs, fmu_name, tmp_path):
    """One declaration: just outside each min/max of the model description, both FMUs refuse with one message."""
    d = designs["cart_pendulum"]
    twin, python = d.folder / "native" / f"{fmu_name}.fmu", d.folder / f"{fmu_name}.fmu"
    md = read_model_description(str(python))
    cases = []
    for v in md.modelVariables:
        if v.causality != "parameter" or v.type == "Boolean":
            continue
        for bound, outward in ((v.min, -math.inf), (v.max, math.inf)):
            if bound is not None:
                value = float(bound)
                cases.append((v.name, int(value) + (1 if outward > 0 else -1) if v.type == "Integer"
                              else math.nextafter(value, outward)))
    assert len(cases) >= 4
    for k, (name, value) in enumerate(cases):
        messages = []
        for fmu in (twin, python):
            log = _Log()
            f, variables = _open(fmu, "p", log, tmp_path / f"{k}-{fmu.parent.name}")
            with pytest.raises(FMICallException, match=r"status 3 \(error\)"):
                _initialise(f, variables, **{name: value})
            f.freeInstance()
            messages.append([m for _, s, m in log.messages if s == 3])
        assert messages[0] == messages[1] and len(messages[0]) == 1, (name, value, messages)
        assert name in messages[0][0] and repr(value) in messages[0][0]


PAIR = Path(__file__).parent / "fmus" / "native"  # the hand-written trivial pair: NativeGain, NativeIntegrator


def test_a_hand_written_model_is_packed_as_the_twins_are(designs, tmp_path):
    """build_model: the twins' runtime sources and capabilities; a step of each model gives its numbers."""
    twin = zipfile.ZipFile(designs["cart_pendulum"].native[0])
    gain, integrator = (build_model(PAIR / name, tmp_path) for name in ("NativeGain", "NativeIntegrator"))
    with zipfile.ZipFile(gain) as z:
        for name in ("ns_runtime.h", "ns_core.c", "ns_numeric.c", "ns_shaping.c", "ns_state.c", "ns_fmi2.c",
                     "fmi2Functions.h"):
            assert z.read(f"sources/{name}") == twin.read(f"sources/{name}"), name
    assert read_model_description(str(gain)).coSimulation.canGetAndSetFMUstate
    results = {}
    for fmu, start, u in ((gain, {0: 2.0}, 0.25), (integrator, {0: 1.5}, -2.0)):
        md = read_model_description(str(fmu))
        slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu), unzipdir=str(tmp_path / fmu.stem)),
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName=fmu.stem)
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.setReal(list(start), list(start.values()))
        slave.exitInitializationMode()
        slave.setReal([1], [u])
        slave.doStep(0.0, 0.1)
        results[fmu.stem] = slave.getReal([2])[0]
        slave.terminate()
        slave.freeInstance()
    assert results == {"NativeGain": -2.0 * 0.25, "NativeIntegrator": 1.5 + 0.1 * -2.0}


def test_a_hand_written_model_must_carry_its_guid(tmp_path):
    folder = tmp_path / "NativeGain"
    shutil.copytree(PAIR / "NativeGain", folder)
    xml = folder / "modelDescription.xml"
    xml.write_text(xml.read_text().replace("0d6c3f0b1a01", "0d6c3f0b1a99"))
    with pytest.raises(NativeBuildError, match=r"model\.c: expected the GUID \{8c1e3c55-.*1a99\}"):
        build_model(folder, tmp_path / "out")
