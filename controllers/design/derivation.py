"""From a plant description to the paper's design: (3), the class checks, psi, (4)-(5), the laws.

Steps, each in the paper's terms (the report in :mod:`.report` prints every one):

1. Form (3), q_i'' = F_i(q, q') + G_i(q) U. From a Lagrangian L = T - V, Lagrange's equations
   with viscous friction give M(q) q'' = Q(q, q') + B(q) U, so G = M^-1 B and F = M^-1 Q.
2. Class checks: n = 2 (one unactuated coordinate; see :data:`N_REQUIRED`), G_n not zero on the
   operating region (Assumption 1, its sign proved by interval arithmetic, :mod:`.intervals`),
   G_1/G_n a function of q_n alone (else psi_1(q_n) does not exist), and the equilibrium is one.
3. psi_1 with psi_1' = G_1/G_n, psi_1(q_n*) = 0: closed form when sympy integrates it (logs taken
   of absolute values whose sign is proved on the range, so it is real; checked against G_1/G_n
   and its quadrature), else composite Gauss-Legendre quadrature with a bound.
4. Regular form (4)-(5): y = q_1 - psi_1(q_n), z = q_n, y'' = Fbar_1 (U cancels),
   z'' = Fbar_n + Gbar_n U with Fbar_n = F_n, Gbar_n = G_n, and
   Fbar_1 = F_1 - psi_1' F_n - psi_1'' (q_n')^2.
5. The virtual input (the paper's (48): tan(theta) for the cart-pendulum). Fbar_1 at rest,
   F0(q), is the configuration's push on y; v = F0 / |s0| with s0 = dF0/dz at the equilibrium
   (y held), so v has slope +-1 there. Each monomial of Fbar_1 in the rates whose coefficient
   divided by v stays finite at the equilibrium goes into the positive gain Phi; the rest is W:
   Fbar_1 = Phi v + W, Phi(equilibrium at rest) = |s0| > 0.
6. NSTSMC with tracking of y* (regulation: y* constant). xi = y - y* (6), varpi = xi' + phi_1(xi)
   (8)-(10), and the feed-forward divided by Phi at rest, Phi_0 = Phi(q, 0) = |s0| (a constant):

       Upsilon_1 = v - y*'' / Phi_0 + varpi                          (13), (48)-(49')

   Only terms whose time derivative is free of the input may enter Upsilon_1, or Upsilon_1'
   would hold z'' and the two-level design (15)-(19) would not hold. v depends on q alone and
   varpi' on the state alone; Phi and W depend on the rates (W is made of rate monomials only),
   so the exact v + (W - y*'')/Phi + varpi is not allowed. What this leaves, exactly:

       xi'' = Phi v + W - y*'' = Phi (Upsilon_1 - varpi) + E,   E = (Phi/Phi_0 - 1) y*'' + W,

   zero at rest; for the cart-pendulum Phi_0 = g and W = 0 without friction, so this is the
   hand-derived (49') and E its feed-forward error. Upsilon_1' = Lambda_1 holds no z'':

       Upsilon_2 = Lambda_1 + phi_2(Upsilon_1)                          (15), (50)
       Upsilon_2' = A + (b + d) z'',   b = dv/dz (y held),               (19)

   The paper's non-singular form (52) divides by b alone (sec^2(theta) for the cart-pendulum),
   so Upsilon_2' - reaching = d z'' exactly: the neglected term, known symbolically. The exact
   form divides by b + d and is singular on b + d = 0, reported as a diagnostic.
7. Baselines: the linearisation at the equilibrium for an LQR, and a linear SMC with a
   boundary layer on the same chain (phi_1, phi_2 linear, a saturated reaching law).

Bounded work (issue 24): expressions over :data:`SIMPLIFY_LIMIT` operations are kept exact and
unsimplified; more than six parameters in T and V are lumped first (:mod:`.lumping`) and the
results mapped back; numpy warnings are errors inside :func:`derive`; the objects are checked
against each other numerically before they are returned (:func:`.checks.check_numerically`).

About 670 lines, one module: the steps above are one pipeline over one set of sympy symbols,
in the paper's order; :func:`derive` runs them top to bottom, each as a step of its
:class:`~.progress.Progress`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import sympy as sp

from .description import Lagrangian, PlantDescription
from .checks import CHECK_POINTS, check_numerically, coordinate_span, psi_fits, samples, strict
from .errors import ClassError, DescriptionError
from .intervals import sign_over
from .lumping import lump
from .progress import Progress
from .zero_dynamics import ZeroDynamics, zero_dynamics

__all__ = ["N_REQUIRED", "SIMPLIFY_LIMIT", "Psi", "Sliding", "Derivation", "derive"]

N_REQUIRED = 2

# The law's own symbols (a leading underscore: no description name can clash with them).
R = tuple(sp.Symbol(f"_r{k}", real=True) for k in range(5))  # y*, y*', ..., y*''''
PSI = sp.Symbol("_psi", real=True)  # psi_1(q_n), computed first (closed form or quadrature)
P1 = tuple(sp.Symbol(n, real=True) for n in ("_p1", "_p1d", "_p1dd"))  # phi_1(xi) and its derivatives
P2 = tuple(sp.Symbol(n, real=True) for n in ("_p2", "_p2d", "_p2dd"))  # phi_2(Upsilon_1) and its derivatives
DXI, DUPS1 = (sp.Symbol(n, real=True) for n in ("_dxi", "_dups1"))  # xi' and Lambda_1 once computed
ZDD = sp.Symbol("_zdd", real=True)  # z'' = q_n'': the chain is affine in it
_SOLVE_LIMIT = 200  # sympy count_ops above which the singular set is not solved for (solve gets slow)
_QUADRATURE_NODES = 5  # Gauss-Legendre points per panel: error term of order 2n = 10
_QUADRATURE_TOLERANCE = 1e-12  # bound on |psi error| / max(1, max |psi|) over the operating range
# sympy count_ops above which an expression is kept as it is (exact, not simplified): cancel's
# polynomial gcds grow much faster than the expression, and took more than 10 minutes on the
# two-link arms' Fbar_1; every expression of the four earlier examples that pays to simplify is
# far below it (the cart-pendulum's largest simplified one has about 110 operations).
SIMPLIFY_LIMIT = 250


@dataclass(frozen=True)
class Psi:
    """psi_1(q_n) with psi_1(q_n*) = 0: closed form, or quadrature of psi_1' from q_n*.

    Attributes:
        closed: the closed form, or None when quadrature is used.
        panels: number of Gauss-Legendre panels (quadrature only) over [q_n*, q_n].
        span: the largest |q_n - q_n*| of the operating range the bound covers.
        error_bound: the bound on the quadrature error over that range, at the default parameters.
    """

    closed: sp.Expr | None
    panels: int = 0
    span: float = 0.0
    error_bound: float = 0.0


@dataclass(frozen=True)
class Sliding:
    """The sliding variables and the law, as expressions in the state, the parameters and the law symbols.

    Later expressions refer to earlier values through the symbols DXI (xi') and DUPS1 (Lambda_1);
    :meth:`expand` replaces them by what they stand for. ``e`` is E of step 6 of the module doc:
    xi'' = Phi (Upsilon_1 - varpi) + E exactly.
    """

    y: sp.Expr
    xi: sp.Expr
    dxi: sp.Expr
    varpi: sp.Expr
    ups1: sp.Expr
    lam1: sp.Expr
    e: sp.Expr
    ups2: sp.Expr
    A: sp.Expr
    b: sp.Expr
    d: sp.Expr
    named: dict

    def expand(self, e: sp.Expr) -> sp.Expr:
        """``e`` with DXI and DUPS1 replaced by their expressions (DUPS1 first: it holds DXI)."""
        return e.xreplace({DUPS1: self.named[DUPS1]}).xreplace({DXI: self.named[DXI]})


@dataclass(frozen=True)
class Derivation:
    """Every object of the design for one plant (sympy expressions over its symbols)."""

    plant: PlantDescription
    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    u: sp.Symbol
    mass_matrix: sp.Matrix | None
    rhs: tuple[sp.Expr, ...] | None  # Lagrangian form: M(q) q'' = rhs (generalised forces with the input)
    F: tuple[sp.Expr, ...]
    G: tuple[sp.Expr, ...]
    ratio: sp.Expr
    psi: Psi
    fbar1: sp.Expr
    fbarn: sp.Expr
    gbarn: sp.Expr
    f0: sp.Expr
    s0: sp.Expr
    v: sp.Expr
    phi_gain: sp.Expr
    phi_rest: sp.Expr  # Phi_0 = Phi at rest = |s0|, the feed-forward's divisor
    w: sp.Expr
    sliding: Sliding
    singular_set: list
    u_eq: sp.Expr
    A: sp.Matrix
    B: sp.Matrix
    unsimplified: tuple[str, ...] = ()  # the objects kept unsimplified (over SIMPLIFY_LIMIT), for the report
    lumped: tuple[tuple[sp.Symbol, sp.Expr], ...] = ()  # lumped parameters and their definitions, if any
    compact: "Derivation | None" = None  # the same objects in the lumped parameters, for the report
    zero: ZeroDynamics | None = None  # q_n's zero dynamics with q_1 on x*(t), for reference shaping, or the refusal

    @property
    def state(self) -> tuple[sp.Symbol, ...]:
        return tuple(s for pair in zip(self.q, self.qd) for s in pair)


def _simplify(e: sp.Expr) -> sp.Expr:
    """cancel, then trigsimp only when it shortens: fast on the rational-in-trig expressions of mechanics.

    Above :data:`SIMPLIFY_LIMIT` operations ``e`` is returned as it is: exact, and cse shares its
    repeated parts in the generated code.
    """
    if sp.count_ops(e) > SIMPLIFY_LIMIT:
        return e
    c = sp.cancel(sp.together(e))
    if c.has(sp.sin, sp.cos, sp.tan) and sp.count_ops(c) < 400:
        t = sp.trigsimp(c)
        if sp.count_ops(t) < sp.count_ops(c):
            return t
    return c


def _lagrange(plant: PlantDescription, dyn: Lagrangian, q, qd, u):
    T, V = dyn.kinetic, dyn.potential
    n = len(q)
    M = sp.Matrix(n, n, lambda i, j: sp.diff(T, qd[i], qd[j]))
    qdv = sp.Matrix(qd)
    if sp.simplify(sp.expand(T - (qdv.T * M * qdv)[0] / 2)) != 0:
        raise ClassError("dynamics.kinetic: T is not a quadratic form in the rates "
                         f"({', '.join(c.rate for c in plant.coordinates)}); a mechanical kinetic energy is 1/2 q'^T M(q) q'")
    if any(s in M.free_symbols for s in qd):
        raise ClassError("dynamics.kinetic: the inertia matrix d^2T/dq'^2 depends on the rates; T must be quadratic in them")
    grad = [sp.diff(T, qd[i]) for i in range(n)]
    Q = []
    for i in range(n):
        coriolis = sum(sp.diff(grad[i], q[j]) * qd[j] for j in range(n))
        Q.append(-coriolis + sp.diff(T, q[i]) - sp.diff(V, q[i]) - dyn.friction[i] * qd[i])
    det = _simplify(M.det())
    adj = M.adjugate()
    F = tuple(_simplify(sum(adj[i, j] * Q[j] for j in range(n)) / det) for i in range(n))
    G = tuple(_simplify(sum(adj[i, j] * dyn.input_map[j] for j in range(n)) / det) for i in range(n))
    eq = {s: v for s, v in zip(q, plant.equilibrium)} | plant.parameter_defaults()
    Me = np.array(M.subs(eq).evalf(), dtype=float)
    if not np.all(np.linalg.eigvalsh(Me) > 0):
        raise ClassError(f"dynamics.kinetic: the inertia matrix at the equilibrium is not positive definite "
                         f"(eigenvalues {np.linalg.eigvalsh(Me).tolist()} at the default parameters)")
    rhs = tuple(Q[i] + dyn.input_map[i] * u for i in range(n))
    return M, rhs, F, G


def _grid(plant: PlantDescription, k: int, points: int = 201) -> np.ndarray:
    return np.linspace(*coordinate_span(plant, k), points)


def _check_gn(plant: PlantDescription, q, G, exact: dict) -> None:
    gn = G[-1]
    qn = plant.coordinates[-1]
    if sp.simplify(gn) == 0:
        raise ClassError(f"Assumption 1 fails: G_n = G_{qn.name} is identically zero, the input {plant.input.name!r} "
                         f"cannot move q_n = {qn.name} at all")
    defaults = plant.parameter_defaults()
    eq = {s: v for s, v in zip(q, plant.equilibrium)}
    at_eq = float(gn.subs(eq).subs(defaults))
    if abs(at_eq) <= 1e-12 * abs(float(gn.subs(defaults).subs({s: 0 for s in q}))) or not math.isfinite(at_eq):
        raise ClassError(f"Assumption 1 fails: G_n = {gn} is {at_eq} at the equilibrium "
                         f"({', '.join(f'{c.name} = {v:g}' for c, v in zip(plant.coordinates, plant.equilibrium))})")
    on = [k for k, s in enumerate(q) if s in gn.free_symbols]
    region = ", ".join(f"{plant.coordinates[k].name} in [{_grid(plant, k)[0]:g}, {_grid(plant, k)[-1]:g}]" for k in on)
    # A sign change on a 201-point grid is a counterexample found fast; no sign change there proves
    # nothing (a zero between two points), so the sign is then proved by interval arithmetic.
    f = sp.lambdify([q[k] for k in on], gn.subs(defaults), "numpy")
    grids = np.meshgrid(*(_grid(plant, k) for k in on), indexing="ij") if on else []
    with np.errstate(all="ignore"):  # a division by zero on the grid is a zero of G_n's denominator: refused below
        values = np.broadcast_to(np.asarray(f(*grids), dtype=float), grids[0].shape if on else ())
    bad = ~np.isfinite(values) | (np.sign(values) != np.sign(at_eq))
    if np.any(bad):
        where = ", ".join(f"{q[k]} = {g[bad].flat[0]:.4g}" for k, g in zip(on, grids))
        raise ClassError(f"Assumption 1 fails on the operating region ({region}): G_n = {gn} vanishes or changes "
                         f"sign, e.g. at {where}; narrow the coordinates' range to where G_n keeps its sign")
    box = {q[k]: (float(_grid(plant, k)[0]), float(_grid(plant, k)[-1])) for k in on}
    proof = sign_over(gn.xreplace(exact), box, {s: v for s, v in defaults.items() if s not in exact})
    if proof.sign == 0:
        where = ", ".join(f"{s} = {v:.6g}" for s, v in proof.witness.items())
        raise ClassError(f"Assumption 1 fails on the operating region ({region}): G_n = {gn} vanishes or changes "
                         f"sign, e.g. at {where}; narrow the coordinates' range to where G_n keeps its sign")
    if proof.sign is None:
        where = ", ".join(f"{s} in [{lo:.6g}, {hi:.6g}]" for s, (lo, hi) in proof.witness.items())
        raise DescriptionError(f"Assumption 1 cannot be decided on the operating region ({region}): the sign of "
                               f"G_n = {gn} is not proved near {where} (interval arithmetic at the default parameters); "
                               "narrow the coordinates' range to exclude that region, or where G_n can be 0 there, "
                               "the plant is outside the class")


def _check_ratio(plant: PlantDescription, q, qd, G) -> sp.Expr:
    ratio = _simplify(G[0] / G[-1])
    others = (ratio.free_symbols & (set(q) | set(qd))) - {q[-1]}
    if others:
        ratio = sp.simplify(ratio)
        others = (ratio.free_symbols & (set(q) | set(qd))) - {q[-1]}
    if others:
        swapped = _simplify(G[-1] / G[0])
        hint = ""
        if not (swapped.free_symbols & (set(q) | set(qd))) - {q[0]}:
            hint = (f"; G_n/G_1 depends on {q[0]} alone, so listing {plant.coordinates[-1].name!r} first "
                    f"and {plant.coordinates[0].name!r} last (q_n) would work")
        raise ClassError(f"psi_1(q_n) does not exist: G_1/G_n = {ratio} depends on "
                         f"{', '.join(sorted(map(str, others)))} besides q_n = {q[-1]}{hint}")
    return ratio


def _real_antiderivative(e: sp.Expr) -> sp.Expr:
    # log(a) of an antiderivative -> log|a|: same derivative a'/a, and real where a < 0
    # (sympy writes 1/cos as log(sin - 1)/2 - log(sin + 1)/2, complex for |sin| < 1).
    return e.replace(sp.log, lambda a: sp.log(sp.Abs(a)))


def _resolve_abs(e: sp.Expr, x: sp.Symbol, span: tuple[float, float], defaults: dict, exact: dict) -> sp.Expr:
    """|a| -> a or -a where a's sign over the operating range is proved (:mod:`.intervals`, at the
    default parameters, lumped ones by their definitions); |a| is kept where it is not: exact
    either way, only longer."""
    def resolve(a: sp.Expr) -> sp.Expr:
        sign = sign_over(a.xreplace(exact), {x: span}, {s: v for s, v in defaults.items() if s not in exact}).sign
        return a if sign == 1 else -a if sign == -1 else sp.Abs(a)

    return e.replace(sp.Abs, resolve)


def _atanh_pairs(e: sp.Expr) -> sp.Expr:
    """c log(1 + w) - c log(1 - w) -> 2 c atanh(w): one call instead of two, and the form of (43)."""
    logs: dict[sp.Expr, sp.Expr] = {}
    rest = []
    for term in sp.Add.make_args(sp.expand(e, log=False)):
        factors = sp.Mul.make_args(term)
        found = [f for f in factors if isinstance(f, sp.log)]
        if len(found) == 1 and found[0].args[0] not in logs:
            logs[found[0].args[0]] = sp.Mul(*(f for f in factors if f is not found[0]))
        else:
            rest.append(term)
    out, used = [], set()
    for arg, coeff in logs.items():
        w = sp.expand(arg - 1)
        partner = sp.expand(1 - w)
        if arg not in used and partner in logs and partner not in used and sp.simplify(coeff + logs[partner]) == 0:
            out.append(2 * coeff * sp.atanh(w))
            used |= {arg, partner}
    out += [c * sp.log(a) for a, c in logs.items() if a not in used]
    return sp.Add(*rest, *out)


def _psi(plant: PlantDescription, q, ratio: sp.Expr, exact: dict) -> Psi:
    qn, qn_eq = q[-1], plant.equilibrium[-1]
    defaults = plant.parameter_defaults()
    grid = _grid(plant, len(q) - 1)
    span = (float(grid[0]), float(grid[-1]))
    # A denominator in q_n with parameters in it (the two-link arms' theta2 + theta3 cos q2) has an
    # antiderivative whose form depends on relations between the parameters (sympy returns a
    # Piecewise in theta2 = theta3 whose branch for theta2 > theta3 is complex: atan written as
    # logs of complex numbers), and took sympy 10 s and more: the quadrature, exact to its bound
    # for every parameter value, is used instead.
    _, den = sp.fraction(sp.together(ratio))
    candidate = None
    if not (qn in den.free_symbols and den.free_symbols & set(defaults)):
        try:
            candidate = sp.integrate(ratio, qn)
        except (NotImplementedError, ValueError):
            candidate = None
    if candidate is not None and not candidate.has(sp.Integral):
        cand = _resolve_abs(_real_antiderivative(candidate), qn, span, defaults, exact)
        cand = cand - cand.subs(qn, qn_eq)
        cand = _atanh_pairs(sp.simplify(cand) if sp.count_ops(cand) < 60 else cand)
        if psi_fits(cand, qn, ratio, qn_eq, samples(span, CHECK_POINTS), defaults) is None:
            return Psi(cand)
    return _quadrature(plant, q, ratio)


def _quadrature(plant: PlantDescription, q, ratio: sp.Expr) -> Psi:
    # Composite n-point Gauss-Legendre on [q_n*, q_n] in P equal panels of width h <= span/P:
    # |error| <= span h^(2n) (n!)^4 / ((2n+1) ((2n)!)^3) max|d^(2n) psi'/dq_n^(2n)|
    # (the classical remainder, summed over panels); the maximum is taken on a 2001-point
    # grid of the operating range at the default parameters.
    k = len(q) - 1
    if plant.coordinates[k].range is None:
        raise ClassError(f"psi_1 has no closed form sympy finds (psi_1' = {ratio}); numerical quadrature needs an "
                         f"error bound over the operating range: declare range = [low, high] for {q[k]}")
    n = _QUADRATURE_NODES
    low, high = plant.coordinates[k].range
    span = max(abs(low - plant.equilibrium[k]), abs(high - plant.equilibrium[k]))
    grid = np.linspace(low, high, 2001)
    defaults = plant.parameter_defaults()
    deriv = sp.lambdify([q[k]], sp.diff(ratio, q[k], 2 * n).subs(defaults), "numpy")
    top = float(np.max(np.abs(np.asarray(deriv(grid), dtype=float) * np.ones_like(grid))))
    r_num = sp.lambdify([q[k]], ratio.subs(defaults), "numpy")
    psi_scale = max(1.0, span * float(np.max(np.abs(np.asarray(r_num(grid), dtype=float) * np.ones_like(grid)))))
    constant = math.factorial(n) ** 4 / ((2 * n + 1) * math.factorial(2 * n) ** 3)
    panels = 1
    while span * (span / panels) ** (2 * n) * constant * top > _QUADRATURE_TOLERANCE * psi_scale:
        panels *= 2
    return Psi(None, panels, span, span * (span / panels) ** (2 * n) * constant * top)


def _rate_monomials(e: sp.Expr, qd) -> list[tuple[sp.Expr, sp.Expr]] | None:
    """e as sum of coefficient(q) * monomial(q'), or None when e is not a polynomial in the rates."""
    try:
        poly = sp.Poly(sp.expand(e), *qd)
    except sp.PolynomialError:
        return None
    if any(s in c.free_symbols for c in poly.coeffs() for s in qd):
        return None
    return [(c, sp.Mul(*(r**p for r, p in zip(qd, powers)))) for powers, c in poly.terms()]


def _virtual_input(plant: PlantDescription, q, qd, ratio, fbar1, progress: Progress):
    rest = {s: 0 for s in qd}
    f0 = _simplify(fbar1.subs(rest))
    eq = {s: v for s, v in zip(q, plant.equilibrium)}
    s0 = _simplify((sp.diff(f0, q[0]) * ratio + sp.diff(f0, q[-1])).subs(eq))
    s0_value = float(s0.subs(plant.parameter_defaults()))
    if s0_value == 0.0 or not math.isfinite(s0_value):
        raise ClassError(f"the configuration does not steer y: Fbar_1 at rest, {f0}, has slope {s0_value} in z = {q[-1]} "
                         "at the equilibrium, so no virtual input v(z) exists for (48)")
    scale = s0 if s0_value > 0 else -s0
    v = _simplify(f0 / scale)
    terms = _rate_monomials(_simplify(fbar1), qd)
    if terms is None:
        return f0, s0, v, scale, _simplify(fbar1 - scale * v)
    defaults = plant.parameter_defaults()
    gain, w = sp.Integer(0), sp.Integer(0)
    for coeff, mono in progress.loop(terms, "virtual input (48): Fbar_1 = Phi v + W, monomial by monomial"):
        if mono == 1:  # the rest term is F0 = |s0| v, exactly
            gain += scale
            continue
        part = _simplify(coeff / v)
        # coeff/v goes into Phi when it is continuous at the equilibrium: its denominator is not 0
        # there (substituted all at once: one coordinate after the other can cancel a 0/0 along a
        # line, as the pendubot's w1^2 term does, while the limit depends on the direction). Kept
        # unsimplified, coeff/v is 0/0 there even where it is continuous: the term goes to W then,
        # which is exact too (the split only decides which part the law sees).
        den = sp.fraction(sp.together(part))[1] if sp.count_ops(part) <= SIMPLIFY_LIMIT else sp.Integer(0)
        den_eq = den.xreplace(eq)
        if den_eq.free_symbols - set(defaults) or sign_over(den_eq, {}, defaults).sign not in (1, -1) or part.has(sp.zoo, sp.nan):
            w += coeff * mono
        else:
            gain += part * mono
    # Phi stays the sum of its simplified parts: over a common denominator it can hold a factor
    # that vanishes at the equilibrium (the pendubot's: 0/0 there in floating point).
    return f0, s0, v, gain, _simplify(w)


def _singular_set(plant: PlantDescription, qd, b_exact: sp.Expr) -> list[sp.Expr]:
    """Where the exact form divides by zero in regulation (y* constant): b + d = 0 solved for q_n'.

    Parameters whose default is zero (friction, typically) are set to zero. Empty when sympy
    finds no solution in closed form (the report then states b + d = 0 only).
    """
    regulation = {r: 0 for r in R} | {p.symbol: 0 for p in plant.parameters if p.default == 0.0}
    total = sp.numer(_simplify(b_exact.subs(regulation)))
    if sp.count_ops(total) > _SOLVE_LIMIT:
        return []
    try:
        return [_simplify(s) for s in sp.solve(total, qd[-1], simplify=False, check=False)]
    except NotImplementedError:
        return []


def _linear(e: sp.Expr, u: sp.Symbol) -> tuple[sp.Expr, sp.Expr]:
    """(e at u = 0, de/du) for an e affine in u (the input, or z'')."""
    k = sp.diff(e, u)
    if u in k.free_symbols:
        raise AssertionError(f"expected an expression affine in the input, found {e}")
    return e.subs(u, 0), k


def derive(plant: PlantDescription, progress: Progress | None = None) -> Derivation:
    """Derive every object of the design for ``plant``.

    Args:
        plant: the loaded description.
        progress: where each step reports what it does and its time (default: nothing printed).

    Raises:
        ClassError: naming the failed condition (n != 2, Assumption 1, no psi_1(q_n), no equilibrium,
            a configuration that does not steer y).
        DescriptionError: a sign the derivation needs cannot be decided on the declared ranges.
        DerivationCheckError: a numerical check of the derivation failed (an internal error).
    """
    with strict():
        return _derive(plant, progress if progress is not None else Progress(enabled=False))


def _derive(given: PlantDescription, progress: Progress) -> Derivation:
    with progress.step("lumped parameters of the inertia matrix and the potential"):
        plant, lumped = lump(given)
    exact = dict(lumped)
    n = len(plant.coordinates)
    if n != N_REQUIRED:
        raise ClassError(
            f"n = {n} coordinates: the designer needs n = 2 (one input, one unactuated coordinate). "
            + ("With n = 1 the plant is fully actuated, not under-actuated. " if n == 1 else
               f"For n = {n} the paper's design has n - 1 = {n - 1} internal outputs y_i, each with its own "
               "attractor Upsilon_i and reaching law (17), and Theorem 1's law (18) solves each of them for the "
               "same single input U: n - 1 equations in one unknown, which the paper does not reconcile. "))
    q = tuple(c.symbol for c in plant.coordinates)
    qd = tuple(c.rate_symbol for c in plant.coordinates)
    u = sp.Symbol(plant.input.name, real=True)
    with progress.step("(3): F and G from the Lagrangian" if isinstance(plant.dynamics, Lagrangian) else "(3): F and G"):
        if isinstance(plant.dynamics, Lagrangian):
            M, rhs, F, G = _lagrange(plant, plant.dynamics, q, qd, u)
        else:
            M, rhs = None, None
            F, G = tuple(_simplify(f) for f in plant.dynamics.F), tuple(_simplify(g) for g in plant.dynamics.G)
    with progress.step("class checks: Assumption 1 (sign of G_n proved on the range), G_1/G_n of q_n alone"):
        _check_gn(plant, q, G, exact)
        ratio = _check_ratio(plant, q, qd, G)

    defaults = plant.parameter_defaults()
    eq = {s: v for s, v in zip(q, plant.equilibrium)} | {s: 0 for s in qd}
    u_eq = _simplify(-F[-1].subs(eq) / G[-1].subs(eq))
    residual = float((F[0] + G[0] * u_eq).subs(eq).subs(defaults))
    if abs(residual) > 1e-9 * max(1.0, abs(float(F[0].subs(eq).subs(defaults)))):
        raise ClassError(f"equilibrium: ({', '.join(f'{c.name} = {v:g}' for c, v in zip(plant.coordinates, plant.equilibrium))}) "
                         f"at rest is no equilibrium for any constant {plant.input.name}: with {plant.input.name} = "
                         f"{float(u_eq.subs(defaults)):g} holding q_n, q_1'' = {residual:g}")
    with progress.step("psi_1: antiderivative of G_1/G_n, checked on the range"):
        psi = _psi(plant, q, ratio, exact)

    # (4)-(5): the flow derivative and the regular form.
    rates = {q[i]: qd[i] for i in range(n)} | {qd[i]: F[i] + G[i] * u for i in range(n)}
    rates |= {R[k]: R[k + 1] for k in range(4)} | {PSI: ratio * qd[-1]}

    def dt(e: sp.Expr) -> sp.Expr:
        missing = e.free_symbols & {R[4], P1[2], P2[2]}
        if missing:
            raise AssertionError(f"the chain needs the derivative of {missing}")
        return sum((sp.diff(e, s) * r for s, r in rates.items() if s in e.free_symbols), sp.Integer(0))

    y = q[0] - PSI
    with progress.step("regular form (4)-(5): Fbar_1 = y''"):
        yd = dt(y)
        fbar1 = _simplify(dt(yd))
    if u in fbar1.free_symbols:
        raise AssertionError(f"the input did not cancel from y'': {fbar1}")
    fbarn, gbarn = F[-1], G[-1]
    f0, s0, v, phi_gain, w = _virtual_input(plant, q, qd, ratio, fbar1, progress)
    with progress.step("numerical checks: (3), G_1/G_n, Fbar_1, Phi v + W at sample states"):
        check_numerically(plant, q, qd, u, M, rhs, F, G, ratio, fbar1, phi_gain, v, w)

    # (6)-(17): the chain of sliding variables; phi_1, phi_2 stay symbols (controllers.fixed_time).
    # The chain is differentiated along the regular form (5) itself: q_1'' = Fbar_1 + psi_1'' q_n'^2
    # + psi_1' z'' and q_n'' = z'', with z'' a symbol, so every derivative is a + c z'' with
    # a, c free of F_i, G_i and U (which enter only in the last line of the law).
    # Named intermediate values (DXI, DUPS1) are symbols with their true rates, so later
    # expressions refer to them instead of repeating them (the generated code computes each once).
    with progress.step("sliding chain (6)-(17): xi, varpi, Upsilon_1, Lambda_1, Upsilon_2, a, b, d"):
        rates[qd[0]] = fbar1 + sp.diff(ratio, q[-1]) * qd[-1] ** 2 + ratio * ZDD
        rates[qd[-1]] = ZDD
        xi = y - R[0]
        dxi = dt(xi)
        rates |= {DXI: fbar1 - R[2], P1[0]: P1[1] * DXI, P1[1]: P1[2] * DXI}
        varpi = DXI + P1[0]
        phi_rest = _simplify(phi_gain.subs(eq))
        ups1 = v - R[2] / phi_rest + varpi  # (49'): see step 6 of the module doc
        lam1, c1 = _linear(dt(ups1), ZDD)
        if _simplify(c1) != 0:
            raise AssertionError(f"Upsilon_1' holds z'' with the coefficient {c1}; Upsilon_1 = {ups1}")
        e = _simplify((phi_gain / phi_rest - 1) * R[2] + w)
        rates |= {DUPS1: dt(lam1), P2[0]: P2[1] * DUPS1}
        ups2 = DUPS1 + P2[0]
        A, b_exact = _linear(dt(ups2), ZDD)
        b = _simplify(sp.diff(v, q[0]) * ratio + sp.diff(v, q[-1]))
        d = b_exact - b
        sliding = Sliding(y, xi, dxi, varpi, ups1, lam1, e, ups2, A, b, d, {DXI: dxi, DUPS1: lam1})
    with progress.step("singular set of the exact form: b + d = 0"):
        singular = _singular_set(plant, qd, sliding.expand(b + d))
    with progress.step("zero dynamics with q_1 on x*(t) (reference shaping), checked against (3)"):
        zero = zero_dynamics(plant, q, qd, u, F, G, ratio, fbar1, exact, _simplify, psi.closed)

    # Linearisation at the equilibrium (LQR), state (q_1, q_1', q_2, q_2').
    with progress.step("linearisation at the equilibrium (LQR)"):
        f_state = [e for i in range(n) for e in (qd[i], F[i] + G[i] * u)]
        X = [s for i in range(n) for s in (q[i], qd[i])]
        at = eq | {u: u_eq}
        Amat = sp.Matrix([[_simplify(sp.diff(fi, xj).subs(at)) for xj in X] for fi in f_state])
        Bmat = sp.Matrix([[_simplify(sp.diff(fi, u).subs(at))] for fi in f_state])
    der = Derivation(given, q, qd, u, M, rhs, F, G, ratio, psi, fbar1, fbarn, gbarn, f0, s0, v, phi_gain, phi_rest, w,
                     sliding, singular, u_eq, Amat, Bmat, lumped=lumped, zero=zero)
    return _unlumped(der, exact) if lumped else der


def _unlumped(der: Derivation, exact: dict) -> Derivation:
    """``der`` with the lumped parameters replaced by their definitions; ``der`` itself as its ``compact``."""
    def back(e):
        return e.xreplace(exact) if isinstance(e, (sp.Basic, sp.MatrixBase)) else e

    s = der.sliding
    sliding = Sliding(*(back(getattr(s, f)) for f in ("y", "xi", "dxi", "varpi", "ups1", "lam1", "e", "ups2", "A", "b", "d")),
                      {k: back(x) for k, x in s.named.items()})
    psi = replace(der.psi, closed=back(der.psi.closed) if der.psi.closed is not None else None)
    return replace(der, mass_matrix=back(der.mass_matrix), rhs=tuple(map(back, der.rhs)), F=tuple(map(back, der.F)),
                   G=tuple(map(back, der.G)), ratio=back(der.ratio), psi=psi,
                   **{f: back(getattr(der, f)) for f in ("fbar1", "fbarn", "gbarn", "f0", "s0", "v", "phi_gain", "phi_rest",
                                                         "w", "u_eq", "A", "B")},
                   sliding=sliding, singular_set=[back(x) for x in der.singular_set], compact=der,
                   zero=replace(der.zero, accel=back(der.zero.accel), a2=back(der.zero.a2),
                                jet=tuple(map(back, der.zero.jet)) if der.zero.jet else der.zero.jet))
