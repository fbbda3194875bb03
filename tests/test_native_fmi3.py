"""Native twins in FMI 3.0 (issue 23): ``orchestrate design --fmi-version 3.0`` against the FMI 2.0
twins and the pythonfmu FMUs of the same design.

The FMI 3.0 twin is the FMI 2.0 twin's C (one model.c, one core) behind FMI 3.0 entry points
(fmus/native/runtime/ns_fmi3.c), its model description written through the project's FMI 3.0
route (fmus/native/fmi3.py). So these tests hold it to the same closed loops bit for bit, the
same variables, the same refusals and FMU state, and to FMI 3.0's own layout: x86_64-linux,
sources/buildDescription.xml, a state machine that refuses calls out of turn.
"""

from __future__ import annotations

import ctypes
import functools
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave, fmi3Float64, fmi3ValueReference
from fmpy.model_description import read_build_description

import orchestrator as orc
from fmus import build
from fmus.native.build import LAYOUTS, build_twin
from orchestrator.cli import main

from test_native import (BAD, CART_CASES, CRANE_STEP, FORWARD_AGREEMENT, STOP, _elf_exports,  # noqa: E402  (one
                         _macho_exports, _pe_exports, _python_message, _tolerance,  # table of cases, one reader of
                         crane_step_python, worst_relative)  # each binary format, one pythonfmu run of the crane)

FMI3_CASES = ("nstsmc, RBF on, force saturating at 20 N", "smc, x* sine", "lqr")
"""Of test_native's cart cases: the RBF estimator held at the limit, a shaped sine reference, the other two laws."""
_FMI2_TYPE = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean"}


@pytest.fixture(scope="module")
def cart(designs):
    """The cart-pendulum's design (a session fixture) with FMI 2.0 twins, and with FMI 3.0 twins."""
    return designs["cart_pendulum"], designs["cart_pendulum", "3.0"]


def _run(system: Path, start: dict, names=None) -> orc.Result:
    return orc.simulate(system, start, names or ["plant.*", "controller.*"], stop_time=STOP)


@pytest.mark.parametrize("case", FMI3_CASES)
def test_fmi3_twin_is_the_fmi2_twin_bit_for_bit_and_follows_the_pythonfmu_fmu(cart, case):
    """Closed loop through orchestrate over 10 s: FMI 3.0 twin == FMI 2.0 twin exactly (one C, one compiler);
    against the pythonfmu FMUs within test_native's bound of each signal's peak, as the FMI 2.0 twin is:
    AGREEMENT (1e-9), SHAPED_AGREEMENT (1e-8) for the shaped x* sine."""
    kind, start = CART_CASES[case]
    two, three = cart
    name = two.systems[kind].name
    fmi2_twin = _run(two.folder / "native" / name, start)
    fmi3_twin = _run(three.native[0].parent / name, start, fmi2_twin.names)
    python = _run(two.systems[kind], start, fmi2_twin.names)
    assert fmi3_twin.names == fmi2_twin.names == python.names
    assert np.array_equal(fmi3_twin.time, fmi2_twin.time)
    for signal in fmi2_twin.names:
        a, b, p = (np.asarray(r[signal]) for r in (fmi3_twin, fmi2_twin, python))
        assert np.array_equal(a, b), signal
        peak = np.max(np.abs(p))
        assert np.max(np.abs(a - p)) <= _tolerance(start) * peak, signal


def test_fmi3_crane_twin_shapes_the_step_forward_as_the_pythonfmu_fmu(designs, tmp_path):
    """The crane's smooth step with ref_target 0 (a centre, shaped forward in time): the FMI 3.0 NSTSMC twin, closing
    the loop with the FMI 2.0 plant twin, against the pythonfmu loop within test_native's FORWARD_AGREEMENT (1e-12)
    of each signal's peak. Only the controller is built in FMI 3.0 (one build, not the design's four): the shaping
    is the controller's, and the plant twin is the same C in either version (test_fmi3_twin_is_the_fmi2_twin...)."""
    d = designs["gantry_crane"]
    pythonfmu = next(f for f in d.fmus if f.stem == "GantryCraneNSTSMC")
    twin = build_twin(d.derived, "nstsmc", pythonfmu, tmp_path, fmi_version="3.0",
                      adapter=functools.partial(d.derived.adapter, "nstsmc"))
    system = d.folder / "native" / d.systems["nstsmc"].name
    text = system.read_text()
    for name, path in (("GantryCraneNSTSMC.fmu", twin), ("GantryCrane.fmu", system.parent / "GantryCrane.fmu")):
        assert f'fmu = "{name}"' in text
        text = text.replace(f'fmu = "{name}"', f"fmu = {str(path)!r}")
    (tmp_path / system.name).write_text(text)
    assert read_model_description(str(twin)).fmiVersion == "3.0"
    mixed = _run(tmp_path / system.name, CRANE_STEP)
    assert worst_relative(mixed, crane_step_python(d.systems["nstsmc"])) <= FORWARD_AGREEMENT


def _variables(fmu: Path) -> list[tuple]:
    return [(v.name, v.valueReference, _FMI2_TYPE.get(v.type, v.type), v.causality, v.variability, v.initial, v.start,
             v.unit, v.min, v.max, v.description) for v in read_model_description(str(fmu)).modelVariables]


def test_model_description_has_the_fmi2_twins_variables_and_time(cart):
    two, three = cart
    for fmi2_twin, fmi3_twin in zip(two.native, three.native):
        assert fmi3_twin.name == fmi2_twin.name
        md = read_model_description(str(fmi3_twin))
        assert md.fmiVersion == "3.0"
        variables = _variables(fmi3_twin)
        *same, time = variables
        assert same == _variables(fmi2_twin)
        # the independent variable comes last, so the other value references are the FMI 2.0 twin's (ns_fmi3.c)
        assert time[:5] == ("time", len(same), "Real", "independent", "continuous") and time[7] == "s"
        cs = md.coSimulation
        assert (cs.modelIdentifier, cs.canGetAndSetFMUstate, cs.canSerializeFMUstate, cs.needsExecutionTool,
                cs.canBeInstantiatedOnlyOncePerProcess, cs.hasEventMode) == (fmi3_twin.stem, True, True, False, False,
                                                                             False)
        assert md.guid != read_model_description(str(fmi2_twin)).guid


def test_the_interface_is_the_hand_written_fmi3_cart_fmus(cart):
    """Where the designed cart and the hand-written FMI 3.0 cart FMUs (fmus/cart_pendulum/declared.py) name the same
    variable, its type, causality, variability and unit agree; time is theirs. (The designed laws differ in
    their own outputs' units and in g > 0 against g >= 0: derived, not hand-written.)"""
    _, three = cart
    for stem, names in (("CartPendulum", ("F", "x", "v", "theta", "omega", "M", "m", "l", "g", "friction_cart",
                                          "friction_pivot", "x0", "v0", "theta0", "omega0", "max_substep", "time")),
                        ("CartPendulumNSTSMC", ("x", "v", "theta", "omega", "F", "F_max", "alpha1", "rbf_on",
                                                "rbf_nodes", "ref_shape", "sample_period", "time"))):
        twin = {v.name: v for v in read_model_description(str(three.native[0].parent / f"{stem}.fmu")).modelVariables}
        hand = {v.name: v for v in read_model_description(str(build.ensure_built(stem, fmi_version="3.0"))).modelVariables}
        for name in names:
            a, b = twin[name], hand[name]
            assert (a.type, a.causality, a.variability, a.unit) == (b.type, b.causality, b.variability, b.unit), name


def test_fmpy_validate_is_clean_and_the_build_description_lists_the_sources(cart):
    from fmpy.validation import validate_fmu

    for twin in cart[1].native:
        assert validate_fmu(str(twin)) == [], twin.name
        (config,) = read_build_description(str(twin))  # validated against fmi3BuildDescription.xsd
        assert config.modelIdentifier == twin.stem
        (files,) = config.sourceFileSets
        assert files.language == "C99" and tuple(files.sourceFiles) == LAYOUTS["3.0"].sources
        with zipfile.ZipFile(twin) as z:
            names = z.namelist()
        assert all(f"sources/{name}" in names for name in files.sourceFiles)
        assert [n for n in names if n.startswith("binaries/")] == [f"binaries/x86_64-linux/{twin.stem}.so"]
        assert not [n for n in names if n.endswith(".py")]


# ---- one process, many instances, bad values, the state machine ----

class _Log:
    def __init__(self):
        self.messages = []

    def __call__(self, env, status, category, message):
        self.messages.append((status, message.decode()))

    def errors(self) -> list[str]:
        return [m for s, m in self.messages if s == 3]


def _open(fmu: Path, name: str, where: Path, log: _Log | None = None):
    md = read_model_description(str(fmu))
    f = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmu), str(where)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    f.instantiate(logMessage=log if log is not None else _Log())
    return f, {v.name: v for v in md.modelVariables}


def _set(f, variables, **values):
    for name, value in values.items():
        v = variables[name]
        {"Boolean": lambda: f.setBoolean([v.valueReference], [bool(value)]),
         "Int32": lambda: f.setInt32([v.valueReference], [int(value)]),
         "Float64": lambda: f.setFloat64([v.valueReference], [float(value)])}[v.type]()


def _initialise(f, variables, **values):
    f.enterInitializationMode(startTime=0.0)
    _set(f, variables, **values)
    f.exitInitializationMode()


REFUSED = [case for case in BAD if case[1] in ("M", "friction_cart", "theta0", "alpha1", "F_max", "ref_shape")]
"""Of test_native's refusals: a negative mass and gain, NaN and inf, an Integer out of its range."""


@pytest.mark.parametrize("case", REFUSED, ids=[f"{a}.{b}={c}" for a, b, c in REFUSED])
def test_bad_values_get_fmi3_error_with_the_python_fmus_message(cart, case, tmp_path):
    fmu_name, name, value = case
    two, three = cart
    twin = three.native[0].parent / f"{fmu_name}.fmu"
    log = _Log()
    bad, variables = _open(twin, "bad", tmp_path / "a", log)
    good, _ = _open(twin, "good", tmp_path / "b")  # a second instance in the same process
    with pytest.raises(FMICallException, match=r"fmi3ExitInitializationMode failed with status 3 \(error\)"):
        _initialise(bad, variables, **{name: value})
    assert log.errors() == [f"bad: {BAD[case]}"]
    assert _python_message(two.folder / f"{fmu_name}.fmu", name, value) == f"py: {BAD[case]}"
    _initialise(good, variables)
    assert good.doStep(0.0, 1e-3) == (False, False, False, 1e-3)
    bad.reset()  # the refused instance is usable again
    _initialise(bad, variables)
    bad.doStep(0.0, 1e-3)
    bad.freeInstance()
    good.freeInstance()


def test_fmu_state_round_trips_bit_for_bit(cart, tmp_path):
    """Get, serialise, deserialise, set: the rolled-back pair reruns the same steps exactly (RBF weights, time)."""
    native = cart[1].native[0].parent
    plant, pv = _open(native / "CartPendulum.fmu", "plant", tmp_path / "p")
    ctl, cv = _open(native / "CartPendulumNSTSMC.fmu", "ctl", tmp_path / "c")
    _initialise(plant, pv, x0=0.5, theta0=0.3)
    _initialise(ctl, cv, rbf_on=True)
    states = [pv[s].valueReference for s in ("x", "v", "theta", "omega")]

    def steps(k0: int, n: int):
        rows = []
        for k in range(k0, k0 + n):
            x = plant.getFloat64(states)
            ctl.setFloat64([cv[s].valueReference for s in ("x", "v", "theta", "omega")], x)
            ctl.doStep(k * 1e-3, 1e-3)
            u = ctl.getFloat64([cv["F"].valueReference, cv["f_hat"].valueReference, cv["time"].valueReference])
            plant.setFloat64([pv["F"].valueReference], u[:1])
            plant.doStep(k * 1e-3, 1e-3)
            rows.append((*x, *u))
        return rows

    steps(0, 300)
    saved = [f.deserializeFMUState(f.serializeFMUState(f.getFMUState())) for f in (plant, ctl)]
    first = steps(300, 300)
    assert first[-1][-1] == 599 * 1e-3 + 1e-3  # time: the end of the controller's last step
    for f, s in zip((plant, ctl), saved):
        f.setFMUState(s)
    assert steps(300, 300) == first
    plant.freeInstance()
    ctl.freeInstance()


def test_calls_out_of_turn_and_bad_arrays_are_refused_with_a_message(cart, tmp_path):
    """The FMI 3.0 state machine and the argument checks: each refusal is fmi3Error and one message naming it."""
    log = _Log()
    f, variables = _open(cart[1].native[0].parent / "CartPendulum.fmu", "p", tmp_path / "p", log)
    dll, c = f.dll, f.component
    vr = (fmi3ValueReference * 2)(variables["x"].valueReference, variables["M"].valueReference)
    out = (fmi3Float64 * 2)()
    calls = {
        "doStep before initialization": (lambda: f.doStep(0.0, 1e-3), "p: fmi3DoStep is not allowed in instantiated"),
        "getter before initialization": (lambda: f.getFloat64([1]), "p: fmi3GetFloat64 is not allowed in instantiated"),
        "configuration mode": (lambda: f.enterConfigurationMode(),
                               "p: fmi3EnterConfigurationMode: not provided (the FMU has no structural parameters)"),
    }
    for what, (call, message) in calls.items():
        with pytest.raises(FMICallException, match=r"status 3 \(error\)"):
            call()
        assert log.errors()[-1] == message, what
    f.enterInitializationMode(startTime=0.0)
    n, x = len(variables) - 1, variables["x"].valueReference
    raw = {
        "nValues != nValueReferences": (lambda: dll.fmi3GetFloat64(c, vr, 2, out, 1),
                                        "p: fmi3GetFloat64: expected nValues = nValueReferences = 2 (every variable "
                                        "is a scalar), received 1"),
        "null values": (lambda: dll.fmi3GetFloat64(c, vr, 2, None, 2), "p: fmi3GetFloat64: expected value-reference and "
                                                                "value arrays, received a null pointer"),
        "unknown value reference": (lambda: dll.fmi3GetFloat64(c, (fmi3ValueReference * 1)(n + 1), 1, out, 1),
                                    f"p: fmi3GetFloat64: unknown value reference {n + 1} (expected 0 to {n})"),
        "wrong type": (lambda: dll.fmi3GetInt32(c, vr, 1, (ctypes.c_int32 * 1)(), 1),
                       f"p: fmi3GetInt32: x (value reference {x}) is a Float64, not an Int32"),
        "a type the FMU has none of": (lambda: dll.fmi3GetUInt8(c, vr, 1, (ctypes.c_uint8 * 1)(), 1),
                                       f"p: fmi3GetUInt8: the FMU has no UInt8 variables (value reference {x} is a "
                                       "Float64)"),
        "set time": (lambda: dll.fmi3SetFloat64(c, (fmi3ValueReference * 1)(n), 1, out, 1),
                     "p: fmi3SetFloat64: time is the independent variable; it cannot be set"),
        "set an output": (lambda: dll.fmi3SetFloat64(c, vr, 1, out, 1), "p: x is an output; it cannot be set"),
    }
    for what, (call, message) in raw.items():  # the raw C calls: arguments fmpy's wrappers never pass
        assert (call(), log.errors()[-1]) == (3, message), what
    f.exitInitializationMode()
    assert dll.fmi3DoStep(c, fmi3Float64(0.0), fmi3Float64(1e-3), True, None, None, None, None) == 3
    assert "expected pointers for eventHandlingNeeded" in log.errors()[-1]
    assert f.getFloat64([n]) == [0.0]  # time: the start time, until a step succeeds
    assert f.doStep(0.0, 1e-3)[3] == 1e-3 and f.getFloat64([n]) == [1e-3]
    f.terminate()
    f.freeInstance()


# ---- the sources inside rebuild, from buildDescription.xml's list ----

def test_sources_rebuild_with_cc_from_the_build_description(cart, tmp_path):
    """buildDescription.xml's sources, compiled with plain cc and -l of its Library, run the closed loop through
    orchestrate exactly (bit for bit) as the shipped binaries do."""
    cc = shutil.which("cc") or shutil.which("gcc")
    native = cart[1].native[0].parent
    rebuilt = tmp_path / "native"
    shutil.copytree(native, rebuilt)
    for name in ("CartPendulum", "CartPendulumNSTSMC"):
        fmu = rebuilt / f"{name}.fmu"
        (config,) = read_build_description(str(fmu))
        src = tmp_path / f"{name}-sources"
        with zipfile.ZipFile(fmu) as z:
            members = {n: z.read(n) for n in z.namelist()}
            z.extractall(src, [n for n in members if n.startswith("sources/")])
        library = tmp_path / f"{name}.so"
        subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-shared", "-fPIC", "-o", str(library),
                        *(str(src / "sources" / s) for s in config.sourceFileSets[0].sourceFiles), "-lm"],
                       check=True, capture_output=True, text=True)
        members[f"binaries/x86_64-linux/{name}.so"] = library.read_bytes()
        with zipfile.ZipFile(fmu, "w") as z:
            for member, data in members.items():
                z.writestr(member, data)
    shipped, again = (orc.simulate(folder / "cart_pendulum_nstsmc.toml", None, ["plant.*", "controller.F"],
                                   stop_time=1.0) for folder in (native, rebuilt))
    for signal in shipped.names:
        assert np.array_equal(shipped[signal], again[signal]), signal


def test_native_options_without_native_are_refused(capsys):
    assert main(["build", "--fmi-version", "3.0"]) == 2
    assert "expected --native with them" in capsys.readouterr().err
    assert main(["build", "--native", "--fmi-version", "2.0", "--platforms", "aarch64-darwin"]) == 2
    assert "unknown FMI 2.0 platform 'aarch64-darwin'" in capsys.readouterr().err


# ---- other platforms (zig): slow the first time (zig builds a Windows libc, ~140 s), so a benchmark ----

_EXPORTS = ("fmi3InstantiateCoSimulation", "fmi3DoStep", "fmi3GetFloat64", "fmi3SetFloat64", "fmi3GetFMUState",
            "fmi3SerializeFMUState", "fmi3EnterConfigurationMode")


@pytest.mark.benchmark
def test_cross_compiled_fmi3_binaries_are_libraries_exporting_the_fmi3_functions(tmp_path):
    from fmus import design as designer

    made = designer.design(build.ROOT / "controllers" / "design" / "examples" / "cart_pendulum.toml",
                           tmp_path / "cart", fmi_version="3.0", platforms=tuple(LAYOUTS["3.0"].platforms))
    for twin in made.native:  # the export tables (test_native's readers: lief) hold the linux library's fmi3 functions
        with zipfile.ZipFile(twin) as z:
            linux = {n for n in _elf_exports(z.read(f"binaries/x86_64-linux/{twin.stem}.so")) if n.startswith("fmi3")}
            dll = _pe_exports(z.read(f"binaries/x86_64-windows/{twin.stem}.dll"))
            dylibs = {cpu: _macho_exports(z.read(f"binaries/{folder}/{twin.stem}.dylib"), cpu)
                      for cpu, folder in (("X86_64", "x86_64-darwin"), ("ARM64", "aarch64-darwin"))}
        assert set(_EXPORTS) <= linux
        assert {n for n in dll if n.startswith("fmi3")} == linux, twin.name
        for cpu, names in dylibs.items():
            assert {n for n in names if n.startswith("fmi3")} == linux, (twin.name, cpu)

