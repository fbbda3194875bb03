"""The RBF estimator (29)-(39) and its robustness modifications."""

import math

import numpy as np
import pytest

from controllers import GainError, RBFEstimator, RBFSettings

SETTINGS = RBFSettings(spans=(0.5, 2.0), nodes=5, width=0.5, gamma_f=20.0, gamma_g=2.0, sigma=0.0, w_max=100.0)


def test_features_are_gaussians_on_a_grid():
    est = RBFEstimator(SETTINGS)
    assert est.settings.centers.shape == (25, 2)
    h = est.features((0.5, -2.0))  # a corner centre: (1, -1) in span units
    j = int(np.argmax(h))
    assert h[j] == pytest.approx(1.0)
    assert tuple(SETTINGS.centers[j]) == (1.0, -1.0)
    # next centre along theta is 0.5 span units away: exp(-0.25 / (2 * 0.25))
    assert sorted(h)[-2] == pytest.approx(math.exp(-0.5))


def test_zero_weights_give_the_nominal_model():
    est = RBFEstimator(SETTINGS)
    assert est.estimate(est.features((0.1, 0.2)), 3.0, -0.8) == (3.0, -0.8)


def test_adaptation_learns_a_constant_drift_error():
    # Sliding variable dynamics s' = (f_true - f_hat); law (39) with gain 1 drives f_hat -> f_true.
    est = RBFEstimator(SETTINGS)
    x, f_true, s, dt = (0.0, 0.0), 2.0, 0.0, 1e-3
    for _ in range(20000):
        h = est.features(x)
        f_hat, _ = est.estimate(h, 0.0, -1.0)
        s += dt * ((f_true - f_hat) - 5.0 * s)
        est.update(h, s, 1.0, 0.0, dt)
    assert est.estimate(est.features(x), 0.0, -1.0)[0] == pytest.approx(f_true, rel=1e-3)


def test_g_hat_keeps_its_sign_and_weights_stay_bounded():
    settings = RBFSettings(spans=(1.0,), nodes=3, gamma_g=1e3, gamma_f=1e3, sigma=0.0, w_max=2.0, g_low=0.5, g_high=2.0)
    est = RBFEstimator(settings)
    h = est.features((0.0,))
    for _ in range(1000):
        est.update(h, 10.0, 1.0, 5.0, 1e-2)  # pushes g_hat far positive
    assert np.linalg.norm(est.w_f) == pytest.approx(2.0) and np.linalg.norm(est.w_g) == pytest.approx(2.0)
    f_hat, g_hat = est.estimate(h, 0.0, -1.0)
    assert g_hat == -0.5  # clipped at g_low * g_nom, never crosses zero


def test_sigma_modification_leaks_weights_to_zero():
    est = RBFEstimator(RBFSettings(spans=(1.0,), nodes=1, sigma=2.0))
    est.w_f = [1.0] * len(est.w_f)
    for _ in range(1000):
        est.update(est.features((0.0,)), 0.0, 1.0, 0.0, 1e-3)
    assert est.w_f[0] == pytest.approx(math.exp(-2.0), rel=1e-2)


def test_bad_settings_are_refused():
    with pytest.raises(GainError, match="rbf_width must be > 0, received 0.0"):
        RBFSettings(spans=(1.0,), width=0.0)
    with pytest.raises(GainError, match=r"rbf_g_low must be in \(0, 1\]"):
        RBFSettings(spans=(1.0,), g_low=0.0)
