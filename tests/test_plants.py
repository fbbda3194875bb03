"""The plant models: their physics as pure functions, and their FMUs driven open-loop through fmpy.

The FMUs are driven by a direct fmpy loop (set inputs, doStep, get outputs) until the engine
takes this over; references are scipy's solve_ivp of the same pure functions, errors
normalised by atol + rtol |y| as in scipy's test_ivp.
"""

import dataclasses
import math
import random
import subprocess
import sys

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Discard, fmi2Error)
from fmpy import calloc, free
from hypothesis import given, strategies as st
from scipy.integrate import solve_ivp

from fmus.cart_pendulum import physics as cp
from fmus.quadcopter import physics as qc
from fmus.integrate import rk4, substeps
from fmus.validation import ParameterError

REF_RTOL = 1e-10  # solve_ivp reference tolerances
REF_ATOL = 1e-12
ORDER_REF_RTOL = 1e-12  # tighter reference for the order test: its finest error is ~2e-9
ORDER_REF_ATOL = 1e-14
FINE_RTOL = 1e-8  # FMU vs reference for max_substep <= 1 ms (measured: 0.06-0.2 of this, mostly the reference's error)
FINE_ATOL = 1e-9
COARSE_RTOL = 1e-5  # FMU vs reference for max_substep = 10 ms (measured: 0.06 of this)
COARSE_ATOL = 1e-6
ORDER_LOW, ORDER_HIGH = 3.7, 4.3  # observed convergence order of RK4 when halving the substep
ROUNDING = 1e-12  # relative: one quantity computed two ways, equal up to round-off
POWER_RTOL = 1e-6  # power balance with a central-difference gradient of the energy
POWER_DELTA = 1e-6  # central-difference step in state space
ENERGY_RTOL = 1e-9  # frictionless energy drift over 10 s at 1 ms, relative to m g l
HOVER_ATOL = 1e-9  # drift of any state in 5 s of hover [m, m/s, rad, rad/s]
YAW_RTOL = 1e-12  # yaw rate and angle against the constant-acceleration solution

CART_OUTPUTS = ("x", "v", "theta", "omega")
QUAD_OUTPUTS = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")
ROTORS = ("w1", "w2", "w3", "w4")


class Instance:
    """One FMU instance driven directly with fmpy, with every log message captured."""

    def __init__(self, path, unzip_dir, name):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages = []
        self.failed = False
        self._logger = fmi2CallbackLoggerTYPE(
            lambda env, instance, status, category, message: self.messages.append((status, message.decode())))
        self._callbacks = fmi2CallbackFunctions(
            logger=self._logger,
            allocateMemory=fmi2CallbackAllocateMemoryTYPE(calloc),
            freeMemory=fmi2CallbackFreeMemoryTYPE(free))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzip_dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)

    @property
    def log(self):
        return "\n".join(message for _, message in self.messages)

    def set(self, **values):
        self.fmu.setReal([self.vr[k] for k in values], [float(v) for v in values.values()])

    def get(self, names):
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

    def initialize(self, **start):
        self.set(**start)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        try:
            self.fmu.exitInitializationMode()
        except FMICallException:
            self.failed = True  # fmi2Error: reset or free the instance, no terminate
            raise

    def run(self, inputs, step, stop, outputs):
        """Outputs at t = 0, step, ..., stop, with ``inputs(t)`` (a dict) set before each doStep."""
        n = round(stop / step)
        values = [self.get(outputs)]
        for k in range(n):
            self.set(**inputs(k * step))
            self.fmu.doStep(k * step, step)
            values.append(self.get(outputs))
        return np.array(values)

    def close(self):
        if not self.failed:
            self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.fixture(scope="module")
def unzipped(built, tmp_path_factory):
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = extract(str(built(name)), unzipdir=str(tmp_path_factory.mktemp(name)))
        return cache[name]

    return get


@pytest.fixture
def open_fmu(built, unzipped):
    opened = []

    def open_(name):
        opened.append(Instance(built(name), unzipped(name), f"{name}{len(opened)}"))
        return opened[-1]

    yield open_
    for instance in opened:
        instance.close()


# --- open-loop cases: piecewise-constant inputs, time-varying disturbances, friction -------------

@dataclasses.dataclass(frozen=True)
class Case:
    fmu: str
    dynamics: object
    params: object
    x0: tuple
    inputs: tuple  # input names
    schedule: tuple  # input values, one tuple per segment, cycled
    segment: float  # input hold time [s]; every communication step divides it
    outputs: tuple
    stop: float = 2.0

    def held(self, t):
        """The input values held at time t (t within 1e-9 segments of a jump counts as after it)."""
        return self.schedule[int(t / self.segment + 1e-9) % len(self.schedule)]

    def u(self, t):
        return self.held(t)[0] if len(self.inputs) == 1 else self.held(t)

    def input_dict(self, t):
        return dict(zip(self.inputs, self.held(t)))

    def start_values(self, **extra):
        initial = {f"{name}0": value for name, value in zip(self.outputs, self.x0)}
        return {**dataclasses.asdict(self.params), **initial, **extra}


HOVER = qc.QuadcopterParams().hover_speed
CART = Case(
    fmu="CartPendulum", dynamics=cp.dynamics,
    params=cp.CartPendulumParams(friction_cart=0.1, friction_pivot=0.002,
                                 disturbance_amplitude=2.0, disturbance_frequency=1.5,
                                 pivot_disturbance_amplitude=0.05, pivot_disturbance_frequency=0.7),
    x0=(0.1, 0.0, 0.3, 0.0), inputs=("F",),
    schedule=((5.0,), (-3.0,), (10.0,), (0.0,), (-8.0,)), segment=0.2, outputs=CART_OUTPUTS)
QUAD = Case(
    fmu="Quadcopter", dynamics=qc.dynamics,
    params=qc.QuadcopterParams(K_x=0.1, K_y=-0.1, K_z=0.2, K_phi=0.05, K_theta=-0.05, K_psi=0.02),
    x0=(0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.05, -0.05, 0.1, 0.0, 0.0, 0.0), inputs=ROTORS,
    schedule=((HOVER + 5, HOVER - 5, HOVER + 5, HOVER - 5), (HOVER + 3, HOVER, HOVER - 3, HOVER + 1),
              (HOVER, HOVER + 2, HOVER, HOVER - 2), (HOVER - 1,) * 4),
    segment=0.2, outputs=QUAD_OUTPUTS)


def reference(case, step, rtol=REF_RTOL, atol=REF_ATOL):
    """solve_ivp of the case's pure function at t = 0, step, ..., restarted at every input jump."""
    times = np.arange(round(case.stop / step) + 1) * step
    values = [np.array(case.x0, dtype=float)]
    y = values[0]
    for k in range(round(case.stop / case.segment)):
        t0, t1 = k * case.segment, (k + 1) * case.segment
        u = case.u(t0)
        wanted = times[(times > t0 + step / 2) & (times < t1 + step / 2)]
        sol = solve_ivp(lambda t, s: case.dynamics(t, s, u, case.params), (t0, t1), y, method="DOP853",
                        rtol=rtol, atol=atol, t_eval=np.append(wanted[:-1], t1))
        values.extend(sol.y.T)
        y = sol.y[:, -1]
    return np.array(values)


def normalised_error(actual, expected, rtol, atol):
    return np.max(np.abs(actual - expected) / (atol + rtol * np.abs(expected)))


@pytest.mark.parametrize("case", [CART, QUAD], ids=["cart", "quad"])
@pytest.mark.parametrize("step, max_substep, rtol, atol", [
    (1e-3, 1e-3, FINE_RTOL, FINE_ATOL),
    (1e-3, 1e-2, FINE_RTOL, FINE_ATOL),  # one substep shorter than max_substep
    (1e-2, 1e-3, FINE_RTOL, FINE_ATOL),
    (2e-2, 5e-4, FINE_RTOL, FINE_ATOL),
    (5e-2, 1e-2, COARSE_RTOL, COARSE_ATOL),
])
def test_fmu_matches_solve_ivp(open_fmu, case, step, max_substep, rtol, atol):
    fmu = open_fmu(case.fmu)
    fmu.initialize(**case.start_values(max_substep=max_substep))
    actual = fmu.run(case.input_dict, step, case.stop, case.outputs)
    assert normalised_error(actual, reference(case, step), rtol, atol) < 1.0


def test_rk4_converges_at_fourth_order(open_fmu):
    step = 1e-2
    expected = reference(CART, step, ORDER_REF_RTOL, ORDER_REF_ATOL)
    errors = []
    for max_substep in (1e-2, 5e-3, 2.5e-3):
        fmu = open_fmu(CART.fmu)
        fmu.initialize(**CART.start_values(max_substep=max_substep))
        errors.append(np.max(np.abs(fmu.run(CART.input_dict, step, CART.stop, CART_OUTPUTS) - expected)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((ORDER_LOW < orders) & (orders < ORDER_HIGH)), orders


def test_substeps_count():
    assert substeps(1e-3, 1e-3) == 1
    assert substeps(0.003 - 0.002, 1e-3) == 1  # 0.0010000000000000002: round-off is no extra step
    assert substeps(0.01, 1e-3) == 10
    assert substeps(0.0105, 1e-3) == 11
    assert substeps(1e-4, 1e-3) == 1


def test_rk4_is_bit_reproducible():
    args = (cp.dynamics, 0.0, (0.0, 0.0, 0.3, 0.0), 0.05, 1.0, CART.params, 1e-3)
    assert rk4(*args) == rk4(*args)


# --- cart-pendulum physics ------------------------------------------------------------------------

def random_cart_states(n, seed):
    rnd = random.Random(seed)
    return [(rnd.uniform(-2, 2), rnd.uniform(-3, 3), rnd.uniform(-7, 7), rnd.uniform(-10, 10)) for _ in range(n)]


def paper_42(state, force, p):
    """(42) as printed: U = F + m l omega^2 sin(theta), rho = 4/3 (M + m) - m cos^2(theta)."""
    x, v, theta, omega = state
    U = force + p.m * p.l * omega**2 * math.sin(theta)
    rho = 4 / 3 * (p.M + p.m) - p.m * math.cos(theta) ** 2
    x_dd = -1 / rho * (p.m * p.g * math.cos(theta) * math.sin(theta) - 4 / 3 * U)
    theta_dd = 1 / (p.l * rho) * ((p.M + p.m) * p.g * math.sin(theta) - math.cos(theta) * U)
    return (v, x_dd, omega, theta_dd)


@pytest.mark.parametrize("state", random_cart_states(20, seed=3))
def test_mass_matrix_form_is_42(state):
    p = cp.CartPendulumParams()
    for force in (-40.0, 0.0, 25.0):
        assert cp.dynamics(0.0, state, force, p) == pytest.approx(paper_42(state, force, p), rel=ROUNDING)


def test_the_pivot_torque_acts_on_the_unactuated_coordinate():
    # At rest upright with F = 0, only tau_d drives: M [x'', theta'']^T = [0, tau_d]^T.
    p = cp.CartPendulumParams(pivot_disturbance_amplitude=0.1, pivot_disturbance_frequency=0.25)
    torque = 0.1  # [N m], at t = 1 s, a quarter period: sin = 1
    det = p.m * p.l**2 * (4 / 3 * (p.M + p.m) - p.m)
    v, x_dd, omega, theta_dd = cp.dynamics(1.0, (0.0, 0.0, 0.0, 0.0), 0.0, p)
    assert (v, omega) == (0.0, 0.0)
    assert theta_dd == pytest.approx((p.M + p.m) * torque / det, rel=ROUNDING)
    assert x_dd == pytest.approx(-p.m * p.l * torque / det, rel=ROUNDING)


@pytest.mark.parametrize("state", random_cart_states(10, seed=4))
def test_power_balance(state):
    # dE/dt = (F + d(t)) v + tau_d(t) omega - c_x v^2 - c_theta omega^2: gravity is in E, friction dissipates.
    p = CART.params
    t, force = 0.37, 6.0
    rate = cp.dynamics(t, state, force, p)
    grad = [(cp.energy([s + POWER_DELTA * (i == j) for j, s in enumerate(state)], p)
             - cp.energy([s - POWER_DELTA * (i == j) for j, s in enumerate(state)], p)) / (2 * POWER_DELTA)
            for i in range(4)]
    x, v, theta, omega = state
    power = ((force + p.disturbance(t)) * v + p.pivot_disturbance(t) * omega
             - p.friction_cart * v**2 - p.friction_pivot * omega**2)
    assert np.dot(grad, rate) == pytest.approx(power, rel=POWER_RTOL, abs=POWER_RTOL * np.abs(grad).max())


def test_frictionless_energy_is_conserved_through_the_bottom(open_fmu):
    p = cp.CartPendulumParams()
    fmu = open_fmu("CartPendulum")
    fmu.initialize(theta0=0.5, v0=0.2)
    states = fmu.run(lambda t: {"F": 0.0}, 1e-3, 10.0, CART_OUTPUTS)
    energies = np.array([cp.energy(s, p) for s in states])
    assert np.abs(energies - energies[0]).max() < ENERGY_RTOL * p.m * p.g * p.l
    assert states[:, 2].max() > math.pi  # it did swing through the bottom


# --- quadcopter physics ---------------------------------------------------------------------------

def test_hover_rotor_speeds_keep_it_in_place(open_fmu):
    p = qc.QuadcopterParams()
    squares = qc.inverse_mixing(p.m * p.g / p.b, 0.0, 0.0, 0.0)
    speeds = [math.sqrt(s) for s in squares]
    assert speeds == pytest.approx([p.hover_speed] * 4, rel=ROUNDING)
    x0 = dict(x0=0.5, y0=-0.2, z0=1.0, psi0=0.7)
    fmu = open_fmu("Quadcopter")
    fmu.initialize(**x0)
    states = fmu.run(lambda t: dict(zip(ROTORS, speeds)), 1e-2, 5.0, QUAD_OUTPUTS)
    start = np.array([x0.get(f"{name}0", 0.0) for name in QUAD_OUTPUTS])
    assert np.abs(states - start).max() < HOVER_ATOL


def test_yaw_torque_gives_the_analytic_yaw_acceleration(open_fmu):
    p = qc.QuadcopterParams()
    U4 = 2.0e4  # rad^2/s^2: rotors 2 and 4 faster than 1 and 3
    speeds = [math.sqrt(s) for s in qc.inverse_mixing(p.m * p.g / p.b, 0.0, 0.0, U4)]
    assert speeds[1] > speeds[0]
    assert qc.mixing(*speeds) == pytest.approx((p.m * p.g / p.b, 0, 0, U4), abs=ROUNDING * p.m * p.g / p.b)
    yaw_acceleration = p.d * U4 / p.Iz  # (53), phi' = theta' = 0
    stop = 2.0
    fmu = open_fmu("Quadcopter")
    fmu.initialize(z0=1.0)
    final = dict(zip(QUAD_OUTPUTS, fmu.run(lambda t: dict(zip(ROTORS, speeds)), 1e-2, stop, QUAD_OUTPUTS)[-1]))
    assert final["r"] == pytest.approx(yaw_acceleration * stop, rel=YAW_RTOL)
    assert final["psi"] == pytest.approx(0.5 * yaw_acceleration * stop**2, rel=YAW_RTOL)
    for name in ("x", "y", "vx", "vy", "vz", "phi", "theta", "p", "q"):
        assert abs(final[name]) < HOVER_ATOL, name
    assert final["z"] == pytest.approx(1.0, abs=HOVER_ATOL)


def test_gyroscopic_and_yaw_terms_share_one_spin_convention():
    # Rotors whose speed enters Omega_bar with + spin about +z: raising one must raise the
    # rotors' angular momentum h_z and lower psi'' (drag reaction opposes the spin); the
    # gyroscopic accelerations must be -omega x h / I.
    p = qc.QuadcopterParams()
    state = (0, 0, 0, 0, 0, 0, 0.1, -0.2, 0.3, 0.7, -1.1, 0.4)
    base = (HOVER, HOVER, HOVER, HOVER)
    for i, spin in enumerate((+1, -1, +1, -1)):
        faster = tuple(w + 10.0 * (j == i) for j, w in enumerate(base))
        assert qc.dynamics(0.0, state, faster, p)[11] - qc.dynamics(0.0, state, base, p)[11] == pytest.approx(
            -spin * p.d * (faster[i] ** 2 - base[i] ** 2) / p.Iz, rel=ROUNDING)
    speeds = (HOVER + 30, HOVER - 20, HOVER + 30, HOVER - 20)  # U2 = U3 = 0, Omega_bar = 100 rad/s
    rates = np.array(state[9:])
    h = np.array([0.0, 0.0, p.Jr * (speeds[0] - speeds[1] + speeds[2] - speeds[3])])
    gyro = -np.cross(rates, h) / np.array([p.Ix, p.Iy, p.Iz])  # Ix = Iy = Iz: no other rate terms
    assert np.array(qc.dynamics(0.0, state, speeds, p)[9:11]) == pytest.approx(gyro[:2], rel=ROUNDING)


@given(st.lists(st.floats(0.0, 2000.0), min_size=4, max_size=4))
def test_inverse_mixing_inverts_mixing(speeds):
    squares = [w * w for w in speeds]
    assert qc.inverse_mixing(*qc.mixing(*speeds)) == pytest.approx(squares, abs=ROUNDING * max(1.0, max(squares)))


# --- FMU behaviour: start values, reset, bad parameters, non-finite states ------------------------

@pytest.mark.parametrize("name, outputs", [("CartPendulum", CART_OUTPUTS), ("Quadcopter", QUAD_OUTPUTS)])
def test_outputs_at_t0_are_the_initial_state(open_fmu, name, outputs):
    rnd = random.Random(5)
    x0 = {f"{n}0": rnd.uniform(-3, 3) for n in outputs}
    fmu = open_fmu(name)
    fmu.set(**x0)
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    assert list(fmu.get(outputs)) == list(x0.values())  # already in initialization mode
    fmu.fmu.exitInitializationMode()
    assert list(fmu.get(outputs)) == list(x0.values())


@pytest.mark.parametrize("name", ["CartPendulum", "Quadcopter"])
def test_reset_returns_to_the_start_values(open_fmu, name):
    fmu = open_fmu(name)
    starts = {v.name: float(v.start) for v in fmu.md.modelVariables if v.start is not None}
    fmu.initialize(x0=1.0, theta0=0.2, m=0.5, max_substep=1e-4)
    for k in range(10):
        fmu.set(**{n: 200.0 for n in ("F", *ROTORS) if n in fmu.vr})
        fmu.fmu.doStep(k * 1e-2, 1e-2)
    fmu.fmu.reset()
    fmu.initialize()
    assert dict(zip(starts, fmu.get(starts))) == starts
    outputs = CART_OUTPUTS if name == "CartPendulum" else QUAD_OUTPUTS
    assert list(fmu.get(outputs)) == [starts[f"{n}0"] for n in outputs]


@pytest.mark.parametrize("name, parameter, value, expected", [
    ("CartPendulum", "m", -1.0, r"m must be > 0, received -1.0"),
    ("CartPendulum", "l", 0.0, r"l must be > 0, received 0.0"),
    ("CartPendulum", "M", math.nan, r"M must be > 0, received nan"),
    ("CartPendulum", "friction_cart", -0.1, r"friction_cart must be >= 0, received -0.1"),
    ("CartPendulum", "theta0", math.inf, r"theta0 must be finite, received inf"),
    ("CartPendulum", "max_substep", 0.0, r"max_substep must be > 0, received 0.0"),
    ("Quadcopter", "m", 0.0, r"m must be > 0, received 0.0"),
    ("Quadcopter", "Iz", math.nan, r"Iz must be > 0, received nan"),
])
def test_bad_parameters_are_refused_with_a_message(open_fmu, name, parameter, value, expected):
    fmu = open_fmu(name)
    with pytest.raises(FMICallException, match=r"fmi2ExitInitializationMode failed") as info:
        fmu.initialize(**{parameter: value})
    assert info.value.status == fmi2Error  # not fatal: fmus.build patches pythonfmu's status (fmus.fmi)
    assert (fmi2Error, f"{name}0: {expected}") in fmu.messages


def test_a_refused_instance_can_be_reset_and_used(open_fmu):
    fmu = open_fmu("Quadcopter")
    with pytest.raises(FMICallException):
        fmu.initialize(Ix=-1.0)
    fmu.fmu.reset()
    fmu.failed = False
    fmu.initialize(z0=2.0)
    fmu.fmu.doStep(0.0, 0.1)
    assert fmu.get(["z"])[0] == pytest.approx(2.0 - 0.5 * 9.81 * 0.1**2, rel=ROUNDING)  # rotors off: free fall


REFUSAL_STRESS = """
import gc, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path = sys.argv[1]
md, unzipped = read_model_description(path), extract(path)
vr = {v.name: v.valueReference for v in md.modelVariables}
def initialized(i, mass):
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="CartPendulum", instanceName=f"c{i}")
    fmu.instantiate()
    fmu.setReal([vr["m"]], [mass])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    try:
        fmu.exitInitializationMode()
    except Exception:
        pass
    return fmu
keep = initialized(-1, 0.23)  # holds the library and the module
cls = sys.modules[open(f"{unzipped}/resources/slavemodule.txt").read()].CartPendulum
count = sys.getrefcount(cls)
for i in range(REPEAT):
    fmu = initialized(i, -1.0)
    if i % 2:
        fmu.reset()
        fmu.terminate()
    fmu.freeInstance()
    garbage = [[object() for _ in range(50)] for _ in range(500)]
    gc.collect()
assert sys.getrefcount(cls) == count, (count, sys.getrefcount(cls))
"""
REFUSALS = 20  # without the extra references this segfaulted within a few cycles


def test_refused_instances_can_be_freed_or_reset_without_corrupting_python(built):
    # In a child process: pythonfmu releases objects twice after an exception (fmus.fmi).
    code = REFUSAL_STRESS.replace("REPEAT", str(REFUSALS))
    done = subprocess.run([sys.executable, "-c", code, str(built("CartPendulum"))],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]


def test_parameter_dataclasses_refuse_bad_values():
    with pytest.raises(ParameterError, match=r"l must be > 0, received 0") as info:
        cp.CartPendulumParams(l=0)
    assert isinstance(info.value, ValueError) and (info.value.name, info.value.value) == ("l", 0)
    with pytest.raises(ValueError, match=r"d must be >= 0, received nan"):
        qc.QuadcopterParams(d=math.nan)
    with pytest.raises(ValueError, match=r"K_z must be finite, received inf"):
        qc.QuadcopterParams(K_z=math.inf)
    with pytest.raises(ValueError, match=r"g must be >= 0, received '9.81'"):
        cp.CartPendulumParams(g="9.81")


@pytest.mark.parametrize("force, expected", [
    (math.nan, "CartPendulum0: non-finite state at t = 0.006 s: x = nan, v = nan, theta = nan, omega = nan"),
    (math.inf, "CartPendulum0: step from t = 0.005 s failed (math domain error) with F = inf"),
])
def test_non_finite_input_discards_the_step_and_keeps_the_last_state(open_fmu, force, expected):
    fmu = open_fmu("CartPendulum")
    fmu.initialize(theta0=0.3)
    fmu.run(lambda t: {"F": 1.0}, 1e-3, 0.005, CART_OUTPUTS)
    before = fmu.get(CART_OUTPUTS)
    fmu.set(F=force)
    with pytest.raises(FMICallException, match=r"fmi2DoStep failed") as info:
        fmu.fmu.doStep(0.005, 1e-3)
    assert info.value.status == fmi2Discard
    assert list(fmu.get(CART_OUTPUTS)) == list(before)
    assert fmu.messages[-1] == (fmi2Error, expected)
    fmu.set(F=0.0)  # the instance is still usable
    fmu.fmu.doStep(0.005, 1e-3)
    assert np.all(np.isfinite(fmu.get(CART_OUTPUTS)))
