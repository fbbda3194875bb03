"""Fixed-step classical Runge-Kutta (RK4) over one communication step."""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

__all__ = ["Dynamics", "substeps", "rk4"]

Dynamics = Callable[[float, Sequence[float], Any, Any], Sequence[float]]
"""A plant's pure function f(t, state, u, params) -> state derivative."""

# dt / max_substep within this relative distance of an integer counts as that integer, so
# that round-off in dt (t_{k+1} - t_k) never adds a needless extra substep.
_RATIO_SLACK = 1e-9


def substeps(dt: float, max_substep: float) -> int:
    """Number n >= 1 of equal substeps of length dt / n <= max_substep (up to round-off).

    Args:
        dt: the step length [s], >= 0.
        max_substep: the longest allowed substep [s], > 0.
    """
    if not max_substep > 0.0:
        raise ValueError(f"max_substep must be > 0, received {max_substep!r}")
    if not dt >= 0.0:
        raise ValueError(f"dt must be >= 0, received {dt!r}")
    return max(1, math.ceil(dt / max_substep * (1.0 - _RATIO_SLACK)))


def rk4(f: Dynamics, t: float, state: Sequence[float], dt: float, u: Any, params: Any,
        max_substep: float) -> tuple[float, ...]:
    """Advance ``state`` from ``t`` to ``t + dt`` with n = ceil(dt / max_substep) RK4 substeps.

    Fixed-step RK4, not solve_ivp: deterministic and bit-reproducible, no per-call set-up
    cost at a 1 ms communication step, and exact in the input since u is held (ZOH) over the step.

    Args:
        f: the plant's pure function f(t, state, u, params).
        t: start time [s].
        state: state at ``t``.
        dt: step length [s], >= 0.
        u: input, held constant over the step.
        params: the plant's parameters, passed to ``f``.
        max_substep: longest substep [s], > 0.

    Returns:
        The state at ``t + dt``.
    """
    n = substeps(dt, max_substep)
    h = dt / n
    half = 0.5 * h
    sixth = h / 6.0
    y = tuple(state)
    for i in range(n):
        ti = t + i * h  # not accumulated: substep times carry no summed round-off
        k1 = f(ti, y, u, params)
        k2 = f(ti + half, tuple(a + half * b for a, b in zip(y, k1)), u, params)
        k3 = f(ti + half, tuple(a + half * b for a, b in zip(y, k2)), u, params)
        k4 = f(ti + h, tuple(a + h * b for a, b in zip(y, k3)), u, params)
        y = tuple(a + sixth * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4))
    return y
