"""The plant-specific C of a native twin: ``model.c`` from a :class:`~controllers.design.derivation.Derivation`.

What it writes is only what differs between plants: the plant's right-hand side, psi_1, the
three stages of the sliding chain (stage 1: psi, y, xi, xi'; stage 2: varpi, Upsilon_1;
stage 3: Upsilon_1', E, Upsilon_2, a, b, d, Fbar_n, Gbar_n), the linearisation and u*, all
from the same sympy expressions as the Python modules (sympy's C99 printer after ``cse``),
and the tables: every variable of the pythonfmu twin's model description (so the two FMUs
have one list of variables), the checks in the order the Python FMU makes them, the roles the
runtime reads by meaning and the controller's domain (every declared coordinate range, as the
Python adapter's, controllers/domain.py). Everything else (the FMI entry points,
the laws, the RBF estimator, RK4, the references, the checks' wording) is the hand-written
runtime in ``fmus/native/runtime/``, the same for every plant.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import sympy as sp
from sympy.printing.c import C99CodePrinter

from controllers.design.codegen import _trig_basis, plant_accelerations
from controllers.design.derivation import P1, P2, PSI, R, Derivation

__all__ = ["model_source", "ROLES"]

ROLES = (
    "NS_MAX_SUBSTEP",
    "NS_SAMPLE_PERIOD", "NS_Y_REF", "NS_REF_SHAPE", "NS_REF_AMPLITUDE", "NS_REF_PERIOD", "NS_REF_START", "NS_U_MAX",
    "NS_ALPHA1", "NS_BETA1", "NS_MU1", "NS_ETA1", "NS_RHO1", "NS_EPS1",
    "NS_ALPHA2", "NS_BETA2", "NS_MU2", "NS_ETA2", "NS_RHO2", "NS_EPS2",
    "NS_ALPHA_BAR", "NS_BETA_BAR", "NS_MU_BAR", "NS_ETA_BAR",
    "NS_RBF_ON", "NS_RBF_NODES", "NS_RBF_SPAN_Z", "NS_RBF_SPAN_ZD", "NS_RBF_WIDTH", "NS_RBF_GAMMA_F", "NS_RBF_GAMMA_G",
    "NS_RBF_SIGMA", "NS_RBF_W_MAX", "NS_RBF_G_LOW", "NS_RBF_G_HIGH",
    "NS_LAMBDA1", "NS_LAMBDA2", "NS_K", "NS_Q", "NS_BOUNDARY",
    "NS_Q_W0", "NS_Q_W1", "NS_Q_W2", "NS_Q_W3", "NS_R_U",
    "NS_OUT_Y", "NS_OUT_XI", "NS_OUT_VARPI", "NS_OUT_UPS1", "NS_OUT_UPS2", "NS_OUT_REACHING", "NS_OUT_D", "NS_OUT_E",
    "NS_OUT_F_HAT", "NS_OUT_G_HAT", "NS_OUT_ERROR",
)
"""enum ns_role of fmus/native/runtime/ns_runtime.h, in its order (tests/test_native.py reads both)."""

_FIXED = ("alpha", "beta", "mu", "eta", "rho", "eps")
_FIXED_CHECKS = ("> 0", "> 0", "> 1", "in (0, 1)", "in (0, 1)", "in (1, 2)")
_KIND = {None: "NS_PLANT", "nstsmc": "NS_NSTSMC", "smc": "NS_SMC", "lqr": "NS_LQR"}
_TYPES = {"Real": "NS_REAL", "Integer": "NS_INTEGER", "Boolean": "NS_BOOLEAN"}
_CAUSALITY = {"parameter": "NS_PARAMETER", "input": "NS_INPUT", "output": "NS_OUTPUT"}


class _Printer(C99CodePrinter):
    """C99 with the description's symbols under their C names.

    The renaming happens here, in the printer, not on the expressions: sympy orders the terms
    of a sum by the symbols' names, and the C must add in the order the Python law does.
    """

    def __init__(self, rename: dict[str, str]) -> None:
        super().__init__()
        self._rename = rename

    def _print_Symbol(self, e: sp.Symbol) -> str:
        return self._rename.get(e.name, e.name)

    def _print_Abs(self, e: sp.Abs) -> str:
        return f"fabs({self._print(e.args[0])})"


_PRINTER: list[_Printer] = []


def _c(e: sp.Expr) -> str:
    return _PRINTER[-1].doprint(e)


def _number(x: float) -> str:
    if math.isinf(x):
        return "HUGE_VAL" if x > 0 else "-HUGE_VAL"
    return repr(float(x))


def _string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


class _Names:
    """C names of the description's symbols: parameters P_<name> = p[i], states X_<name> = x[i]."""

    def __init__(self, der: Derivation) -> None:
        plant = der.plant
        self.params = {x.symbol: (f"P_{x.name}", i) for i, x in enumerate(plant.parameters)}
        states = [s for c in plant.coordinates for s in (c.symbol, c.rate_symbol)]
        self.states = {s: (f"X_{s.name}", i) for i, s in enumerate(states)}
        self.refs = {r: (r.name, i) for i, r in enumerate(R)}
        self.c_names = {s.name: n for table in (self.params, self.states) for s, (n, _) in table.items()}
        self.c_names[der.u.name] = "u"
        _PRINTER[:] = [_Printer(self.c_names)]

    def used(self, symbols: set[str]) -> set[str]:
        """The C names of ``symbols`` (names of sympy symbols)."""
        return {self.c_names.get(n, n) for n in symbols}

    def unpack(self, used: set[str], chain: Sequence[str] = ()) -> list[str]:
        """The local constants a function's lines use: parameters, states, references, earlier chain values."""
        lines = [f"    const double {n} = p[{i}];" for n, i in self.params.values() if n in used]
        lines += [f"    const double {n} = x[{i}];" for n, i in self.states.values() if n in used]
        lines += [f"    const double {n} = r[{i}];" for n, i in self.refs.values() if n in used]
        for name in chain:
            if name in used:
                lines.append(f"    const double {name} = {_CHAIN[name]};")
        return lines


# The chain's symbols (controllers.design.derivation) -> where the runtime keeps them (ns_chain).
_CHAIN = {"_psi": "c->psi", "_y": "c->y", "_xi": "c->xi", "_dxi": "c->dxi", "_p1": "c->p1[0]", "_p1d": "c->p1[1]",
          "_p1dd": "c->p1[2]", "_varpi": "c->varpi", "_ups1": "c->ups1", "_p2": "c->p2[0]", "_p2d": "c->p2[1]",
          "_p2dd": "c->p2[2]", "_dups1": "c->dups1"}


def _straight_line(outputs: list[tuple[str, sp.Expr]], names: _Names) -> tuple[list[str], set[str]]:
    """cse over ``outputs`` (name, expression; a later one may use an earlier one's name): C lines, names used."""
    exprs = [_trig_basis(sp.sympify(e)) for _, e in outputs]
    temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("_x"), optimizations="basic")
    nodes = [(t.name, e) for t, e in temps] + [(n, e) for (n, _), e in zip(outputs, reduced)]
    defined = {n for n, _ in nodes}
    done: set[str] = set()
    lines: list[str] = []
    used: set[str] = set()
    pending = list(nodes)
    while pending:  # topological order, keeping cse's where it is one
        for i, (name, e) in enumerate(pending):
            needs = {s.name for s in e.free_symbols}
            if all(n in done or n not in defined for n in needs):
                used |= names.used(needs - defined)
                lines.append(f"    const double {name} = {_c(e)};")
                done.add(name)
                pending.pop(i)
                break
        else:
            raise AssertionError(f"cyclic definitions among {[n for n, _ in pending]}")
    return lines, used


def _plant_functions(der: Derivation, names: _Names) -> list[str]:
    outs = [(n, e) for n, e, _ in plant_accelerations(der)]
    coords = der.plant.coordinates
    stores = []
    for k, c in enumerate(coords):
        stores += [f"    dx[{2 * k}] = X_{c.rate};", f"    dx[{2 * k + 1}] = {c.name}_dd;"]
    rates = {f"X_{c.rate}" for c in coords}
    lines, used = _straight_line(outs, names)
    body = names.unpack(used | rates) + lines + stores
    if "u" not in used:
        body.insert(0, "    (void)u;")
    return ["/* (3): the state derivative at x under the input u (fmus/integrate.py's f) */",
            "static void rhs(const double *p, const double *x, double u, double *dx)", "{", *body, "}", ""]


def _psi(der: Derivation, names: _Names) -> tuple[list[str], list[str], list[tuple[str, sp.Expr]]]:
    """(functions before the stages, lines that compute _psi in stage 1, or the output that does)."""
    if der.psi.closed is not None:
        return [], [], [("_psi", der.psi.closed)]
    qn_name = names.states[der.plant.coordinates[-1].symbol][0]
    temps, (rate,) = sp.cse([der.ratio], symbols=sp.numbered_symbols("_x"))  # as codegen.py's _psi_rate
    lines = [f"    const double {t.name} = {_c(e)};" for t, e in temps] + [f"    return {_c(rate)};"]
    used = names.used({x.name for e in [*(e for _, e in temps), rate] for x in e.free_symbols})
    fn = ["/* psi_1'(q_n) = G_1 / G_n */", f"static double psi_rate(const double *p, double {qn_name})", "{",
          *names.unpack(used - {qn_name}), *lines, "}", ""]
    call = [f"    const double _psi = ns_gauss_legendre(psi_rate, p, {_number(der.plant.equilibrium[-1])}, {qn_name}, "
            f"{der.psi.panels});  /* |error| <= {der.psi.error_bound:.3g} */"]
    return fn, call, []


def _ordered(outputs: list[tuple[str, sp.Expr]], names: _Names,
             levels: dict[str, int]) -> list[tuple[str, sp.Expr, int]]:
    """cse over every output at once, as controllers/design/codegen.py's _straight_line: (name, expr, level).

    A line's level is the highest of the levels of what it uses (``levels``: the symbols each
    stage's runtime call provides); the same cse as the Python law, so both compute alike.
    """
    exprs = [_trig_basis(sp.sympify(e)) for _, e in outputs]
    temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("_x"), optimizations="basic")
    nodes = [(t.name, e) for t, e in temps] + [(n, e) for (n, _), e in zip(outputs, reduced)]
    defined = {n for n, _ in nodes}
    level = dict(levels)
    order: list[tuple[str, sp.Expr, int]] = []
    pending = list(nodes)
    while pending:
        for i, (name, e) in enumerate(pending):
            needs = {x.name for x in e.free_symbols}
            if all(n in level or n not in defined for n in needs):
                level[name] = max((level.get(n, 0) for n in needs), default=0)
                order.append((name, e, level[name]))
                pending.pop(i)
                break
        else:
            raise AssertionError(f"cyclic definitions among {[n for n, _ in pending]}")
    return order


def _sliding_functions(der: Derivation, names: _Names) -> list[str]:
    s = der.sliding
    helper, psi_call, psi_out = _psi(der, names)
    outputs = psi_out + [("_y", s.y), ("_xi", s.xi), ("_dxi", s.dxi), ("_varpi", s.varpi), ("_ups1", s.ups1),
                         ("_dups1", s.lam1), ("_e", s.e), ("_ups2", s.ups2), ("_a", s.A), ("_b", s.b), ("_d", s.d),
                         ("_fbar_n", der.fbarn), ("_gbar_n", der.gbarn)]
    levels = {x.name: 2 for x in P1} | {x.name: 3 for x in P2} | ({} if psi_out else {PSI.name: 1})
    order = _ordered(outputs, names, levels)
    outputs_named = {n for n, _ in outputs}
    by_name = {n: (e, lv) for n, e, lv in order}
    stored = {"_psi": 1, "_y": 1, "_xi": 1, "_dxi": 1, "_varpi": 2, "_ups1": 2}  # kept in ns_chain by stage
    out = list(helper)
    for k in (1, 2, 3):
        lo = 0 if k == 1 else k
        wanted = {n for n, _, lv in order if lo <= lv <= k and n in outputs_named}
        if k == 1 and not psi_out:
            wanted.discard("_psi")
        # the earlier levels' temporaries a line needs are computed again (the stored values are read)
        needed, stack = set(), list(wanted)
        while stack:
            n = stack.pop()
            if n in needed or n not in by_name:
                continue
            if n not in wanted and n in stored and stored[n] < k:
                continue
            needed.add(n)
            stack += [x.name for x in by_name[n][0].free_symbols]
        lines, used = [], set()
        for n, e, lv in order:
            if n in needed:
                used |= names.used({x.name for x in e.free_symbols})
                lines.append(f"    const double {n} = {_c(e)};")
        if k == 1 and psi_call:
            used.add(names.states[der.plant.coordinates[-1].symbol][0])
            used.add("p")
        chain = tuple(n for n in _CHAIN if n not in needed and not (k == 1 and n == "_psi" and psi_call))
        body = names.unpack(used, chain if k > 1 else ())
        body += (psi_call if k == 1 else []) + lines
        body += [f"    c->{n[1:]} = {n};" for n, _, lv in order if n in wanted and n.lstrip("_") in _FIELDS]
        if k == 1 and psi_call:
            body.append("    c->psi = _psi;")
        for arg, table in (("p", names.params.values()), ("x", names.states.values()), ("r", names.refs.values())):
            if not any(n in used for n, _ in table) and not (arg == "p" and "p" in used):
                body.insert(0, f"    (void){arg};")
        out += [f"/* stage {k} of the chain (4)-(19) */",
                f"static void stage{k}(const double *p, const double *x, const double *r, ns_chain *c)", "{", *body,
                "}", ""]
    out += _lqr_functions(der, names)
    return out


_FIELDS = {"psi", "y", "xi", "dxi", "varpi", "ups1", "dups1", "e", "ups2", "a", "b", "d", "fbar_n", "gbar_n"}


def _lqr_functions(der: Derivation, names: _Names) -> list[str]:
    outs = [(f"_a{i}{j}", der.A[i, j]) for i in range(4) for j in range(4)] + [(f"_b{i}", der.B[i, 0]) for i in range(4)]
    lines, used = _straight_line(outs, names)
    stores = [f"    a[{4 * i + j}] = _a{i}{j};" for i in range(4) for j in range(4)] + [f"    b[{i}] = _b{i};" for i in range(4)]
    body = names.unpack(used) + lines + stores
    if not any(n in used for n, _ in names.params.values()):
        body.insert(0, "    (void)p;")
    u_lines, u_used = _straight_line([("_u_eq", der.u_eq)], names)
    u_body = names.unpack(u_used) + u_lines + ["    return _u_eq;"]
    if not any(n in u_used for n, _ in names.params.values()):
        u_body.insert(0, "    (void)p;")
    return ["/* A, B of (3) at the equilibrium (the LQR's linearisation) */",
            "static void linearisation(const double *p, double *a, double *b)", "{", *body, "}", "",
            "/* the input that holds the equilibrium */", "static double u_eq(const double *p)", "{", *u_body, "}", ""]


def _bounds(low: float | None, low_open: bool, high: float | None, high_open: bool) -> str:
    return (f"{int(low is not None)}, {int(low_open)}, {int(high is not None)}, {int(high_open)}, "
            f"{_number(low if low is not None else 0.0)}, {_number(high if high is not None else 0.0)}")


def _interval(vr: int, label: str, low=None, low_open=True, high=None, high_open=True) -> str:
    return f"    {{{vr}, NS_INTERVAL, {_string(label)}, \"\", {_bounds(low, low_open, high, high_open)}, 0, -1}},"


def _require(vr: int, label: str, expected: str, low=None, low_open=True, high=None, high_open=True,
             finite: bool = False, when: int = -1) -> str:
    return (f"    {{{vr}, NS_REQUIRE, {_string(label)}, {_string(expected)}, {_bounds(low, low_open, high, high_open)}, "
            f"{int(finite)}, {when}}},")


def _description_bounds(x: Any) -> tuple:
    low = x.greater_than if x.greater_than is not None else x.minimum
    high = x.less_than if x.less_than is not None else x.maximum
    return (None if low is None else float(low), x.greater_than is not None or low is None,
            None if high is None else float(high), x.less_than is not None or high is None)


def _checks(p: Any, kind: str | None, vr: dict[str, int]) -> list[str]:
    """The checks in the order the Python FMU makes them (fmus/slave.py, the generated params.py and law.py)."""
    plant = p.plant
    if kind is None:
        rows = [_interval(vr[x.name], x.name, *_description_bounds(x)) for x in plant.parameters]
        rows += [_interval(vr[f"{name}0"], f"{name}0") for name, _, _ in p.states]
        return rows + [_interval(vr["max_substep"], "max_substep", 0.0, True)]
    rows = [_require(vr["sample_period"], "sample_period", ">= 0 and finite (0: every step)", 0.0, False, finite=True)]
    rows += [_interval(vr[f"{x.name}_nom"], x.name, *_description_bounds(x)) for x in plant.parameters]
    rows += [_require(vr["ref_shape"], "shape", "one of [0, 1, 2]", 0.0, False, 2.0, False),
             _require(vr["ref_period"], "period", "> 0", 0.0, True)]
    u_max = _require(vr[f"{p.u.name}_max"], "u_max", ">= 0 (0: no saturation)", 0.0, False)
    if kind == "nstsmc":
        on = vr["rbf_on"]
        z, zd = p.z.name, p.z.rate
        rows += [_require(vr[f"rbf_span_{z}"], "rbf span 0", "> 0", 0.0, True, when=on),
                 _require(vr[f"rbf_span_{zd}"], "rbf span 1", "> 0", 0.0, True, when=on),
                 _require(vr["rbf_nodes"], "rbf_nodes", ">= 1", 1.0, False, when=on),
                 _require(vr["rbf_width"], "rbf_width", "> 0", 0.0, True, when=on),
                 _require(vr["rbf_gamma_f"], "rbf_gamma_f", ">= 0", 0.0, False, when=on),
                 _require(vr["rbf_gamma_g"], "rbf_gamma_g", ">= 0", 0.0, False, when=on),
                 _require(vr["rbf_sigma"], "rbf_sigma", ">= 0", 0.0, False, when=on),
                 _require(vr["rbf_w_max"], "rbf_w_max", "> 0", 0.0, True, when=on),
                 _require(vr["rbf_g_low"], "rbf_g_low", "in (0, 1]", 0.0, True, 1.0, False, when=on),
                 _require(vr["rbf_g_high"], "rbf_g_high", ">= 1", 1.0, False, when=on)]
        limits = {"> 0": (0.0, True, None, True), "> 1": (1.0, True, None, True),
                  "in (0, 1)": (0.0, True, 1.0, True), "in (1, 2)": (1.0, True, 2.0, True)}
        for suffix in ("1", "2"):
            rows += [_require(vr[f"{g}{suffix}"], f"{g}{suffix}", words, *limits[words])
                     for g, words in zip(_FIXED, _FIXED_CHECKS)]
        rows += [_require(vr[f"{g}_bar"], f"{g}_bar", words, *limits[words])
                 for g, words in zip(_FIXED[:4], _FIXED_CHECKS[:4])]
        return rows + [u_max]
    if kind == "smc":
        rows += [_require(vr[n], n, "> 0", 0.0, True) for n in ("lambda1", "lambda2", "k", "boundary")]
        return rows + [_require(vr["q"], "q", ">= 0", 0.0, False), u_max]
    return rows  # the LQR's weights: one message for all of them (ns_core.c)


def _roles(p: Any, kind: str | None, vr: dict[str, int]) -> dict[str, int]:
    u, z, zd = p.u.name, p.z.name, p.z.rate
    names = {"NS_MAX_SUBSTEP": "max_substep", "NS_SAMPLE_PERIOD": "sample_period", "NS_Y_REF": "y_ref",
             "NS_REF_SHAPE": "ref_shape", "NS_REF_AMPLITUDE": "ref_amplitude", "NS_REF_PERIOD": "ref_period",
             "NS_REF_START": "ref_start", "NS_U_MAX": f"{u}_max", "NS_RBF_SPAN_Z": f"rbf_span_{z}",
             "NS_RBF_SPAN_ZD": f"rbf_span_{zd}", "NS_R_U": f"r_{u}", "NS_OUT_Y": "y", "NS_OUT_XI": "xi1",
             "NS_OUT_VARPI": "varpi1", "NS_OUT_UPS1": "ups1", "NS_OUT_UPS2": "ups2", "NS_OUT_REACHING": "reaching",
             "NS_OUT_D": "residual_gain", "NS_OUT_E": "feedforward_error", "NS_OUT_F_HAT": "f_hat",
             "NS_OUT_G_HAT": "g_hat", "NS_OUT_ERROR": "error"}
    names |= {f"NS_Q_W{i}": f"q_{name}" for i, (name, _, _) in enumerate(p.states)}
    for role in ROLES:
        names.setdefault(role, role.removeprefix("NS_").lower())
    if kind is None:  # the plant's names are its own (a state may be called y); only max_substep is a role
        return {"NS_MAX_SUBSTEP": vr["max_substep"]}
    return {role: vr[names[role]] for role in ROLES if names[role] in vr and role != "NS_MAX_SUBSTEP"}


def model_source(p: Any, kind: str | None, variables: Sequence[Any], guid: str, identifier: str) -> str:
    """``model.c`` of one native FMU.

    Args:
        p: the design's names (``fmus.design._Plant``).
        kind: None (the plant), ``"nstsmc"``, ``"smc"`` or ``"lqr"``.
        variables: the pythonfmu twin's model variables (fmpy's ``ScalarVariable``), value references 0..n-1.
        guid: the native FMU's GUID.
        identifier: its model identifier.
    """
    der = p.der
    vr = {v.name: v.valueReference for v in variables}
    if sorted(vr.values()) != list(range(len(variables))):
        raise AssertionError(f"{identifier}: expected value references 0..{len(variables) - 1}")
    names = _Names(der)
    ordered = sorted(variables, key=lambda v: v.valueReference)
    rows = []
    for v in ordered:
        start = {"true": 1.0, "false": 0.0}.get(str(v.start).lower(), None) if v.type == "Boolean" else None
        value = start if start is not None else (float(v.start) if v.start is not None else 0.0)
        rows.append(f"    {{{_string(v.name)}, {_TYPES[v.type]}, {_CAUSALITY[v.causality]}, {_number(value)}}},")
    state_names = [name for name, _, _ in p.states]
    functions = _plant_functions(der, names) if kind is None else _sliding_functions(der, names)
    roles = _roles(p, kind, vr)
    role_rows = ", ".join(str(roles.get(r, -1)) for r in ROLES)
    if kind is None:
        params = [vr[x.name] for x in p.plant.parameters]
        domain: list[str] = []
    else:
        params = [vr[f"{x.name}_nom"] for x in p.plant.parameters]
        domain = []
        for i, c in enumerate(p.plant.coordinates):
            bounded = c.range is not None  # as fmus/design.py's DOMAIN: every declared range, for every kind
            low, high = c.range if bounded else (0.0, 0.0)
            domain += [f"    {{{2 * i}, {int(bounded)}, {_number(low)}, {_number(high)}}},",
                       f"    {{{2 * i + 1}, 0, 0.0, 0.0}},"]
    checks = _checks(p, kind, vr)
    equilibrium = [v for x in p.plant.equilibrium for v in (float(x), 0.0)]
    sliding = kind in ("nstsmc", "smc")
    lqr = kind == "lqr"
    lines = [
        f"/* {identifier}: the plant-specific part of a native FMU, generated by fmus/native/ccode.py from",
        f" * {p.source} (orchestrate design); do not edit, regenerate. The runtime is fmus/native/runtime/. */",
        '#include "ns_runtime.h"', "", "#include <math.h>", "",
        *functions,
        f"static const ns_variable model_variables[{len(rows)}] = {{", *rows, "};", "",
        f"static const ns_check model_checks[{max(1, len(checks))}] = {{", *(checks or ["    {0, 0, \"\", \"\", 0, 0, 0, 0, 0.0, 0.0, 0, -1},"]), "};", "",
        f"static const int model_state[{len(state_names)}] = {{{', '.join(str(vr[n]) for n in state_names)}}};",
        f"static const int model_initial[{len(state_names)}] = {{{', '.join(str(vr[f'{n}0']) if kind is None else '-1' for n in state_names)}}};",
        f"static const int model_param[{max(1, len(params))}] = {{{', '.join(map(str, params)) or '-1'}}};",
        f"static const double model_equilibrium[{len(equilibrium)}] = {{{', '.join(map(_number, equilibrium))}}};",
        f"static const ns_domain model_domain[{max(1, len(domain))}] = {{", *(domain or ["    {0, 0, 0.0, 0.0},"]), "};", "",
        "const ns_model NS_MODEL = {",
        f"    {_string(identifier)}, {_string(guid)}, {_KIND[kind]},",
        f"    {len(rows)}, model_variables, {len(checks)}, model_checks,",
        f"    {len(state_names)}, model_state, model_initial, {len(params)}, model_param, {vr[p.u.name]},",
        f"    {{{role_rows}}},",
        f"    {'rhs' if kind is None else 'NULL'},",
        f"    {'stage1, stage2, stage3' if sliding or lqr else 'NULL, NULL, NULL'},",
        f"    {'linearisation, u_eq' if sliding or lqr else 'NULL, NULL'},",
        f"    model_equilibrium, {len(domain)}, model_domain,",
        "};",
        "",
    ]
    return "\n".join(lines)
