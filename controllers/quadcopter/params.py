"""The quadcopter controllers' parameters: names, defaults, units, and the law they build.

One table per controller kind (``nstsmc``, ``fosmc``); the FMU adapters register exactly
these names as FMU parameters, so a name, its default and its unit are written once.

Default gains and why. Measured through the FMUs (tests/test_quadcopter_closed_loop.py,
1 ms step, paper's plant, the default helix: R = 1 m, 10 s per lap, climb 0.1 m/s, yaw to
0.5 rad, 3 s smooth start); "disturbed" is K = 1 sin(2 pi t) on z'' [m/s^2] and on phi'',
theta'', psi'' [rad/s^2], the matched channels, where Delta sits in (5) and (19):
- z, psi (58)-(61): alpha = beta = 4, alpha_bar = beta_bar = 8, mu = 1.2, eta = 0.6,
  rho = 0.05, eps = 1.5. The z and psi errors dominate when disturbed; halving these
  gains doubled the error after 10 s (1.7 mm -> 3.6 mm).
- x, y (62)-(66): manifold alpha1 = beta1 = 0.5, attractor alpha2 = beta2 = 2, reaching
  alpha_bar = beta_bar = 5, the other exponents as above. Once Upsilon_1 = 0 the error obeys
  xi'' + xi' + phi_1(xi) = 0 (14), whose damping is fixed at 1, so the manifold must stay
  soft: near zero phi_1 has slope alpha1 + beta1 chi_bar = 3.5 (damping ratio 0.27). A grid
  over alpha1 in [0.1, 1], alpha2 in [1, 4], alpha_bar in [5, 10] moved the disturbed
  errors by less than 15 %, so the middle was kept.
- a_max = 4 m/s^2: commanded tilt below atan(sqrt(2) 4 / 9.81) = 30 deg; the default helix
  needs at most 1.25 m/s^2 (in its smooth start), inside the clamp's linear half.
- Rotors: w_min = 0, w_max = 400 rad/s (thrust-to-weight 3.1; hover at 226 rad/s; the
  flights below stay within 157-288 rad/s).
- RBF: one input (the channel's rate) per actuated equation, 3 centres over +-1 (m/s or
  rad/s), width 0.5 span units; gamma_f = 20, gamma_g = 1, sigma = 0.01. With 20 % more
  mass and inertia the law without it keeps a standing error (the reaching law balances a
  constant g/6 thrust deficit); with it the error after 10 s is below a tenth of that and
  g_hat_z settles at m_nom/m (test_rbf_removes_the_mismatch_offset).
- Result: position error below 1 cm after 10 s on the helix, a figure eight and a hover
  step (1 m in z and 1 rad in psi over 2 s), nominal, disturbed and with +-20 % mismatch
  (test_nstsmc_tracks_below_a_centimetre_after_ten_seconds, which prints the errors).
  Unmatched disturbances on x'', y'' (the plant's K_x, K_y) enter the chain below the
  input and are only attenuated: K_x = K_y = 0.2 m/s^2 leaves 8.4 mm (in-process).
- FOSMC: z, psi lambda = 8, k = 8, K = 3, boundary 0.05; x, y lambda = 1, k = 2, K = 0.5,
  boundary 0.05; phi, theta lambda = 20, k = 30, K = 5, boundary 0.5; alpha = 0.7, memory
  2000 samples (2 s at 1 ms). The inner attitude loops are about ten times faster than the
  outer position loops, which a cascade needs since it ignores the commands' rates. From a
  first set (z, psi 4/4/1, attitude 10/20/5) this cut the error after 10 s from 1.5 mm to
  0.6 mm nominal and from 8 mm to 2.7 mm disturbed; with the mismatch it is 2.7 mm.
"""

from __future__ import annotations

from functools import partial

from ..domain import Domain, Interval
from ..interval import trusted
from ..parameters import (Parameter, fixed_time_gains, fixed_time_parameters, reaching_gains, reaching_parameters,
                          rbf_parameters, rbf_settings, resolve, table_of)
from ..rbf import RBFSettings
from .fosmc import FRACTIONAL_RANGES, CascadeHorizontal, FractionalChannel, FractionalGains
from .law import ENVELOPE, FlightEstimators, FlightLaw
from .model import NOMINAL_RANGES, QuadcopterModel, RotorLimits
from .nstsmc import AxisGains, FixedTimeChannel, NestedHorizontal
from .reference import FlightReference, check_reference

__all__ = ["KINDS", "parameters", "domain", "quadcopter_law"]


def _fractional(channel: str, unit: str, lam: float, k: float, K: float, boundary: float) -> dict[str, Parameter]:
    what, valid = f"FOSMC {channel} channel", {field: row[1] for field, row in FRACTIONAL_RANGES.items()}
    return {
        f"lambda_{channel}": Parameter(lam, "1", f"{what}: surface s = e' + lambda D^(alpha-1) e, > 0", valid["lam"]),
        f"k_{channel}": Parameter(k, "1/s", f"{what}: proportional reaching gain, >= 0", valid["k"]),
        f"K_{channel}": Parameter(K, f"{unit}/s2", f"{what}: switching gain of K sat(s/boundary), > 0", valid["K"]),
        f"boundary_{channel}": Parameter(boundary, f"{unit}/s", f"{what}: boundary-layer half-width, > 0",
                                         valid["boundary"]),
    }


_COMMON = {
    "m_nom": Parameter(0.650, "kg", "mass of the controller's nominal model", NOMINAL_RANGES["m"]),
    "Ix_nom": Parameter(7.5e-3, "kg.m2", "inertia about body x of the controller's model", NOMINAL_RANGES["Ix"]),
    "Iy_nom": Parameter(7.5e-3, "kg.m2", "inertia about body y of the controller's model", NOMINAL_RANGES["Iy"]),
    "Iz_nom": Parameter(7.5e-3, "kg.m2", "inertia about body z of the controller's model", NOMINAL_RANGES["Iz"]),
    "b_nom": Parameter(3.13e-5, "N.s2", "thrust coefficient of the controller's model", NOMINAL_RANGES["b"]),
    "l_nom": Parameter(0.23, "m", "arm length of the controller's model", NOMINAL_RANGES["l"]),
    "d_nom": Parameter(7.5e-7, "N.m.s2", "drag (yaw torque) coefficient of the controller's model", NOMINAL_RANGES["d"]),
    "Jr_nom": Parameter(6e-5, "kg.m2", "rotor inertia of the controller's model", NOMINAL_RANGES["Jr"]),
    "g_nom": Parameter(9.81, "m/s2", "gravitational acceleration of the controller's model", NOMINAL_RANGES["g"]),
    "ref_shape": Parameter(3, "1", "reference: 0 hover (step in z, psi), 1 circle, 2 figure-eight, 3 helix"),
    "ref_height": Parameter(1.0, "m", "reference altitude (start of the helix)"),
    "ref_radius": Parameter(1.0, "m", "radius of the circle, helix, figure-eight, >= 0"),
    "ref_period": Parameter(10.0, "s", "time of one lap, > 0"),
    "ref_climb": Parameter(0.1, "m/s", "climb rate of the helix"),
    "ref_yaw": Parameter(0.5, "rad", "heading reached at the end of the ramp"),
    "ref_ramp": Parameter(3.0, "s", "duration of the C4 start from rest at the origin, > 0"),
    "w_min": Parameter(0.0, "rad/s", "lowest rotor speed, >= 0"),
    "w_max": Parameter(400.0, "rad/s", "highest rotor speed, > w_min"),
    "a_max": Parameter(4.0, "m/s2", "clamp of the demanded horizontal acceleration per axis, > 0"),
}

_RBF = rbf_parameters(
    "RBF estimators of the drift and gain of z'', phi'', theta'', psi'' (29)",
    "RBF centres per estimator (input: the channel's rate)",
    {"rbf_span_v": (1.0, "m/s", "centres of the z estimator span [-span, span] in vz"),
     "rbf_span_rate": (1.0, "rad/s", "centres of the attitude estimators span [-span, span] in p, q, r")},
    RBFSettings(spans=(1.0,), nodes=3, gamma_f=20.0, gamma_g=1.0), None)

_TABLES: dict[str, dict[str, Parameter]] = {
    "nstsmc": {
        **_COMMON,
        **fixed_time_parameters("_z", "z manifold (58)", 4.0, 4.0),
        **reaching_parameters("_z", "z reaching law (59)", 8.0, 8.0),
        **fixed_time_parameters("_psi", "psi manifold (58)", 4.0, 4.0),
        **reaching_parameters("_psi", "psi reaching law (59)", 8.0, 8.0),
        **fixed_time_parameters("_x1", "x manifold varpi (62)", 0.5, 0.5),
        **fixed_time_parameters("_x2", "x attractor Upsilon_2 (65)", 2.0, 2.0),
        **reaching_parameters("_x", "x reaching law (66)", 5.0, 5.0),
        **fixed_time_parameters("_y1", "y manifold varpi (62)", 0.5, 0.5),
        **fixed_time_parameters("_y2", "y attractor Upsilon_2 (65)", 2.0, 2.0),
        **reaching_parameters("_y", "y reaching law (66)", 5.0, 5.0),
        **_RBF,
    },
    "fosmc": {
        **_COMMON,
        "fo_alpha": Parameter(0.7, "1", "fractional order alpha of s = e' + lambda D^(alpha-1) e, in (0, 1)",
                              FRACTIONAL_RANGES["alpha"][1]),
        "fo_memory": Parameter(2000, "1", "Grunwald-Letnikov memory [samples], >= 1", FRACTIONAL_RANGES["memory"][1]),
        **_fractional("z", "m", 8.0, 8.0, 3.0, 0.05),
        **_fractional("psi", "rad", 8.0, 8.0, 3.0, 0.05),
        **_fractional("x", "m", 1.0, 2.0, 0.5, 0.05),
        **_fractional("y", "m", 1.0, 2.0, 0.5, 0.05),
        **_fractional("phi", "rad", 20.0, 30.0, 5.0, 0.5),
        **_fractional("theta", "rad", 20.0, 30.0, 5.0, 0.5),
    },
}

KINDS = tuple(_TABLES)


def parameters(kind: str) -> dict[str, Parameter]:
    """The parameter table of one controller kind (``nstsmc`` or ``fosmc``)."""
    return table_of(_TABLES, kind)


def domain(kind: str) -> Domain:
    """Where the flight law of ``kind`` is defined (:mod:`controllers.domain`): |phi|, |theta| < ENVELOPE.

    Both laws divide by Lz = cos(phi) cos(theta), zero at pi/2; the envelope (80 deg) keeps
    them clear of it (:mod:`.law`).
    """
    table_of(_TABLES, kind)  # an unknown kind is named here as in parameters()
    envelope = Interval(-ENVELOPE, ENVELOPE)
    return {"phi": envelope, "theta": envelope}


def quadcopter_law(kind: str, **values: float | int | bool) -> FlightLaw:
    """Build a flight law of ``kind`` from parameter values (defaults for those not given).

    Raises:
        GainError: an unknown kind or parameter name (with the closest valid names), or a
            value outside its range (naming the parameter).
    """
    p = resolve(_TABLES, kind, values)
    model = trusted(QuadcopterModel, **{n: p[f"{n}_nom"] for n in NOMINAL_RANGES})  # resolve checked them
    reference = FlightReference(*(p[f"ref_{n}"] for n in ("shape", "height", "radius", "period", "climb", "yaw",
                                                          "ramp")))
    check_reference(reference, model.g, p["a_max"])
    rotors = RotorLimits(p["w_min"], p["w_max"])
    if kind == "nstsmc":
        level, reach = partial(fixed_time_gains, p), partial(reaching_gains, p)
        horizontal = NestedHorizontal(model.g, AxisGains(level("_x1"), level("_x2"), reach("_x")),
                                      AxisGains(level("_y1"), level("_y2"), reach("_y")), p["a_max"])
        estimators = None
        if p["rbf_on"]:
            rate = rbf_settings(p, ("rbf_span_rate",))
            estimators = FlightEstimators(rbf_settings(p, ("rbf_span_v",)), rate, rate, rate)
        return FlightLaw(model, reference, FixedTimeChannel(level("_z"), reach("_z")),
                         FixedTimeChannel(level("_psi"), reach("_psi")), horizontal, rotors, estimators)
    fo = lambda c: trusted(FractionalGains, **{f: p[name.format(c)] for f, (name, _) in FRACTIONAL_RANGES.items()},
                           name=c)
    horizontal = CascadeHorizontal(model.g, fo("x"), fo("y"), fo("phi"), fo("theta"), p["a_max"])
    return FlightLaw(model, reference, FractionalChannel(fo("z")), FractionalChannel(fo("psi")), horizontal, rotors)
