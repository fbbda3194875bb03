"""The plant description file (TOML, data only) and the typed, frozen objects it loads into.

Layout (every key is checked; an unknown key is an error listing the valid ones)::

    name = "CartPendulum"               # an identifier: names the generated modules and classes
    description = "free text"

    [[coordinates]]                     # q_1 .. q_n in the order of (3): the last one is q_n,
    name = "x"                          # the coordinate the transformation psi_i(q_n) depends on
    unit = "m"
    rate = "v"                          # name of its rate (default "<name>_dot")
    description = "cart position"
    range = [-5.0, 5.0]                 # optional operating region, checked by the class checks

    [input]                             # exactly one input: class (3) has one U
    name = "F"
    unit = "N"
    kind = "force"                      # "force" (on a length) or "torque" (on an angle)
    acts_on = "x"

    [parameters.M]
    unit = "kg"                         # required: "1" for a pure number
    default = 2.5
    greater_than = 0.0                  # optional bounds: greater_than / min, less_than / max
    description = "cart mass"

    [dynamics]                          # (a) a Lagrangian ...
    form = "lagrangian"
    kinetic = "..."                     # T(q, q') [J]
    potential = "..."                   # V(q) [J]
    friction = { x = "friction_cart" }  # optional viscous coefficients: generalised force -c q'
    input = { x = "1" }                 # optional generalised force per unit input (default 1 on acts_on)
    # ... or (b) the F_i and G_i of (3):  form = "direct", F = { x = "...", ... }, G = { ... }

    stop_time = 15.0                    # optional: the generated systems' run length [s], > 1 s (the
                                        # check's window); a slow plant needs a longer one
    [equilibrium]                       # optional, default all zero; rates are zero there
    [initial]                           # optional initial state (coordinates and rates)
    [reference]                         # optional y* (default constant 0): offset, shape, amplitude, period, start
    [gains.nstsmc] / [gains.smc] / [gains.lqr]   # optional; defaults are the cart-pendulum's
    [gains.rbf]                         # optional: turns the RBF estimator on (spans of z and z', rates, ...)

About 480 lines, one module: the layout above, the typed objects and their reader are one
format, checked key by key where it is read, so that every error names its table.
"""

from __future__ import annotations

import keyword
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import sympy as sp

from ..blocks import LinearGains, LQRWeights
from ..cart_pendulum.params import parameters as cart_pendulum_table
from ..errors import GainError
from ..fixed_time import FixedTimeGains, ReachingGains
from ..rbf import RBFSettings
from ..reference import Reference, Shape
from .errors import ClassError, DescriptionError, DimensionError, closest
from .expressions import FUNCTIONS, Quantity, parse_expression
from .limits import check_description, check_name
from .units import Dim, parse_unit

__all__ = [
    "Coordinate", "Input", "Parameter", "Lagrangian", "Direct",
    "Gains", "PlantDescription", "EXAMPLES", "examples", "load", "loads",
]

ENERGY = parse_unit("J", "energy")
SECOND = parse_unit("s", "time")


@dataclass(frozen=True)
class Coordinate:
    """One generalised coordinate q_i and its rate."""

    name: str
    unit: str
    dim: Dim
    rate: str
    description: str
    range: tuple[float, float] | None
    symbol: sp.Symbol = field(repr=False)
    rate_symbol: sp.Symbol = field(repr=False)


@dataclass(frozen=True)
class Input:
    """The single input U of (3)."""

    name: str
    unit: str
    dim: Dim
    kind: str
    acts_on: str
    description: str


@dataclass(frozen=True)
class Parameter:
    """A physical parameter: default value, unit and valid range."""

    name: str
    unit: str
    dim: Dim
    default: float
    description: str
    greater_than: float | None
    minimum: float | None
    less_than: float | None
    maximum: float | None
    symbol: sp.Symbol = field(repr=False)

    def range_text(self) -> str:
        low = f"({self.greater_than:g}" if self.greater_than is not None else (
            f"[{self.minimum:g}" if self.minimum is not None else "(-inf")
        high = f"{self.less_than:g})" if self.less_than is not None else (
            f"{self.maximum:g}]" if self.maximum is not None else "inf)")
        return f"{low}, {high}"

    def admits(self, value: float) -> bool:
        """Whether ``value`` is a finite real inside the range."""
        return (math.isfinite(value)
                and (self.greater_than is None or value > self.greater_than)
                and (self.minimum is None or value >= self.minimum)
                and (self.less_than is None or value < self.less_than)
                and (self.maximum is None or value <= self.maximum))


@dataclass(frozen=True)
class Lagrangian:
    """Dynamics form (a): T, V, viscous friction per coordinate, generalised force per unit input."""

    kinetic: sp.Expr
    potential: sp.Expr
    friction: tuple[sp.Expr, ...]
    input_map: tuple[sp.Expr, ...]


@dataclass(frozen=True)
class Direct:
    """Dynamics form (b): F_i(q, q') and G_i(q) of (3)."""

    F: tuple[sp.Expr, ...]
    G: tuple[sp.Expr, ...]


@dataclass(frozen=True)
class Gains:
    """The gains of the three designs (the cart-pendulum's defaults where the file is silent).

    The RBF estimator is on only when the file has a [gains.rbf] table (its keys default to the
    cart-pendulum's rbf_* parameters; spans are those of z and z'): its spans depend on the plant.
    """

    manifold: FixedTimeGains
    attractor: FixedTimeGains
    reaching: ReachingGains
    smc: LinearGains
    lqr: LQRWeights  # Q = diag(q) on (q - q*, q' - q*'), R = r on the input
    rbf: RBFSettings | None  # None: no [gains.rbf] table, the NSTSMC uses the nominal model only


@dataclass(frozen=True)
class PlantDescription:
    """A plant description, checked for keys, types, units, names and dimensions."""

    name: str
    description: str
    coordinates: tuple[Coordinate, ...]
    input: Input
    parameters: tuple[Parameter, ...]
    dynamics: Lagrangian | Direct
    equilibrium: tuple[float, ...]
    initial: tuple[float, ...]
    reference: Reference
    gains: Gains
    source: str
    stop_time: float = 15.0  # [s] run length of the generated systems, sweep, tune and check
    gains_given: bool = False  # the file has a [gains] table (else every gain is the cart-pendulum's default)

    @property
    def state_names(self) -> tuple[str, ...]:
        """(q_1, q_1', q_2, q_2', ...) by their names: the plant's state order."""
        return tuple(n for c in self.coordinates for n in (c.name, c.rate))

    def parameter_defaults(self) -> dict[sp.Symbol, float]:
        return {p.symbol: p.default for p in self.parameters}


# ---- reading helpers -----------------------------------------------------------------

def _keys(table: Any, where: str, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict:
    if not isinstance(table, dict):
        raise DescriptionError(f"{where}: expected a table, received {type(table).__name__} {table!r}")
    valid = required + optional
    for key in table:
        if key not in valid:
            raise DescriptionError(f"{where}: unknown key {key!r}{closest(key, valid)}; valid keys: {', '.join(valid)}")
    for key in required:
        if key not in table:
            raise DescriptionError(f"{where}: missing required key {key!r}")
    return table


def _string(table: dict, key: str, where: str, default: str | None = None) -> str:
    value = table.get(key, default)
    if not isinstance(value, str):
        raise DescriptionError(f"{where}.{key}: expected a string, received {type(value).__name__} {value!r}")
    return value


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DescriptionError(f"{where}: expected a number, received {type(value).__name__} {value!r}")
    if not math.isfinite(value):
        raise DescriptionError(f"{where}: expected a finite number, received {value!r}")
    return float(value)


def _identifier(value: str, where: str, taken: Mapping[str, str]) -> str:
    if not value.isidentifier() or keyword.iskeyword(value):
        raise DescriptionError(f"{where}: {value!r} is not a valid name (letters, digits, _, not a Python keyword)")
    check_name(value, where)
    if value.startswith("_"):
        raise DescriptionError(f"{where}: {value!r} begins with '_', which is kept for the designer's own names")
    if value in FUNCTIONS or value == "t":
        raise DescriptionError(f"{where}: {value!r} is reserved (a function name or the time t); choose another name")
    if value in taken:
        raise DescriptionError(f"{where}: name {value!r} is already used by {taken[value]}")
    return value


def _coordinate(raw: Any, i: int, taken: dict[str, str]) -> Coordinate:
    where = f"coordinates[{i}]"
    t = _keys(raw, where, ("name", "unit"), ("rate", "description", "range"))
    name = _identifier(_string(t, "name", where), f"{where}.name", taken)
    taken[name] = where
    unit = _string(t, "unit", where)
    dim = parse_unit(unit, f"{where}.unit")
    rate = _identifier(_string(t, "rate", where, f"{name}_dot"), f"{where}.rate", taken)
    taken[rate] = f"{where}.rate"
    region = None
    if "range" in t:
        r = t["range"]
        if not isinstance(r, list) or len(r) != 2:
            raise DescriptionError(f"{where}.range: expected [low, high], received {r!r}")
        low, high = (_number(v, f"{where}.range") for v in r)
        if not low < high:
            raise DescriptionError(f"{where}.range: expected low < high, received {r!r}")
        region = (low, high)
    return Coordinate(name, unit, dim, rate, _string(t, "description", where, ""), region,
                      sp.Symbol(name, real=True), sp.Symbol(rate, real=True))


def _parameter(name: str, raw: Any, taken: dict[str, str]) -> Parameter:
    where = f"parameters.{name}"
    _identifier(name, where, taken)
    taken[name] = where
    if isinstance(raw, dict) and "unit" not in raw:
        raise DescriptionError(f"{where}: parameter {name!r} has no unit; add unit = \"...\" "
                               "(e.g. \"kg\", \"N s/m\"; \"1\" for a pure number)")
    t = _keys(raw, where, ("unit", "default"), ("description", "greater_than", "min", "less_than", "max"))
    unit = _string(t, "unit", where)
    dim = parse_unit(unit, f"{where}.unit")
    bounds = {k: _number(t[k], f"{where}.{k}") if k in t else None for k in ("greater_than", "min", "less_than", "max")}
    if bounds["greater_than"] is not None and bounds["min"] is not None:
        raise DescriptionError(f"{where}: give either greater_than or min, not both")
    if bounds["less_than"] is not None and bounds["max"] is not None:
        raise DescriptionError(f"{where}: give either less_than or max, not both")
    low = bounds["greater_than"] if bounds["greater_than"] is not None else bounds["min"]
    positive = low is not None and (low > 0 or (low == 0 and bounds["greater_than"] is not None))
    symbol = sp.Symbol(name, positive=True) if positive else sp.Symbol(name, real=True)
    p = Parameter(name, unit, dim, _number(t["default"], f"{where}.default"), _string(t, "description", where, ""),
                  bounds["greater_than"], bounds["min"], bounds["less_than"], bounds["max"], symbol)
    if not p.admits(p.default):
        raise DescriptionError(f"{where}.default: expected a value in {p.range_text()}, received {p.default!r}")
    return p


def _per_coordinate(raw: Any, where: str, coords: tuple[Coordinate, ...], symbols: dict[str, Quantity],
                    dims: list[Dim], default: str | None) -> tuple[sp.Expr, ...]:
    names = tuple(c.name for c in coords)
    t = _keys(raw if raw is not None else {}, where, () if default is not None else names, names)
    out = []
    for c, dim in zip(coords, dims):
        if c.name not in t:
            out.append(sp.Integer(0))
            continue
        q = parse_expression(t[c.name], symbols, f"{where}.{c.name}")
        _expect_dim(q, dim, f"{where}.{c.name}")
        out.append(q.expr)
    return tuple(out)


def _expect_dim(q: Quantity, dim: Dim, where: str) -> None:
    if q.dim is not None and q.dim != dim:
        raise DimensionError(f"{where}: expected dimension {dim}, received {q.dim}")


def _fixed_time(table: dict, level: str, where: str) -> FixedTimeGains:
    names = ("alpha", "beta", "mu", "eta", "rho", "eps")
    values = [_number(table.get(f"{n}{level}", cart_pendulum_table("nstsmc")[f"{n}{level}"].default), f"{where}.{n}{level}")
              for n in names]
    return FixedTimeGains(*values, name=level)


def _gains(raw: Any, states: tuple[str, ...], input_name: str) -> Gains:
    t = _keys(raw if raw is not None else {}, "gains", (), ("nstsmc", "smc", "lqr", "rbf"))
    cp_n, cp_s, cp_l = (cart_pendulum_table(k) for k in ("nstsmc", "smc", "lqr"))
    ft = tuple(f"{g}{lv}" for lv in "12" for g in ("alpha", "beta", "mu", "eta", "rho", "eps"))
    reach = ("alpha_bar", "beta_bar", "mu_bar", "eta_bar")
    nst = _keys(t.get("nstsmc", {}), "gains.nstsmc", (), ft + reach)
    smc = _keys(t.get("smc", {}), "gains.smc", (), ("lambda1", "lambda2", "k", "q", "boundary"))
    lqr = _keys(t.get("lqr", {}), "gains.lqr", (), ("q", "r"))
    try:
        manifold = _fixed_time(nst, "1", "gains.nstsmc")
        attractor = _fixed_time(nst, "2", "gains.nstsmc")
        reaching = ReachingGains(*(_number(nst.get(k, cp_n[k].default), f"gains.nstsmc.{k}") for k in reach))
    except GainError as e:
        raise DescriptionError(f"gains.nstsmc: {e}") from None
    try:  # the baselines' own settings objects check them, in the FMU parameters' words
        s = LinearGains(*(_number(smc.get(k, cp_s[k].default), f"gains.smc.{k}") for k in ("lambda1", "lambda2", "k", "q", "boundary")))
    except GainError as e:
        raise DescriptionError(f"gains.smc: {e}") from None
    n = len(states)
    default_q = [cp_l[k].default for k in ("q_x", "q_v", "q_theta", "q_omega")] if n == 4 else [1.0] * n
    q = lqr.get("q", default_q)
    if not isinstance(q, list) or len(q) != n:
        raise DescriptionError(f"gains.lqr.q: expected a list of {n} weights (one per state "
                               f"{', '.join(states)}), received {q!r}")
    try:
        weights = LQRWeights(tuple(_number(v, "gains.lqr.q") for v in q), _number(lqr.get("r", cp_l["r_F"].default), "gains.lqr.r"),
                             states, input_name)
    except GainError as e:
        raise DescriptionError(f"gains.lqr: {e}") from None
    return Gains(manifold, attractor, reaching, s, weights, _rbf(t["rbf"], cp_n) if "rbf" in t else None)


def _rbf(raw: Any, table: dict) -> RBFSettings:
    keys = ("nodes", "width", "gamma_f", "gamma_g", "sigma", "w_max", "g_low", "g_high")
    t = _keys(raw, "gains.rbf", (), ("spans",) + keys)
    spans = t.get("spans", [table["rbf_span_theta"].default, table["rbf_span_omega"].default])
    if not isinstance(spans, list) or len(spans) != 2:
        raise DescriptionError(f"gains.rbf.spans: expected [span of z, span of z'], received {spans!r}")
    values = {k: _number(t.get(k, table[f"rbf_{k}"].default), f"gains.rbf.{k}") for k in keys}
    if float(values["nodes"]) != int(values["nodes"]):
        raise DescriptionError(f"gains.rbf.nodes: expected an integer, received {values['nodes']!r}")
    values["nodes"] = int(values["nodes"])
    try:
        return RBFSettings(spans=tuple(_number(v, "gains.rbf.spans") for v in spans), **values)
    except GainError as e:
        raise DescriptionError(f"gains.rbf: {e}") from None




def _reference(raw: Any) -> Reference:
    t = _keys(raw if raw is not None else {}, "reference", (), ("offset", "shape", "amplitude", "period", "start"))
    shapes = {s.name.lower(): s for s in Shape}
    shape = _string(t, "shape", "reference", "constant")
    if shape not in shapes:
        raise DescriptionError(f"reference.shape: unknown shape {shape!r}{closest(shape, shapes)}; valid: {', '.join(shapes)}")
    values = {k: _number(t[k], f"reference.{k}") for k in ("offset", "amplitude", "period", "start") if k in t}
    try:
        return Reference(shape=shapes[shape], **values)
    except GainError as e:
        raise DescriptionError(f"reference: {e}") from None


def loads(text: str, source: str = "<string>") -> PlantDescription:
    """Load a plant description from TOML text.

    Raises:
        DescriptionError: (and its subclasses ExpressionError, DimensionError) for a bad file;
        ClassError: for more than one input.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise DescriptionError(f"{source}: not valid TOML: {e}") from None
    top = _keys(data, source, ("name", "coordinates", "input", "parameters", "dynamics"),
                ("description", "stop_time", "equilibrium", "initial", "reference", "gains"))
    name = _string(top, "name", source)
    check_name(name, "name")
    if not name.isidentifier() or not name[0].isupper():
        raise DescriptionError(f"name: expected a CamelCase identifier (it names modules and classes), received {name!r}")
    taken: dict[str, str] = {}
    raw_coords = top["coordinates"]
    if not isinstance(raw_coords, list) or not raw_coords:
        raise DescriptionError("coordinates: expected an array of tables [[coordinates]], one per coordinate")
    coords = tuple(_coordinate(c, i, taken) for i, c in enumerate(raw_coords))
    raw_inputs = top["input"]
    if isinstance(raw_inputs, list):
        if len(raw_inputs) != 1:
            names = [i.get("name", "?") if isinstance(i, dict) else "?" for i in raw_inputs]
            raise ClassError(f"input: the system has {len(raw_inputs)} inputs ({', '.join(map(str, names))}); "
                             "class (3) has exactly one input U")
        raw_inputs = raw_inputs[0]
    ti = _keys(raw_inputs, "input", ("name", "unit", "kind", "acts_on"), ("description",))
    input_name = _identifier(_string(ti, "name", "input"), "input.name", taken)
    taken[input_name] = "input"
    kind = _string(ti, "kind", "input")
    if kind not in ("force", "torque"):
        raise DescriptionError(f"input.kind: expected \"force\" or \"torque\", received {kind!r}")
    by_name = {c.name: c for c in coords}
    acts_on = _string(ti, "acts_on", "input")
    if acts_on not in by_name:
        raise DescriptionError(f"input.acts_on: unknown coordinate {acts_on!r}{closest(acts_on, by_name)}; "
                               f"coordinates: {', '.join(by_name)}")
    unit = _string(ti, "unit", "input")
    inp = Input(input_name, unit, parse_unit(unit, "input.unit"), kind, acts_on, _string(ti, "description", "input", ""))
    expected = parse_unit("N", "") if kind == "force" else parse_unit("N m", "")
    if inp.dim != expected:
        raise DescriptionError(f"input.unit: a {kind} has dimension {expected}, received {unit!r} ({inp.dim})")
    if inp.dim * by_name[acts_on].dim != ENERGY:
        raise DescriptionError(f"input: a {kind} acting on {acts_on!r} [{by_name[acts_on].unit}] does no work "
                               f"of dimension J; a force acts on a length, a torque on an angle")
    raw_params = top["parameters"]
    if not isinstance(raw_params, dict):
        raise DescriptionError("parameters: expected a table of [parameters.NAME] tables")
    params = tuple(_parameter(k, v, taken) for k, v in raw_params.items())

    symbols = {c.name: Quantity(c.symbol, c.dim) for c in coords}
    symbols.update({c.rate: Quantity(c.rate_symbol, c.dim / SECOND) for c in coords})
    symbols.update({p.name: Quantity(p.symbol, p.dim) for p in params})
    td = top["dynamics"]
    form = td.get("form") if isinstance(td, dict) else None
    if form == "lagrangian":
        _keys(td, "dynamics", ("form", "kinetic", "potential"), ("friction", "input"))
        kinetic = parse_expression(td["kinetic"], symbols, "dynamics.kinetic")
        _expect_dim(kinetic, ENERGY, "dynamics.kinetic")
        config_only = {k: v for k, v in symbols.items() if k not in {c.rate for c in coords}}
        potential = parse_expression(td["potential"], config_only, "dynamics.potential")
        _expect_dim(potential, ENERGY, "dynamics.potential")
        friction = _per_coordinate(td.get("friction"), "dynamics.friction", coords, symbols,
                                   [ENERGY * SECOND / (c.dim * c.dim) for c in coords], default="0")
        input_map = _per_coordinate(td.get("input", {acts_on: "1"}), "dynamics.input", coords, config_only,
                                    [ENERGY / (c.dim * inp.dim) for c in coords], default="0")
        dynamics: Lagrangian | Direct = Lagrangian(kinetic.expr, potential.expr, friction, input_map)
    elif form == "direct":
        _keys(td, "dynamics", ("form", "F", "G"))
        F = _per_coordinate(td["F"], "dynamics.F", coords, symbols, [c.dim / SECOND**2 for c in coords], default=None)
        config_only = {k: v for k, v in symbols.items() if k not in {c.rate for c in coords}}
        G = _per_coordinate(td["G"], "dynamics.G", coords, config_only,
                            [c.dim / (SECOND**2 * inp.dim) for c in coords], default=None)
        dynamics = Direct(F, G)
    else:
        raise DescriptionError(f"dynamics.form: expected \"lagrangian\" or \"direct\", received {form!r}")

    te = _keys(top.get("equilibrium", {}), "equilibrium", (), tuple(by_name))
    equilibrium = tuple(_number(te.get(c.name, 0.0), f"equilibrium.{c.name}") for c in coords)
    state_names = tuple(n for c in coords for n in (c.name, c.rate))
    tinit = _keys(top.get("initial", {}), "initial", (), state_names)
    eq_state = {n: v for c, v in zip(coords, equilibrium) for n, v in ((c.name, v), (c.rate, 0.0))}
    initial = tuple(_number(tinit.get(n, eq_state[n]), f"initial.{n}") for n in state_names)
    stop_time = _number(top.get("stop_time", 15.0), "stop_time")
    if not stop_time > 1.0:  # the check judges the run's last second
        raise DescriptionError(f"stop_time: expected a run length > 1 s, received {stop_time!r}")
    plant = PlantDescription(name, _string(top, "description", source, ""), coords, inp, params, dynamics, equilibrium,
                             initial, _reference(top.get("reference")), _gains(top.get("gains"), state_names, inp.name), source,
                             stop_time, "gains" in top)
    check_description(plant)
    return plant


EXAMPLES = Path(__file__).with_name("examples")
"""The shipped example descriptions, package data: ``orchestrate design NAME`` finds them by name."""


def examples() -> list[str]:
    """The names of the shipped example descriptions (their file stems)."""
    return sorted(p.stem for p in EXAMPLES.glob("*.toml"))


def load(path: str | Path) -> PlantDescription:
    """Load a plant description file, or a shipped example by name (``gantry_crane``); see :func:`loads`.

    A plain name (no folder, no ``.toml``) that is not a file here is a shipped example's,
    so that a design folder of the same name (``./gantry_crane/``) does not hide it.
    """
    path = Path(path)
    if not path.is_file() and path.suffix != ".toml" and len(path.parts) == 1 and path.name in examples():
        path = EXAMPLES / f"{path.name}.toml"
    try:
        data = path.read_bytes()
    except OSError as e:
        raise DescriptionError(f"cannot read plant description {str(path)!r}: {e.strerror}; expected a description "
                               f"file or a shipped example's name ({', '.join(examples())})") from None
    return loads(_utf8(data, path), str(path))


def _utf8(data: bytes, path: Path) -> str:
    """The text of a description file, which TOML requires to be UTF-8 (a UTF-8 byte-order mark is dropped)."""
    try:
        return data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as e:
        raise DescriptionError(f"{path}: not UTF-8 (byte {e.start} is {data[e.start:e.start + 1]!r}); expected a TOML "
                               f"file in UTF-8 (save it as UTF-8)") from None
