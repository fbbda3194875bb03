"""Building blocks every plant's laws use, whatever the plant: saturation and the LQR gain, and the baselines' settings.

The settings objects (:class:`InputLimit`, :class:`LinearGains`, :class:`LQRWeights`) declare their
fields' ranges beside them (the parameter tables' rows read them) and check each field when built
in Python; an FMU builds them with :func:`controllers.interval.trusted` from the values
:func:`controllers.parameters.resolve` checked, so a value meets the check once either way.
Pure numpy, so that they travel in the controller FMUs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .interval import NON_NEGATIVE, POSITIVE, check_fields, check_value

__all__ = ["LIMIT", "LINEAR_RANGES", "LQR_RANGES", "InputLimit", "LinearGains", "LQRWeights", "saturate", "lqr_gain"]

LIMIT = NON_NEGATIVE
"""The valid range of an input limit (``F_max``, a designed plant's ``<u>_max``); 0: none."""
LINEAR_RANGES = {"lambda1": POSITIVE, "lambda2": POSITIVE, "k": POSITIVE, "q": NON_NEGATIVE, "boundary": POSITIVE}
"""The valid range of each field of :class:`LinearGains`, the FMU parameter of the same name."""
LQR_RANGES = {"q": NON_NEGATIVE, "r": POSITIVE}
"""The valid range of :class:`LQRWeights`' state weights (each ``q_<state>``) and input weight (``r_<input>``)."""


@dataclass(frozen=True)
class InputLimit:
    """|u| <= value; 0: no limit.

    Attributes:
        value: the limit [unit of the input], >= 0.
        name: the FMU parameter it is (for the message), e.g. ``F_max``.
    """

    value: float = 0.0
    name: str = "F_max"

    def __post_init__(self) -> None:
        check_value(self.name, self.value, LIMIT)

    def __call__(self, u: float) -> float:
        """``u`` clipped to the limit (:func:`saturate`)."""
        return saturate(u, self.value)


@dataclass(frozen=True)
class LinearGains:
    """The linear SMC's gains: varpi_1 = xi' + lambda1 xi, Upsilon_2 = Upsilon_1' + lambda2 Upsilon_1,
    Upsilon_2' = -k sat(Upsilon_2 / boundary) - q Upsilon_2 (ranges: :data:`LINEAR_RANGES`)."""

    lambda1: float = 1.0  # [1/s] the manifold's slope
    lambda2: float = 2.0  # [1/s] the second level's slope
    k: float = 3.0  # [unit of Upsilon_2 / s] the switching gain
    q: float = 1.0  # [1/s] the proportional reaching gain
    boundary: float = 0.1  # [unit of Upsilon_2] the boundary layer's half-width

    def __post_init__(self) -> None:
        check_fields(self, LINEAR_RANGES)


@dataclass(frozen=True)
class LQRWeights:
    """The LQR's weights Q = diag(q), R = r, named as the FMU parameters ``q_<state>`` and ``r_<input>``.

    Attributes:
        q: one weight per state, in the order of ``states``, each >= 0.
        r: the input weight, > 0.
        states: the states' names (the cart's x, v, theta, omega).
        input: the input's name (the cart's F).
    """

    q: tuple[float, ...] = (10.0, 1.0, 100.0, 1.0)
    r: float = 0.1
    states: tuple[str, ...] = ("x", "v", "theta", "omega")
    input: str = "F"

    def __post_init__(self) -> None:
        if len(self.q) != len(self.states):
            raise ValueError(f"LQR state weights: expected {len(self.states)} (one per state {', '.join(self.states)}), "
                             f"received {len(self.q)}")
        for name, value in zip(self.states, self.q):
            check_value(f"q_{name}", value, LQR_RANGES["q"])
        check_value(f"r_{self.input}", self.r, LQR_RANGES["r"])


def saturate(value: float, limit: float) -> float:
    """Clip to [-limit, limit]; limit <= 0 means no limit."""
    if limit <= 0.0:
        return value
    return min(max(value, -limit), limit)


def lqr_gain(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """K of u = -K x minimising int x'Qx + u'Ru, from the stable subspace of the Hamiltonian.

    The eigenvectors' P is off by up to 1.5e-11 of the gain on the two-link arms (their stable
    eigenvalues span 2.7 to 300 rad/s, two nearly repeated); Newton's steps on the Riccati residual
    take it to round-off, as the native runtime's gain (ns_numeric.c) does from its own start, so
    the two routes agree to ~1e-13. Written here (not scipy.linalg.solve_continuous_are) so the
    controller FMUs need numpy only.
    """
    r_inv = np.linalg.inv(r)
    n = a.shape[0]
    hamiltonian = np.block([[a, -b @ r_inv @ b.T], [-q, -a.T]])
    values, vectors = np.linalg.eig(hamiltonian)
    stable = vectors[:, values.real < 0.0]
    if stable.shape[1] != n:
        raise ValueError(f"LQR: expected {n} stable Hamiltonian eigenvalues, found {stable.shape[1]} "
                         "(is (A, B) stabilisable and Q >= 0?)")
    p = np.real(stable[n:] @ np.linalg.inv(stable[:n]))
    return r_inv @ b.T @ _refined(a, b, q, r_inv, 0.5 * (p + p.T))


def _refined(a: np.ndarray, b: np.ndarray, q: np.ndarray, r_inv: np.ndarray, p: np.ndarray) -> np.ndarray:
    """P after Newton's steps (A - BK)'X + X(A - BK) = -(A'P + PA - PBK + Q), P += X, until X is round-off."""
    eye = np.eye(a.shape[0])
    previous = np.inf
    for _ in range(20):
        k = r_inv @ b.T @ p
        closed = (a - b @ k).T
        residual = a.T @ p + p @ a - p @ b @ k + q
        step = np.linalg.solve(np.kron(closed, eye) + np.kron(eye, closed), -residual.ravel()).reshape(p.shape)
        p = p + 0.5 * (step + step.T)
        change, size = np.max(np.abs(step)), np.max(np.abs(p))
        if not change <= size:
            raise ValueError("LQR: Newton's steps on the Riccati equation diverge (is (A, B) stabilisable and Q >= 0?)")
        if change <= 1e-15 * size or change > 0.5 * previous:
            break
        previous = change
    return p
