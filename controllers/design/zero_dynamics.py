"""The zero dynamics of q_n with q_1 held on a reference x*(t): what reference shaping needs of a plant.

With ``ref_target = 0`` a designed law's reference x* is the actuated coordinate's, and the law
tracks the y* on which the nominal q_1 follows x* exactly (:mod:`controllers.shaping`). That
y* is x* - psi_1(z*), where z* is a bounded motion of the zero dynamics of the regular form
(4)-(5): y = q_1 - psi_1(z), y'' = Fbar_1(q, q'), so holding q_1 on x*(t) asks

    z'' = (x*'' - psi_1''(z) z'^2 - Fbar_1(x*, x*', z, z')) / psi_1'(z)              (Z)

and its linearisation at the equilibrium is z'' = (z - z*) / a^2 - x*'' / psi_1'(z*) with

    a^2 = -psi_1'(z*) / Phi_z,   Phi_z = dFbar_1/dz at rest, q_1 held.

a^2 > 0: a saddle (the upright rod), whose bounded z* leans before x* moves (non-causal);
a^2 < 0: a centre (the hanging load), whose periodic z* exists for a periodic x* off
resonance. Shaping is refused (:attr:`ZeroDynamics.refusal`, in the report and in the law's
message) where (Z) is not of that form: Fbar_1 depends on q_1 itself (the rest point of z then
moves with x*, or does not exist: a spring on q_1, gravity on an actuated link), psi_1' = G_1/G_n
vanishes or its sign is not proved on the range ((Z) divides by it), or Phi_z = 0 (a^2 infinite:
z does not act on y at rest). n = 2 always here (the designer refuses more unactuated coordinates).

(Z) is checked at design time against a second route, the plant's (3) itself
(:func:`controllers.design.checks.check_zero_dynamics`).

A centre has no bounded z* at rest on both sides of a step; its target is causal instead
(controllers/shaping.py): z* at rest before the step, integrated forward along (Z). The law
then needs y*^(n) = x*^(n) - psi^(n), n = 0..4, along that motion: :func:`psi_jet` gives the
five as expressions in (z, z', x*, x*', x*'', x*''', x*''''), by the total derivative along (Z)

    D f = f_z z' + f_z' z'' + sum_i f_{x*^(i)} x*^(i+1),   z'' = accel of (Z),

generated once for both back-ends (the runtime's RK4, once per language, only integrates (Z)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import sympy as sp

from .checks import CHECK_POINTS, check_zero_dynamics, coordinate_span, sample_states
from .description import PlantDescription
from .intervals import sign_over

__all__ = ["Q1DD", "Q1D3", "Q1D4", "SADDLE", "CENTRE", "ZeroDynamics", "jet_arguments", "psi_jet", "zero_dynamics"]

Q1DD = sp.Symbol("_q1dd", real=True)  # x*'': the reference's acceleration, the one input of (Z) besides the state
Q1D3 = sp.Symbol("_q1d3", real=True)  # x*''' and x*'''': psi's higher total derivatives need them (psi_jet)
Q1D4 = sp.Symbol("_q1d4", real=True)
SADDLE, CENTRE = "saddle", "centre"


@dataclass(frozen=True)
class ZeroDynamics:
    """(Z) of the module doc for one plant, or why shaping does not apply.

    Attributes:
        accel: z'' of (Z) in the state symbols (q_1, q_1' standing for x*, x*') and :data:`Q1DD`;
            None when refused.
        a2: a^2 in the parameters; None when refused.
        kind: :data:`SADDLE` or :data:`CENTRE` (the sign of a^2 at the default parameters); "" when refused.
        refusal: why shaping does not apply ("" when it does): the law's message for ref_target = 0.
        jet: (psi, psi', psi'', psi''', psi'''') along (Z) (:func:`psi_jet`), in :attr:`arguments` and the
            parameters, for a centre only; None for a saddle, when refused, or where psi_1 has no closed form
            (a centre's step is then refused).
        arguments: the jet's argument symbols in order, (z, z', x*, x*', x*'', x*''', x*'''')
            (:func:`jet_arguments`: x*, x*' are q_1's and q_1''s state symbols, x*'' is :data:`Q1DD`).
    """

    accel: sp.Expr | None
    a2: sp.Expr | None
    kind: str
    refusal: str
    jet: tuple[sp.Expr, ...] | None = None
    arguments: tuple[sp.Symbol, ...] = ()


def _refused(reason: str) -> ZeroDynamics:
    return ZeroDynamics(None, None, "", reason)


def jet_arguments(q, qd) -> tuple[sp.Symbol, ...]:
    """The arguments of :func:`psi_jet`'s expressions, in order: (z, z', x*, x*', x*'', x*''', x*'''')."""
    return (q[-1], qd[-1], q[0], qd[0], Q1DD, Q1D3, Q1D4)


def psi_jet(psi: sp.Expr, accel: sp.Expr, q, qd) -> tuple[sp.Expr, ...]:
    """(psi, psi', psi'', psi''', psi'''') of psi_1(z(t)) while q_1 moves on x*(t) and z obeys (Z).

    Each is the total derivative D of the one before (module doc): z -> z', z' -> accel and
    x*^(i) -> x*^(i+1) for i = 0..3, in the symbols of :func:`jet_arguments` and the parameters.
    Not simplified: the back-ends cse them.

    Args:
        psi: psi_1(z) in closed form.
        accel: z'' of (Z) (:attr:`ZeroDynamics.accel`).
        q, qd: the coordinates' and rates' symbols.
    """
    z, dz, *reference = jet_arguments(q, qd)
    rates = [(z, dz), (dz, accel), *zip(reference[:-1], reference[1:])]
    jet = [psi]
    for _ in range(4):
        f = jet[-1]
        jet.append(sum((sp.diff(f, s) * r for s, r in rates if s in f.free_symbols), sp.Integer(0)))
    return tuple(jet)


def _depends(e: sp.Expr, plant: PlantDescription, q, qd, exact: dict) -> bool:
    """Whether ``e`` is not identically 0: structurally, else at seeded states of the operating region (numbers,
    not a simplification: the two-link arms' Fbar_1 has about a thousand operations)."""
    if e == 0:
        return False
    defaults = plant.parameter_defaults()
    values = sample_states(plant, CHECK_POINTS, seed=4)
    point = [values[c.name] for c in plant.coordinates] + [values[c.rate] for c in plant.coordinates]
    f = sp.lambdify([*q, *qd], e.xreplace(exact).subs(defaults), "numpy")
    return bool(np.any(np.abs(np.asarray(f(*point), dtype=float)) > 1e-12))


def zero_dynamics(plant: PlantDescription, q, qd, u, F, G, ratio: sp.Expr, fbar1: sp.Expr, exact: dict,
                  simplify: Callable[[sp.Expr], sp.Expr] = sp.cancel, psi: sp.Expr | None = None) -> ZeroDynamics:
    """(Z), a^2 and its kind for the plant, checked against (3); or the reason shaping is refused.

    Args:
        plant: the (possibly lumped) description.
        q, qd, u: the coordinates', rates' and input's symbols.
        F, G: form (3).
        ratio: psi_1' = G_1/G_n.
        fbar1: Fbar_1 of (5).
        exact: lumped parameters -> their definitions (for the sign proofs at the defaults).
        simplify: the derivation's simplification (bounded, :func:`.derivation._simplify`).
        psi: psi_1(z) in closed form, for :func:`psi_jet` (a centre's); None (quadrature): no jet.
    """
    q1, z = q[0], q[-1]
    (x_name, z_name) = (c.name for c in (plant.coordinates[0], plant.coordinates[-1]))
    if _depends(sp.diff(fbar1, q1), plant, q, qd, exact):
        return _refused(f"Fbar_1 of the regular form depends on {x_name} itself, so the rest point of {z_name} "
                        f"moves with the reference (or there is none: a spring on {x_name}, gravity on it), which "
                        "reference shaping does not solve; use ref_target = 1 (the paper's output y)")
    defaults = plant.parameter_defaults()
    lumped = {s: v for s, v in defaults.items() if s not in exact}
    span = coordinate_span(plant, len(q) - 1)
    proof = sign_over(ratio.xreplace(exact), {z: span}, lumped)
    if proof.sign not in (1, -1):
        where = "; ".join(f"{s} near {v}" for s, v in proof.witness.items())
        what = "vanishes" if proof.sign == 0 else "is not proved to keep its sign"
        return _refused(f"psi_1' = G_1/G_n {what} on {z_name} in [{span[0]:g}, {span[1]:g}] ({where}), and the zero "
                        f"dynamics divide by it (singular); use ref_target = 1 (the paper's output y)")
    rest = {s: v for s, v in zip(q, plant.equilibrium)} | {s: 0 for s in qd}
    phi_z = sp.diff(fbar1, z).subs(rest)
    value = float(phi_z.xreplace(exact).subs(defaults)) if phi_z.free_symbols else float(phi_z)
    if value == 0.0 or not math.isfinite(value):
        return _refused(f"dFbar_1/d{z_name} is {value:g} at rest: {z_name} does not act on y there, the zero "
                        f"dynamics have no linear part (a^2 infinite, singular); use ref_target = 1 (the paper's "
                        "output y)")
    a2 = sp.simplify(-ratio.subs(rest) / phi_z)
    accel = simplify((Q1DD - sp.diff(ratio, z) * qd[-1] ** 2 - fbar1) / ratio)
    check_zero_dynamics(plant, q, qd, u, F, G, accel, Q1DD)
    kind = SADDLE if float(a2.xreplace(exact).subs(defaults)) > 0.0 else CENTRE
    jet = psi_jet(psi, accel, q, qd) if psi is not None and kind == CENTRE else None  # a saddle's step needs none
    return ZeroDynamics(accel, a2, kind, "", jet, jet_arguments(q, qd))
