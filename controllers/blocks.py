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

    Written here (not scipy.linalg.solve_continuous_are) so the controller FMUs need numpy only.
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
    return r_inv @ b.T @ p
