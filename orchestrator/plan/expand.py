"""Sweep expansion: axes and a mode -> the ordered list of run points.

Modes:

- ``grid``: the Cartesian product of the axes, in file order, the last axis varying fastest.
- ``zip``: the i-th value of every axis together; all axes must have the same length.
- ``random``: ``samples`` independent uniform draws (numpy PCG64 seeded with ``seed``).
- ``lhs``: a Latin hypercube of ``samples`` points (``scipy.stats.qmc.LatinHypercube``).
- ``sobol``: the first ``samples`` points of a scrambled Sobol sequence
  (``scipy.stats.qmc.Sobol``); ``samples`` must be a power of 2, which keeps its balance.

In the sampled modes, ``paired = [keys]`` names ``values`` axes that are not sampled: every
draw of the other axes is run with each combination of their values (common random numbers),
so the arms of a comparison (controllers, an estimator on and off) see the same plants and the
comparison is paired. Runs are draw-major: the combinations of draw 0, then of draw 1, ...;
``samples`` counts draws, so the sweep has ``samples`` times the combinations runs.

Grid and zip axes list their values (``values``, ``linspace``, ``geomspace``); random, lhs and
sobol axes are distributions, each mapped from the unit sample by its inverse CDF
(``uniform``, ``loguniform``, or ``values``: a uniform choice among the listed values).
Everything is a pure function of the settings, so the same file and seed give the same runs.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError, unknown_name

__all__ = ["MODES", "GRID_KINDS", "SAMPLED_KINDS", "MAX_RUNS", "Value", "Axis", "SweepSettings", "expand"]

Value = float | int | bool | str
MODES = ("grid", "zip", "random", "lhs", "sobol")
GRID_KINDS = ("values", "linspace", "geomspace")
SAMPLED_KINDS = ("values", "uniform", "loguniform")
MAX_RUNS = 1_000_000  # far beyond any study here; stops a typo from expanding into billions of runs
_SAMPLED_MODES = ("random", "lhs", "sobol")
_FORMS = {
    "values": "a non-empty list of numbers, booleans or strings",
    "linspace": "[start, stop, count] (count >= 1 evenly spaced values)",
    "geomspace": "[start, stop, count] (start and stop non-zero, of one sign; count >= 1)",
    "uniform": "[low, high] with low < high",
    "loguniform": "[low, high] with 0 < low < high",
}


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _finite(value: object, what: str) -> float:
    if not _is_number(value) or not math.isfinite(value):
        raise ConfigError(f"{what}: expected a finite number, received {value!r}")
    return float(value)


def _count(value: object, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(f"{what}: expected an integer >= 1, received {value!r}")
    return value


@dataclass(frozen=True)
class Axis:
    """One swept key and how its values are made.

    Attributes:
        key: what is swept, ``instance.variable`` or ``system``.
        kind: one of :data:`GRID_KINDS` or :data:`SAMPLED_KINDS`.
        spec: the kind's list as written in the file (see the module docstring).
    """

    key: str
    kind: str
    spec: tuple[Any, ...]

    def __post_init__(self) -> None:
        if self.kind not in _FORMS:
            raise unknown_name("axis kind", str(self.kind), _FORMS)
        spec = tuple(self.spec)
        object.__setattr__(self, "spec", spec)
        form = f"{self.kind} = {_FORMS[self.kind]}"
        if self.kind == "values":
            if not spec:
                raise ConfigError(f"{form}: received an empty list")
            for value in spec:
                if not isinstance(value, bool | int | float | str):
                    raise ConfigError(f"{form}: received {value!r} ({type(value).__name__})")
                if isinstance(value, float) and not math.isfinite(value):
                    raise ConfigError(f"{form}: expected finite numbers, received {value!r}")
            kinds = {"string" if isinstance(v, str) else "boolean" if isinstance(v, bool) else "number" for v in spec}
            if len(kinds) > 1:
                raise ConfigError(f"{form}: expected values of one type, received a mix of {', '.join(sorted(kinds))}")
            return
        if len(spec) != (3 if self.kind in ("linspace", "geomspace") else 2):
            raise ConfigError(f"{form}: received {list(spec)!r}")
        ends = [_finite(v, form) for v in spec[:2]]
        if self.kind in ("linspace", "geomspace"):
            _count(spec[2], f"{form}: count")
            if self.kind == "geomspace" and (ends[0] * ends[1] <= 0):
                raise ConfigError(f"{form}: received {list(spec)!r}")
        elif not ends[0] < ends[1] or (self.kind == "loguniform" and ends[0] <= 0):
            raise ConfigError(f"{form}: received {list(spec)!r}")

    @property
    def length(self) -> int | None:
        """Number of grid values (None for a distribution)."""
        if self.kind == "values":
            return len(self.spec)
        return self.spec[2] if self.kind in ("linspace", "geomspace") else None

    def grid_values(self) -> list[Value]:
        """The listed values (``values``, ``linspace``, ``geomspace``)."""
        if self.kind == "values":
            return list(self.spec)
        start, stop, count = self.spec
        space = np.linspace if self.kind == "linspace" else np.geomspace
        return space(float(start), float(stop), count).tolist()

    def from_unit(self, u: np.ndarray) -> list[Value]:
        """Map unit samples in [0, 1) to this axis's values by the inverse CDF."""
        if self.kind == "values":
            index = np.minimum((u * len(self.spec)).astype(np.intp), len(self.spec) - 1)
            return [self.spec[i] for i in index]
        from scipy import stats  # imported when needed: it costs about a second

        low, high = (float(v) for v in self.spec)
        law = stats.uniform(loc=low, scale=high - low) if self.kind == "uniform" else stats.loguniform(low, high)
        return law.ppf(u).tolist()


@dataclass(frozen=True)
class SweepSettings:
    """The ``[sweep]`` table: a mode, its axes, and for the sampled modes a count and a seed.

    Attributes:
        mode: one of :data:`MODES`.
        axes: the swept keys, in file order.
        samples: number of runs of ``random``, ``lhs`` and ``sobol`` (required there, refused
            elsewhere).
        seed: seed of ``random``, ``lhs`` and ``sobol`` (default 0; refused elsewhere).
        paired: keys of ``values`` axes crossed with every draw instead of sampled (sampled
            modes only; see the module docstring).
    """

    mode: str = "grid"
    axes: tuple[Axis, ...] = ()
    samples: int | None = None
    seed: int | None = None
    paired: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise unknown_name("mode", str(self.mode), MODES)
        axes = tuple(self.axes)
        object.__setattr__(self, "axes", axes)
        keys = [a.key for a in axes]
        for key in keys:
            if keys.count(key) > 1:
                raise ConfigError(f"axis {key!r} is given twice; expected each key once")
        sampled = self.mode in _SAMPLED_MODES
        allowed = SAMPLED_KINDS if sampled else GRID_KINDS
        for axis in axes:
            if axis.kind not in allowed:
                other = "random, lhs or sobol" if axis.kind in SAMPLED_KINDS else "grid or zip"
                raise ConfigError(f"axis {axis.key!r}: mode {self.mode!r} expects one of {', '.join(allowed)}, "
                                  f"received {axis.kind} (which needs mode {other})")
        object.__setattr__(self, "paired", tuple(self.paired))
        if self.paired:
            if not sampled:
                raise ConfigError(f"paired applies to modes random, lhs and sobol only; remove it or change "
                                  f"mode = {self.mode!r}")
            kinds = {a.key: a.kind for a in axes}
            for key in self.paired:
                if kinds.get(key) != "values":
                    have = f"a {kinds[key]} axis" if key in kinds else "no such axis"
                    raise ConfigError(f"paired: {key!r} must be a values axis of [sweep.axes], received {have}")
                if self.paired.count(key) > 1:
                    raise ConfigError(f"paired: {key!r} is given twice; expected each key once")
            if len(self.paired) == len(axes):
                raise ConfigError("paired: every axis is paired, so nothing is drawn; expected at least one "
                                  "sampled axis, or mode = 'grid'")
        if not sampled:
            for name in ("samples", "seed"):
                if getattr(self, name) is not None:
                    raise ConfigError(f"{name} applies to modes random, lhs and sobol only; remove it or "
                                      f"change mode = {self.mode!r}")
            if self.mode == "zip" and len({a.length for a in axes}) > 1:
                lengths = ", ".join(f"{a.key} has {a.length}" for a in axes)
                raise ConfigError(f"mode 'zip' expects axes of one length, received {lengths}")
        else:
            if self.samples is None:
                raise ConfigError(f"samples is missing: mode {self.mode!r} expects the number of runs")
            _count(self.samples, "samples")
            if self.seed is None:
                object.__setattr__(self, "seed", 0)
            elif isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
                raise ConfigError(f"seed: expected an integer >= 0, received {self.seed!r}")
            if not axes:
                raise ConfigError(f"mode {self.mode!r} expects at least one axis in [sweep.axes], received none")
            if self.mode == "sobol" and self.samples & (self.samples - 1):
                low = 1 << (self.samples.bit_length() - 1)
                raise ConfigError(f"samples: mode 'sobol' expects a power of 2 (it keeps the sequence balanced), "
                                  f"received {self.samples}; e.g. {low} or {2 * low}")
        if self.n_runs > MAX_RUNS:
            raise ConfigError(f"the sweep expands to {self.n_runs} runs; expected at most {MAX_RUNS}")

    @property
    def n_runs(self) -> int:
        """Number of runs the sweep expands to."""
        if self.mode == "grid":
            return math.prod(a.length for a in self.axes)
        if self.mode == "zip":
            return self.axes[0].length if self.axes else 1
        return self.samples * math.prod(a.length for a in self.axes if a.key in self.paired)

    @property
    def drawn(self) -> tuple[Axis, ...]:
        """The axes the sampled modes draw (all but the paired ones)."""
        return tuple(a for a in self.axes if a.key not in self.paired)


def _unit_sample(settings: SweepSettings) -> np.ndarray:
    d, n, seed = len(settings.drawn), settings.samples, settings.seed
    if settings.mode == "random":
        return np.random.default_rng(seed).random((n, d))
    from scipy.stats import qmc  # imported when needed: it costs about a second

    engine = qmc.LatinHypercube(d, rng=seed) if settings.mode == "lhs" else qmc.Sobol(d, rng=seed)
    return engine.random(n)


def expand(settings: SweepSettings) -> list[dict[str, Value]]:
    """The run points of a sweep, in run order: one ``{axis key: value}`` per run.

    A sweep without axes (grid or zip) is one run with no swept values.
    """
    keys = [a.key for a in settings.axes]
    if settings.mode == "grid":
        return [dict(zip(keys, point)) for point in itertools.product(*(a.grid_values() for a in settings.axes))]
    if settings.mode == "zip":
        if not keys:
            return [{}]
        return [dict(zip(keys, point)) for point in zip(*(a.grid_values() for a in settings.axes))]
    unit = _unit_sample(settings)
    drawn = settings.drawn
    draws = [dict(zip((a.key for a in drawn), point))
             for point in zip(*(axis.from_unit(unit[:, j]) for j, axis in enumerate(drawn)))]
    paired = [a for a in settings.axes if a.key in settings.paired]
    combinations = [dict(zip((a.key for a in paired), c)) for c in itertools.product(*(a.grid_values() for a in paired))]
    return [{key: {**draw, **arm}[key] for key in keys} for draw in draws for arm in combinations]
