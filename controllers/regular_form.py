"""The designed laws' runtime: the two-level sliding law on the regular form (4)-(5) of any plant of class (3).

A plant made by ``controllers.design`` brings only what is plant-specific, as a generated
module of straight-line functions and data (docs/designer.md, "What is generated"): ``psi``,
``stage1``, ``stage2``, ``stage3``, ``linearisation``, the zero dynamics ``zero_dynamics`` and
``zero_dynamics_rest`` (or ``SHAPING_REFUSAL``: why there are none), the parameter declarations
``PARAMETERS`` and the default gains ``GAINS``. Everything else is here, once: the order in
which the stages are called, the fixed-time functions between them (:mod:`controllers.fixed_time`),
the reaching law, the solution for z'' and the input, saturation, the RBF estimator with
conditional integration (its weights held while the input saturates, as the hand-written
cart-pendulum law does), the linear SMC, the LQR, the parameter tables with their checks and
the quadrature of psi where it has no closed form, and ``ref_target``: with 0 the reference is
q_1's x*, and the law gets the y* of :mod:`controllers.shaping` on which the nominal q_1
follows it. The native C runtime mirrors these functions one for one.

Sliding chain, for a plant module ``laws`` with parameters ``params`` (its nominal model):

    xi = y - y*,  varpi = xi' + phi_1(xi),  Upsilon_1 = v - y*''/Phi_0 + varpi,
    Upsilon_2 = Upsilon_1' + phi_2(Upsilon_1),  Upsilon_2' = a + (b + d) z''

and the law asks Upsilon_2' = reaching(Upsilon_2): z'' = (reaching - a)/b (the paper's
form (52); ``exact``: divided by b + d), U = (z'' - Fbar_n)/Gbar_n (5), saturated.
"""

from __future__ import annotations

import copy
import dataclasses
from functools import lru_cache
from types import ModuleType
from typing import Any, Callable, Mapping, NamedTuple, Sequence

import numpy as np

from .blocks import LIMIT, LINEAR_RANGES, LQR_RANGES, InputLimit, LinearGains, LQRWeights, lqr_gain, saturate
from .errors import GainError
from .fixed_time import FixedTimeGains, PhiValue, ReachingGains, phi, reaching_law
from .interval import trusted
from .parameters import (BINARY, POSITIVE, REFERENCE_SHAPES, Parameter, check_value, fixed_time_gains,
                         fixed_time_parameters, rbf_parameters, rbf_settings, reaching_gains, reaching_parameters,
                         reference as checked_reference, resolve, table_of)
from .rbf import RBFEstimator, RBFSettings
from .reference import Reference, Shape
from .shaping import ZeroDynamics, shape_reference

__all__ = ["QUADRATURE_NODES", "KINDS", "REF_TARGETS", "gauss_legendre", "parameter_type", "model", "zero_dynamics",
           "SlidingOutput", "SlidingLaw", "nstsmc", "linear_smc", "LQROutput", "LQRController", "states", "lqr_weights",
           "input_limit", "tables", "parameters", "law", "per_second"]

QUADRATURE_NODES = 5
"""Gauss-Legendre points per panel of :func:`gauss_legendre` (the designer's error bound assumes it)."""
_NODES, _WEIGHTS = (tuple(float(v) for v in a) for a in np.polynomial.legendre.leggauss(QUADRATURE_NODES))

KINDS = ("nstsmc", "smc", "lqr")
"""The controller kinds of every designed plant."""
SADDLE = "saddle"  # a generated ZERO_DYNAMICS (controllers/design/zero_dynamics.py), else "centre" or ""
Q1, OUTPUT = 0, 1
REF_TARGETS = (Q1, OUTPUT)
"""``ref_target``: the reference is the actuated coordinate's (q_1 follows x*: y* shaped), or the paper's output y's."""

Manifold = Callable[[float], PhiValue]


def gauss_legendre(rate: Callable[[float, Any], float], start: float, end: float, panels: int, params: Any) -> float:
    """The integral of ``rate(s, params)`` from ``start`` to ``end``: ``panels`` equal panels of 5-point Gauss-Legendre.

    psi_1 where sympy finds no antiderivative: the designer picks ``panels`` so that the
    classical remainder bound stays below 1e-12 of psi_1's scale (docs/designer.md, step 2).
    """
    h = (end - start) / panels
    total = 0.0
    for k in range(panels):
        mid = start + (k + 0.5) * h
        total += sum(w * rate(mid + 0.5 * h * x, params) for x, w in zip(_NODES, _WEIGHTS))
    return 0.5 * h * total


def parameter_type(name: str, declarations: Mapping[str, Parameter]) -> type:
    """A frozen dataclass ``name`` with one float field per declaration (its default), checked when built.

    Raises (when an instance is built):
        GainError: (a ValueError) naming the first parameter outside its declared range.
    """
    def __post_init__(self: Any) -> None:
        for field, par in declarations.items():
            check_value(field, getattr(self, field), par.valid)

    fields = [(field, float, dataclasses.field(default=par.default)) for field, par in declarations.items()]
    return dataclasses.make_dataclass(name, fields, frozen=True, namespace={"__post_init__": __post_init__})


@lru_cache(maxsize=None)
def _model_type(laws: ModuleType) -> type:
    return parameter_type(f"{laws.NAME}Model", laws.PARAMETERS)


def model(laws: ModuleType, **values: float) -> Any:
    """The nominal model of the plant ``laws`` (its ``PARAMETERS``, defaults for those not given), checked."""
    return _model_type(laws)(**values)


def zero_dynamics(laws: ModuleType, params: Any) -> ZeroDynamics:
    """What :mod:`controllers.shaping` needs of the plant ``laws`` on its nominal model ``params``, in w = z - z*.

    From the generated ``zero_dynamics`` (z'' with q_1 on x*(t)) and ``zero_dynamics_rest`` (a^2), and
    ``psi`` (vectorised here: the quadrature's psi is scalar). Shaping's grid starts from w = 0.

    Raises:
        GainError: the designer refused shaping for this plant (``SHAPING_REFUSAL``, named).
    """
    if laws.SHAPING_REFUSAL:
        raise GainError(f"ref_target = 0 (the reference is {laws.COORDINATES[0][0]}'s): {laws.SHAPING_REFUSAL}")
    rest = laws.EQUILIBRIUM[2]
    psi = np.vectorize(lambda w: laws.psi(rest + float(w), params), otypes=[float])

    def accel(w: np.ndarray, dw: np.ndarray, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> np.ndarray:
        return laws.zero_dynamics((x, dx, rest + w, dw), ddx, params)

    jet = None
    if hasattr(laws, "psi_jet"):  # a centre's step: psi's time derivatives along the forward z*
        def jet(w: float, dw: float, *reference: float) -> tuple[float, float, float, float, float]:
            return laws.psi_jet((rest + w, dw, *reference), params)

    return ZeroDynamics(psi=psi, accel=accel, a2=float(laws.zero_dynamics_rest(params)), jet=jet)


class SlidingOutput(NamedTuple):
    """One sample of a sliding law on the regular form."""

    u: float  # the input, after saturation
    y: float  # (4)
    xi: float  # (6)
    dxi: float  # (7)
    varpi: float  # (8)
    ups1: float  # (13)
    dups1: float  # Upsilon_1' (49')
    e: float  # E: xi'' = Phi (Upsilon_1 - varpi) + E on the nominal model
    ups2: float  # (15)
    reaching: float  # the Upsilon_2' asked for (17)
    b: float  # coefficient of z'' the law divides by (52)
    d: float  # coefficient of z'' the paper's form leaves out: Upsilon_2' - reaching = d z''
    zdd: float  # the z'' the law asks for (18), (52)
    fbar_n: float  # (5), nominal
    gbar_n: float  # (5), nominal
    f_hat: float  # the Fbar_n the input was computed with: nominal, or the RBF estimate (29)
    g_hat: float  # the Gbar_n the input was computed with


class SlidingLaw:
    """A two-level sliding law on the regular form of ``laws``; ``step`` has the in-process loop's signature.

    With an ``estimator`` (29)-(39), Fbar_n and Gbar_n in the last line of the law are its
    estimates on (z, z'), and its weights adapt with Upsilon_2 through the gain b, as (39),
    only while the law's own input is applied: under ``u_max``, Upsilon_2 leaves the reaching
    law because of the limit, not of a model error, and adapting on it winds the estimate up
    (docs/paper-reproduction.md, saturation). Held weights: conditional integration.

    Args:
        laws: the plant's generated module.
        params: its nominal model (:func:`model`).
        reference: y*(t).
        manifold: phi_1 with its derivatives.
        attractor: phi_2 with its derivatives.
        reaching: Upsilon_2 -> the Upsilon_2' asked for.
        limit: the input limit (:class:`~controllers.blocks.InputLimit`, named ``<u>_max``); its default: none.
        exact: divide by b + d (singular where it vanishes) instead of b (the paper's (52)).
        estimator: the RBF estimator, or None for the nominal model.
    """

    def __init__(self, laws: ModuleType, params: Any, reference: Reference, manifold: Manifold, attractor: Manifold,
                 reaching: Callable[[float], float], limit: InputLimit = InputLimit(), exact: bool = False,
                 estimator: RBFEstimator | None = None) -> None:
        self.laws, self.params, self.reference, self.limit, self.exact = laws, params, reference, limit, exact
        self.manifold, self.attractor, self.reaching, self.estimator = manifold, attractor, reaching, estimator

    def __deepcopy__(self, memo: dict[int, Any]) -> SlidingLaw:
        # An FMU state (fmus.slave.keep_state) deep-copies the law; the generated module is code, shared
        # by every copy (a module cannot be copied), the rest is the law's state.
        memo[id(self.laws)] = self.laws
        copied = object.__new__(type(self))
        memo[id(self)] = copied
        copied.__dict__.update(copy.deepcopy(self.__dict__, memo))
        return copied

    def step(self, t: float, state: Sequence[float], dt: float) -> SlidingOutput:
        """Sample the state at t; the input is held over [t, t + dt]; the estimator (if any) adapts."""
        laws, params = self.laws, self.params
        r = self.reference.derivatives(t)
        psi = laws.psi(state[2], params)
        y, xi, dxi = laws.stage1(state, r, params, psi)
        p1 = self.manifold(xi)
        varpi, ups1 = laws.stage2(state, r, params, dxi, p1)
        p2 = self.attractor(ups1)
        dups1, e, ups2, a, b, d, fbar_n, gbar_n = laws.stage3(state, r, params, dxi, p1, p2)
        wanted = self.reaching(ups2)  # (17), (51)
        zdd = (wanted - a) / (b + d if self.exact else b)  # (18), (52): the z'' that makes (17) hold
        f_hat, g_hat = fbar_n, gbar_n
        estimator = self.estimator
        if estimator is not None:
            h = estimator.features((state[2], state[3]))
            f_hat, g_hat = estimator.estimate(h, fbar_n, gbar_n)
        asked = (zdd - f_hat) / g_hat  # (5): z'' = Fbar_n + Gbar_n U
        u = self.limit(asked)
        if estimator is not None and u == asked:
            estimator.update(h, ups2, b, u, dt)  # (39), with the input applied
        return SlidingOutput(u, y, xi, dxi, varpi, ups1, dups1, e, ups2, wanted, b, d, zdd, fbar_n, gbar_n, f_hat,
                             g_hat)


def nstsmc(laws: ModuleType, params: Any, reference: Reference, manifold: FixedTimeGains, attractor: FixedTimeGains,
           reaching: ReachingGains, limit: InputLimit = InputLimit(), exact: bool = False,
           rbf: RBFSettings | None = None) -> SlidingLaw:
    """The paper's fixed-time NSTSMC (8)-(17) for the plant ``laws``; with ``rbf``, the RBF estimator (29)-(39) on (z, z')."""
    return SlidingLaw(laws, params, reference, lambda s: phi(s, manifold), lambda s: phi(s, attractor),
                      lambda s: reaching_law(s, reaching), limit, exact,
                      RBFEstimator(rbf) if rbf is not None else None)


def linear_smc(laws: ModuleType, params: Any, reference: Reference, gains: LinearGains,
               limit: InputLimit = InputLimit()) -> SlidingLaw:
    """Linear SMC on the same chain: phi_1 = lambda1 s, phi_2 = lambda2 s,
    Upsilon_2' = -k sat(Upsilon_2 / boundary) - q Upsilon_2 (boundary layer of half-width ``boundary``)."""
    lambda1, lambda2, k, q, boundary = gains.lambda1, gains.lambda2, gains.k, gains.q, gains.boundary
    return SlidingLaw(laws, params, reference, lambda s: PhiValue(lambda1 * s, lambda1, 0.0),
                      lambda s: PhiValue(lambda2 * s, lambda2, 0.0),
                      lambda s: -k * saturate(s / boundary, 1.0) - q * s, limit)


class LQROutput(NamedTuple):
    """One sample of the LQR."""

    u: float  # the input, after saturation
    error: float  # q_1 - y*


class LQRController:
    """LQR on the linearisation at the equilibrium: U = U* - K e, e = (q1 - y*, q1' - y*', qn - qn*, qn'),
    Q = diag(q), R = r (``weights``: :func:`lqr_weights` names them as the plant's states and input)."""

    def __init__(self, laws: ModuleType, params: Any, reference: Reference, weights: LQRWeights,
                 limit: InputLimit = InputLimit()) -> None:
        a, b, u_eq = laws.linearisation(params)
        self.reference, self.limit, self.u_eq = reference, limit, float(u_eq)
        self.target = laws.EQUILIBRIUM[2]
        self.gain = tuple(float(k) for k in lqr_gain(np.array(a, dtype=float).reshape(4, 4),
                                                     np.array(b, dtype=float).reshape(4, 1), np.diag(weights.q),
                                                     np.array([[weights.r]]))[0])

    def step(self, t: float, state: Sequence[float], dt: float) -> LQROutput:
        """Sample the state at t; the input is held over [t, t + dt]."""
        q1, q1d, qn, qnd = state
        r0, r1, *_ = self.reference.derivatives(t)
        k1, k2, k3, k4 = self.gain
        e0 = q1 - r0
        u = self.u_eq - (k1 * e0 + k2 * (q1d - r1) + k3 * (qn - self.target) + k4 * qnd)
        return LQROutput(self.limit(u), e0)


def states(laws: ModuleType) -> tuple[str, str, str, str]:
    """The plant's four states, in the LQR's order: q_1, q_1', z, z'."""
    (q1, q1d, _, _), (z, zd, _, _) = laws.COORDINATES
    return q1, q1d, z, zd


def lqr_weights(laws: ModuleType, q: Sequence[float], r: float) -> LQRWeights:
    """The LQR's weights for the plant ``laws``, named ``q_<state>``, ``r_<input>`` as its FMU's parameters; checked."""
    return LQRWeights(tuple(q), r, states(laws), laws.INPUT[0])


def input_limit(laws: ModuleType, value: float) -> InputLimit:
    """The input limit ``value`` of the plant ``laws``, named ``<input>_max`` as its FMU's parameter; checked."""
    return InputLimit(value, f"{laws.INPUT[0]}_max")


def _default_refusal(laws: ModuleType) -> str:
    """"" where ref_target = 0 shapes the description's own reference, else why the default is 1 (a description's tail)."""
    if laws.SHAPING_REFUSAL:
        return "; 0 is refused for this plant (its design report says why), so the default is 1"
    ref = laws.REFERENCE
    reference = Reference(ref["y_ref"], ref["ref_shape"], ref["ref_amplitude"], ref["ref_period"], ref["ref_start"])
    if laws.ZERO_DYNAMICS != SADDLE and reference.shape is Shape.SMOOTH_STEP and reference.amplitude != 0.0:
        # 0 holds q_1 on x* and leaves z the swing the step excites (a centre, design report section 9),
        # where the description's own check and tune ask z to come to rest.
        return ("; the zero dynamics are a centre: on the description's step, 0 holds it on its reference and "
                "leaves the swing the step excites (the design report says why), so the default is 1")
    return ""


def per_second(unit: str, power: int = 1) -> str:
    """``unit``/s^power as the FMUs write units: ``m`` -> ``m/s``, ``1`` -> ``1/s``, ``rad`` (2) -> ``rad/s2``."""
    suffix = "s" if power == 1 else f"s{power}"
    return f"1/{suffix}" if unit == "1" else f"{unit}/{suffix}"


@lru_cache(maxsize=None)
def tables(laws: ModuleType) -> dict[str, dict[str, Parameter]]:
    """The controller FMUs' parameter tables of the plant ``laws``, defaults from its ``GAINS`` and ``REFERENCE``.

    Every kind has the nominal model (``<parameter>_nom``, declared as the plant's parameter),
    the reference and the input limit; then its own gains.
    """
    (q1, q1d, q1_unit, _), (z, zd, z_unit, _) = laws.COORDINATES
    u, u_unit, _ = laws.INPUT
    y_unit = q1_unit
    gains, ref = laws.GAINS, laws.REFERENCE
    common = {f"{name}_nom": par._replace(description=f"nominal {par.description} of the controller's model")
              for name, par in laws.PARAMETERS.items()}
    common |= {
        "y_ref": Parameter(ref["y_ref"], y_unit, f"constant part of the reference: of {q1}* (ref_target 0), of y* of "
                                                 f"the output y = {q1} - psi_1({z}) (4) (ref_target 1)"),
        "ref_target": Parameter(OUTPUT if _default_refusal(laws) else Q1, "1",
                                f"what the reference is for: 0 {q1} ({q1} follows {q1}*: y* shaped), 1 the paper's "
                                f"output y (4)" + _default_refusal(laws), BINARY),
        "ref_shape": Parameter(ref["ref_shape"], "1", "reference shape: 0 constant, 1 sine, 2 smooth step (C6)",
                               REFERENCE_SHAPES),
        "ref_amplitude": Parameter(ref["ref_amplitude"], y_unit, "sine amplitude or smooth-step height"),
        "ref_period": Parameter(ref["ref_period"], "s", "sine period or smooth-step duration, > 0", POSITIVE),
        "ref_start": Parameter(ref["ref_start"], "s", "time at which the sine or the step begins"),
        f"{u}_max": Parameter(0.0, u_unit, f"input saturation |{u}| <= {u}_max; 0: none", LIMIT),
    }

    def fixed_time(suffix: str, what: str, values: Mapping[str, float]) -> dict[str, Parameter]:
        rows = fixed_time_parameters(suffix, what, values["alpha"], values["beta"])
        return {k: row._replace(default=values[k.removesuffix(suffix)]) for k, row in rows.items()}

    r = gains["reaching"]
    reaching = {k: row._replace(default={"mu_bar": r["mu"], "eta_bar": r["eta"]}.get(k, row.default))
                for k, row in reaching_parameters("", "reaching law (17)", r["alpha"], r["beta"]).items()}
    rbf = gains["rbf"]
    spans = {f"rbf_span_{z}": (rbf["spans"][0], z_unit, f"RBF centres span [-span, span] in {z}"),
             f"rbf_span_{zd}": (rbf["spans"][1], per_second(z_unit), f"RBF centres span [-span, span] in {zd}")}
    settings = RBFSettings(**{k: v for k, v in rbf.items() if k != "on"})
    rbf_rows = rbf_parameters("RBF estimator of Fbar_n, Gbar_n (29) (off: nominal model only)",
                              f"RBF centres per input ({z}, {zd}); nodes^2 in all", spans, settings, "Gbar_n")
    rbf_rows["rbf_on"] = rbf_rows["rbf_on"]._replace(default=rbf["on"])
    s = gains["smc"]
    states = ((q1, q1_unit), (q1d, per_second(q1_unit)), (z, z_unit), (zd, per_second(z_unit)))
    lqr = {f"q_{name}": Parameter(w, f"1/({unit})2" if unit != "1" else "1", f"LQR state weight on {name} - {name}*",
                                  LQR_RANGES["q"])
           for (name, unit), w in zip(states, gains["lqr"]["q"])}
    lqr[f"r_{u}"] = Parameter(gains["lqr"]["r"], f"1/({u_unit})2", f"LQR input weight on {u}, > 0", LQR_RANGES["r"])
    return {
        "nstsmc": {**common, **fixed_time("1", "manifold varpi (8)", gains["manifold"]),
                   **fixed_time("2", "attractor Upsilon_2 (15)", gains["attractor"]), **reaching, **rbf_rows},
        "smc": {**common,
                "lambda1": Parameter(s["lambda1"], "1/s", "linear manifold varpi = xi' + lambda1 xi, > 0",
                                     LINEAR_RANGES["lambda1"]),
                "lambda2": Parameter(s["lambda2"], "1/s", "linear surface Upsilon_2 = Upsilon_1' + lambda2 Upsilon_1, > 0",
                                     LINEAR_RANGES["lambda2"]),
                "k": Parameter(s["k"], "1/s2", "switching gain of the saturated reaching law, > 0", LINEAR_RANGES["k"]),
                "q": Parameter(s["q"], "1/s", "proportional gain of the reaching law, >= 0", LINEAR_RANGES["q"]),
                "boundary": Parameter(s["boundary"], "1/s", "boundary-layer half-width of sat(Upsilon_2 / boundary), > 0",
                                      LINEAR_RANGES["boundary"])},
        "lqr": {**common, **lqr},
    }


def parameters(laws: ModuleType, kind: str) -> dict[str, Parameter]:
    """The parameter table of one controller kind (``nstsmc``, ``smc``, ``lqr``) of the plant ``laws``."""
    return table_of(tables(laws), kind)


def law(laws: ModuleType, kind: str, **values: float | int | bool) -> SlidingLaw | LQRController:
    """Build a controller of ``kind`` for the plant ``laws`` from parameter values (defaults for those not given).

    Raises:
        GainError: an unknown kind or parameter name, or a value outside its declared range
            (named as the FMU parameter).
    """
    p = resolve(tables(laws), kind, values)
    # resolve checked every value once (ref_target is an Integer in BINARY: 0 or 1); what is built from them trusts it.
    params = trusted(_model_type(laws), **{name: p[f"{name}_nom"] for name in laws.PARAMETERS})
    reference = checked_reference(p, "y_ref")
    if p["ref_target"] == Q1:
        reference = shape_reference(reference, zero_dynamics(laws, params))
    q1, q1d, z, zd = names = states(laws)
    u = laws.INPUT[0]
    limit = trusted(InputLimit, value=p[f"{u}_max"], name=f"{u}_max")
    if kind == "nstsmc":
        rbf = rbf_settings(p, (f"rbf_span_{z}", f"rbf_span_{zd}")) if p["rbf_on"] else None
        return nstsmc(laws, params, reference, fixed_time_gains(p, "1"), fixed_time_gains(p, "2"), reaching_gains(p, ""),
                      limit, rbf=rbf)
    if kind == "smc":
        return linear_smc(laws, params, reference, trusted(LinearGains, **{g: p[g] for g in LINEAR_RANGES}), limit)
    weights = trusted(LQRWeights, q=tuple(p[f"q_{name}"] for name in names), r=p[f"r_{u}"], states=names, input=u)
    return LQRController(laws, params, reference, weights, limit)
