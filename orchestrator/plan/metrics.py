"""Scores of one run's recorded signals: tracking metrics of an error, effort metrics of an input.

All metrics are computed on the recorded output grid (``output_interval``); integrals use the
trapezoidal rule, times are measured from the first recorded time t0. With e = y - target:

- ``settling_time``: the first grid time t_i - t0 from which |e| <= band at every later
  sample; 0 if |e| never leaves the band, NaN if the last sample is outside it.
- ``overshoot``: the largest excursion past the target, on the side opposite to the initial
  error: max(0, max(-sign(e_0) e)); when e_0 = 0 every departure counts: max |e|.
- ``iae`` = int |e| dt, ``ise`` = int e^2 dt, ``itae`` = int (t - t0) |e| dt.
- ``final_error``: e at the last sample (signed).

For an effort signal u: ``energy`` = int u^2 dt, ``peak`` = max |u|, ``total_variation`` =
sum |u_(k+1) - u_k| (chattering; record at the step size to see all of it).

A target may be another recorded signal (a reference output), compared sample by sample:
e_i = y(t_i) - target(t_i). That is a comparison at the same instant because a recorded row
holds every component's outputs at the same communication point t_i, read right after its
step to t_i (orchestrator.engine.simulator); so a reference output must be the reference at that point,
as FMI defines an output after doStep(t, h): the project's controller FMUs output r(t_k + h)
after doStep(t_k, h) (fmus/quadcopter/controller.py). Nothing here shifts a signal by a
"coupling delay": how far a signal computed from a sample lags depends on the FMU that
computes it, which the model description does not say, not on the coupling alone.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy import trapezoid

from ..errors import ConfigError

__all__ = ["TRACKING", "EFFORT", "DEFINITIONS", "MetricSpec", "tracking_metrics", "effort_metrics", "metric_columns",
           "metric_unit", "score"]

TRACKING = ("settling_time", "overshoot", "iae", "ise", "itae", "final_error")
EFFORT = ("energy", "peak", "total_variation")

DEFINITIONS = {
    "settling_time": "first time t - t0 from which |e| <= band at every later sample; 0 if |e| never leaves the "
                     "band, NaN if the last sample is outside it (or, with hold, if it is inside for less than "
                     "hold before the run ends)",
    "overshoot": "largest excursion past the target, on the side opposite to the initial error (when e(t0) = 0: "
                 "max |e|)",
    "iae": "integral of |e| dt",
    "ise": "integral of e^2 dt",
    "itae": "integral of (t - t0) |e| dt",
    "final_error": "e at the last sample (signed)",
    "energy": "integral of u^2 dt",
    "peak": "max |u|",
    "total_variation": "sum of |u(k+1) - u(k)| over the recorded samples (chattering)",
}
"""Each metric's definition as the report shows it (e = signal - target, u = the effort signal)."""

# Each metric's unit as (power of the signal's unit, power of the second).
_DIMENSIONS = {"settling_time": (0, 1), "overshoot": (1, 0), "iae": (1, 1), "ise": (2, 1), "itae": (1, 2),
               "final_error": (1, 0), "energy": (2, 1), "peak": (1, 0), "total_variation": (1, 0)}
_SUPERSCRIPTS = {1: "", 2: "\u00b2"}


def metric_unit(metric: str, unit: str | None) -> str | None:
    """The unit of ``metric`` of a signal in ``unit`` (None: the signal's unit is unknown).

    >>> metric_unit("ise", "rad"), metric_unit("itae", "m/s"), metric_unit("iae", "1")
    ('rad\u00b2\u00b7s', '(m/s)\u00b7s\u00b2', 's')
    """
    power, seconds = _DIMENSIONS[metric]
    if power and unit is None:
        return None
    parts = []
    if power and unit not in ("", "1"):
        base = f"({unit})" if re.search(r"[/*\u00b7 ^]", unit) else unit
        parts.append(base + _SUPERSCRIPTS[power])
    if seconds:
        parts.append("s" + _SUPERSCRIPTS[seconds])
    return "\u00b7".join(parts) or "1"


@dataclass(frozen=True)
class MetricSpec:
    """Which metrics to compute for one recorded signal.

    Attributes:
        signal: the signal, ``instance.variable``.
        target: the value the signal should reach (tracking metrics): a number, or the
            ``instance.variable`` of a recorded reference signal.
        band: half-width of the settling band around ``target``, > 0; giving it asks for the
            tracking metrics.
        effort: True asks for the effort metrics.
        hold: how long [s] the signal must stay in the band before the run ends for a settling
            time (else NaN), >= 0; with 0, entering the band at the last sample counts.
    """

    signal: str
    target: float | str = 0.0
    band: float | None = None
    effort: bool = False
    hold: float = 0.0

    def __post_init__(self) -> None:
        if self.band is not None and not self.band > 0:
            raise ConfigError(f"band: expected a number > 0, received {self.band!r}")
        if not (self.hold >= 0 and np.isfinite(self.hold)):
            raise ConfigError(f"hold: expected a finite number of seconds >= 0, received {self.hold!r}")
        if self.hold and self.band is None:
            raise ConfigError("hold: expected band = <half-width> beside it (hold qualifies the settling time), "
                              "received no band")
        if self.band is None and not self.effort:
            raise ConfigError("expected band = <half-width> (tracking metrics) and/or effort = true (effort "
                              "metrics), received neither")

    @property
    def names(self) -> tuple[str, ...]:
        """The metric names this spec produces."""
        return (TRACKING if self.band is not None else ()) + (EFFORT if self.effort else ())


def tracking_metrics(time: np.ndarray, signal: np.ndarray, target: float | np.ndarray,
                     band: float, hold: float = 0.0) -> dict[str, float]:
    """Tracking metrics of ``signal`` against ``target`` (see the module docstring).

    Args:
        time: the recorded times (strictly increasing).
        signal: the recorded values, aligned with ``time``.
        target: the reference: a value, or values aligned with ``time``.
        band: half-width of the settling band, > 0.
        hold: the least time [s] inside the band at the end of the run for a settling time.
    """
    t = np.asarray(time, dtype=np.float64)
    e = np.asarray(signal, dtype=np.float64) - target
    if not len(e):
        return dict.fromkeys(TRACKING, float("nan"))
    magnitude = np.abs(e)
    outside = np.flatnonzero(magnitude > band)
    if not len(outside):
        settling = 0.0
    elif outside[-1] == len(e) - 1:
        settling = float("nan")
    else:
        settling = float(t[outside[-1] + 1] - t[0])
    # Inside for less than hold at the end: not shown to have settled. The slack is round-off
    # of the time grid, so that a hold of a whole number of steps is met by as many steps.
    if t[-1] - t[0] - settling < hold * (1.0 - 1e-9):
        settling = float("nan")
    side = np.sign(e[0])
    overshoot = float(np.max(magnitude) if side == 0 else max(0.0, float(np.max(-side * e))))
    return {
        "settling_time": settling,
        "overshoot": overshoot,
        "iae": float(trapezoid(magnitude, t)),
        "ise": float(trapezoid(e * e, t)),
        "itae": float(trapezoid((t - t[0]) * magnitude, t)),
        "final_error": float(e[-1]),
    }


def effort_metrics(time: np.ndarray, signal: np.ndarray) -> dict[str, float]:
    """Effort metrics of an input ``signal`` (see the module docstring)."""
    u = np.asarray(signal, dtype=np.float64)
    if not len(u):
        return dict.fromkeys(EFFORT, float("nan"))
    return {
        "energy": float(trapezoid(u * u, np.asarray(time, dtype=np.float64))),
        "peak": float(np.max(np.abs(u))),
        "total_variation": float(np.sum(np.abs(np.diff(u)))),
    }


def metric_columns(specs: Sequence[MetricSpec]) -> list[str]:
    """The summary column names ``<instance.variable>.<metric>``, in spec order."""
    return [f"{spec.signal}.{name}" for spec in specs for name in spec.names]


def score(time: np.ndarray, signals: Mapping[str, np.ndarray], specs: Sequence[MetricSpec]) -> dict[str, float]:
    """Every metric of ``specs`` for one run, by column name."""
    columns: dict[str, float] = {}
    for spec in specs:
        values: dict[str, float] = {}
        if spec.band is not None:
            target = signals[spec.target] if isinstance(spec.target, str) else spec.target
            values |= tracking_metrics(time, signals[spec.signal], target, spec.band, spec.hold)
        if spec.effort:
            values |= effort_metrics(time, signals[spec.signal])
        columns |= {f"{spec.signal}.{name}": value for name, value in values.items()}
    return columns
