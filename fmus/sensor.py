"""A measurement chain between plant and controller: noise, quantisation, a low-pass filter, a delay.

Each channel i turns the true signal u_i at the sample t_k into the measurement y_i:

    w   = q_i round((u_i + sigma_i n_k) / q_i)      Gaussian noise n_k ~ N(0, 1), then the quantiser
    z_k = a z_(k-1) + (1 - a) w_k,  a = exp(-h/tau_i)   first-order low-pass tau z' = w - z
    y_k = z_(k-d)                                   a delay of d whole samples

in the order a sensor, its converter and the digital side meet them. sigma_i = 0, q_i = 0,
tau_i = 0 and d = 0 switch the stage off, so the default chain passes u through unchanged.

- Noise: one numpy ``Generator`` (PCG64) from ``seed`` draws every channel at every sample,
  whether or not its sigma is 0, so a channel's noise sequence does not depend on another
  channel's settings; :meth:`Sensor.reset` starts the same sequence again.
- Quantiser: mid-tread (0 is a level), ``floor(x / q + 1/2) q``: the error is within q/2.
- Filter: the exact discretisation of tau z' = w - z over one step h with the new sample w_k
  held over it, so its step response at t = k h is 1 - exp(-t/tau) exactly. It starts at the
  first sample (z_0 = w_0): a constant signal passes without a start transient.
- Delay: y_k = z_(k-d); until d samples have gone by the sensor shows its first reading z_0.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from fmus.validation import NON_NEGATIVE, Interval, ParameterError, check

__all__ = ["SensorParams", "Sensor"]

_WHOLE = Interval(low=0.0, high=2.0**31 - 1, low_open=False, high_open=False)  # an FMI Integer, >= 0


@dataclass(frozen=True)
class SensorParams:
    """Parameters of a sensor with ``len(sigma)`` channels; every tuple has one entry per channel.

    Channel ``i`` (1-based) is named ``sigma<i>``, ``quantum<i>``, ``tau<i>`` in messages, as the
    Sensor FMU's parameters.

    Raises:
        ParameterError: (a ValueError) naming the first parameter outside its range.
        ValueError: tuples of different lengths, or none.
    """

    sigma: tuple[float, ...] = (0.0,)  # noise standard deviation per channel [unit of the channel], >= 0
    quantum: tuple[float, ...] = (0.0,)  # quantisation step per channel [unit of the channel], >= 0; 0: none
    tau: tuple[float, ...] = (0.0,)  # low-pass time constant per channel [s], >= 0; 0: no filter
    delay_steps: int = 0  # delay of every channel [whole samples], >= 0
    seed: int = 0  # seed of the noise generator (numpy PCG64) [-], >= 0

    def __post_init__(self) -> None:
        lengths = {len(self.sigma), len(self.quantum), len(self.tau)}
        if len(lengths) != 1 or 0 in lengths:
            raise ValueError(f"sensor channels: expected sigma, quantum and tau of one length >= 1, received "
                             f"{len(self.sigma)}, {len(self.quantum)} and {len(self.tau)} values")
        for field in ("sigma", "quantum", "tau"):
            for i, value in enumerate(getattr(self, field), start=1):
                check(f"{field}{i}", value, NON_NEGATIVE)
        for field in ("delay_steps", "seed"):
            value = getattr(self, field)
            if not isinstance(value, int) or isinstance(value, bool):
                raise ParameterError(field, value, _WHOLE)
            check(field, value, _WHOLE)

    @property
    def channels(self) -> int:
        """Number of channels."""
        return len(self.sigma)


class Sensor:
    """The measurement chain of :class:`SensorParams` (module docstring), one call per sample.

    Args:
        params: the sensor's parameters.
    """

    def __init__(self, params: SensorParams) -> None:
        self.params = params
        self._noisy = any(params.sigma)
        self.reset()

    def reset(self) -> None:
        """Back to before the first sample: the same noise sequence, empty filter and delay line."""
        self._rng = np.random.default_rng(self.params.seed)
        self._filtered: list[float] | None = None
        self._pipeline: deque[tuple[float, ...]] = deque(maxlen=self.params.delay_steps + 1)

    def step(self, u: Sequence[float], h: float) -> tuple[float, ...]:
        """The measurement of the true values ``u`` at this sample, ``h`` [s] after the previous one.

        Args:
            u: the true signal of every channel.
            h: the sample step [s], > 0 (it sets the filter's coefficient).

        Returns:
            The measurement of every channel, as the controller is to see it now.
        """
        params = self.params
        if len(u) != params.channels:
            raise ValueError(f"sensor input: expected {params.channels} channel values, received {len(u)}")
        # Drawn even when no sigma is set: the sequence stays the same whichever channels are noisy.
        noise = self._rng.standard_normal(params.channels)
        values = [float(v) for v in u]
        if self._noisy:
            values = [v + s * n for v, s, n in zip(values, params.sigma, noise)]
        values = [math.floor(v / q + 0.5) * q if q > 0.0 else v for v, q in zip(values, params.quantum)]
        if self._filtered is None:
            self._filtered = values
        else:
            for i, (z, w, tau) in enumerate(zip(self._filtered, values, params.tau)):
                a = math.exp(-h / tau) if tau > 0.0 else 0.0
                self._filtered[i] = a * z + (1.0 - a) * w
        self._pipeline.append(tuple(self._filtered))
        return self._pipeline[0]
