"""The derivation report: every object of :func:`~.derivation.derive` in Markdown with LaTeX.

Each section states the paper's general formula with its equation number, then what it
becomes for the plant, so a researcher can check it line by line against the paper.
Expressions longer than :data:`LONG` operations are summarised (their size, and where the
generated code has them) rather than printed: they are correct but unreadable.
"""

from __future__ import annotations

import sympy as sp

from .derivation import DUPS1, DXI, P1, P2, PSI, R, SIMPLIFY_LIMIT, Derivation
from .description import Lagrangian
from .zero_dynamics import Q1DD

__all__ = ["report", "regulation", "LONG"]

LONG = 150  # sympy count_ops above which an expression is summarised, not printed

_NAMES = {R[0]: r"y^{\star}", R[1]: r"\dot{y}^{\star}", R[2]: r"\ddot{y}^{\star}", R[3]: r"y^{\star(3)}",
          R[4]: r"y^{\star(4)}", PSI: r"\psi_1", P1[0]: r"\phi_1(\xi)", P1[1]: r"\phi_1'(\xi)",
          P1[2]: r"\phi_1''(\xi)", P2[0]: r"\phi_2(\Upsilon_1)", P2[1]: r"\phi_2'(\Upsilon_1)",
          P2[2]: r"\phi_2''(\Upsilon_1)", DXI: r"\dot\xi", DUPS1: r"\Lambda_1"}


def _tex(e: sp.Expr, der: Derivation) -> str:
    names = dict(_NAMES)
    for c in der.plant.coordinates:
        names[c.rate_symbol] = r"\dot{%s}" % sp.latex(c.symbol)
    for x in der.plant.parameters:
        if "_" in x.name:
            names[x.symbol] = r"\mathit{%s}" % x.name.replace("_", r"\_")
    for k, (symbol, _) in enumerate(der.lumped, start=1):
        names[symbol] = r"\vartheta_{%d}" % k
    return sp.latex(e, symbol_names=names)


def _eq(lhs: str, e: sp.Expr, der: Derivation, where: str = "the generated law", in_regulation: bool = False) -> str:
    """``lhs = e``; a long ``e`` is named only, with its regulation form when that is short.

    ``in_regulation`` adds the regulation form to a short ``e`` too, where it differs: for terms
    the paper states in regulation (its D).
    """
    ops = sp.count_ops(e)
    short = ops <= LONG
    if short and not in_regulation:
        return f"$${lhs} = {_tex(e, der)}$$"
    kept = "; kept unsimplified: exact, over the simplification budget" if ops > SIMPLIFY_LIMIT else ""
    text = f"$${lhs} = {_tex(e, der)}$$" if short else f"$${lhs} = \\text{{({ops} operations{kept}; see {where})}}$$"
    special = regulation(der, e)
    if sp.count_ops(special) <= LONG and not (short and sp.simplify(special - e) == 0):
        text += f"\n\nIn regulation ($y^\\star$ constant, parameters with default 0 set to 0): $${lhs} = {_tex(special, der)}$$"
    return text


def regulation(der: Derivation, e: sp.Expr) -> sp.Expr:
    """``e`` for a constant y* and the parameters whose default is 0 (friction, typically) at 0."""
    zero = {r: 0 for r in R} | {x.symbol: 0 for x in der.plant.parameters if x.default == 0.0}
    special = der.sliding.expand(e).subs(zero)
    if sp.count_ops(special) > SIMPLIFY_LIMIT:  # the derivation's budget: kept exact, not simplified
        return special
    return sp.simplify(sp.cancel(special))


def _lumped_lines(der: Derivation) -> list[str]:
    if not der.lumped:
        return []
    mapping = ", ".join(f"$\\vartheta_{{{k}}} = {_tex(d, der)}$" for k, (_, d) in enumerate(der.lumped, start=1))
    return ["The derivation works in lumped parameters (each parameter coefficient of $M(q)$ and $V(q)$ one "
            f"symbol, Spong's form): {mapping}. Every expression of this report is in them; the generated code "
            "substitutes their definitions.", ""]


def report(der: Derivation) -> str:
    """The derivation of ``der`` as a Markdown document (in its lumped parameters, if it has them)."""
    der = der.compact if der.compact is not None else der
    p = der.plant
    c1, cn = p.coordinates[0], p.coordinates[-1]
    q1, qn = sp.latex(c1.symbol), sp.latex(cn.symbol)
    s = der.sliding
    out = [f"# Derivation report: {p.name}", "",
           f"From `{p.source}` by `controllers.design`. {p.description}", "",
           "Equation numbers are those of the paper (fixed-time NSTSMC with RBF estimator).", "",
           "## 1. The description", "",
           "| coordinate | unit | rate | operating range | meaning |", "|---|---|---|---|---|"]
    for c in p.coordinates:
        rng = f"[{c.range[0]:g}, {c.range[1]:g}]" if c.range else "(not declared)"
        out.append(f"| `{c.name}` | {c.unit} | `{c.rate}` | {rng} | {c.description} |")
    out += ["", f"Input `{p.input.name}` [{p.input.unit}], a {p.input.kind} on `{p.input.acts_on}`. "
            f"q_1 = `{c1.name}`, q_n = `{cn.name}` (the last coordinate listed).", "",
            "| parameter | unit | default | range | meaning |", "|---|---|---|---|---|"]
    out += [f"| `{x.name}` | {x.unit} | {x.default:g} | {x.range_text()} | {x.description} |" for x in p.parameters]
    out += ["", "## 2. Equations of motion in the form (3)", "",
            r"(3): $\ddot q_i = F_i(q, \dot q) + G_i(q)\,U$, one input $U$.", ""]
    if isinstance(p.dynamics, Lagrangian):
        d = p.dynamics
        out += ["From the Lagrangian $L = T - V$ with", "", _eq("T", d.kinetic, der), _eq("V", d.potential, der), "",
                r"Lagrange's equations $\frac{d}{dt}\frac{\partial T}{\partial \dot q_i} - \frac{\partial T}{\partial q_i}"
                r" + \frac{\partial V}{\partial q_i} = -c_i \dot q_i + b_i U$ give $M(q)\ddot q = Q(q,\dot q) + b\,U$"
                r" with $M = \partial^2 T / \partial \dot q^2$, so $G = M^{-1} b$ and $F = M^{-1} Q$:", "",
                f"$$M(q) = {_tex(der.mass_matrix, der)}$$", "",
                *_lumped_lines(der),
                "friction " + ", ".join(f"$c_{{{sp.latex(c.symbol)}}} = {_tex(f, der)}$" for c, f in zip(p.coordinates, d.friction))
                + "; input map " + ", ".join(f"$b_{{{sp.latex(c.symbol)}}} = {_tex(b, der)}$" for c, b in zip(p.coordinates, d.input_map)),
                ""]
    else:
        out += ["Given directly as $F_i$ and $G_i$.", ""]
    for c, f, g in zip(p.coordinates, der.F, der.G):
        out += [_eq(f"F_{{{sp.latex(c.symbol)}}}", f, der, "the generated plant"),
                _eq(f"G_{{{sp.latex(c.symbol)}}}", g, der, "the generated plant")]
    eq_text = ", ".join(f"${sp.latex(c.symbol)} = {v:g}$" for c, v in zip(p.coordinates, p.equilibrium))
    out += ["", "## 3. Class checks", "",
            "- n = 2: one input, one coordinate not directly actuated in the regular form.",
            f"- Assumption 1: $G_n = G_{{{qn}}} \\neq 0$ at the equilibrium ({eq_text}) and keeps its sign on the "
            "operating range of the coordinates it depends on (proved by interval arithmetic over the declared ranges at the default parameters, controllers/design/intervals.py).",
            f"- $\\psi_1$ exists: $G_1/G_n = {_tex(der.ratio, der)}$ depends on $q_n = {qn}$ alone.",
            f"- The equilibrium is one: held by the constant input $U^{{\\star}} = {_tex(der.u_eq, der)}$.", "",
            "## 4. The transformation (4)", "",
            r"$y = q_1 - \psi_1(q_n)$, $z = q_n$, with $\frac{d\psi_1}{dq_n} = \frac{G_1}{G_n}$ and $\psi_1(q_n^{\star}) = 0$:", "",
            f"$$\\frac{{d\\psi_1}}{{d{qn}}} = {_tex(der.ratio, der)}$$", ""]
    if der.psi.closed is not None:
        out += [f"$$\\psi_1 = {_tex(der.psi.closed, der)}$$",
                "(sympy's antiderivative, logarithms taken of absolute values and resolved by their sign on the "
                "operating range, so that $\\psi_1$ is real there, and $c\\log(1+w) - c\\log(1-w)$ written $2c\\,\\mathrm{artanh}\\,w$; "
                "its derivative was checked against $G_1/G_n$ on the operating range.)"]
    else:
        out += [f"No closed form: $\\psi_1$ is computed by composite {5}-point Gauss-Legendre quadrature from "
                f"$q_n^{{\\star}}$ in {der.psi.panels} panels; for $|q_n - q_n^{{\\star}}| \\le {der.psi.span:g}$ the error is at most "
                f"{der.psi.error_bound:.3g} (classical remainder, with the maximum of the 10th derivative of $G_1/G_n$ "
                "on the operating range at the default parameters)."]
    out += ["", "## 5. Regular form (4)-(5)", "",
            r"$\ddot y = \bar F_1$ (the input cancels), $\ddot z = \bar F_n + \bar G_n U$, where"
            r" $\bar F_1 = F_1 - \psi_1' F_n - \psi_1'' \dot q_n^2$, $\bar F_n = F_n$, $\bar G_n = G_n$:", "",
            _eq(r"\bar F_1", der.fbar1, der), _eq(r"\bar F_n", der.fbarn, der), _eq(r"\bar G_n", der.gbarn, der), "",
            "## 6. The virtual input (48)", "",
            r"$\bar F_1$ at rest, $F_0(q)$, is split off as $v = F_0/|s_0|$, $s_0 = \partial F_0/\partial z|_y$ at the "
            r"equilibrium (so $v$ has slope $\pm 1$ there); $\bar F_1 = \Phi\,v + W$ with $\Phi > 0$ near the equilibrium "
            r"(the rate monomials of $\bar F_1$ that stay finite when divided by $v$) and $W$ the rest.", "",
            _eq("F_0", der.f0, der), _eq("s_0", der.s0, der), _eq("v", der.v, der), _eq(r"\Phi", der.phi_gain, der),
            _eq("W", der.w, der), "",
            r"The law divides by $b$ (section 7), not by $\Phi$: where $\Phi$ vanishes (a rate-dependent $\Phi$ at "
            r"large rates) the virtual input loses its grip on $\ddot y$, and the sliding dynamics "
            r"$\ddot\xi = -\Phi\varpi + E$ with it.", "",
            "## 7. The NSTSMC chain (6)-(17) with tracking of y*", "",
            r"$\phi_i(s) = \alpha_i |s|^{\kappa_i}\mathrm{sign}(s) + \beta_i \chi_i(s)$ of (8)-(10) and the reaching law (17) "
            "are evaluated by `controllers/fixed_time.py`; they stay symbols here.", "",
            _eq(r"\xi", s.xi, der) + " (6)", _eq(r"\dot\xi", s.dxi, der) + " (7)",
            _eq(r"\varpi", s.varpi, der) + " (8)", "",
            r"(13), (48)-(49'): $\Upsilon_1 = v - \ddot y^{\star}/\Phi_0 + \varpi$ with $\Phi_0 = \Phi$ at rest. "
            r"Only terms whose derivative along the flow is free of the input may enter $\Upsilon_1$; $\Phi$ and $W$ in general "
            r"depend on the rates, so the exact $v + (W - \ddot y^{\star})/\Phi + \varpi$ would put $\ddot z$ into "
            r"$\dot\Upsilon_1$. What this leaves, exactly: "
            r"$\ddot\xi = \Phi v + W - \ddot y^{\star} = \Phi(\Upsilon_1 - \varpi) + E$, "
            r"$E = (\Phi/\Phi_0 - 1)\ddot y^{\star} + W$, zero at rest (regulation: $y^\star$ constant, $E = W$).", "",
            _eq(r"\Phi_0", der.phi_rest, der), _eq(r"\Upsilon_1", s.ups1, der), _eq("E", s.e, der), "",
            r"Along the flow $\dot\Upsilon_1 = \Lambda_1$, free of $\ddot z$:", "",
            _eq(r"\Lambda_1", s.lam1, der), "",
            r"(15), (50): $\Upsilon_2 = \Lambda_1 + \phi_2(\Upsilon_1)$; along the flow $\dot\Upsilon_2 = a + (b + d)\ddot z$"
            r" with $b = \partial v/\partial z|_y$:", "",
            _eq("b", s.b, der), _eq("d", s.d, der, in_regulation=True), "",
            r"**Paper's non-singular form** (52): $\ddot z_{\mathrm{wanted}} = (\mathrm{reaching}(\Upsilon_2) - a)/b$,"
            r" $U = (\ddot z_{\mathrm{wanted}} - \bar F_n)/\bar G_n$. On the nominal model"
            r" $\dot\Upsilon_2 - \mathrm{reaching} = d\,\ddot z$ exactly: the neglected term.", "",
            r"**Exact form** (diagnostic): divides by $b + d$, singular on $b + d = 0$."]
    if der.singular_set:
        out += [f"For regulation (parameters with default 0 set to 0) that is $\\dot{{{qn}}} = "
                + " \\;\\text{or}\\; ".join(_tex(x, der) for x in der.singular_set) + "$."]
    else:
        out += ["sympy finds no closed-form solution of $b + d = 0$ for the rate of $q_n$; evaluate `SlidingOutput.b + d`."]
    out += ["", "## 8. Baselines", "",
            "Linearisation of (3) at the equilibrium, state $(q_1, \\dot q_1, q_n, \\dot q_n)$, for the LQR "
            "$U = U^\\star - K e$:", "", f"$$A = {_tex(der.A, der)}, \\quad B = {_tex(der.B, der)}$$", "",
            r"Linear SMC with a boundary layer on the same chain: $\phi_1 = \lambda_1 s$, $\phi_2 = \lambda_2 s$, "
            r"$\dot\Upsilon_2 = -k\,\mathrm{sat}(\Upsilon_2/\delta) - q\Upsilon_2$.", ""]
    return "\n".join(out + _zero_dynamics_lines(der, q1, qn))


def _zero_dynamics_lines(der: Derivation, q1: str, qn: str) -> list[str]:
    """Section 9: the zero dynamics that reference shaping (ref_target = 0) solves, or why it is refused."""
    zero = der.zero
    out = ["## 9. Zero dynamics: reference shaping (ref_target = 0)", "",
           rf"With $q_1 = {q1}$ held on a reference $x^\star(t)$, $y = x^\star - \psi_1(z)$ and $\ddot y = \bar F_1$ "
           r"leave $\ddot z = (\ddot x^\star - \psi_1''(z)\dot z^2 - \bar F_1)/\psi_1'(z)$; the law tracks "
           r"$y^\star = x^\star - \psi_1(z^\star)$ on a bounded solution $z^\star$ of it (controllers/shaping.py).", ""]
    if zero is None or zero.refusal:
        reason = zero.refusal if zero is not None else "not derived"
        return out + [f"**Refused** for this plant: {reason}. The controllers' `ref_target` defaults to 1 here, "
                      "and 0 is refused with this reason.", ""]
    kind = (r"a saddle ($a^2 > 0$): its bounded $z^\star$ is non-causal, it leans before $x^\star$ moves; every "
            "reference shape" if zero.kind == "saddle" else
            r"a centre ($a^2 < 0$): a swing. Under a sine the target is its periodic $z^\star$. A step has no "
            r"bounded target at rest on both sides of it; it gets the causal one: $z^\star$ at rest until the step "
            r"starts, then this equation integrated forward (RK4, with $\psi_1$'s time derivatives along it from "
            r"the generated psi_jet" + ("" if zero.jet is not None else
                                        r"; refused here: $\psi_1$ has no closed form, so there is no psi_jet") +
            rf"). ${q1}$ is then on $x^\star$ and ${qn}$ keeps the swing the step leaves it (it decays only "
            "where the centre is damped), so ref_target defaults to 1 where the description's reference is a step")
    accel = zero.accel.xreplace({Q1DD: sp.Symbol(r"\ddot x^{\star}")})
    return out + [_eq(rf"\ddot {qn}", accel, der, "the generated zero_dynamics"), "",
                  r"(the state's $q_1$, $\dot q_1$ standing for $x^\star$, $\dot x^\star$; checked against (3) with "
                  r"$\ddot q_1 = \ddot x^\star$ at sample states). Its linearisation at rest: "
                  r"$\ddot z = (z - z^\star)/a^2 - \ddot x^\star/\psi_1'(z^\star)$ with", "",
                  _eq("a^2", zero.a2, der, "the generated zero_dynamics_rest"), "", f"so the zero dynamics are {kind}.", ""]
