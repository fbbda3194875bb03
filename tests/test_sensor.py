"""The sensor model (fmus/sensor.py) without FMI: noise statistics, quantiser, delay, filter, seeds, refusals."""

import math

import numpy as np
import pytest

from fmus.sensor import Sensor, SensorParams

H = 1e-3  # [s] sample step
N = 40_000  # samples for the noise statistics
SIGMA = (1e-3, 1e-2, 1e-3, 1e-2)  # [m, m/s, rad, rad/s] the noise study's sigma (docs/paper-reproduction.md (g))
# The sample mean of N normals has standard deviation sigma/sqrt(N), the sample standard
# deviation about sigma/sqrt(2N): both must lie within this many of those.
STAT_SIGMAS = 4.0
CORRELATION_MAX = 4.0 / math.sqrt(N)  # |sample correlation| between two independent channels
FILTER_ATOL = 1e-12  # step response vs 1 - exp(-t/tau): exact discretisation, round-off only


def run(sensor, inputs, h=H):
    return np.array([sensor.step(u, h) for u in inputs])


def four(**values):
    """Parameters of a 4-channel sensor; each keyword is a 4-tuple or a scalar for all channels."""
    def of(name):
        value = values.pop(name, 0.0)
        return tuple(value) if isinstance(value, tuple) else (value,) * 4
    fields = {name: of(name) for name in ("sigma", "quantum", "tau")}
    return SensorParams(**fields, **values)


def test_the_default_chain_passes_the_signal_through_unchanged():
    u = np.random.default_rng(5).normal(size=(200, 4))
    np.testing.assert_array_equal(run(Sensor(four()), u), u)


def test_noise_has_the_set_mean_and_standard_deviation_per_channel():
    truth = np.array([0.5, -1.0, 0.3, 2.0])
    y = run(Sensor(four(sigma=SIGMA, seed=7)), np.tile(truth, (N, 1)))
    noise = y - truth
    sigma = np.array(SIGMA)
    assert (np.abs(noise.mean(axis=0)) <= STAT_SIGMAS * sigma / math.sqrt(N)).all(), noise.mean(axis=0)
    assert (np.abs(noise.std(axis=0) / sigma - 1.0) <= STAT_SIGMAS / math.sqrt(2 * N)).all(), noise.std(axis=0)
    correlation = np.corrcoef(noise.T)[np.triu_indices(4, 1)]
    assert (np.abs(correlation) <= CORRELATION_MAX).all(), correlation
    assert (np.abs(np.corrcoef(noise[1:, 0], noise[:-1, 0])[0, 1]) <= CORRELATION_MAX)  # white: no lag-1 memory


def test_a_channel_without_sigma_is_exact_and_the_others_noise_does_not_depend_on_it():
    u = np.tile([0.1, 0.2, 0.3, 0.4], (500, 1))
    all_noisy = run(Sensor(four(sigma=SIGMA, seed=3)), u)
    one_quiet = run(Sensor(four(sigma=(SIGMA[0], 0.0, SIGMA[2], SIGMA[3]), seed=3)), u)
    np.testing.assert_array_equal(one_quiet[:, 1], u[:, 1])
    np.testing.assert_array_equal(one_quiet[:, [0, 2, 3]], all_noisy[:, [0, 2, 3]])


def test_quantiser_rounds_to_the_nearest_level_of_its_step():
    q = (1e-3, 0.01, 2 * math.pi / 4096, 0.05)  # e.g. a 12-bit encoder on theta
    u = np.linspace(-0.1, 0.1, 4001)[:, None] * np.array([1.0, 3.0, 0.5, 7.0])
    y = run(Sensor(four(quantum=q)), u)
    levels = y / np.array(q)
    np.testing.assert_allclose(levels, np.round(levels), rtol=0, atol=1e-9)  # on the grid of multiples of q
    assert (np.abs(y - u) <= np.array(q) / 2 * (1 + 1e-9)).all()  # the nearest level
    assert set(np.unique(np.round(np.diff(levels, axis=0)))) <= {0.0, 1.0}  # a ramp climbs one level at a time
    assert Sensor(four(quantum=1.0)).step((0.5, -0.5, 1.49, -1.51), H) == (1.0, 0.0, 1.0, -2.0)  # mid-tread


@pytest.mark.parametrize("d", [1, 3, 25])
def test_delay_is_exactly_whole_samples_and_holds_the_first_reading_until_then(d):
    u = np.random.default_rng(11).normal(size=(300, 4))
    params = dict(sigma=SIGMA, quantum=1e-4, tau=0.01, seed=2)
    undelayed = run(Sensor(four(**params)), u)
    delayed = run(Sensor(four(**params, delay_steps=d)), u)
    np.testing.assert_array_equal(delayed[d:], undelayed[:-d])
    np.testing.assert_array_equal(delayed[:d], np.tile(undelayed[0], (d, 1)))


@pytest.mark.parametrize("tau", [2e-3, 0.02, 0.5])
def test_filter_step_response_is_one_minus_exp_of_minus_t_over_tau(tau):
    steps = int(5 * tau / H)
    u = np.ones((steps + 1, 4))
    u[0] = 0.0  # the filter starts at its first sample (0), the unit step arrives at t = 0 + h
    y = run(Sensor(four(tau=(tau, tau, 0.0, tau))), u)
    t = H * np.arange(steps + 1)
    np.testing.assert_allclose(y[:, 0], 1.0 - np.exp(-t / tau), rtol=0, atol=FILTER_ATOL)
    np.testing.assert_array_equal(y[:, 2], u[:, 2])  # tau = 0: no filter
    assert y[-1, 0] == pytest.approx(1.0 - math.exp(-5.0), abs=FILTER_ATOL)


def test_filter_starts_at_its_first_sample_so_a_constant_passes_unchanged():
    u = np.tile([0.5, 0.0, 0.3, -2.0], (100, 1))
    np.testing.assert_allclose(run(Sensor(four(tau=0.05)), u), u, rtol=1e-15, atol=0)


def test_same_seed_gives_the_same_measurements_bit_for_bit_and_reset_starts_again():
    u = np.random.default_rng(1).normal(size=(2000, 4))
    params = four(sigma=SIGMA, quantum=1e-4, tau=0.01, delay_steps=2, seed=42)
    first, second = Sensor(params), Sensor(params)
    a = run(first, u)
    np.testing.assert_array_equal(a, run(second, u))
    first.reset()
    np.testing.assert_array_equal(a, run(first, u))
    other = run(Sensor(four(sigma=SIGMA, quantum=1e-4, tau=0.01, delay_steps=2, seed=43)), u)
    assert not np.array_equal(a, other)


@pytest.mark.parametrize("values, message", [
    (dict(sigma=(1e-3, -0.01, 0.0, 0.0)), r"sigma2 must be >= 0, received -0\.01"),
    (dict(sigma=(math.nan, 0.0, 0.0, 0.0)), r"sigma1 must be >= 0, received nan"),
    (dict(quantum=(0.0, 0.0, -1e-3, 0.0)), r"quantum3 must be >= 0, received -0\.001"),
    (dict(tau=(0.0, 0.0, 0.0, math.inf)), r"tau4 must be >= 0, received inf"),
    (dict(delay_steps=-1), r"delay_steps must be in \[0, 2\.14748e\+09\], received -1"),
    (dict(delay_steps=1.5), r"delay_steps must be in \[0, 2\.14748e\+09\], received 1\.5"),
    (dict(seed=-3), r"seed must be in \[0, 2\.14748e\+09\], received -3"),
])
def test_bad_parameters_are_refused_naming_the_parameter_and_its_range(values, message):
    with pytest.raises(ValueError, match=message):
        four(**values)


def test_channels_of_different_lengths_are_refused():
    with pytest.raises(ValueError, match=r"expected sigma, quantum and tau of one length >= 1, received 2, 1 and 1"):
        SensorParams(sigma=(0.0, 0.0))
    with pytest.raises(ValueError, match=r"sensor input: expected 4 channel values, received 3"):
        Sensor(four()).step((0.0, 0.0, 0.0), H)
