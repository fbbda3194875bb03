"""RBF neural-network estimator of a drift f(x) and an input gain g(x) (eqs (29)-(39)).

The network corrects a nominal model instead of replacing it, the way practitioners use
(29): f_hat = f_nom + W_F^T h(x), g_hat = g_nom + W_G^T h(x). From zero weights this starts
at the nominal model, where (29) alone would start at g_hat = 0, a singular law.

Robustness, on top of the gradient law (39):
- sigma-modification (leakage -sigma*W), so weights do not drift under bounded noise;
- projection onto the ball |W| <= w_max after every step (bounded weights);
- g_hat clipped to [g_low, g_high] * g_nom: it keeps the sign of g_nom and stays away
  from zero, so dividing by it is always safe.

The network is small (3 to 25 nodes here) and runs at every control step, so it computes
with Python floats and lists: a numpy call costs about a microsecond whatever the size,
more than the arithmetic on 25 floats. The centres lie on a grid, so each Gaussian is a
product of one factor per input, one exp per node of each axis (10 for 25 nodes on 2 inputs).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from operator import mul

import numpy as np

from .interval import AT_LEAST_ONE, NON_NEGATIVE, POSITIVE, Interval, check_value

__all__ = ["RBF_NODES", "G_LOW", "RBF_SPAN", "RBF_RANGES", "RBFSettings", "RBFEstimator"]


RBF_NODES = Interval(1.0, 16.0, low_open=False, high_open=False)
"""``nodes`` per input: the native twins hold the weights in fixed storage (no allocation in doStep;
fmus/native/runtime/ns_runtime.h NS_RBF_MAX_NODES), 256 centres on two inputs."""
G_LOW = Interval(0.0, 1.0, high_open=False)
"""``g_low``, (0, 1]."""
RBF_SPAN = POSITIVE
"""Each of ``spans``."""
RBF_RANGES = {"nodes": RBF_NODES, "width": POSITIVE, "gamma_f": NON_NEGATIVE, "gamma_g": NON_NEGATIVE,
              "sigma": NON_NEGATIVE, "w_max": POSITIVE, "g_low": G_LOW, "g_high": AT_LEAST_ONE}
"""The valid range of each field of :class:`RBFSettings` after ``spans`` (each :data:`RBF_SPAN`), the
FMU parameter ``rbf_<field>``: the one declaration, which the parameter tables
(``controllers.parameters.rbf_parameters``) and the settings' own check read."""


@dataclass(frozen=True)
class RBFSettings:
    """Network layout and adaptation rates.

    Attributes:
        spans: half-range of each network input; centres lie on a grid over
            [-span, span] per input, and inputs are divided by their span before the
            Gaussian (30), so one width serves inputs of different units.
        nodes: grid points per input (nodes**len(spans) hidden nodes in all), in [1, 16].
        width: Gaussian width b_j of (30), in span units [-], > 0.
        gamma_f: adaptation rate of W_F (Upsilon_1 of (39)), >= 0.
        gamma_g: adaptation rate of W_G (Upsilon_2 of (39)), >= 0.
        sigma: leakage of the sigma-modification [1/s], >= 0.
        w_max: bound on |W_F| and on |W_G|, > 0.
        g_low: lower bound of g_hat / g_nom [-], in (0, 1].
        g_high: upper bound of g_hat / g_nom [-], >= 1.

    Built directly, it checks each field against :data:`RBF_RANGES` (a span against
    :data:`RBF_SPAN`); ``controllers.parameters.rbf_settings`` builds it from an FMU's values,
    which ``resolve`` checked against the same rows, with :func:`~controllers.interval.trusted`.
    """

    spans: tuple[float, ...]
    nodes: int = 5
    width: float = 0.5
    gamma_f: float = 5.0
    gamma_g: float = 0.5
    sigma: float = 0.01
    w_max: float = 50.0
    g_low: float = 0.5
    g_high: float = 2.0

    def __post_init__(self) -> None:
        for i, span in enumerate(self.spans):
            check_value(f"rbf span {i}", span, RBF_SPAN)
        for field, valid in RBF_RANGES.items():
            check_value(f"rbf_{field}", getattr(self, field), valid)

    @property
    def axis(self) -> tuple[float, ...]:
        """The centres' coordinates along each input, in span units: ``nodes`` points on [-1, 1]."""
        return tuple(np.linspace(-1.0, 1.0, self.nodes).tolist()) if self.nodes > 1 else (0.0,)

    @property
    def centers(self) -> np.ndarray:
        """Grid of centres in span units, shape (nodes**inputs, inputs); the last input varies fastest."""
        return np.array(list(itertools.product(self.axis, repeat=len(self.spans))))


class RBFEstimator:
    """Adaptive estimates f_hat, g_hat around a nominal model; weights start at zero.

    Attributes:
        w_f: weights of the drift correction, one per centre (in the order of
            :attr:`RBFSettings.centers`).
        w_g: weights of the gain correction.
    """

    def __init__(self, settings: RBFSettings) -> None:
        self.settings = settings
        self._axis = settings.axis
        self._scale = tuple(1.0 / span for span in settings.spans)
        self._minus_inv_two_b2 = -1.0 / (2.0 * settings.width**2)
        size = len(self._axis) ** len(settings.spans)
        self.w_f = [0.0] * size
        self.w_g = [0.0] * size

    def features(self, x: tuple[float, ...]) -> list[float]:
        """Hidden layer h(x) of (30), one value per centre."""
        k, exp = self._minus_inv_two_b2, math.exp
        h = [1.0]
        for value, scale in zip(x, self._scale):  # exp(-|d|^2/2b^2) = product over the inputs
            z = value * scale
            factors = [exp(k * (z - a) * (z - a)) for a in self._axis]
            h = [p * q for p in h for q in factors]
        return h

    def estimate(self, h: list[float], f_nom: float, g_nom: float) -> tuple[float, float]:
        """f_hat and g_hat of (29) as corrections of the nominal f_nom, g_nom."""
        s = self.settings
        f_hat = f_nom + sum(map(mul, self.w_f, h))
        g_hat = g_nom + sum(map(mul, self.w_g, h))
        lo, hi = sorted((s.g_low * g_nom, s.g_high * g_nom))
        return f_hat, min(max(g_hat, lo), hi)

    def update(self, h: list[float], sliding: float, gain: float, u: float, dt: float) -> None:
        """One explicit Euler step of the weight law (39), with leakage and projection.

        Args:
            h: hidden layer at the sample, from :meth:`features`.
            sliding: the outermost sliding variable at the sample.
            gain: the coefficient through which z'' enters that variable's derivative
                (d Fbar_i / d z_n2 in (39)).
            u: the control input applied over the step.
            dt: the step [s].
        """
        s = self.settings
        common = dt * sliding * gain
        rate_f, rate_g, leak = s.gamma_f * common, s.gamma_g * common * u, dt * s.sigma
        self.w_f = self._project([w + (rate_f * hj - leak * w) for w, hj in zip(self.w_f, h)])
        self.w_g = self._project([w + (rate_g * hj - leak * w) for w, hj in zip(self.w_g, h)])

    def _project(self, w: list[float]) -> list[float]:
        """``w`` scaled back onto the ball |w| <= w_max if it left it."""
        w_max = self.settings.w_max
        norm = math.sqrt(sum(map(mul, w, w)))
        return [v * (w_max / norm) for v in w] if norm > w_max else w
