"""Parameter declarations: what an FMU exposes, with its default, unit, description and valid range.

A parameter is declared once, as a :class:`Parameter` in its table (name -> Parameter). Every
reader takes it from there: the law's check when it is built (:func:`resolve`), the FMU's
variables and their min/max in the model description (:class:`fmus.slave.Kit`), the docs'
tables (tests/test_parameter_docs.py) and, through the model description, the orchestrator's
plan-time range check (``orchestrator.system.ranges``).

A law's gain and settings objects declare their fields' ranges themselves (``FIXED_TIME_RANGES``,
``REACHING_RANGES``, ``RBF_RANGES``), and their rows here read them. :func:`resolve` is an FMU's one
check of its values; the objects built from them afterwards (:func:`fixed_time_gains`,
:func:`reaching_gains`, :func:`rbf_settings`) are built with :func:`controllers.interval.trusted`,
without checking again.
"""

from __future__ import annotations

from typing import Mapping, NamedTuple, Sequence

from .errors import GainError, closest
from .fixed_time import FIXED_TIME_RANGES, REACHING_RANGES, FixedTimeGains, ReachingGains
from .interval import ANY, AT_LEAST_ONE, NON_NEGATIVE, POSITIVE, Interval, check_value, trusted
from .rbf import G_LOW, RBF_NODES, RBF_RANGES, RBF_SPAN, RBFSettings

__all__ = ["Interval", "ANY", "POSITIVE", "NON_NEGATIVE", "AT_LEAST_ONE", "RBF_NODES", "REFERENCE_SHAPES",
           "REFERENCE_SHAPES_OR_INPUT", "G_LOW",
           "BINARY", "Parameter",
           "check_value", "table_of", "resolve", "fixed_time_parameters", "reaching_parameters", "fixed_time_gains",
           "reaching_gains", "rbf_parameters", "rbf_settings"]

# The named ranges ANY .. AT_LEAST_ONE (controllers.interval) and RBF_NODES, G_LOW (controllers.rbf)
# are here too, for the tables that read them.
REFERENCE_SHAPES = Interval(0.0, 2.0, low_open=False, high_open=False)
"""The scalar references' ``ref_shape``: :class:`controllers.reference.Shape`."""
REFERENCE_SHAPES_OR_INPUT = Interval(0.0, 3.0, low_open=False, high_open=False)
"""``ref_shape`` of a controller that can take its reference as an FMU input too, 3 (the hand-written cart
controllers: :data:`controllers.cart_pendulum.params.REFERENCE_INPUT`)."""
BINARY = Interval(0.0, 1.0, low_open=False, high_open=False)
"""An Integer switch of 0 or 1 (e.g. the cart's ``ref_target``)."""


class Parameter(NamedTuple):
    """One parameter as the FMU exposes it; its name is its key in the table.

    Attributes:
        default: the start value (its type is the FMU variable's: float Real, int Integer, bool Boolean).
        unit: the unit symbol as the FMUs write it (``"1"`` dimensionless, ``""`` for a Boolean).
        description: one line.
        valid: the values accepted (a Boolean's is ignored).
    """

    default: float | int | bool
    unit: str
    description: str
    valid: Interval = ANY


def table_of(tables: Mapping[str, Mapping[str, Parameter]], kind: str) -> dict[str, Parameter]:
    """The table of ``kind``; an unknown kind is a GainError listing the known ones."""
    if kind not in tables:
        raise GainError(f"unknown controller kind {kind!r}; expected one of {', '.join(tables)}")
    return dict(tables[kind])


def resolve(tables: Mapping[str, Mapping[str, Parameter]], kind: str,
            values: Mapping[str, float | int | bool]) -> dict[str, float | int | bool]:
    """Every parameter of ``kind``: the given values, defaults for the rest, each checked against its declaration.

    Raises:
        GainError: an unknown kind, an unknown name (with the closest valid names), or a value
            outside its declared range (naming the parameter, the value and the range).
    """
    table = table_of(tables, kind)
    for name in values:
        if name not in table:
            raise GainError(f"unknown parameter {name!r} for {kind}{closest(name, table)}; valid: {', '.join(table)}")
    resolved = {name: values.get(name, par.default) for name, par in table.items()}
    for name, par in table.items():
        if not isinstance(par.default, bool):
            check_value(name, resolved[name], par.valid)
    return resolved


def fixed_time_parameters(suffix: str, what: str, alpha: float, beta: float) -> dict[str, Parameter]:
    """The six parameters of one fixed-time function phi (8)-(9): ``alpha<suffix>`` .. ``eps<suffix>``.

    Args:
        suffix: appended to each name, e.g. ``"1"`` or ``"_z"``.
        what: the level they shape, for the descriptions, e.g. ``"manifold varpi_1 (47)"``.
        alpha: default of ``alpha<suffix>``; ``beta`` of ``beta<suffix>``. The exponents
            default to mu = 1.2, eta = 0.6, rho = 0.05, eps = 1.5 (docs/paper.md).
    """
    ranges = FIXED_TIME_RANGES
    return {
        f"alpha{suffix}": Parameter(alpha, "1", f"{what}: gain of the |s|^kappa term, > 0 (8)", ranges["alpha"]),
        f"beta{suffix}": Parameter(beta, "1", f"{what}: gain of the chi term, > 0 (8)", ranges["beta"]),
        f"mu{suffix}": Parameter(1.2, "1", f"{what}: exponent for |s| > 1, > 1 (9)", ranges["mu"]),
        f"eta{suffix}": Parameter(0.6, "1", f"{what}: exponent for rho <= |s| <= 1, in (0, 1) (9)", ranges["eta"]),
        f"rho{suffix}": Parameter(0.05, "1", f"{what}: half-width of the non-singular band, in (0, 1) (9)",
                                  ranges["rho"]),
        f"eps{suffix}": Parameter(1.5, "1", f"{what}: exponent of chi inside the band, in (1, 2) (9)",
                                  ranges["eps"]),
    }


def reaching_parameters(suffix: str, what: str, alpha: float, beta: float) -> dict[str, Parameter]:
    """The four parameters of one reaching law (17): ``alpha_bar<suffix>`` .. ``eta_bar<suffix>``.

    Args:
        suffix: appended to each name, e.g. ``""`` or ``"_z"``.
        what: the law, for the descriptions, e.g. ``"reaching law (51)"``.
        alpha: default of ``alpha_bar<suffix>``; ``beta`` of ``beta_bar<suffix>``. The exponents
            default to mu_bar = 1.2, eta_bar = 0.6.
    """
    ranges = REACHING_RANGES
    return {
        f"alpha_bar{suffix}": Parameter(alpha, "1", f"{what}: gain alpha_bar, > 0", ranges["alpha"]),
        f"beta_bar{suffix}": Parameter(beta, "1", f"{what}: gain beta_bar, > 0", ranges["beta"]),
        f"mu_bar{suffix}": Parameter(1.2, "1", f"{what}: exponent for |s| > 1, > 1", ranges["mu"]),
        f"eta_bar{suffix}": Parameter(0.6, "1", f"{what}: exponent for |s| <= 1, in (0, 1)", ranges["eta"]),
    }


def fixed_time_gains(values: Mapping[str, float | int | bool], suffix: str) -> FixedTimeGains:
    """The gains of :func:`fixed_time_parameters` ``suffix`` from ``values`` that :func:`resolve` checked
    (not checked again), named ``suffix``."""
    return trusted(FixedTimeGains, **{g: values[f"{g}{suffix}"] for g in FIXED_TIME_RANGES}, name=suffix)


def reaching_gains(values: Mapping[str, float | int | bool], suffix: str) -> ReachingGains:
    """The gains of :func:`reaching_parameters` ``suffix`` from ``values`` that :func:`resolve` checked
    (not checked again), named ``suffix``."""
    return trusted(ReachingGains, **{g: values[f"{g}_bar{suffix}"] for g in REACHING_RANGES}, name=suffix)


def rbf_parameters(on: str, nodes: str, spans: Mapping[str, tuple[float, str, str]], defaults: RBFSettings,
                   gain: str | None) -> dict[str, Parameter]:
    """The parameters of an RBF estimator (29)-(39): ``rbf_on``, its centres, width and adaptation.

    Args:
        on: the description of ``rbf_on`` (what is estimated).
        nodes: the description of ``rbf_nodes`` (the inputs the centres lie over).
        spans: per span parameter (e.g. ``"rbf_span_theta"``): default, unit, description.
        defaults: the defaults of every other parameter (its ``spans`` are not used).
        gain: the name of the nominal input gain the estimate corrects (e.g. ``"Gbar_2"``), or
            None to describe it in words.
    """
    ratio = f"Ghat / {gain} nominal" if gain else "the estimated over the nominal input gain"
    keeps = f"; 0 keeps Ghat at the nominal {gain}" if gain else ""
    d, ranges = defaults, RBF_RANGES
    return {
        "rbf_on": Parameter(True, "", on),
        "rbf_nodes": Parameter(d.nodes, "1", nodes, ranges["nodes"]),
        **{name: Parameter(*row, RBF_SPAN) for name, row in spans.items()},
        "rbf_width": Parameter(d.width, "1", "Gaussian width b_j in span units (30)", ranges["width"]),
        "rbf_gamma_f": Parameter(d.gamma_f, "1", "adaptation rate of W_F (39)", ranges["gamma_f"]),
        "rbf_gamma_g": Parameter(d.gamma_g, "1", f"adaptation rate of W_G (39){keeps}", ranges["gamma_g"]),
        "rbf_sigma": Parameter(d.sigma, "1/s", "sigma-modification leakage", ranges["sigma"]),
        "rbf_w_max": Parameter(d.w_max, "1", "bound on the norm of each weight vector (projection)", ranges["w_max"]),
        "rbf_g_low": Parameter(d.g_low, "1", f"lower bound of {ratio}, in (0, 1]", ranges["g_low"]),
        "rbf_g_high": Parameter(d.g_high, "1", f"upper bound of {ratio}, >= 1", ranges["g_high"]),
    }


def rbf_settings(values: Mapping[str, float | int | bool], spans: Sequence[str]) -> RBFSettings:
    """The settings of :func:`rbf_parameters` from ``values`` that :func:`resolve` checked (not checked again),
    over the span parameters ``spans``."""
    return trusted(RBFSettings, spans=tuple(values[name] for name in spans),
                   **{field: values[f"rbf_{field}"] for field in RBF_RANGES})
