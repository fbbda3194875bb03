"""Lumped parameters of Spong's form: each parameter coefficient of M(q) and V(q) becomes one symbol.

The acrobot's inertia matrix in its eight physical parameters is Spong's
M = [[theta1 + theta2 + 2 theta3 cos q2, theta2 + theta3 cos q2], [., theta2]] with
theta1 = m1 lc1^2 + m2 l1^2 + I1, theta2 = m2 lc2^2 + I2, theta3 = m2 l1 lc2. Derived in the
physical parameters, every rational function of the derivation is one in eight symbols, and the
polynomial arithmetic of cancel grows with their number; in the lumped ones it is small. So,
when the Lagrangian involves more than :data:`LUMP_ABOVE` parameters (the four earlier examples
have at most five; their derivations are unchanged), each entry of M(q) and V(q) is written as
a sum of configuration-dependent factors (cos q2, cos(q1 + q2), 1, ...) times parameter
coefficients, and each coefficient that is not a single parameter becomes a positive symbol
``_k1``, ``_k2``, ... (its numeric factor kept outside: 2 theta3, not a new symbol). The
derivation runs on T = 1/2 q'^T M q' and V in those symbols; :func:`~.derivation.derive` maps
every result back (the definitions are substituted, so the generated code sees the user's
parameters only) and keeps the lumped forms and the mapping for the report.
"""

from __future__ import annotations

from dataclasses import replace

import sympy as sp

from .description import Lagrangian, Parameter, PlantDescription

__all__ = ["LUMP_ABOVE", "lump"]

LUMP_ABOVE = 6  # parameters in T and V above which the Lagrangian is lumped


def _split(term: sp.Expr, q: set) -> tuple[sp.Expr, sp.Expr]:
    """(parameter coefficient, configuration factor) of one product term."""
    coeff, factor = [], []
    for f in sp.Mul.make_args(term):
        (factor if f.free_symbols & q else coeff).append(f)
    return sp.Mul(*coeff), sp.Mul(*factor)


def lump(plant: PlantDescription) -> tuple[PlantDescription, tuple[tuple[sp.Symbol, sp.Expr], ...]]:
    """``plant`` with its Lagrangian in lumped parameters, and the (symbol, definition) pairs.

    Returns ``plant`` itself and ``()`` when it is not a Lagrangian, has at most
    :data:`LUMP_ABOVE` parameters in T and V, or when lumping would not replace anything.
    """
    dyn = plant.dynamics
    if not isinstance(dyn, Lagrangian):
        return plant, ()
    params = {p.symbol for p in plant.parameters}
    if len((dyn.kinetic.free_symbols | dyn.potential.free_symbols) & params) <= LUMP_ABOVE:
        return plant, ()
    q = {c.symbol for c in plant.coordinates}
    qd = [c.rate_symbol for c in plant.coordinates]
    names: dict[sp.Expr, sp.Symbol] = {}

    def symbol_for(coeff: sp.Expr) -> sp.Expr:
        number, rest = coeff.as_coeff_Mul()
        if rest == 1 or rest.is_Symbol or (rest.is_Pow and rest.base.is_Symbol):
            return coeff
        if rest not in names:
            names[rest] = sp.Symbol(f"_k{len(names) + 1}", positive=True) if rest.is_positive else \
                sp.Symbol(f"_k{len(names) + 1}", real=True)
        return number * names[rest]

    def compact(e: sp.Expr) -> sp.Expr:
        groups: dict[sp.Expr, sp.Expr] = {}
        for term in sp.Add.make_args(sp.expand(e)):
            coeff, factor = _split(term, q)
            groups[factor] = groups.get(factor, sp.Integer(0)) + coeff
        return sp.Add(*(symbol_for(sp.factor_terms(c)) * f for f, c in groups.items()))

    n = len(qd)
    hessian = sp.Matrix(n, n, lambda i, j: sp.diff(dyn.kinetic, qd[i], qd[j]))
    qdv = sp.Matrix(qd)
    if hessian.free_symbols & set(qd) or sp.expand(dyn.kinetic - (qdv.T * hessian * qdv)[0] / 2) != 0:
        return plant, ()  # not a quadratic form in the rates: the derivation refuses it as written
    M = hessian.applyfunc(compact)
    V = compact(dyn.potential)
    if not names:
        return plant, ()
    kinetic = sp.expand((qdv.T * M * qdv)[0] / 2)
    defaults = plant.parameter_defaults()
    extra = tuple(Parameter(s.name, "", None, float(d.subs(defaults)), f"lumped: {d}", None, None, None, None, s)
                  for d, s in names.items())
    return (replace(plant, parameters=(*plant.parameters, *extra), dynamics=replace(dyn, kinetic=kinetic, potential=V)),
            tuple((s, d) for d, s in names.items()))
