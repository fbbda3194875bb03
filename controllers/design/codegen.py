"""Plain Python modules from a :class:`~.derivation.Derivation`: what is plant-specific, and nothing else.

Two modules per plant (docs/designer.md, "What is generated"): the plant's rates
``dynamics(t, state, u, params)``, and the laws' half: the parameter declarations, the
default gains and the straight-line functions ``psi``, ``stage1``, ``stage2``, ``stage3`` and
``linearisation`` that :mod:`controllers.regular_form` (the one runtime: the law's logic, the
RBF estimator, saturation, references, checks) calls. Every function is straight-line and
common-subexpression-eliminated (sympy.cse), with the paper's equation numbers in comments;
the modules import math and :mod:`controllers.parameters`, never sympy.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from types import ModuleType
from typing import Callable

import sympy as sp
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.pycode import PythonCodePrinter

from controllers.parameters import Interval
from controllers.rbf import RBFSettings
from controllers.regular_form import QUADRATURE_NODES

from .derivation import DXI, P1, P2, PSI, R, Derivation, _QUADRATURE_NODES
from .zero_dynamics import Q1DD
from .description import Parameter
from .errors import DescriptionError

__all__ = ["fmi_unit", "plant_accelerations", "zero_dynamics_outputs", "psi_jet_outputs", "plant_module", "law_module",
           "write_modules", "module_names", "import_generated"]

RESERVED = {"t", "state", "u", "r", "params", "p1", "p2", "math", "psi", "psi_rate", "stage1", "stage2", "stage3",
            "linearisation", "dynamics", "gauss_legendre", "Interval", "Parameter", "annotations", "numpy",
            "zero_dynamics", "zero_dynamics_rest", "psi_jet", "jet"}
_RBF_DEFAULTS = RBFSettings(spans=(0.5, 2.0), gamma_f=20.0, gamma_g=0.0)  # the cart-pendulum's rbf_* defaults
assert _QUADRATURE_NODES == QUADRATURE_NODES, "the designer's bound is for the runtime's quadrature"


class _Printer(PythonCodePrinter):
    def __init__(self) -> None:
        super().__init__({"fully_qualified_modules": True, "standard": "python3"})

    def _print_Abs(self, e: sp.Abs) -> str:
        return f"abs({self._print(e.args[0])})"


def _print(e: sp.Expr) -> str:
    return _Printer().doprint(e)


def _print_numpy(e: sp.Expr) -> str:
    """numpy's functions: the zero dynamics are evaluated on a whole collocation grid at once (controllers/shaping.py)."""
    return NumPyPrinter({"fully_qualified_modules": True}).doprint(e)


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


def _trig_basis(e: sp.Expr) -> sp.Expr:
    """sin(2x), cos(2x), tan(x) written in sin(x), cos(x): fewer trigonometric calls once cse shares them."""
    return sp.expand_trig(e.replace(sp.tan, lambda a: sp.sin(a) / sp.cos(a)))


def fmi_unit(unit: str) -> str:
    """A description unit as the FMUs write it: ``N s/m`` -> ``N.s/m`` (the hand-written FMUs' style)."""
    return ".".join(unit.split())


def _number(value: float) -> str:
    return repr(float(value)) if math.isfinite(value) else ("math.inf" if value > 0 else "-math.inf")


def _interval(p: Parameter) -> str:
    """The declaration's valid range as Python source: ``Interval(low=0.0)``, open or closed bounds."""
    low, low_open = (p.greater_than, True) if p.greater_than is not None else (p.minimum, False)
    high, high_open = (p.less_than, True) if p.less_than is not None else (p.maximum, False)
    interval = Interval(-math.inf if low is None else float(low), math.inf if high is None else float(high),
                        low is None or low_open, high is None or high_open)
    default = Interval()
    fields = [f"{name}={_number(value) if isinstance(value, float) else repr(value)}"
              for name in ("low", "high", "low_open", "high_open")
              if (value := getattr(interval, name)) != getattr(default, name)]
    return f"Interval({', '.join(fields)})"


def _function(signature: str, doc: str, outputs: list[tuple[str, sp.Expr, str]], inputs: set[str],
              unpack: list[str], returns: str, printer: Callable[[sp.Expr], str] = _print) -> list[str]:
    """One straight-line function: ``unpack`` lines, then the cse'd ``outputs`` in dependency order, then ``returns``.

    ``outputs``: (name, expression, comment), where an expression may use an earlier output by
    its name; every other symbol must be one of ``inputs`` (the arguments, once unpacked).
    """
    temps, reduced = sp.cse([_trig_basis(e) for _, e, _ in outputs], symbols=sp.numbered_symbols("_x"),
                            optimizations="basic")
    # Keyed by name: an output's name is the symbol later expressions use (whatever its assumptions).
    nodes = [(t.name, e, "") for t, e in temps] + [(n, e, c) for (n, _, c), e in zip(outputs, reduced)]
    defined = {name for name, _, _ in nodes}
    free = {s.name for _, e, _ in nodes for s in e.free_symbols} - defined
    if not free <= inputs:
        raise AssertionError(f"{signature}: the expressions need {sorted(free - inputs)}, which are no input")
    done: set[str] = set()
    pending, order = list(nodes), []
    while pending:  # topological order, keeping cse's order where it already is one
        for i, (name, e, c) in enumerate(pending):
            if all(s.name in done or s.name not in defined for s in e.free_symbols):
                done.add(name)
                order.append(pending.pop(i))
                break
        else:
            raise AssertionError(f"cyclic definitions among {[n[0] for n in pending]}")
    used = free | {s.name for _, e, _ in nodes for s in e.free_symbols}
    lines = [f"def {signature}:", f'    """{doc}"""']
    lines += [f"    {line}" for line in unpack if any(n.strip() in used for n in line.split("=")[0].split(","))]
    lines += [f"    {name} = {printer(e)}" + (f"  # {c}" if c else "") for name, e, c in order]
    return lines + [f"    return {returns}"]


def _unpack_params(der: Derivation, holder: str = "params") -> list[str]:
    """One line per parameter: the generated functions read them as attributes, as C reads a struct's fields."""
    return [f"{x.name} = {holder}.{x.name}" for x in der.plant.parameters]


def _inputs(der: Derivation, *extra) -> set[str]:
    return {*der.plant.state_names, *(x.name for x in der.plant.parameters), *(s.name for group in extra for s in group)}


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


def zero_dynamics_outputs(der: Derivation) -> tuple[list[tuple[str, sp.Expr, str]], list[tuple[str, sp.Expr, str]]]:
    """(the lines of ``zero_dynamics``, the lines of ``zero_dynamics_rest``): (name, expression, comment), each one cse.

    One list for every back-end (this module's Python, fmus/native's C), as :func:`plant_accelerations`;
    both empty where shaping is refused (``der.zero.refusal``).
    """
    zero = der.zero
    if zero is None or zero.refusal:
        return [], []
    return ([("_zdd", zero.accel, "z'' = (x*'' - psi_1''(z) z'^2 - Fbar_1) / psi_1'(z), q_1 on x*")],
            [("_a2", zero.a2, f"a^2 = -psi_1'(z*) / (dFbar_1/dz at rest): {zero.kind}")])


def psi_jet_outputs(der: Derivation) -> list[tuple[str, sp.Expr, str]]:
    """The lines of ``psi_jet`` (:func:`.zero_dynamics.psi_jet`): ``_psi0`` .. ``_psi4``, one cse, in
    ``der.zero.arguments`` and the parameters; one list for every back-end, as :func:`zero_dynamics_outputs`.
    Empty where there is no jet (shaping refused, or psi_1 by quadrature)."""
    zero = der.zero
    if zero is None or zero.refusal or zero.jet is None:
        return []
    return [(f"_psi{n}", e, f"d^{n}/dt^{n} psi_1(z(t)) along (Z)" if n else "psi_1(z)") for n, e in enumerate(zero.jet)]


def _zero_dynamics_functions(der: Derivation) -> list[str]:
    """``zero_dynamics`` and ``zero_dynamics_rest`` (controllers/design/zero_dynamics.py), or nothing if refused."""
    accel, rest = zero_dynamics_outputs(der)
    if not accel:
        return []
    state = [f"{', '.join(der.plant.state_names)} = state"]
    return [
        "",
        "",
        *_function(f"zero_dynamics(state, {Q1DD.name}, params)",
                   "z'' while q_1 moves on x*(t): state = (x*, x*', z, z'), _q1dd = x*''; floats or numpy arrays.",
                   accel, _inputs(der, [Q1DD]), state + _unpack_params(der), "_zdd", _print_numpy),
        "",
        "",
        *_function("zero_dynamics_rest(params)", "a^2 of the linearised zero dynamics z'' = (z - z*)/a^2 + ...: "
                   "> 0 a saddle, < 0 a centre.", rest, _inputs(der), _unpack_params(der), "_a2"),
        *_psi_jet_function(der),
    ]


def _psi_jet_function(der: Derivation) -> list[str]:
    """``psi_jet(jet, params)``: psi_1 and its four time derivatives along (Z) (a centre's step, controllers/shaping.py)."""
    outputs = psi_jet_outputs(der)
    if not outputs:
        return []
    names = ", ".join(s.name for s in der.zero.arguments)
    doc = (f"(psi, psi', psi'', psi''', psi'''') of psi_1(z(t)) along (Z): jet = ({names}) = (z, z', x*, x*', "
           "x*'', x*''', x*''''); floats.")
    return ["", "", *_function("psi_jet(jet, params)", doc, outputs, _inputs(der, der.zero.arguments),
                               [f"{names} = jet", *_unpack_params(der)],
                               f"({', '.join(name for name, _, _ in outputs)})")]


def plant_module(der: Derivation) -> str:
    """Source of the plant module: ``dynamics(t, state, u, params)``, the rates of (3), and nothing else."""
    _check_names(der)
    p = der.plant
    units = ", ".join(f"{c.name} [{c.unit}], {c.rate} [{c.unit}/s]" for c in p.coordinates)
    origin = ("Lagrange's equations of the description's T and V, with viscous friction"
              if der.mass_matrix is not None else "the description's F_i and G_i")
    outs = plant_accelerations(der)
    inp = p.input.name
    rates = ", ".join(f"{c.rate}, {c.name}_dd" for c in p.coordinates)
    unpack = [f"{', '.join(p.state_names)} = state", *([f"{inp} = u"] if inp != "u" else []), *_unpack_params(der)]
    lines = [
        f'"""{p.name}: {p.description}',
        "",
        f"Generated by controllers.design from {Path(p.source).name}; do not edit, regenerate.",
        f"Form (3) of the paper, q'' = F(q, q') + G(q) {inp}, from {origin}.",
        f"State ({', '.join(p.state_names)}): {units}. Input {inp} [{p.input.unit}], a {p.input.kind} on {p.input.acts_on}.",
        "The parameters and their ranges: PARAMETERS of the laws module.",
        '"""',
        "",
        "from __future__ import annotations",
        "",
        "import math",
        "",
        '__all__ = ["dynamics"]',
        "",
        "",
        *_function("dynamics(t, state, u, params)", f"State derivative ({rates}) under the input u [{p.input.unit}].",
                   outs, _inputs(der) | {inp}, unpack, f"({rates})"),
        "",
    ]
    return "\n".join(lines)


def _gains(der: Derivation) -> dict:
    """The description's gains as the runtime's tables read them (controllers.regular_form.tables)."""
    g = der.plant.gains
    fixed = ("alpha", "beta", "mu", "eta", "rho", "eps")
    rbf = g.rbf or _RBF_DEFAULTS
    return {
        "manifold": {k: float(getattr(g.manifold, k)) for k in fixed},
        "attractor": {k: float(getattr(g.attractor, k)) for k in fixed},
        "reaching": {k: float(getattr(g.reaching, k)) for k in ("alpha", "beta", "mu", "eta")},
        "rbf": {"on": g.rbf is not None, "nodes": int(rbf.nodes), "spans": tuple(float(s) for s in rbf.spans),
                **{k: float(getattr(rbf, k)) for k in ("width", "gamma_f", "gamma_g", "sigma", "w_max", "g_low",
                                                         "g_high")}},
        "smc": {k: float(getattr(g.smc, k)) for k in ("lambda1", "lambda2", "k", "q", "boundary")},
        "lqr": {"q": tuple(float(w) for w in g.lqr.q), "r": float(g.lqr.r)},
    }


def _psi_function(der: Derivation) -> list[str]:
    """``psi(q_n, params)``: the closed form, or the runtime's quadrature over the generated ``psi_rate``."""
    qn = der.q[-1]
    unpack = _unpack_params(der)
    if der.psi.closed is not None:
        return _function(f"psi({qn}, params)", "psi_1(q_n), closed form, psi_1(q_n*) = 0.",
                         [("_psi", der.psi.closed, "")], _inputs(der), unpack, "_psi")
    qn_eq = float(der.plant.equilibrium[-1])
    rate = _function(f"psi_rate({qn}, params)", "psi_1'(q_n) = G_1 / G_n.", [("_rate", der.ratio, "")],
                     _inputs(der), unpack, "_rate")
    return [
        f"PSI_PANELS = {der.psi.panels}  # Gauss-Legendre panels: |error| <= {der.psi.error_bound:.3g} for "
        f"|q_n - q_n*| <= {der.psi.span:g}",
        "",
        "",
        *rate,
        "",
        "",
        f"def psi({qn}, params):",
        f'    """psi_1(q_n) = integral of psi_1\' from q_n* = {qn_eq!r}: PSI_PANELS panels of {QUADRATURE_NODES}-point',
        f"    Gauss-Legendre; |error| <= {der.psi.error_bound:.3g} for |q_n - q_n*| <= {der.psi.span:g} at the default",
        '    parameters (the classical remainder with max |d^10 psi_1\'/dq_n^10| on the operating range)."""',
        f"    return gauss_legendre(psi_rate, {qn_eq!r}, {qn}, PSI_PANELS, params)",
    ]


def law_module(der: Derivation) -> str:
    """Source of the laws module: declarations, default gains, and the straight-line stages the runtime calls."""
    _check_names(der)
    p = der.plant
    s = der.sliding
    q1, q1d, qn_name, qnd = p.state_names
    state = [f"{', '.join(p.state_names)} = state"]
    params = _unpack_params(der)
    refs = [f"{', '.join(r.name for r in R)} = r"]
    p1 = [f"{', '.join(x.name for x in P1)} = p1"]
    p2 = [f"{', '.join(x.name for x in P2)} = p2"]
    stage1 = _function(
        "stage1(state, r, params, _psi)", "(y, xi, xi'): (4), (6), (7), given psi_1(q_n).",
        [("_y", s.y, "(4): y = q_1 - psi_1(q_n)"), ("_xi", s.xi, "(6): xi = y - y*"), ("_dxi", s.dxi, "(7): xi'")],
        _inputs(der, R, [PSI]), state + refs + params, "(_y, _xi, _dxi)")
    stage2 = _function(
        "stage2(state, r, params, _dxi, p1)", "(varpi, Upsilon_1): (8)-(10), (13), given xi' and phi_1(xi).",
        [("_varpi", s.varpi, "(8)-(10): varpi = xi' + phi_1(xi)"),
         ("_ups1", s.ups1, "(13), (48)-(49'): Upsilon_1 = v - y*''/Phi_0 + varpi")],
        _inputs(der, R, [DXI], P1), state + refs + params + p1, "(_varpi, _ups1)")
    stage3 = _function(
        "stage3(state, r, params, _dxi, p1, p2)",
        "(Upsilon_1', E, Upsilon_2, a, b, d, Fbar_n, Gbar_n), given xi', phi_1(xi) and phi_2(Upsilon_1).",
        [("_dups1", s.lam1, "(49'): Upsilon_1', free of z''"),
         ("_e", s.e, "E: xi'' = Phi (Upsilon_1 - varpi) + E, E = (Phi/Phi_0 - 1) y*'' + W"),
         ("_ups2", s.ups2, "(15), (50): Upsilon_2 = Upsilon_1' + phi_2(Upsilon_1)"),
         ("_a", s.A, "(19): Upsilon_2' = a + (b + d) z''"),
         ("_b", s.b, "(52): b = dv/dz, kept"),
         ("_d", s.d, "d: the part of the z''-coefficient the paper's form leaves out"),
         ("_fbar_n", der.fbarn, "(5): Fbar_n"),
         ("_gbar_n", der.gbarn, "(5): Gbar_n")],
        _inputs(der, R, [DXI], P1, P2), state + refs + params + p1 + p2,
        "(_dups1, _e, _ups2, _a, _b, _d, _fbar_n, _gbar_n)")
    lin = _function(
        "linearisation(params)", f"(A row-major, B, U*) of (3) at the equilibrium, state {p.state_names}.",
        [*((f"_a{i}{j}", der.A[i, j], "") for i in range(4) for j in range(4)),
         *((f"_b{i}", der.B[i, 0], "") for i in range(4)), ("_u_eq", der.u_eq, "U* holding the equilibrium")],
        _inputs(der), params,
        "((" + ", ".join(f"_a{i}{j}" for i in range(4) for j in range(4)) + "), ("
        + ", ".join(f"_b{i}" for i in range(4)) + "), _u_eq)")
    coordinates = tuple((c.name, c.rate, fmi_unit(c.unit), c.description) for c in p.coordinates)
    ref = p.reference
    reference = {"y_ref": float(ref.offset), "ref_shape": int(ref.shape), "ref_amplitude": float(ref.amplitude),
                 "ref_period": float(ref.period), "ref_start": float(ref.start)}
    declarations = [f"    {x.name!r}: Parameter({float(x.default)!r}, {fmi_unit(x.unit)!r}, {x.description!r}, "
                    f"{_interval(x)})," for x in p.parameters]
    gains = _gains(der)
    zero = der.zero
    shaping = not zero.refusal
    lines = [
        f'"""{p.name}: the plant-specific half of its laws (the runtime: controllers.regular_form).',
        "",
        f"Generated by controllers.design from {Path(p.source).name}; do not edit, regenerate. The",
        "derivation report (controllers.design.report) gives every expression below in LaTeX.",
        "",
        f"Regular form (4)-(5): y = {q1} - psi_1({qn_name}), z = {qn_name}; y'' = Phi v + W with the virtual input",
        f"v = {der.v} and the positive gain Phi; Upsilon_1 = v - y*''/Phi_0 + varpi, Phi_0 = {der.phi_rest}.",
        '"""',
        "",
        "from __future__ import annotations",
        "",
        "import math",
        *(["", "import numpy"] if shaping else []),
        "",
        "from controllers.parameters import Interval, Parameter",
        *(["from controllers.regular_form import gauss_legendre"] if der.psi.closed is None else []),
        "",
        '__all__ = ["NAME", "DESCRIPTION", "COORDINATES", "STATE", "INPUT", "EQUILIBRIUM", "DOMAIN", "PARAMETERS", "GAINS",',
        '           "REFERENCE", "STOP_TIME", "ZERO_DYNAMICS", "SHAPING_REFUSAL", "psi", "stage1", "stage2", "stage3",',
        '           "linearisation"' + (', "zero_dynamics", "zero_dynamics_rest"' if shaping else "")
        + (', "psi_jet"]' if psi_jet_outputs(der) else "]"),
        "",
        f"NAME = {p.name!r}",
        f"DESCRIPTION = {p.description!r}",
        f"COORDINATES = {coordinates!r}",
        f"STATE = {p.state_names!r}",
        f"INPUT = {(p.input.name, fmi_unit(p.input.unit), p.input.description)!r}",
        f"EQUILIBRIUM = {tuple(float(v) for x in p.equilibrium for v in (x, 0.0))!r}",
        f"DOMAIN = {({c.name: (float(c.range[0]), float(c.range[1])) for c in p.coordinates if c.range is not None})!r}"
        "  # the declared operating ranges, where Gbar_n != 0 was checked: the laws' domain",
        "PARAMETERS = {",
        *declarations,
        "}",
        "GAINS = {",
        *(f"    {kind!r}: {values!r}," for kind, values in gains.items()),
        "}",
        f"REFERENCE = {reference!r}",
        f"STOP_TIME = {float(p.stop_time)!r}",
        f"ZERO_DYNAMICS = {zero.kind!r}  # of q_n with q_1 on x*(t): 'saddle', 'centre', or '' (shaping refused)",
        f"SHAPING_REFUSAL = {zero.refusal!r}  # why ref_target = 0 is refused ('' where it is not)",
        "",
        "",
        *_psi_function(der),
        "",
        "",
        *stage1,
        "",
        "",
        *stage2,
        "",
        "",
        *stage3,
        "",
        "",
        *lin,
        *_zero_dynamics_functions(der),
        "",
    ]
    return "\n".join(lines)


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
