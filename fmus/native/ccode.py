"""The plant-specific C of a native twin: ``model.c`` from a :class:`~controllers.design.derivation.Derivation`.

What it writes is only what differs between plants: the plant's right-hand side, psi_1, the
three stages of the sliding chain (stage 1: psi, y, xi, xi'; stage 2: varpi, Upsilon_1;
stage 3: Upsilon_1', E, Upsilon_2, a, b, d, Fbar_n, Gbar_n), the linearisation and u*, the
zero dynamics for reference shaping (and a centre's psi jet, for its step), all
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

from controllers import regular_form
from controllers.design.codegen import _trig_basis, plant_accelerations, psi_jet_outputs, zero_dynamics_outputs
from controllers.design.derivation import P1, P2, PSI, R, Derivation
from controllers.parameters import ANY as FINITE, NON_NEGATIVE, POSITIVE, Interval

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
    "NS_REF_TARGET",
)
"""enum ns_role of fmus/native/runtime/ns_runtime.h, in its order (tests/test_native.py reads both)."""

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


def _straight_line(outputs: list[tuple[str, sp.Expr]], names: _Names,
                   wanted: set[str] | None = None) -> tuple[list[str], set[str]]:
    """One cse over ``outputs`` (name, expression; a later one may use an earlier one's name), as
    controllers/design/codegen.py's ``_function`` makes it for one Python function: C lines, C names used.

    The same expressions through the same cse in the same order, so that C and Python compute
    alike, operation for operation. ``wanted``: only the lines these outputs need (None: all).
    """
    exprs = [_trig_basis(sp.sympify(e)) for _, e in outputs]
    temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("_x"), optimizations="basic")
    nodes = [(t.name, e) for t, e in temps] + [(n, e) for (n, _), e in zip(outputs, reduced)]
    defined = {n for n, _ in nodes}
    done: set[str] = set()
    order: list[tuple[str, sp.Expr]] = []
    pending = list(nodes)
    while pending:  # topological order, keeping cse's where it is one
        for i, (name, e) in enumerate(pending):
            if all(s.name in done or s.name not in defined for s in e.free_symbols):
                done.add(name)
                order.append(pending.pop(i))
                break
        else:
            raise AssertionError(f"cyclic definitions among {[n for n, _ in pending]}")
    keep = set(defined) if wanted is None else set()
    stack = [] if wanted is None else list(wanted)
    exprs_by_name = dict(order)
    while stack:
        n = stack.pop()
        if n in exprs_by_name and n not in keep:
            keep.add(n)
            stack += [s.name for s in exprs_by_name[n].free_symbols]
    lines: list[str] = []
    used: set[str] = set()
    for name, e in order:
        if name in keep:
            used |= names.used({s.name for s in e.free_symbols} - defined)
            lines.append(f"    const double {name} = {_c(e)};")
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


def _unused(body: list[str], used: set[str], names: _Names, args: str = "pxr") -> list[str]:
    """``body`` with ``(void)arg;`` for each pointer argument it never reads (warning-free under -Wextra)."""
    tables = {"p": names.params.values(), "x": names.states.values(), "r": names.refs.values()}
    idle = [f"    (void){a};" for a in args if a not in used and not any(n in used for n, _ in tables[a])]
    return idle + body


def _psi(der: Derivation, names: _Names) -> list[str]:
    """``psi(p, q_n)``: codegen.py's ``psi``, the closed form or the quadrature of its ``psi_rate``, each its own cse."""
    qn_name = names.states[der.plant.coordinates[-1].symbol][0]
    if der.psi.closed is not None:
        lines, used = _straight_line([("_psi", der.psi.closed)], names)
        body = names.unpack(used - {qn_name}) + lines + ["    return _psi;"]
        return ["/* psi_1(q_n), closed form, psi_1(q_n*) = 0 */", f"static double psi(const double *p, double {qn_name})",
                "{", *_unused(body, used, names, "p"), "}", ""]
    lines, used = _straight_line([("_rate", der.ratio)], names)
    body = names.unpack(used - {qn_name}) + lines + ["    return _rate;"]
    return ["/* psi_1'(q_n) = G_1 / G_n */", f"static double psi_rate(const double *p, double {qn_name})", "{",
            *_unused(body, used | {qn_name}, names, "p"), "}", "",
            f"/* psi_1(q_n): {der.psi.panels} panels of Gauss-Legendre from q_n*; |error| <= {der.psi.error_bound:.3g} */",
            f"static double psi(const double *p, double {qn_name})", "{",
            f"    return ns_gauss_legendre(psi_rate, p, {_number(der.plant.equilibrium[-1])}, {qn_name}, {der.psi.panels});",
            "}", ""]


def _sliding_functions(der: Derivation, names: _Names) -> list[str]:
    """psi and the three stages, each one cse over its outputs as the Python laws module's (codegen.py law_module)."""
    s = der.sliding
    qn_name = names.states[der.plant.coordinates[-1].symbol][0]
    stages = (
        ((), [("_y", s.y), ("_xi", s.xi), ("_dxi", s.dxi)]),
        (("_dxi", "_p1", "_p1d", "_p1dd"), [("_varpi", s.varpi), ("_ups1", s.ups1)]),
        (("_dxi", "_p1", "_p1d", "_p1dd", "_p2", "_p2d", "_p2dd"),
         [("_dups1", s.lam1), ("_e", s.e), ("_ups2", s.ups2), ("_a", s.A), ("_b", s.b), ("_d", s.d),
          ("_fbar_n", der.fbarn), ("_gbar_n", der.gbarn)]),
    )
    out = _psi(der, names)
    for k, (chain, outputs) in enumerate(stages, start=1):
        lines, used = _straight_line(outputs, names)
        if k == 1:  # SlidingLaw.step: psi = laws.psi(state[2], params), then stage1(state, r, params, psi)
            used |= {qn_name, "p"}
            lines = ["    const double _psi = psi(p, " + qn_name + ");", *lines, "    c->psi = _psi;"]
        body = names.unpack(used, chain) + lines + [f"    c->{n[1:]} = {n};" for n, _ in outputs]
        out += [f"/* stage {k} of the chain (4)-(19) */",
                f"static void stage{k}(const double *p, const double *x, const double *r, ns_chain *c)", "{",
                *_unused(body, used, names), "}", ""]
    return out + _lqr_functions(der, names) + _zero_dynamics_functions(der, names)


def _zero_dynamics_functions(der: Derivation, names: _Names) -> list[str]:
    """``zero_dynamics`` and ``zero_dynamics_rest`` for reference shaping, each one cse over codegen.py's
    ``zero_dynamics_outputs`` (the lines the Python laws module gets); nothing where shaping is refused."""
    accel, rest = zero_dynamics_outputs(der)
    if not accel:
        return []
    lines, used = _straight_line([(n, e) for n, e, _ in accel], names)
    body = names.unpack(used) + lines + ["    return _zdd;"]
    if "_q1dd" not in used:
        body.insert(0, "    (void)_q1dd;")
    r_lines, r_used = _straight_line([(n, e) for n, e, _ in rest], names)
    jet = _psi_jet_function(der, names)
    return ["/* z'' while q_1 moves on x*(t): x = (x*, x*', z, z'), _q1dd = x*'' (reference shaping, ns_shaping.c) */",
            "static double zero_dynamics(const double *p, const double *x, double _q1dd)", "{",
            *_unused(body, used, names, "px"), "}", "",
            "/* a^2 of the linearised zero dynamics: > 0 a saddle, < 0 a centre */",
            "static double zero_dynamics_rest(const double *p)", "{",
            *_unused(names.unpack(r_used) + r_lines + ["    return _a2;"], r_used, names, "p"), "}", "",
            *jet,
            f"static const ns_zero_dynamics model_zero_dynamics = {{psi, zero_dynamics, zero_dynamics_rest, "
            f"{_number(float(der.plant.equilibrium[-1]))}, {'psi_jet' if jet else 'NULL'}}};", ""]


def _psi_jet_function(der: Derivation, names: _Names) -> list[str]:
    """``psi_jet(p, arg, out)``: codegen.py's ``psi_jet`` (one cse over ``psi_jet_outputs``), arg in the order of
    ``der.zero.arguments``; nothing where there is no jet (shaping refused, or psi_1 by quadrature)."""
    outputs = psi_jet_outputs(der)
    if not outputs:
        return []
    lines, used = _straight_line([(n, e) for n, e, _ in outputs], names)
    arguments = [names.c_names.get(s.name, s.name) for s in der.zero.arguments]
    unpack = [f"    const double {n} = arg[{i}];" for i, n in enumerate(arguments) if n in used]
    body = names.unpack(used - set(arguments)) + unpack + lines + [f"    out[{i}] = {n};" for i, (n, _, _) in
                                                                    enumerate(outputs)]
    names_text = ", ".join(arguments)
    return [f"/* psi_1(z(t)) and its four time derivatives along the zero dynamics, arg = ({names_text}):",
            " * a centre's step shaped forward in time (ns_shaping.c ns_forward_jet) */",
            "static void psi_jet(const double *p, const double *arg, double *out)", "{",
            *_unused(body, used | {"arg"}, names, "p"), "}", ""]


def _lqr_functions(der: Derivation, names: _Names) -> list[str]:
    """A, B and U* from one cse, as codegen.py's ``linearisation``; each C function keeps the lines it needs."""
    outs = [(f"_a{i}{j}", der.A[i, j]) for i in range(4) for j in range(4)] + [(f"_b{i}", der.B[i, 0]) for i in range(4)]
    outs.append(("_u_eq", der.u_eq))
    ab = {n for n, _ in outs[:-1]}
    lines, used = _straight_line(outs, names, ab)
    stores = [f"    a[{4 * i + j}] = _a{i}{j};" for i in range(4) for j in range(4)] + [f"    b[{i}] = _b{i};" for i in range(4)]
    u_lines, u_used = _straight_line(outs, names, {"_u_eq"})
    return ["/* A, B of (3) at the equilibrium (the LQR's linearisation) */",
            "static void linearisation(const double *p, double *a, double *b)", "{",
            *_unused(names.unpack(used) + lines + stores, used, names, "p"), "}", "",
            "/* the input that holds the equilibrium */", "static double u_eq(const double *p)", "{",
            *_unused(names.unpack(u_used) + u_lines + ["    return _u_eq;"], u_used, names, "p"), "}", ""]


def _row(vr: int, label: str, valid: Interval, expected: str | None = None) -> str:
    """One ns_check: the value at ``vr`` must lie in ``valid`` (always finite, as Interval.__contains__)."""
    low, high = valid.low, valid.high
    bounds = (f"{int(math.isfinite(low))}, {int(valid.low_open)}, {int(math.isfinite(high))}, {int(valid.high_open)}, "
              f"{_number(low if math.isfinite(low) else 0.0)}, {_number(high if math.isfinite(high) else 0.0)}")
    words = valid.expected() if expected is None else expected
    return f"    {{{vr}, {_string(label)}, {_string(words)}, {bounds}}},"


def _checks(p: Any, kind: str | None, vr: dict[str, int]) -> list[str]:
    """The checks in the order the Python FMU makes them, from the one declaration (the laws' ``PARAMETERS`` and
    :func:`controllers.regular_form.tables`): fmus/slave.py PlantAdapter, fmus/controller_adapter.py and
    controllers.parameters.resolve, every refusal in the one wording (:func:`controllers.interval.refusal`)."""
    laws = p.laws
    if kind is None:  # PlantAdapter.initialize: the parameters' dataclass, the initial state, max_substep
        rows = [_row(vr[name], name, par.valid) for name, par in laws.PARAMETERS.items()]
        rows += [_row(vr[f"{name}0"], f"{name}0", FINITE) for name, _, _ in p.states]
        return rows + [_row(vr["max_substep"], "max_substep", POSITIVE)]
    # ControllerAdapter.initialize's own check, then resolve's over the kind's table (Booleans unchecked)
    rows = [_row(vr["sample_period"], "sample_period", NON_NEGATIVE, ">= 0 and finite (0: every step)")]
    return rows + [_row(vr[name], name, par.valid)
                   for name, par in regular_form.tables(laws)[kind].items() if not isinstance(par.default, bool)]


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


# The last derivation's functions, plant's and controllers': a design generates model.c twice per twin
# (draft and final) for each of its kinds and FMI versions, and the cse of the same expressions was
# most of a design's time. Keyed by identity and holding the derivation, so the key cannot be reused.
_LAST: list[Any] = [None, {}]


def _functions(der: Derivation, names: _Names, plant: bool) -> list[str]:
    """The plant's (``plant``) or the controllers' C functions of ``der``, made once per derivation."""
    if _LAST[0] is not der:
        _LAST[:] = [der, {}]
    made: dict[bool, list[str]] = _LAST[1]
    if plant not in made:
        made[plant] = _plant_functions(der, names) if plant else _sliding_functions(der, names)
    return made[plant]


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
    functions = _functions(der, names, kind is None)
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
    zero = der.zero
    shaping = kind is not None and bool(zero_dynamics_outputs(der)[0])
    # regular_form.zero_dynamics's refusal of ref_target = 0, worded as it is
    refusal = (f"ref_target = 0 (the reference is {p.plant.coordinates[0].name}'s): {zero.refusal}"
               if kind is not None and zero is not None and zero.refusal else "")
    lines = [
        f"/* {identifier}: the plant-specific part of a native FMU, generated by fmus/native/ccode.py from",
        f" * {p.source} (orchestrate design); do not edit, regenerate. The runtime is fmus/native/runtime/. */",
        '#include "ns_runtime.h"', "", "#include <math.h>", "",
        *functions,
        f"static const ns_variable model_variables[{len(rows)}] = {{", *rows, "};", "",
        f"static const ns_check model_checks[{max(1, len(checks))}] = {{", *(checks or ["    {0, \"\", \"\", 0, 0, 0, 0, 0.0, 0.0},"]), "};", "",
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
        "    NULL,",
        f"    {'&model_zero_dynamics' if shaping else 'NULL'}, {_string(refusal) if refusal else 'NULL'},",
        "};",
        "",
    ]
    return "\n".join(lines)
