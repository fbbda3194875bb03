"""The derivation's numerical checks: every result against another route to it, in real arithmetic.

Run before anything is written (:func:`.derivation.derive`): a closed form of psi_1 against
G_1/G_n and its quadrature (:func:`psi_fits`), and (3), G_1/G_n, Fbar_1 and Phi v + W against
each other at seeded sample states (:func:`check_numerically`); inside the derivation numpy's
warnings are errors (:func:`strict`). A module of its own: these are the derivation's proof, not
its steps.
"""

from __future__ import annotations

import warnings
from contextlib import contextmanager

import numpy as np
import sympy as sp

from .description import PlantDescription
from .errors import DerivationCheckError

__all__ = ["CHECK_POINTS", "CHECK_TOLERANCE", "coordinate_span", "samples", "psi_fits", "strict", "sample_states",
           "check_numerically", "check_zero_dynamics"]

CHECK_POINTS = 64  # sample points of the numerical checks of psi_1 and of the regular form
CHECK_TOLERANCE = 1e-9  # their relative tolerance
_REFERENCE_NODES = 5  # Gauss-Legendre points per panel of the checks' reference quadrature of psi_1


def coordinate_span(plant: PlantDescription, k: int) -> tuple[float, float]:
    """The operating range of coordinate ``k``: its declared range, else its equilibrium +- 1."""
    c = plant.coordinates[k]
    return c.range if c.range is not None else (plant.equilibrium[k] - 1.0, plant.equilibrium[k] + 1.0)


def _gauss_psi(ratio_num, qn_eq: float, points: np.ndarray, panels: int = 64) -> np.ndarray:
    """psi_1 at ``points`` by composite Gauss-Legendre quadrature of psi_1' from q_n* (the checks' reference)."""
    nodes, weights = np.polynomial.legendre.leggauss(_REFERENCE_NODES)
    out = []
    for p in points:
        edges = np.linspace(qn_eq, p, panels + 1)
        half = (edges[1:] - edges[:-1]) / 2
        mids = (edges[1:] + edges[:-1]) / 2
        xs = mids[:, None] + half[:, None] * nodes[None, :]
        out.append(float(np.sum(half[:, None] * weights[None, :] * np.asarray(ratio_num(xs), dtype=float))))
    return np.array(out)


def psi_fits(cand: sp.Expr, qn: sp.Symbol, ratio: sp.Expr, qn_eq: float, points: np.ndarray,
              defaults: dict) -> str | None:
    """Why the closed form ``cand`` is not psi_1 on ``points`` (None: it is, to CHECK_TOLERANCE).

    Two tests in real arithmetic: its derivative (symbolic) is G_1/G_n at every point, and its
    value is the quadrature of G_1/G_n from q_n* (which a jump between points, at a branch cut
    of atan or log, would fail).
    """
    ratio_num = sp.lambdify([qn], ratio.subs(defaults), "numpy")
    try:
        value = np.asarray(sp.lambdify([qn], cand.subs(defaults), "numpy")(points), dtype=float) * np.ones_like(points)
        slope = np.asarray(sp.lambdify([qn], sp.diff(cand, qn).subs(defaults), "numpy")(points), dtype=float)
        target = np.asarray(ratio_num(points), dtype=float) * np.ones_like(points)
        integral = _gauss_psi(ratio_num, qn_eq, points)
    except (FloatingPointError, TypeError, ValueError, ZeroDivisionError, RuntimeWarning, np.exceptions.ComplexWarning) as exc:
        return f"it does not evaluate in real arithmetic on the range ({type(exc).__name__}: {exc})"
    scale = max(1.0, float(np.max(np.abs(target))), float(np.max(np.abs(integral))))
    slope_error = float(np.max(np.abs(slope * np.ones_like(points) - target))) / scale
    value_error = float(np.max(np.abs(value - integral))) / scale
    if not (slope_error <= CHECK_TOLERANCE and value_error <= CHECK_TOLERANCE):
        return (f"d psi_1/d{qn} differs from G_1/G_n by {slope_error:.3g} and psi_1 from the quadrature of "
                f"G_1/G_n by {value_error:.3g} (relative, at {len(points)} points of the range; tolerance "
                f"{CHECK_TOLERANCE:g})")
    return None


def samples(span: tuple[float, float], count: int, seed: int = 0) -> np.ndarray:
    """``count`` points of ``span``: both ends and seeded uniform ones between (deterministic)."""
    inner = np.random.default_rng(seed).uniform(span[0], span[1], count - 2)
    return np.concatenate([[span[0]], np.sort(inner), [span[1]]])


@contextmanager
def strict():
    """numpy's floating-point warnings (and complex-to-real casts) are errors inside the derivation."""
    with np.errstate(all="raise"), warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        warnings.simplefilter("error", np.exceptions.ComplexWarning)
        yield


def sample_states(plant: PlantDescription, count: int, seed: int = 1) -> dict[str, np.ndarray]:
    """Seeded sample states over the operating region: coordinates in their ranges, rates and the input in [-1, 1]."""
    rng = np.random.default_rng(seed)
    out = {}
    for k, c in enumerate(plant.coordinates):
        out[c.name] = rng.uniform(*coordinate_span(plant, k), count)
        out[c.rate] = rng.uniform(-1.0, 1.0, count)
    out[plant.input.name] = rng.uniform(-1.0, 1.0, count)
    return out


def check_numerically(plant: PlantDescription, q, qd, u, M, rhs, F, G, ratio, fbar1, phi_gain, v, w) -> None:
    """The derivation's objects against each other at sample states, in real arithmetic, to CHECK_TOLERANCE.

    (3) against a numerical solve of M q'' = rhs, G_1/G_n against its definition, y'' of the
    transformation (computed from q'' with psi_1' and psi_1'') against Fbar_1, and Fbar_1 against
    Phi v + W. Each failure is a defect of the designer (the simplification kept an expression
    that is not equal, a branch of psi_1 was taken wrongly): DerivationCheckError.
    """
    defaults = plant.parameter_defaults()
    values = sample_states(plant, CHECK_POINTS)
    args = [*q, *qd, u]
    point = [values[c.name] for c in plant.coordinates] + [values[c.rate] for c in plant.coordinates] + [values[plant.input.name]]

    def num(e: sp.Expr) -> np.ndarray:
        return np.asarray(sp.lambdify(args, e.subs(defaults), "numpy")(*point), dtype=float) * np.ones(CHECK_POINTS)

    def compare(what: str, got: np.ndarray, want: np.ndarray) -> None:
        scale = max(float(np.max(np.abs(want))), 1e-300)
        error = float(np.max(np.abs(got - want))) / scale
        if not error <= CHECK_TOLERANCE:
            raise DerivationCheckError(f"internal error: the derivation's numerical check failed: {what} differ by "
                                       f"{error:.3g} of their peak at {CHECK_POINTS} sample states of the operating "
                                       f"region (tolerance {CHECK_TOLERANCE:g}); nothing was written")

    n = len(q)
    qdd = np.array([num(F[i] + G[i] * u) for i in range(n)])
    if M is not None:
        Mn = np.array([[num(M[i, j]) for j in range(n)] for i in range(n)]).transpose(2, 0, 1)
        b = np.array([num(r) for r in rhs]).T
        compare("(3) and a numerical solve of M(q) q'' = Q + b U", qdd, np.linalg.solve(Mn, b[..., None])[..., 0].T)
    gn = num(G[-1])
    compare("G_1/G_n and its simplified form", num(ratio), num(G[0]) / gn)
    slope, curve = num(ratio), num(sp.diff(ratio, q[-1]))
    ydd = qdd[0] - slope * qdd[-1] - curve * values[plant.coordinates[-1].rate] ** 2
    compare("y'' = q_1'' - psi_1' q_n'' - psi_1'' q_n'^2 and Fbar_1 of the regular form (4)-(5)", num(fbar1), ydd)
    compare("Fbar_1 and Phi v + W", num(phi_gain * v + w), num(fbar1))


def check_zero_dynamics(plant: PlantDescription, q, qd, u, F, G, accel: sp.Expr, q1dd: sp.Symbol) -> None:
    """The zero dynamics z'' = accel (:mod:`.zero_dynamics`, from psi_1 and Fbar_1) against (3) itself.

    The second route: with q_1'' = x*'' asked of (3), U = (x*'' - F_1)/G_1 and z'' = F_n + G_n U,
    at the seeded sample states with x*'' in [-1, 1], to CHECK_TOLERANCE (DerivationCheckError).
    """
    defaults = plant.parameter_defaults()
    values = sample_states(plant, CHECK_POINTS, seed=2)
    ddx = np.random.default_rng(3).uniform(-1.0, 1.0, CHECK_POINTS)
    args = [*q, *qd, u, q1dd]
    point = [values[c.name] for c in plant.coordinates] + [values[c.rate] for c in plant.coordinates] + [
        values[plant.input.name], ddx]

    def num(e: sp.Expr) -> np.ndarray:
        return np.asarray(sp.lambdify(args, e.subs(defaults), "numpy")(*point), dtype=float) * np.ones(CHECK_POINTS)

    held = (ddx - num(F[0])) / num(G[0])
    want = num(F[-1]) + num(G[-1]) * held
    error = float(np.max(np.abs(num(accel) - want))) / max(float(np.max(np.abs(want))), 1e-300)
    if not error <= CHECK_TOLERANCE:
        raise DerivationCheckError(f"internal error: the derivation's numerical check failed: the zero dynamics "
                                   f"(q_1 held on x*) and (3) with q_1'' = x*'' differ by {error:.3g} of their peak "
                                   f"at {CHECK_POINTS} sample states (tolerance {CHECK_TOLERANCE:g}); nothing was "
                                   "written")
