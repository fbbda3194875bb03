"""The Sensor FMU in systems: the same numbers as the in-process chain, SSP export, refusals, the noise verdicts.

System-level runs go through the public API (``import orchestrator as orc``) and the CLI.
"""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import orchestrator as orc
from controllers.cart_pendulum.params import cart_pendulum_law
from fmus.inprocess import simulate_closed_loop
from fmus.cart_pendulum.physics import CartPendulumParams, dynamics
from fmus.sensor import Sensor, SensorParams

ROUTES_RTOL = 1e-12  # FMU route vs in-process route: the same arithmetic, only round-off may differ
STOP = 2.0  # [s] of the route comparison
STATES = ("x", "v", "theta", "omega")
SIGMA = (1e-3, 1e-2, 1e-3, 1e-2)  # [m, m/s, rad, rad/s] as the *_sensor systems set it, seed 1
# The chain the route test runs: every stage on (the systems themselves switch on only the noise).
CHAIN = {"tau2": 0.01, "tau4": 0.01, "quantum3": 2 * np.pi / 4096, "delay_steps": 2}
ORCHESTRATE = shutil.which("orchestrate", path=str(Path(sys.executable).parent)) or "orchestrate"

# Verdicts of docs/paper-reproduction.md (g), on seed 1, 10 s at a 1 ms step:
NOISY_TV_RATIO = 3.0  # NSTSMC's total variation of F over the LQR's under the same noise, at least (measured 4.2)
FILTER_TV_CUT = 5.0  # a 10 ms low-pass on every channel cuts the NSTSMC's total variation by at least (measured 9.1)
NOISE_FREE_TV = 200.0  # [N] the NSTSMC's total variation without noise is below this (measured 160)
GAIN_TV_CUT = 1.8  # alpha_bar = beta_bar = 1 in place of 3 cuts it by at least (measured 2.2)
SMC_FILTER_TV_CUT = 10.0  # a 10 ms low-pass cuts the linear SMC's total variation by at least (measured 14)
TWISTING_FILTER_X_RATIO = 3.0  # ... and raises the twisting law's max |x| over the last 3 s by at least (measured 9.0)
ARMS = Path(__file__).parents[1] / "sweeps" / "arms"  # the baselines' sensor systems (paper-reproduction (g))
FILTER_10_MS = {f"sensor.tau{i}": 0.01 for i in range(1, 5)}


def chain_params(overrides):
    values = {"sigma": SIGMA, "quantum": (0.0,) * 4, "tau": (0.0,) * 4, "delay_steps": 0, "seed": 1}
    for key, value in overrides.items():
        if key[-1].isdigit():
            field, i = key[:-1], int(key[-1]) - 1
            values[field] = tuple(value if j == i else v for j, v in enumerate(values[field]))
        else:
            values[key] = value
    return SensorParams(**values)


@pytest.mark.parametrize("kind", ["nstsmc", "lqr"])
def test_fmu_route_matches_the_in_process_chain(kind):
    r = orc.simulate(f"cart_pendulum_{kind}_sensor", {f"sensor.{k}": v for k, v in CHAIN.items()},
                     stop_time=STOP, output_interval=1e-3)
    sensor, law = Sensor(chain_params(CHAIN)), cart_pendulum_law(kind)
    measured = []

    def control(t, state, h):
        measured.append(sensor.step(state, h))
        return law.step(t, measured[-1], h)

    run = simulate_closed_loop(control, lambda o: o.F, dynamics, CartPendulumParams(), (0.5, 0.0, 0.3, 0.0),
                               step_size=1e-3, n_steps=round(STOP / 1e-3), max_substep=1e-3)
    fmu_states = np.column_stack([r[f"plant.{n}"] for n in STATES])
    assert (np.abs(fmu_states - run.states) <= ROUTES_RTOL * (1.0 + np.abs(run.states))).all()
    np.testing.assert_allclose(r["controller.F"][1:], run.inputs, rtol=ROUTES_RTOL, atol=ROUTES_RTOL)
    # Row k + 1 holds what the sensor measured at t_k; before the first step its outputs are 0.
    fmu_measured = np.column_stack([r[f"sensor.y{i}"] for i in range(1, 5)])
    np.testing.assert_allclose(fmu_measured[1:], np.array(measured), rtol=ROUTES_RTOL, atol=ROUTES_RTOL)
    assert (fmu_measured[0] == 0.0).all()


def orchestrate(*args):
    return subprocess.run([ORCHESTRATE, *map(str, args)], capture_output=True, text=True, timeout=300)


def test_the_exported_ssp_reruns_to_the_same_numbers(tmp_path):
    archive = tmp_path / "sensor.ssp"
    done = orchestrate("export-ssp", "cart_pendulum_nstsmc_sensor", archive)
    assert done.returncode == 0, done.stderr
    runs = {"toml": ("cart_pendulum_nstsmc_sensor", []), "ssp": (archive, []),
            "no-x-noise": ("cart_pendulum_nstsmc_sensor", ["--set", "sensor.sigma1=0"])}
    for name, (source, more) in runs.items():
        done = orchestrate("run", source, "--stop-time", 1.0, "--set", "sensor.tau1=0.005", *more,
                           "--out", tmp_path / f"{name}.csv")
        assert done.returncode == 0, done.stderr
    frames = {name: pd.read_csv(tmp_path / f"{name}.csv") for name in runs}
    pd.testing.assert_frame_equal(frames["toml"], frames["ssp"], check_exact=True)
    # The archive carries the noise of the system (sigma, seed): without x's the run differs.
    assert not frames["ssp"]["plant.x"].equals(frames["no-x-noise"]["plant.x"])


@pytest.mark.parametrize("setting, message", [
    ("sensor.sigma2=-0.01", r"parameter sigma2: expected a value in [0, inf), received -0.01"),
    ("sensor.tau1=-0.002", r"parameter tau1: expected a value in [0, inf), received -0.002"),
    ("sensor.delay_steps=-1", r"parameter delay_steps: expected a value in [0, 2.14748e+09], received -1"),
])
def test_a_bad_sensor_parameter_is_refused_naming_it(setting, message):
    done = orchestrate("run", "cart_pendulum_nstsmc_sensor", "--stop-time", 0.01, "--set", setting)
    assert done.returncode == 1
    assert message in done.stderr + done.stdout


def total_variation(system, start_values=None):
    r = orc.simulate(system, start_values, ["controller.F"], output_interval=1e-3)
    return np.abs(np.diff(r["controller.F"])).sum()


def test_noise_makes_the_nstsmc_chatter_more_than_the_lqr_and_a_filter_or_gentler_reaching_gains_recover_it():
    noisy = total_variation("cart_pendulum_nstsmc_sensor")
    assert total_variation("cart_pendulum_nstsmc_sensor", {f"sensor.sigma{i}": 0.0 for i in range(1, 5)}) < NOISE_FREE_TV
    assert noisy > NOISY_TV_RATIO * total_variation("cart_pendulum_lqr_sensor")
    filtered = total_variation("cart_pendulum_nstsmc_sensor", {f"sensor.tau{i}": 0.01 for i in range(1, 5)})
    assert noisy > FILTER_TV_CUT * filtered
    gentler = total_variation("cart_pendulum_nstsmc_sensor", {"controller.alpha_bar": 1.0, "controller.beta_bar": 1.0})
    assert noisy > GAIN_TV_CUT * gentler


def test_under_noise_the_linear_smc_chatters_more_than_the_nstsmc_and_a_filter_costs_the_twisting_law_its_position():
    smc = str(ARMS / "cart_pendulum_smc_sensor.toml")
    noisy = total_variation(smc)
    assert noisy > total_variation("cart_pendulum_nstsmc_sensor")  # measured 17,800 N against 13,700 N
    assert noisy > SMC_FILTER_TV_CUT * total_variation(smc, FILTER_10_MS)

    def late_x(start_values):
        r = orc.simulate(str(ARMS / "cart_pendulum_twisting_sensor.toml"), start_values, ["plant.x"],
                         output_interval=1e-3)
        return np.abs(r["plant.x"][r.time >= 7.0]).max()

    assert late_x(FILTER_10_MS) > TWISTING_FILTER_X_RATIO * late_x({})  # measured 10.0 mm against 1.1 mm


def test_a_reset_instance_repeats_its_noise_bit_for_bit_and_another_seed_changes_it():
    system = orc.load_system("cart_pendulum_nstsmc_sensor").with_settings(stop_time=1.0, output_interval=1e-3)
    with orc.Simulator(system) as simulator:  # one set of instances, reset before every run (as a sweep's worker)
        first = simulator.run()
        other_seed = simulator.run({"sensor.seed": 2})
        again = simulator.run()
    for name in ("sensor.y1", "sensor.y4", "plant.x", "controller.F"):
        np.testing.assert_array_equal(first[name], again[name], err_msg=name)
    assert not np.array_equal(first["sensor.y1"], other_seed["sensor.y1"])
