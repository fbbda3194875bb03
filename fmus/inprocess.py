"""The in-process route: a plant's pure function and a control law in one Python loop, no FMI.

It runs exactly what the FMUs run (the same pure functions, the same RK4 substeps, the same
sampled-data timing: the law samples the state at t_k and its output is held over
[t_k, t_(k+1)]), so the FMU co-simulation and this loop must agree to round-off. Tests use
it as the second route to the same answer; benchmarks use it as the no-FMI baseline.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple, Sequence

import numpy as np

from fmus.integrate import Dynamics, rk4

__all__ = ["ClosedLoopRun", "simulate_closed_loop"]


class ClosedLoopRun(NamedTuple):
    """States at t_0..t_N, the inputs held over [t_k, t_(k+1)] for k < N, and the law's step results."""

    time: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    outputs: list  # the law's step results, one per step


def simulate_closed_loop(
    control: Callable[[float, tuple[float, ...], float], Any],
    to_input: Callable[[Any], float | tuple[float, ...]],
    dynamics: Dynamics,
    params: Any,
    x0: Sequence[float],
    *,
    step_size: float,
    n_steps: int,
    max_substep: float,
    start_time: float = 0.0,
) -> ClosedLoopRun:
    """Close the loop of ``control`` around ``dynamics`` for ``n_steps`` steps of ``step_size``.

    Args:
        control: the law's ``step(t_k, state, h)``.
        to_input: the plant input from a step result (e.g. ``lambda o: o.F``).
        dynamics: the plant's pure function f(t, state, u, params).
        params: the plant's parameters.
        x0: the state at ``start_time``.
        step_size: the communication step h [s].
        n_steps: number of steps.
        max_substep: the plant's longest RK4 substep [s] (as the plant FMU's parameter).
        start_time: t_0 [s].
    """
    state = tuple(float(v) for v in x0)
    states = np.empty((n_steps + 1, len(state)))
    states[0] = state
    inputs, outputs = [], []
    for k in range(n_steps):
        t = start_time + k * step_size
        out = control(t, state, step_size)
        u = to_input(out)
        inputs.append(u)
        outputs.append(out)
        state = rk4(dynamics, t, state, step_size, u, params, max_substep)
        states[k + 1] = state
    return ClosedLoopRun(start_time + step_size * np.arange(n_steps + 1), states, np.array(inputs), outputs)
