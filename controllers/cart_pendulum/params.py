"""The cart-pendulum controllers' parameters: names, defaults, units, and the law they build.

One table per controller kind; the FMU adapters register exactly these names as FMU
parameters, so a name, its default and its unit are written once.

Default gains and why. What each claim rests on is a test of tests/test_cart_pendulum_closed_loop.py
(named below); the measured times and forces are in docs/paper-reproduction.md (a), next to
the command that gives them.
- NSTSMC: the starting set of docs/paper.md (alpha1 = beta1 = 0.3, alpha2 = beta2 = 1,
  alpha_bar = beta_bar = 3, mu = 1.2, eta = 0.6, rho = 0.05, eps = 1.5 at every level). On the
  paper's plant it settles (|x|, |theta| < 1e-3) from (x0, theta0) = (0.5 m, 0.3 rad) within
  10 s with peak |F| <= 100 N and no chattering (test_default_gains_settle_within_10s,
  test_no_chattering_and_twisting_chatters_more), and from (-3, -0.8), (0, 1.0), (5, 0),
  (2, 0.5) within 12 s (test_converges_from_far_initial_states). The manifold level is the
  slowest (alpha1, beta1 small) so that tan(theta), the virtual input, stays well inside
  (-pi/2, pi/2) for metre-sized offsets.
- RBF: Gaussians on (theta, omega), 5 x 5 centres over +-0.5 rad, +-2 rad/s (the range a
  recovery from 0.3 rad covers), width 0.5 span units (neighbours overlap at e^-0.5);
  gamma_f = 20: under 20 % mass mismatch it cuts the IAE of theta against the nominal law
  by at least 5 % with no more than 10 % more peak force
  (test_rbf_estimator_reduces_error_under_mismatch). gamma_g = 0: the G-gradient of (39) is
  weighted by U, large in the transient, so adapting Ghat answers the start's force itself:
  gamma_g = 0.1 raises the peak force by more than half (test_adapting_ghat_raises_the_peak_force).
  Set rbf_gamma_g > 0 to adapt Ghat too.
- Linear SMC: lambda1 = 1, lambda2 = 2, k = 3, q = 1, boundary 0.1: settles from (0.5, 0.3)
  within 10 s without chattering (test_baselines_settle_without_chattering).
- Twisting: lambda1 = 1, r1 = 10, r2 = 5 (r1 > r2 > 0): settles from (0.5, 0.3), (0, 1.0) and
  (5, 0) within 12 s; the smaller gains r1 = 5, r2 = 2 do not settle from theta0 = 1.0 rad
  (test_twisting_gains_are_the_ones_that_recover_from_one_radian). It chatters at a 1 ms
  sample time, as a discontinuous law must.
- LQR: Q = diag(10, 1, 100, 1), R = 0.1: settles from (0.5, 0.3) within 10 s without
  chattering (test_baselines_settle_without_chattering).
"""

from __future__ import annotations

import math

from ..domain import Domain, Interval
from ..errors import require
from ..causal_shaping import DEFAULT_INPUT_TAU, InputShapedReference
from ..interval import trusted
from ..parameters import (BINARY, NON_NEGATIVE, POSITIVE, REFERENCE_SHAPES_OR_INPUT, Parameter, fixed_time_gains,
                          fixed_time_parameters, rbf_parameters, rbf_settings, reaching_gains, reaching_parameters,
                          resolve, table_of)
from ..rbf import RBFSettings
from ..reference import Reference
from ..shaping import shape_reference
from .law import NOMINAL_RANGES, CartPendulumModel, LQRController, SlidingLaw, linear_smc, nstsmc, twisting

__all__ = ["KINDS", "REFERENCE_INPUT", "parameters", "domain", "cart_pendulum_law"]

_COMMON = {
    "M_nom": Parameter(2.5, "kg", "nominal cart mass of the controller's model", NOMINAL_RANGES["M"]),
    "m_nom": Parameter(0.23, "kg", "nominal rod mass of the controller's model", NOMINAL_RANGES["m"]),
    "l_nom": Parameter(0.36, "m", "nominal rod half-length of the controller's model", NOMINAL_RANGES["l"]),
    "g_nom": Parameter(9.81, "m/s2", "gravitational acceleration of the controller's model", NOMINAL_RANGES["g"]),
    "x_ref": Parameter(0.0, "m", "constant part of the reference: of the cart position x* (ref_target 0), "
                                 "of the output y* of (43) (ref_target 1)"),
    "ref_target": Parameter(0, "1", "what the reference is for: 0 the cart position x (y* shaped so that x "
                                    "follows x*), 1 the paper's output y (43)", BINARY),
    "ref_shape": Parameter(0, "1", "reference shape: 0 constant, 1 sine, 2 smooth step (C6), 3 x_ref plus the input "
                                   "ref_input (filtered, shaped causally)", REFERENCE_SHAPES_OR_INPUT),
    "ref_amplitude": Parameter(0.0, "m", "sine amplitude or smooth-step height"),
    "ref_period": Parameter(10.0, "s", "sine period or smooth-step duration, > 0", POSITIVE),
    "ref_start": Parameter(0.0, "s", "time at which the sine or the step begins"),
    "ref_tau": Parameter(DEFAULT_INPUT_TAU, "s", "time constant T of the filter that makes the input reference's "
                                                "derivatives (ref_shape 3), > 0", POSITIVE),
    "F_max": Parameter(0.0, "N", "force saturation |F| <= F_max; 0: none", NON_NEGATIVE),
}

_RBF = rbf_parameters(
    "RBF estimator of Fbar_2, Gbar_2 on (off: nominal model only) (29)",
    "RBF centres per input (theta, omega); nodes^2 in all",
    {"rbf_span_theta": (0.5, "rad", "RBF centres span [-span, span] in theta"),
     "rbf_span_omega": (2.0, "rad/s", "RBF centres span [-span, span] in omega")},
    RBFSettings(spans=(0.5, 2.0), nodes=5, gamma_f=20.0, gamma_g=0.0), "Gbar_2")

_TABLES: dict[str, dict[str, Parameter]] = {
    "nstsmc": {
        **_COMMON,
        **fixed_time_parameters("1", "manifold varpi_1 (47)", 0.3, 0.3),
        **fixed_time_parameters("2", "attractor Upsilon_2 (50)", 1.0, 1.0),
        **reaching_parameters("", "reaching law (51)", 3.0, 3.0),
        **_RBF,
    },
    "smc": {
        **_COMMON,
        "lambda1": Parameter(1.0, "1/s", "linear manifold varpi_1 = xi' + lambda1 xi, > 0", POSITIVE),
        "lambda2": Parameter(2.0, "1/s", "linear surface Upsilon_2 = Upsilon_1' + lambda2 Upsilon_1, > 0", POSITIVE),
        "k": Parameter(3.0, "1/s2", "switching gain of the saturated reaching law, > 0", POSITIVE),
        "q": Parameter(1.0, "1/s", "proportional gain of the reaching law, >= 0", NON_NEGATIVE),
        "boundary": Parameter(0.1, "1/s", "boundary-layer half-width of sat(Upsilon_2 / boundary), > 0", POSITIVE),
    },
    "twisting": {
        **_COMMON,
        "lambda1": Parameter(1.0, "1/s", "linear manifold varpi_1 = xi' + lambda1 xi, > 0", POSITIVE),
        "r1": Parameter(10.0, "1/s2", "twisting gain on sign(Upsilon_1), > r2", POSITIVE),
        "r2": Parameter(5.0, "1/s2", "twisting gain on sign(Upsilon_1'), > 0", POSITIVE),
    },
    "lqr": {
        **_COMMON,
        "q_x": Parameter(10.0, "1/m2", "LQR state weight on x - x*", NON_NEGATIVE),
        "q_v": Parameter(1.0, "s2/m2", "LQR state weight on v - x*'", NON_NEGATIVE),
        "q_theta": Parameter(100.0, "1/rad2", "LQR state weight on theta", NON_NEGATIVE),
        "q_omega": Parameter(1.0, "s2/rad2", "LQR state weight on omega", NON_NEGATIVE),
        "r_F": Parameter(0.1, "1/N2", "LQR input weight on F, > 0", POSITIVE),
    },
}

KINDS = tuple(_TABLES)
CART, OUTPUT = 0, 1  # ref_target: the reference is for the cart position x, or for the output y of (43)
REF_TARGETS = (CART, OUTPUT)
REFERENCE_INPUT = 3  # ref_shape: the reference arrives as the FMU input ref_input (controllers.causal_shaping)


def parameters(kind: str) -> dict[str, Parameter]:
    """The parameter table of one controller kind (``nstsmc``, ``smc``, ``twisting``, ``lqr``)."""
    return table_of(_TABLES, kind)


def domain(kind: str) -> Domain:
    """Where the law of ``kind`` is defined (:mod:`controllers.domain`).

    Every law of this plant needs |theta| < pi/2: there Gbar_2 = -cos(theta) / (l rho) of (44)
    (:meth:`CartPendulumModel.drift_and_gain`) changes sign, and y (43), which the LQR reports
    too, and tan(theta) (48) leave the reals.
    """
    table_of(_TABLES, kind)  # an unknown kind is named here as in parameters()
    return {"theta": Interval(-math.pi / 2, math.pi / 2)}


def cart_pendulum_law(kind: str, **values: float | int | bool) -> SlidingLaw | LQRController:
    """Build a controller of ``kind`` from parameter values (defaults for those not given).

    Raises:
        GainError: an unknown kind or parameter name (with the closest valid names), or a
            value outside its range (naming the parameter).
    """
    p = resolve(_TABLES, kind, values)
    model = trusted(CartPendulumModel, **{n: p[f"{n}_nom"] for n in NOMINAL_RANGES})  # resolve checked them
    require("ref_target", p["ref_target"], p["ref_target"] in REF_TARGETS, "0 (the cart position x) or 1 (the output y)")
    if p["ref_shape"] == REFERENCE_INPUT:  # known up to t only: the causal linearised shaping
        a2 = model.zero_dynamics().a2 if p["ref_target"] == CART else 0.0  # 0: y* = F x*, unshaped
        reference = InputShapedReference(a2, p["ref_tau"], p["x_ref"])
    else:
        reference = Reference(p["x_ref"], p["ref_shape"], p["ref_amplitude"], p["ref_period"], p["ref_start"])
        if p["ref_target"] == CART:
            reference = shape_reference(reference, model.zero_dynamics())
    f_max = p["F_max"]
    if kind == "nstsmc":
        rbf = None
        if p["rbf_on"]:
            rbf = rbf_settings(p, ("rbf_span_theta", "rbf_span_omega"))
        return nstsmc(model, reference, fixed_time_gains(p, "1"), fixed_time_gains(p, "2"), reaching_gains(p, ""), rbf,
                      f_max)
    if kind == "smc":
        return linear_smc(model, reference, p["lambda1"], p["lambda2"], p["k"], p["q"], p["boundary"], f_max)
    if kind == "twisting":
        return twisting(model, reference, p["lambda1"], p["r1"], p["r2"], f_max)
    q = (p["q_x"], p["q_v"], p["q_theta"], p["q_omega"])
    return LQRController(model, reference, q, p["r_F"], f_max)
