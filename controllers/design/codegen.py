"""Plain Python modules from a :class:`~.derivation.Derivation`: the plant f(t, x, u, params) and the laws.

The generated code is straight-line and common-subexpression-eliminated (sympy.cse), with
the paper's equation numbers in comments; it imports math (and, for the laws, numpy and
``controllers``), never sympy. The fixed-time pieces phi_1, phi_2 and the reaching law are
called from :mod:`controllers.fixed_time`, as the hand-written laws do, so chi and its
derivatives exist once.

About 470 lines, one module: the plant and the law generators share the printer, the
parameter class and the unpacking of the state and parameters.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from .derivation import P1, P2, PSI, Derivation, _QUADRATURE_NODES
from .description import Parameter
from .errors import DescriptionError

__all__ = ["plant_accelerations", "plant_module", "law_module", "write_modules", "module_names", "import_generated"]

RESERVED = {"t", "state", "u", "params", "model", "reference", "manifold", "attractor", "reaching", "exact",
            "u_max", "math", "np", "self", "dt", "wanted", "zdd", "p1", "p2"}


class _Printer(PythonCodePrinter):
    def __init__(self) -> None:
        super().__init__({"fully_qualified_modules": True, "standard": "python3"})

    def _print_Abs(self, e: sp.Abs) -> str:
        return f"abs({self._print(e.args[0])})"


def _print(e: sp.Expr) -> str:
    return _Printer().doprint(e)


def module_names(name: str) -> tuple[str, str]:
    """(plant module, law module) file stems for a plant ``name``: ``cart_pendulum_plant``, ``cart_pendulum_laws``."""
    snake = "".join(f"_{c.lower()}" if c.isupper() and i else c.lower() for i, c in enumerate(name))
    return f"{snake}_plant", f"{snake}_laws"


def _check_names(der: Derivation) -> None:
    p = der.plant
    for n in [*p.state_names, *(x.name for x in p.parameters)]:
        if n in RESERVED:
            raise DescriptionError(f"name {n!r} is used by the generated code; choose another "
                                   f"(reserved: {', '.join(sorted(RESERVED))})")


def _params_class(cls: str, params: tuple[Parameter, ...], what: str) -> list[str]:
    lines = ["@dataclass(frozen=True)", f"class {cls}:",
             f'    """{what} (defaults from the description).', "",
             "    Raises:", "        ValueError: naming the first parameter outside its range.", '    """', ""]
    for p in params:
        lines.append(f"    {p.name}: float = {p.default!r}  # {p.description} [{p.unit}], in {p.range_text()}")
    lines += ["", "    def __post_init__(self) -> None:", "        for name, low, low_open, high, high_open in ("]
    for p in params:
        low = p.greater_than if p.greater_than is not None else p.minimum
        high = p.less_than if p.less_than is not None else p.maximum
        lines.append(f"            ({p.name!r}, {low if low is None else float(low)!r}, {p.greater_than is not None}, "
                     f"{high if high is None else float(high)!r}, {p.less_than is not None}),")
    lines += [
        "        ):",
        "            value = getattr(self, name)",
        "            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)",
        "            ok = ok and (low is None or (value > low if low_open else value >= low))",
        "            ok = ok and (high is None or (value < high if high_open else value <= high))",
        "            if not ok:",
        "                valid = (('(' if low_open else '[') + ('-inf' if low is None else f'{low:g}') + ', '",
        "                         + ('inf' if high is None else f'{high:g}') + (')' if high_open or high is None else ']'))",
        "                raise ValueError(f'parameter {name}: expected a value in {valid}, received {value!r}')",
    ]
    return lines


def _unpack(der: Derivation, holder: str) -> list[str]:
    p = der.plant
    state = ", ".join(p.state_names)
    names = [x.name for x in p.parameters]
    lines = [f"    {state} = state"]
    if names:
        lines.append(f"    {', '.join(names)} = {', '.join(f'{holder}.{n}' for n in names)}")
    return lines


def _trig_basis(e: sp.Expr) -> sp.Expr:
    """sin(2x), cos(2x), tan(x) written in sin(x), cos(x): fewer trigonometric calls once cse shares them."""
    return sp.expand_trig(e.replace(sp.tan, lambda a: sp.sin(a) / sp.cos(a)))


def _straight_line(outputs: list[tuple[str, sp.Expr, str]], stages: list[list[str]], stage_symbols: list[set],
                   indent: str = "    ") -> list[str]:
    """cse over every output; each line goes in the first stage where every symbol it needs exists.

    ``outputs``: (name, expression, comment), where an expression may use an earlier output
    by its name; ``stages``: the code lines that end each stage (the calls);
    ``stage_symbols``: the symbols that stage's lines make available.
    """
    temps, reduced = sp.cse([_trig_basis(e) for _, e, _ in outputs], symbols=sp.numbered_symbols("_x"),
                            optimizations="basic")
    # Keyed by name: an output's name is the symbol later expressions use (whatever its assumptions).
    nodes = [(t.name, e, "") for t, e in temps] + [(n, e, c) for (n, _, c), e in zip(outputs, reduced)]
    level = {s.name: k + 1 for k, syms in enumerate(stage_symbols) for s in syms}
    defined = {name for name, _, _ in nodes}
    pending, order = list(nodes), []
    while pending:  # topological order, keeping cse's order where it already is one
        for i, (name, e, c) in enumerate(pending):
            needs = {s.name for s in e.free_symbols}
            if all(n in level or n not in defined for n in needs):
                level[name] = max((level.get(n, 0) for n in needs), default=0)
                order.append(pending.pop(i))
                break
        else:
            raise AssertionError(f"cyclic definitions among {[n[0] for n in pending]}")
    lines: list[str] = []
    for k in range(len(stages) + 1):
        lines += [f"{indent}{name} = {_print(e)}" + (f"  # {c}" if c else "") for name, e, c in order if level[name] == k]
        if k < len(stages):
            lines += [f"{indent}{line}" for line in stages[k]]
    return lines


def plant_accelerations(der: Derivation) -> list[tuple[str, sp.Expr, str]]:
    """(name, expression, comment) lines that end in ``<q>_dd`` for each coordinate: the plant's (3).

    One list for every back-end (this module's Python, fmus/native's C); an expression may use
    an earlier line by its name.
    """
    p = der.plant
    if der.mass_matrix is not None:
        # M(q) q'' = Q + b U solved by Cramer's rule: the generated plant reads like (and costs
        # about what) the hand-written one does, where F + G U would repeat det M in every term.
        (n1, n2) = (c.name for c in p.coordinates)
        m11, m12, m22, f1, f2, det = (sp.Symbol(n) for n in ("_m11", "_m12", "_m22", "_f1", "_f2", "_det"))
        return [("_m11", der.mass_matrix[0, 0], "inertia matrix M(q) = d^2 T / dq'^2"),
                ("_m12", der.mass_matrix[0, 1], ""), ("_m22", der.mass_matrix[1, 1], ""),
                ("_f1", der.rhs[0], f"generalised force on {n1}, input included"),
                ("_f2", der.rhs[1], f"generalised force on {n2}, input included"),
                ("_det", m11 * m22 - m12**2, "det M > 0"),
                (f"{n1}_dd", (m22 * f1 - m12 * f2) / det, f"(3): F_{n1} + G_{n1} {p.input.name}"),
                (f"{n2}_dd", (m11 * f2 - m12 * f1) / det, f"(3): F_{n2} + G_{n2} {p.input.name}")]
    else:
        return [(f"{c.name}_dd", f + g * der.u, f"(3): F_{c.name} + G_{c.name} {p.input.name}")
                for c, f, g in zip(p.coordinates, der.F, der.G)]


def plant_module(der: Derivation) -> str:
    """Source of the plant module: ``{Name}Params`` and ``dynamics(t, state, u, params)``."""
    _check_names(der)
    p = der.plant
    cls = f"{p.name}Params"
    units = ", ".join(f"{c.name} [{c.unit}], {c.rate} [{c.unit}/s]" for c in p.coordinates)
    origin = ("Lagrange's equations of the description's T and V, with viscous friction"
              if der.mass_matrix is not None else "the description's F_i and G_i")
    outs = plant_accelerations(der)
    inp = p.input.name
    body = _unpack(der, "params")
    if inp != "u":
        body.append(f"    {inp} = u")
    body += _straight_line(outs, [], [])
    rates = ", ".join(f"{c.rate}, {c.name}_dd" for c in p.coordinates)
    lines = [
        f'"""{p.name}: {p.description}',
        "",
        f"Generated by controllers.design from {Path(p.source).name}; do not edit, regenerate.",
        f"Form (3) of the paper, q'' = F(q, q') + G(q) {inp}, from {origin}.",
        f"State ({', '.join(p.state_names)}): {units}. Input {inp} [{p.input.unit}], a {p.input.kind} on {p.input.acts_on}.",
        '"""',
        "",
        "from __future__ import annotations",
        "",
        "import math",
        "from dataclasses import dataclass",
        "from typing import Sequence",
        "",
        f'__all__ = ["{cls}", "STATE", "INPUT", "dynamics"]',
        "",
        f"STATE = {p.state_names!r}",
        f"INPUT = {inp!r}",
        "",
        "",
        *_params_class(cls, p.parameters, f"Physical parameters of {p.name}"),
        "",
        "",
        f"def dynamics(t: float, state: Sequence[float], u: float, params: {cls}) -> tuple[float, ...]:",
        f'    """State derivative ({rates}) at ``state`` under the input ``u`` [{p.input.unit}]."""',
        *body,
        f"    return ({rates})",
        "",
    ]
    return "\n".join(lines)


def _psi_lines(der: Derivation) -> tuple[list[str], list[str], list[tuple[str, sp.Expr, str]]]:
    """(module-level helper lines, the line computing _psi in the law, or the output computing it)."""
    qn = der.q[-1]
    if der.psi.closed is not None:
        return [], [], [("_psi", der.psi.closed, "psi_1(q_n), closed form, psi_1(q_n*) = 0")]
    nodes, weights = np.polynomial.legendre.leggauss(_QUADRATURE_NODES)
    names = [x.name for x in der.plant.parameters]
    temps, (ratio,) = sp.cse([der.ratio], symbols=sp.numbered_symbols("_x"))
    qn_eq = der.plant.equilibrium[-1]
    helper = [
        f"_GL_NODES = {tuple(float(x) for x in nodes)!r}",
        f"_GL_WEIGHTS = {tuple(float(x) for x in weights)!r}",
        "",
        "",
        f"def _psi_rate({qn}: float, model: \"{der.plant.name}Model\") -> float:",
        '    """psi_1\'(q_n) = G_1 / G_n."""',
        *([f"    {', '.join(names)} = {', '.join(f'model.{n}' for n in names)}"] if names else []),
        *[f"    {t} = {_print(e)}" for t, e in temps],
        f"    return {_print(ratio)}",
        "",
        "",
        f"def _psi_quadrature({qn}: float, model: \"{der.plant.name}Model\") -> float:",
        f'    """psi_1(q_n) = integral of psi_1\' from q_n* = {qn_eq!r}: {der.psi.panels} panels of {_QUADRATURE_NODES}-point',
        f"    Gauss-Legendre; |error| <= {der.psi.error_bound:.3g} for |q_n - q_n*| <= {der.psi.span:g} at the default",
        '    parameters (the classical remainder with max |d^10 psi_1\'/dq_n^10| on the operating range)."""',
        f"    h = ({qn} - {qn_eq!r}) / {der.psi.panels}",
        "    total = 0.0",
        f"    for k in range({der.psi.panels}):",
        f"        mid = {qn_eq!r} + (k + 0.5) * h",
        "        total += sum(w * _psi_rate(mid + 0.5 * h * x, model) for x, w in zip(_GL_NODES, _GL_WEIGHTS))",
        "    return 0.5 * h * total",
    ]
    return helper, [f"_psi = _psi_quadrature({qn}, model)  # psi_1(q_n) by quadrature, psi_1(q_n*) = 0"], []


def law_module(der: Derivation) -> str:
    """Source of the laws module: the nominal model, the NSTSMC (both forms), the linear SMC and the LQR."""
    _check_names(der)
    p = der.plant
    s = der.sliding
    model = f"{p.name}Model"
    qn = p.coordinates[-1]
    helper, psi_line, psi_output = _psi_lines(der)
    outs = [
        *psi_output,
        ("_y", s.y, "(4): y = q_1 - psi_1(q_n)"),
        ("_xi", s.xi, "(6): xi = y - y*"),
        ("_dxi", s.dxi, "(7): xi'"),
        ("_varpi", s.varpi, "(8)-(10): varpi = xi' + phi_1(xi)"),
        ("_ups1", s.ups1, "(13), (48)-(49'): Upsilon_1 = v - y*''/Phi_0 + varpi"),
        ("_dups1", s.lam1, "(49'): Upsilon_1', free of z''"),
        ("_e", s.e, "E: xi'' = Phi (Upsilon_1 - varpi) + E, E = (Phi/Phi_0 - 1) y*'' + W"),
        ("_ups2", s.ups2, "(15), (50): Upsilon_2 = Upsilon_1' + phi_2(Upsilon_1)"),
        ("_a", s.A, "(19): Upsilon_2' = a + (b + d) z''"),
        ("_b", s.b, "(52): b = dv/dz, kept"),
        ("_d", s.d, "d: the part of the z''-coefficient the paper's form leaves out"),
        ("_fbar_n", der.fbarn, "(5): Fbar_n"),
        ("_gbar_n", der.gbarn, "(5): Gbar_n"),
    ]
    stages = [
        psi_line,
        ["_p1, _p1d, _p1dd = p1 = manifold(_xi)  # (8)-(12) via controllers.fixed_time"],
        ["_p2, _p2d, _p2dd = p2 = attractor(_ups1)  # (15)-(16) via controllers.fixed_time"],
    ]
    stage_symbols = [set() if psi_output else {PSI}, set(P1), set(P2)]
    body = _unpack(der, "model") + ["    _r0, _r1, _r2, _r3, _r4 = reference.derivatives(t)"]
    body += _straight_line(outs, stages, stage_symbols)
    body += [
        "    wanted = reaching(_ups2)  # (17), (51)",
        "    zdd = (wanted - _a) / (_b + _d if exact else _b)  # (18), (52): the z'' that makes (17) hold",
        "    u = saturate((zdd - _fbar_n) / _gbar_n, u_max)  # (5): z'' = Fbar_n + Gbar_n U",
        "    return SlidingOutput(u, _y, _xi, _dxi, _varpi, _ups1, _dups1, _e, _ups2, wanted, _b, _d, zdd, _fbar_n, _gbar_n,",
        "                         _fbar_n, _gbar_n)",
    ]
    A_lines = _straight_line([(f"_a{i}{j}", der.A[i, j], "") for i in range(4) for j in range(4)]
                             + [(f"_b{i}", der.B[i, 0], "") for i in range(4)], [], [])
    eq = dict(zip(der.q, p.equilibrium))
    u_eq = _print(der.u_eq)
    q1, q1d, qn_name, qnd = p.state_names
    lines = [
        f'"""{p.name} laws: the paper\'s NSTSMC (both forms), a linear SMC with a boundary layer, an LQR.',
        "",
        f"Generated by controllers.design from {Path(p.source).name}; do not edit, regenerate. The",
        "derivation report (controllers.design.report) gives every expression below in LaTeX.",
        "",
        f"Regular form (4)-(5): y = {q1} - psi_1({qn_name}), z = {qn_name}; y'' = Fbar_1 = Phi v + W with the virtual",
        f"input v = {der.v} (slope +-1 at the equilibrium) and the positive gain Phi. Sliding chain:",
        "Upsilon_1 = v - y*''/Phi_0 + varpi with Phi_0 = Phi at rest, so Upsilon_1' holds no input and",
        "xi'' = Phi (Upsilon_1 - varpi) + E exactly, E = (Phi/Phi_0 - 1) y*'' + W (SlidingOutput.e);",
        "Upsilon_2 = Upsilon_1' + phi_2(Upsilon_1);",
        "Upsilon_2' = a + (b + d) z''. The paper's form (52) divides by b: on the nominal model",
        "Upsilon_2' - reaching = d z'' exactly (SlidingOutput.d). The exact form (exact=True) divides by",
        "b + d and is singular where b + d = 0.",
        '"""',
        "",
        "from __future__ import annotations",
        "",
        "import math",
        "from dataclasses import dataclass",
        "from typing import Callable, NamedTuple, Sequence",
        "",
        "import numpy as np",
        "",
        "from controllers.cart_pendulum import lqr_gain, saturate",
        "from controllers.fixed_time import FixedTimeGains, PhiValue, ReachingGains, phi, reaching_law",
        "from controllers.rbf import RBFEstimator, RBFSettings",
        "from controllers.reference import Reference",
        "",
        f'__all__ = ["{model}", "SlidingOutput", "SlidingLaw", "evaluate", "nstsmc", "linear_smc", '
        '"linearisation", "LQRController"]',
        "",
        f"STATE = {p.state_names!r}",
        f"EQUILIBRIUM = {tuple(v for c, x in zip(p.coordinates, p.equilibrium) for v in (x, 0.0))!r}",
        "",
        "",
        *_params_class(model, p.parameters, f"The controller's nominal model of {p.name}"),
        "",
        "",
        "class SlidingOutput(NamedTuple):",
        '    """One sample of a sliding law on the regular form."""',
        "",
        f"    u: float  # input {p.input.name} [{p.input.unit}], after saturation",
        f"    y: float  # (4) [{p.coordinates[0].unit}]",
        "    xi: float  # (6)",
        "    dxi: float  # (7)",
        "    varpi: float  # (8)",
        "    ups1: float  # (13)",
        "    dups1: float  # Upsilon_1' (49')",
        "    e: float  # E: xi'' = Phi (Upsilon_1 - varpi) + E on the nominal model",
        "    ups2: float  # (15)",
        "    reaching: float  # the Upsilon_2' asked for (17)",
        "    b: float  # coefficient of z'' the law divides by (52)",
        "    d: float  # coefficient of z'' the paper's form leaves out: Upsilon_2' - reaching = d z''",
        "    zdd: float  # the z'' the law asks for (18), (52)",
        "    fbar_n: float  # (5), nominal",
        "    gbar_n: float  # (5), nominal",
        "    f_hat: float  # the Fbar_n the input was computed with: nominal, or the RBF estimate (29)",
        "    g_hat: float  # the Gbar_n the input was computed with",
        "",
        "",
        *helper,
        *([""] * (2 if helper else 0)),
        "def evaluate(",
        "    t: float,",
        "    state: Sequence[float],",
        f"    model: {model},",
        "    reference: Reference,",
        "    manifold: Callable[[float], PhiValue],",
        "    attractor: Callable[[float], PhiValue],",
        "    reaching: Callable[[float], float],",
        "    u_max: float = 0.0,",
        "    exact: bool = False,",
        ") -> SlidingOutput:",
        '    """The sliding chain (4)-(17) and the input at (t, state); no side effects."""',
        *body,
        "",
        "",
        "class SlidingLaw:",
        '    """A two-level sliding law on the regular form; ``step`` has the in-process loop\'s signature.',
        "",
        "    With an ``estimator`` (29)-(39), Fbar_n and Gbar_n in the last line of the law are its",
        "    estimates on (z, z'), and its weights adapt with Upsilon_2 through the gain b, as (39).",
        '    """',
        "",
        f"    def __init__(self, model: {model}, reference: Reference, manifold: Callable[[float], PhiValue],",
        "                 attractor: Callable[[float], PhiValue], reaching: Callable[[float], float],",
        "                 u_max: float = 0.0, exact: bool = False, estimator: RBFEstimator | None = None) -> None:",
        "        if not u_max >= 0.0:",
        "            raise ValueError(f'u_max must be >= 0 (0: no saturation), received {u_max!r}')",
        "        self.model, self.reference, self.u_max, self.exact = model, reference, u_max, exact",
        "        self.manifold, self.attractor, self.reaching, self.estimator = manifold, attractor, reaching, estimator",
        "",
        "    def step(self, t: float, state: Sequence[float], dt: float) -> SlidingOutput:",
        '        """Sample the state at t; the input is held over [t, t + dt]; the estimator (if any) adapts."""',
        "        out = evaluate(t, state, self.model, self.reference, self.manifold, self.attractor, self.reaching,",
        "                       self.u_max, self.exact)",
        "        if self.estimator is None:",
        "            return out",
        "        h = self.estimator.features((state[2], state[3]))",
        "        f_hat, g_hat = self.estimator.estimate(h, out.fbar_n, out.gbar_n)",
        "        asked = (out.zdd - f_hat) / g_hat  # (5) with the estimates (33)",
        "        u = saturate(asked, self.u_max)",
        "        if u == asked:  # (39); the weights are held while the input saturates (conditional integration)",
        "            self.estimator.update(h, out.ups2, out.b, u, dt)",
        "        return out._replace(u=u, f_hat=f_hat, g_hat=g_hat)",
        "",
        "",
        f"def nstsmc(model: {model}, reference: Reference, manifold: FixedTimeGains, attractor: FixedTimeGains,",
        "           reaching: ReachingGains, u_max: float = 0.0, exact: bool = False,",
        "           rbf: RBFSettings | None = None) -> SlidingLaw:",
        '    """The paper\'s fixed-time NSTSMC (8)-(17): phi_1, phi_2 and the reaching law from controllers.fixed_time;',
        '    with ``rbf``, the RBF estimator (29)-(39) of controllers.rbf on (z, z\')."""',
        "    return SlidingLaw(model, reference, lambda s: phi(s, manifold), lambda s: phi(s, attractor),",
        "                      lambda s: reaching_law(s, reaching), u_max, exact,",
        "                      RBFEstimator(rbf) if rbf is not None else None)",
        "",
        "",
        f"def linear_smc(model: {model}, reference: Reference, lambda1: float, lambda2: float, k: float, q: float,",
        "               boundary: float, u_max: float = 0.0) -> SlidingLaw:",
        '    """Linear SMC on the same chain: phi_1 = lambda1 s, phi_2 = lambda2 s,',
        '    Upsilon_2\' = -k sat(Upsilon_2 / boundary) - q Upsilon_2 (boundary layer of half-width ``boundary``)."""',
        "    for name, value in (('lambda1', lambda1), ('lambda2', lambda2), ('k', k), ('boundary', boundary)):",
        "        if not value > 0.0:",
        "            raise ValueError(f'{name} must be > 0, received {value!r}')",
        "    if not q >= 0.0:",
        "        raise ValueError(f'q must be >= 0, received {q!r}')",
        "    return SlidingLaw(model, reference, lambda s: PhiValue(lambda1 * s, lambda1, 0.0),",
        "                      lambda s: PhiValue(lambda2 * s, lambda2, 0.0),",
        "                      lambda s: -k * saturate(s / boundary, 1.0) - q * s, u_max)",
        "",
        "",
        f"def linearisation(model: {model}) -> tuple[np.ndarray, np.ndarray]:",
        f'    """A, B of (3) at the equilibrium, state {p.state_names}, input {p.input.name} = u* there."""',
        *_unpack_params(der),
        *A_lines,
        "    a = np.array([[_a00, _a01, _a02, _a03], [_a10, _a11, _a12, _a13], [_a20, _a21, _a22, _a23], [_a30, _a31, _a32, _a33]], dtype=float)",
        "    return a, np.array([[_b0], [_b1], [_b2], [_b3]], dtype=float)",
        "",
        "",
        "class LQROutput(NamedTuple):",
        '    """One sample of the LQR."""',
        "",
        f"    u: float  # input {p.input.name} [{p.input.unit}], after saturation",
        f"    error: float  # {q1} - y* [{p.coordinates[0].unit}]",
        "",
        "",
        "class LQRController:",
        f'    """LQR on the linearisation at the equilibrium: {p.input.name} = u* - K e,',
        f"    e = ({q1} - y*, {q1d} - y*', {qn_name} - {p.equilibrium[-1]!r}, {qnd}), Q = diag(q), R = r.",
        '    """',
        "",
        f"    def __init__(self, model: {model}, reference: Reference, q: Sequence[float], r: float,",
        "                 u_max: float = 0.0) -> None:",
        "        if len(q) != 4 or min(q) < 0.0 or not r > 0.0:",
        "            raise ValueError(f'LQR weights: expected 4 weights q >= 0 and r > 0, received q = {list(q)}, r = {r!r}')",
        "        self.reference, self.u_max = reference, u_max",
        "        self.gain = tuple(float(k) for k in lqr_gain(*linearisation(model), np.diag(q), np.array([[r]]))[0])",
        *["        " + line.strip() for line in _unpack_params(der)],
        f"        self.u_eq = float({u_eq})",
        "",
        "    def step(self, t: float, state: Sequence[float], dt: float) -> LQROutput:",
        '        """Sample the state at t; the input is held over [t, t + dt]."""',
        f"        {', '.join(p.state_names)} = state",
        "        r0, r1, *_ = self.reference.derivatives(t)",
        "        k1, k2, k3, k4 = self.gain",
        f"        e = ({q1} - r0, {q1d} - r1, {qn_name} - {p.equilibrium[-1]!r}, {qnd})",
        "        u = self.u_eq - (k1 * e[0] + k2 * e[1] + k3 * e[2] + k4 * e[3])",
        "        return LQROutput(saturate(u, self.u_max), e[0])",
        "",
    ]
    return "\n".join(lines)


def _unpack_params(der: Derivation) -> list[str]:
    names = [x.name for x in der.plant.parameters]
    return [f"    {', '.join(names)} = {', '.join(f'model.{n}' for n in names)}"] if names else []


def write_modules(der: Derivation, out_dir: str | Path, extra: dict[str, str] | None = None) -> tuple[Path, ...]:
    """Write the plant and law modules (and any ``extra`` files, name -> text) into ``out_dir``.

    Every text is generated before the first file is written, so a refusal writes nothing.
    Returns the paths, plant module first, then the laws, then the extra files.
    """
    plant_name, law_name = module_names(der.plant.name)
    texts = {f"{plant_name}.py": plant_module(der), f"{law_name}.py": law_module(der), **(extra or {})}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = tuple(out / name for name in texts)
    for path, text in zip(paths, texts.values()):
        path.write_text(text)
    return paths


def import_generated(path: str | Path, name: str | None = None) -> ModuleType:
    """Import a generated module from its file (registered in sys.modules, as dataclasses need)."""
    path = Path(path)
    name = name or f"_generated_{path.stem}_{abs(hash(str(path.resolve())))}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
