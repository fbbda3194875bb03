"""Building blocks every plant's laws use, whatever the plant: saturation and the LQR gain.

Pure numpy, so that they travel in the controller FMUs.
"""

from __future__ import annotations

import numpy as np

__all__ = ["saturate", "lqr_gain"]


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
