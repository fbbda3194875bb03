"""``orchestrate design``: a plant description file -> a design folder with the plant's FMUs.

:func:`design` derives the paper's design (:mod:`controllers.design`), then writes the plant
in the project's per-plant layout under ``DIR/src/`` and builds its four FMUs into ``DIR``::

    DIR/<Name>.fmu  <Name>NSTSMC.fmu  <Name>SMC.fmu  <Name>LQR.fmu
    DIR/<plant>_nstsmc.toml  <plant>_smc.toml  <plant>_lqr.toml   a system file per controller
    DIR/sweep.toml  DIR/tune.toml                                  examples (relative FMU paths)
    DIR/<plant>_derivation.md                                      the derivation report
    DIR/src/controllers/designed/<plant>/  law.py (generated), params.py (the FMU parameter tables)
    DIR/src/fmus/designed/<plant>/         physics.py (generated), plant.py, controller.py, fmi2/<Name>.py

Why ``designed/`` between the package and the plant: the generated packages travel beside the
project's (``src/`` is the builder's overlay, :func:`fmus.build.build_script`), and a designed
plant may carry the name of a hand-written one (the cart-pendulum through the designer is the
cross-check of both), so they get a namespace of their own and never replace the project's.
The FMUs follow the hand-written ones' conventions: every variable with a unit and a
description, private code per FMU, the plant's physical parameters and initial state on the
plant FMU, the gains and the nominal model on the controller FMUs, all checked when
initialization ends. sympy stays here: the generated modules are plain Python and numpy.

Everything is derived and generated before the first file is written, so a refused description
(:class:`DesignError`) writes nothing. This module is left out of every FMU (fmus/build.py).

About 600 lines, one module: it is the templates of every file of a design folder, and they
are one format: a name one of them uses (a state, an output, a parameter, a file) is the name
the others use, so they are written side by side.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from controllers.design import DesignError, derive, law_module, load, module_names, plant_module, report
from controllers.design.derivation import Derivation
from controllers.design.description import PlantDescription
from controllers.design.errors import DescriptionError
from controllers.design.limits import check_generated
from controllers.design.progress import Progress
from controllers.parameters import Parameter, fixed_time_parameters, reaching_parameters
from controllers.rbf import RBFSettings
from fmus.build import build_script, replace_text
from fmus.native.build import NativeBuildError, build_twin

__all__ = ["DesignError", "NativeBuildError", "Design", "KINDS", "SETTLED_FOR", "default_folder", "design", "build_native", "native_texts",
           "SHIPPED_NATIVE", "native_dist"]

KINDS = {"": None, "NSTSMC": "nstsmc", "SMC": "smc", "LQR": "lqr"}
"""FMU name suffix -> controller kind (None: the plant FMU)."""
STEP = 1e-3  # [s] communication step of the generated systems, as the hand-written ones
BAND_FRACTION = 1e-2  # settled: within 1 % of the signal's scale (_bands) ...
SETTLED_FOR = 1.0  # [s] ... over the run's last second: the check, and the metrics' hold in sweep.toml and tune.toml
_TUNED = ("alpha1", "beta1", "alpha2", "beta2", "alpha_bar", "beta_bar")  # the NSTSMC gains tune.toml searches
_RBF_DEFAULTS = RBFSettings(spans=(0.5, 2.0), gamma_f=20.0, gamma_g=0.0)  # the cart-pendulum's rbf_* defaults


@dataclass(frozen=True)
class Design:
    """What :func:`design` wrote: the folder, its FMUs and files, and what the check run looks at."""

    name: str  # the plant's name, e.g. "GantryCrane"
    folder: Path
    fmus: tuple[Path, ...]  # plant, NSTSMC, SMC, LQR
    systems: dict[str, Path]  # controller kind -> its system file
    sweep: Path
    tune: Path
    report: Path
    initial: dict[str, float]  # the description's initial state, by state name
    tracking: str  # the signal |y - y*| is read from: "controller.xi1"
    unactuated: str  # the signal of z = q_n: "plant.<z>"
    z_target: float  # z at the equilibrium [unit of z]
    units: tuple[str, str]  # of y and of z
    bands: tuple[float, float]  # settling bands of |y - y*| and |z - z*| (_bands), in those units
    gains: str = "the default gains"  # whose gains the check runs: "the description's gains" with a [gains] table
    native: tuple[Path, ...] = ()  # the native twins in DIR/native/ (plant, NSTSMC, SMC, LQR), () with native=False


def _snake(name: str) -> str:
    return module_names(name)[0].removesuffix("_plant")


def default_folder(description: str | Path) -> Path:
    """``./<snake name>/`` of the plant of ``description`` (loaded only for its name).

    Raises:
        DesignError: the description does not load.
    """
    return Path(_snake(load(description).name))


def _fmi_unit(unit: str) -> str:
    """A description unit as the FMUs write it: ``N s/m`` -> ``N.s/m`` (the hand-written FMUs' style)."""
    return ".".join(unit.split())


def _per_second(unit: str, power: int = 1) -> str:
    suffix = "s" if power == 1 else f"s{power}"
    return f"1/{suffix}" if unit == "1" else f"{unit}/{suffix}"


def _var(name: str, unit: str, description: str) -> str:
    return f"Var({name!r}, {unit!r}, {description!r})"


class _Plant:
    """The names and units of one description that every generated file uses."""

    def __init__(self, plant: PlantDescription, der: Derivation) -> None:
        self.plant, self.der = plant, der
        self.name, self.snake = plant.name, _snake(plant.name)
        (self.q1, self.z) = plant.coordinates
        self.u = plant.input
        self.u_unit = _fmi_unit(plant.input.unit)
        self.y_unit, self.z_unit = _fmi_unit(self.q1.unit), _fmi_unit(self.z.unit)
        self.states = [s for c in plant.coordinates for s in (
            (c.name, _fmi_unit(c.unit), c.description),
            (c.rate, _per_second(_fmi_unit(c.unit)), f"rate of {c.name}: {c.description}"))]
        self.source = Path(plant.source).name if plant.source else "a description"


def _bands(p: _Plant) -> tuple[float, float]:
    """Settling bands of |y - y*| and |z - z*|: BAND_FRACTION of each one's scale.

    The scale of y is the larger of its initial offset from the equilibrium and the reference's
    reach (offset and amplitude); of z its initial offset. Where that is 0 (z starts at rest),
    the half-width of the coordinate's operating range, else 1 of its unit. So a 3 mm TORA is
    asked to settle to 30 um, a crane moved by 1 m to 1 cm.
    """
    plant = p.plant
    q1_eq, z_eq = plant.equilibrium
    start = dict(zip(plant.state_names, plant.initial))
    reach = abs(plant.reference.offset - q1_eq) + abs(plant.reference.amplitude)

    def band(coordinate, scale: float) -> float:
        if scale == 0.0 and coordinate.range is not None:
            scale = (coordinate.range[1] - coordinate.range[0]) / 2
        return BAND_FRACTION * (scale or 1.0)

    return (band(p.q1, max(abs(start[p.q1.name] - q1_eq), reach)), band(p.z, abs(start[p.z.name] - z_eq)))


def _unique(names: list[str], fmu: str) -> None:
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise DescriptionError(f"FMU {fmu}: the variable name {name!r} is used twice (a state, parameter or "
                                   f"output of the generated FMU); rename it in the description")
        seen.add(name)


def _tables(p: _Plant) -> dict[str, dict[str, Parameter]]:
    """The controller FMUs' parameter tables, defaults from the description."""
    plant, g = p.plant, p.plant.gains
    ref = plant.reference
    common = {f"{x.name}_nom": Parameter(x.default, _fmi_unit(x.unit), f"nominal {x.description} of the controller's model")
              for x in plant.parameters}
    common |= {
        "y_ref": Parameter(ref.offset, p.y_unit, f"reference y* of the output y = {p.q1.name} - psi_1({p.z.name}) (4): "
                                                 f"constant part"),
        "ref_shape": Parameter(int(ref.shape), "1", "reference shape: 0 constant, 1 sine, 2 smooth step (C4)"),
        "ref_amplitude": Parameter(ref.amplitude, p.y_unit, "sine amplitude or smooth-step height"),
        "ref_period": Parameter(ref.period, "s", "sine period or smooth-step duration, > 0"),
        "ref_start": Parameter(ref.start, "s", "time at which the sine or the step begins"),
        f"{p.u.name}_max": Parameter(0.0, p.u_unit, f"input saturation |{p.u.name}| <= {p.u.name}_max; 0: none"),
    }

    def fixed_time(suffix: str, what: str, gains) -> dict[str, Parameter]:
        rows = fixed_time_parameters(suffix, what, gains.alpha, gains.beta)
        values = {"mu": gains.mu, "eta": gains.eta, "rho": gains.rho, "eps": gains.eps}
        return {k: r._replace(default=values.get(k.removesuffix(suffix), r.default)) for k, r in rows.items()}

    reaching = {k: r._replace(default={"mu_bar": g.reaching.mu, "eta_bar": g.reaching.eta}.get(k, r.default))
                for k, r in reaching_parameters("", "reaching law (17)", g.reaching.alpha, g.reaching.beta).items()}
    rbf = g.rbf or RBFSettings(spans=_RBF_DEFAULTS.spans, gamma_f=_RBF_DEFAULTS.gamma_f, gamma_g=_RBF_DEFAULTS.gamma_g)
    z, zd = p.z.name, p.z.rate
    rbf_rows = {
        "rbf_on": Parameter(g.rbf is not None, "", "RBF estimator of Fbar_n, Gbar_n (29) (off: nominal model only)"),
        "rbf_nodes": Parameter(rbf.nodes, "1", f"RBF centres per input ({z}, {zd}); nodes^2 in all"),
        f"rbf_span_{z}": Parameter(rbf.spans[0], p.z_unit, f"RBF centres span [-span, span] in {z}"),
        f"rbf_span_{zd}": Parameter(rbf.spans[1], _per_second(p.z_unit), f"RBF centres span [-span, span] in {zd}"),
        "rbf_width": Parameter(rbf.width, "1", "Gaussian width b_j in span units (30)"),
        "rbf_gamma_f": Parameter(rbf.gamma_f, "1", "adaptation rate of W_F (39)"),
        "rbf_gamma_g": Parameter(rbf.gamma_g, "1", "adaptation rate of W_G (39); 0 keeps Ghat at the nominal Gbar_n"),
        "rbf_sigma": Parameter(rbf.sigma, "1/s", "sigma-modification leakage"),
        "rbf_w_max": Parameter(rbf.w_max, "1", "bound on the norm of each weight vector (projection)"),
        "rbf_g_low": Parameter(rbf.g_low, "1", "lower bound of Ghat / Gbar_n nominal, in (0, 1]"),
        "rbf_g_high": Parameter(rbf.g_high, "1", "upper bound of Ghat / Gbar_n nominal, >= 1"),
    }
    s = g.smc
    lqr = {f"q_{name}": Parameter(w, f"1/({unit})2" if unit != "1" else "1", f"LQR state weight on {name} - {name}*")
           for (name, unit, _), w in zip(p.states, g.lqr.q)}
    lqr[f"r_{p.u.name}"] = Parameter(g.lqr.r, f"1/({p.u_unit})2", f"LQR input weight on {p.u.name}, > 0")
    return {
        "nstsmc": {**common, **fixed_time("1", "manifold varpi (8)", g.manifold),
                   **fixed_time("2", "attractor Upsilon_2 (15)", g.attractor), **reaching, **rbf_rows},
        "smc": {**common,
                "lambda1": Parameter(s.lambda1, "1/s", "linear manifold varpi = xi' + lambda1 xi, > 0"),
                "lambda2": Parameter(s.lambda2, "1/s", "linear surface Upsilon_2 = Upsilon_1' + lambda2 Upsilon_1, > 0"),
                "k": Parameter(s.k, "1/s2", "switching gain of the saturated reaching law, > 0"),
                "q": Parameter(s.q, "1/s", "proportional gain of the reaching law, >= 0"),
                "boundary": Parameter(s.boundary, "1/s", "boundary-layer half-width of sat(Upsilon_2 / boundary), > 0")},
        "lqr": {**common, **lqr},
    }


def _outputs(p: _Plant) -> dict[str, list[tuple[str, str, str, str]]]:
    """(name, unit, description, field of the law's result) of the sliding and the LQR controllers' outputs."""
    u, yu, zu = p.u.name, p.y_unit, p.z_unit
    held = (u, p.u_unit, f"{p.u.description}, held over the step (after {u}_max)", "u")
    return {
        "sliding": [
            held,
            ("y", yu, f"output y = {p.q1.name} - psi_1({p.z.name}) of the regular form (4)", "y"),
            ("xi1", yu, "tracking error xi = y - y* (6)", "xi"),
            ("varpi1", _per_second(yu), "manifold varpi = xi' + phi_1(xi) (8)", "varpi"),
            ("ups1", zu, "attractor Upsilon_1 = v - y*''/Phi_0 + varpi (13)", "ups1"),
            ("ups2", _per_second(zu), "attractor Upsilon_2 (15), the outermost sliding variable", "ups2"),
            ("reaching", _per_second(zu, 2), "Upsilon_2' the reaching law asks for (17)", "reaching"),
            ("residual_gain", "1", "d: Upsilon_2' - reaching = d z'' on the nominal model (the paper's form)", "d"),
            ("feedforward_error", _per_second(yu, 2), "E: xi'' = Phi (Upsilon_1 - varpi) + E on the nominal model", "e"),
            ("f_hat", _per_second(zu, 2), "estimate of Fbar_n (nominal, or RBF-corrected) (29)", "f_hat"),
            ("g_hat", f"{_per_second(zu, 2)}/({p.u_unit})", "estimate of Gbar_n (nominal, or RBF-corrected) (29)", "g_hat"),
        ],
        "lqr": [held, ("error", yu, f"{p.q1.name} - y*, the LQR's first state error", "error")],
    }


def _params_module(p: _Plant, tables: dict[str, dict[str, Parameter]]) -> str:
    rows = {kind: "\n".join(f"        {name!r}: Parameter({par.default!r}, {par.unit!r}, {par.description!r}),"
                            for name, par in table.items()) for kind, table in tables.items()}
    model = tuple(x.name for x in p.plant.parameters)
    weights = tuple(f"q_{name}" for name, _, _ in p.states)
    z, zd, u = p.z.name, p.z.rate, p.u.name
    return f'''"""The {p.name} controllers' parameters: names, defaults, units, and the law they build.

Generated by fmus.design from {p.source}; do not edit, run ``orchestrate design`` again. One
table per controller kind; the FMU adapters register exactly these names. Defaults: the
description's [gains] (the cart-pendulum's where it is silent), [reference] and parameters.
"""

from __future__ import annotations

from controllers.designed.{p.snake}.law import {p.name}Model, LQRController, SlidingLaw, linear_smc, nstsmc
from controllers.parameters import Parameter, fixed_time_gains, reaching_gains, resolve, table_of
from controllers.rbf import RBFSettings
from controllers.reference import Reference

__all__ = ["KINDS", "parameters", "law"]

_TABLES: dict[str, dict[str, Parameter]] = {{
''' + "".join(f"    {kind!r}: {{\n{rows[kind]}\n    }},\n" for kind in tables) + f'''}}
KINDS = tuple(_TABLES)
_MODEL = {model!r}  # the nominal model's fields, each the parameter <name>_nom
_LQR_WEIGHTS = {weights!r}


def parameters(kind: str) -> dict[str, Parameter]:
    """The parameter table of one controller kind ({", ".join(tables)})."""
    return table_of(_TABLES, kind)


def law(kind: str, **values: float | int | bool) -> SlidingLaw | LQRController:
    """Build a controller of ``kind`` from parameter values (defaults for those not given).

    Raises:
        GainError: an unknown kind or parameter name; ValueError: a value outside its range.
    """
    p = resolve(_TABLES, kind, values)
    model = {p.name}Model(**{{name: p[f"{{name}}_nom"] for name in _MODEL}})
    # C4 (controllers.design.description.DESIGN_STEP_SMOOTHNESS): the designed laws track y* unshaped.
    reference = Reference(p["y_ref"], p["ref_shape"], p["ref_amplitude"], p["ref_period"], p["ref_start"], smoothness=4)
    u_max = p["{u}_max"]
    if kind == "nstsmc":
        rbf = RBFSettings(spans=(p["rbf_span_{z}"], p["rbf_span_{zd}"]), nodes=p["rbf_nodes"], width=p["rbf_width"],
                          gamma_f=p["rbf_gamma_f"], gamma_g=p["rbf_gamma_g"], sigma=p["rbf_sigma"],
                          w_max=p["rbf_w_max"], g_low=p["rbf_g_low"], g_high=p["rbf_g_high"]) if p["rbf_on"] else None
        return nstsmc(model, reference, fixed_time_gains(p, "1"), fixed_time_gains(p, "2"), reaching_gains(p, ""),
                      u_max, rbf=rbf)
    if kind == "smc":
        return linear_smc(model, reference, p["lambda1"], p["lambda2"], p["k"], p["q"], p["boundary"], u_max)
    return LQRController(model, reference, tuple(p[name] for name in _LQR_WEIGHTS), p["r_{u}"], u_max)
'''


def _plant_adapter(p: _Plant) -> str:
    states = "\n".join(f"    {_var(*s)}," for s in p.states)
    params = "\n".join(f"            {_var(x.name, _fmi_unit(x.unit), f'{x.description}, in {x.range_text()}')},"
                       for x in p.plant.parameters)
    return f'''"""The {p.name} plant FMU's interface: {p.u.name} in, the state out, the description's parameters.

Generated by fmus.design from {p.source}; do not edit, run ``orchestrate design`` again.
"""

from __future__ import annotations

from typing import Any

from fmus.designed.{p.snake}.physics import {p.name}Params, dynamics
from fmus.slave import Kit, PlantAdapter, Var

__all__ = ["STATES", "plant"]

STATES = (
{states}
)
"""The plant's outputs, which are also every {p.name} controller's inputs."""


def plant(slave: Any, kit: Kit) -> PlantAdapter:
    """The adapter of the {p.name} plant FMU.

    Args:
        slave: the FMU object, in its ``__init__``.
        kit: the FMI version's variable registration (``fmus.fmi.FMI2``).
    """
    return PlantAdapter(
        slave, dynamics, {p.name}Params,
        inputs=[{_var(p.u.name, p.u_unit, p.u.description)}],
        states=STATES,
        params=[
{params}
        ],
        max_substep={STEP!r},
        kit=kit,
    )
'''


def _controller_adapter(p: _Plant, outputs: dict[str, list[tuple[str, str, str, str]]]) -> str:
    lists = {kind: "\n".join(f"    ({_var(n, unit, d)}, lambda o: o.{field})," for n, unit, d, field in rows)
             for kind, rows in outputs.items()}
    # The declared operating ranges are where the design checked Gbar_n != 0: the laws' domain.
    domain = "".join(f"\n    {c.name!r}: Interval({c.range[0]!r}, {c.range[1]!r}, closed=True),"
                     for c in p.plant.coordinates if c.range is not None)
    return f'''"""What the {p.name} controller FMUs share: the plant's state in, {p.u.name} and the law's variables out.

Generated by fmus.design from {p.source}; do not edit, run ``orchestrate design`` again.
"""

from __future__ import annotations

from functools import partial
from typing import Any

from controllers.designed.{p.snake}.params import law, parameters
from controllers.domain import Interval
from fmus.controller_adapter import ControllerAdapter, Output
from fmus.designed.{p.snake}.plant import STATES
from fmus.slave import Kit, Var

__all__ = ["DOMAIN", "SLIDING_OUTPUTS", "LQR_OUTPUTS", "controller"]

DOMAIN = {{{domain}
}}
"""Where the laws are defined: the description's declared operating ranges (Gbar_n != 0 checked there)."""

SLIDING_OUTPUTS: tuple[Output, ...] = (
{lists["sliding"]}
)

LQR_OUTPUTS: tuple[Output, ...] = (
{lists["lqr"]}
)


def controller(slave: Any, kind: str, kit: Kit) -> ControllerAdapter:
    """The adapter of the {p.name} controller ``kind`` (nstsmc, smc, lqr).

    Args:
        slave: the FMU object, in its ``__init__``.
        kind: the controller kind.
        kit: the FMI version's variable registration (``fmus.fmi.FMI2``).
    """
    outputs = LQR_OUTPUTS if kind == "lqr" else SLIDING_OUTPUTS
    return ControllerAdapter(slave, partial(law, kind), parameters(kind), STATES, outputs, kit, domain=DOMAIN)
'''


_WHAT = {
    None: "the plant (3) from the description",
    "nstsmc": "fixed-time non-singular terminal SMC (8)-(18) on the regular form (4)-(5)",
    "smc": "linear SMC with a boundary layer on the regular form (4)-(5)",
    "lqr": "LQR on the linearisation at the equilibrium",
}


def _script(p: _Plant, suffix: str, kind: str | None) -> str:
    cls = f"{p.name}{suffix}"
    if kind is None:
        imports, make, member = f"from fmus.designed.{p.snake}.plant import plant", "plant(self, FMI2)", "_plant"
        calls = "self._plant.initialize()", "self._plant.step(current_time, step_size)"
    else:
        imports, member = f"from fmus.designed.{p.snake}.controller import controller", "_adapter"
        make = f"controller(self, {kind!r}, FMI2)"
        calls = "self._adapter.initialize()", "self._adapter.step(current_time, step_size)"
    return f'''"""{cls} FMU: {_WHAT[kind]}; generated by fmus.design from {p.source}."""

from pythonfmu import DefaultExperiment, Fmi2Slave

{imports}
from fmus.fmi import FMI2, errors_reach_host

__all__ = ["{cls}"]


class {cls}(Fmi2Slave):
    """{p.name}: {_WHAT[kind]}."""

    author = "nstsmc-cosim (orchestrate design)"
    description = {f"{p.name}: {_WHAT[kind]}"!r}
    default_experiment = DefaultExperiment(start_time=0.0, stop_time={p.plant.stop_time!r}, step_size={STEP!r})

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        errors_reach_host(self, kwargs)
        self.{member} = {make}

    def exit_initialization_mode(self):
        {calls[0]}

    def do_step(self, current_time, step_size):
        return {calls[1]}
'''


def _system(p: _Plant, kind: str) -> str:
    start = "\n".join(f"{name}0 = {value!r}" for (name, _, _), value in zip(p.states, p.plant.initial))
    links = "".join(f'\n[[connections]]\nfrom = "plant.{name}"\nto = "controller.{name}"\n' for name, _, _ in p.states)
    return f'''# {p.name} closed by its generated {kind.upper()} controller (orchestrate design, from {p.source}).
# Run: orchestrate run {p.snake}_{kind}.toml  (FMU paths are relative to this file)

[simulation]
start_time = 0.0
stop_time = {p.plant.stop_time!r}
step_size = {STEP!r}
output_interval = 1e-2
coupling = "gauss-seidel"
order = ["controller", "plant"]   # the controller samples the state at t_k, the plant holds {p.u.name}_k

[components.plant]
fmu = "{p.name}.fmu"

[components.plant.start]
{start}

[components.controller]
fmu = "{p.name}{kind.upper()}.fmu"
{links}
[[connections]]
from = "controller.{p.u.name}"
to = "plant.{p.u.name}"
'''


def _swept(p: _Plant) -> tuple[str, float]:
    """The initial value a sweep varies (the first the description sets away from 0) and its value."""
    for (name, _, _), value in zip(p.states, p.plant.initial):
        if value != 0.0:
            return name, value
    return p.z.name, 0.1


def _sweep(p: _Plant, folder: str) -> str:
    name, value = _swept(p)
    q1_eq, z_eq = p.plant.equilibrium
    band_y, band_z = _bands(p)
    return f'''# {p.name}: its three generated controllers in regulation (y* = {q1_eq!r}, the equilibrium), from
# three initial values of {name} around the description's; the other initial values are the systems'.
#
#     orchestrate {folder}/sweep.toml && orchestrate report results/{p.snake}_sweep

name = "{p.snake}_sweep"
description = "{p.name}: NSTSMC vs linear SMC vs LQR in regulation from three initial {name}"
record = ["plant.*", "controller.{p.u.name}"]

[simulation]
stop_time = {p.plant.stop_time!r}

[parameters]
"controller.ref_shape" = 0
"controller.y_ref" = {q1_eq!r}

[sweep]
mode = "grid"

[sweep.axes]
system = {{ values = ["{p.snake}_nstsmc.toml", "{p.snake}_smc.toml", "{p.snake}_lqr.toml"] }}
"plant.{name}0" = {{ values = [{0.5 * value:.12g}, {value:.12g}, {1.5 * value:.12g}] }}

[metrics]
"plant.{p.q1.name}" = {{ target = {q1_eq!r}, band = {band_y:.6g}, hold = {SETTLED_FOR!r} }}   # 1 % of the scale of y (fmus.design)
"plant.{p.z.name}" = {{ target = {z_eq!r}, band = {band_z:.6g}, hold = {SETTLED_FOR!r} }}
"controller.{p.u.name}" = {{ effort = true }}
'''


def _tune(p: _Plant, folder: str, tables: dict[str, dict[str, Parameter]]) -> str:
    name, value = _swept(p)
    z_eq = p.plant.equilibrium[1]
    band_y, band_z = _bands(p)
    table = tables["nstsmc"]
    bounds = "\n".join(f'"controller.{g}" = {{ low = {table[g].default / 5:.6g}, high = {table[g].default * 5:.6g}, '
                       f'scale = "log" }}' for g in _TUNED)
    return f'''# Tuning the {p.name} NSTSMC: the gains alpha, beta of the manifold (8), the attractor (15) and
# the reaching law (17), from a fifth to five times the defaults on a log scale, by
# differential evolution with the co-simulation in the loop. Objective: the worst case over two
# initial values of {name} of the settling times of |y - y*| (controller.xi1) and of {p.z.name}
# into 1 % of their scales (the bands below, as orchestrate design's check); a candidate that
# is not inside both bands over the last {SETTLED_FOR:g} s of the {p.plant.stop_time:g} s run (hold) is infeasible. The defaults are candidate 0.
#
#     nice -n 15 orchestrate tune {folder}/tune.toml && orchestrate report results/{p.snake}_tune
#
# Keep the gains it finds in the description's [gains.nstsmc] table, with this command beside them.

name = "{p.snake}_tune"
description = "{p.name} NSTSMC gains alpha1, beta1, alpha2, beta2, alpha_bar, beta_bar by differential evolution"
system = "{p.snake}_nstsmc.toml"
record = ["plant.*", "controller.{p.u.name}", "controller.xi1"]

[simulation]
stop_time = {p.plant.stop_time!r}

[metrics]
"controller.xi1" = {{ target = 0.0, band = {band_y:.6g}, hold = {SETTLED_FOR!r} }}
"plant.{p.z.name}" = {{ target = {z_eq!r}, band = {band_z:.6g}, hold = {SETTLED_FOR!r} }}
"controller.{p.u.name}" = {{ effort = true }}

[executor]
kind = "local"
workers = 2
timeout = 120.0

[tune]
seed = 1
popsize = 3                        # 3 x 6 parameters = 18 candidates per generation
aggregate = "worst"

[tune.parameters]
{bounds}

[tune.objective]
"controller.xi1.settling_time" = 1.0
"plant.{p.z.name}.settling_time" = 1.0

[tune.budget]
evaluations = 72                   # the first population and 3 generations of 18
seconds = 900.0

[tune.scenarios]
mode = "zip"

[tune.scenarios.axes]
"plant.{name}0" = {{ values = [{value!r}, {-value!r}] }}
'''


def _texts(p: _Plant, folder: str) -> dict[str, str]:
    """Every file of the design folder but the FMUs: relative path -> text."""
    tables = _tables(p)
    outputs = _outputs(p)
    for kind, table in tables.items():
        rows = outputs["lqr" if kind == "lqr" else "sliding"]
        _unique([*(s[0] for s in p.states), *(r[0] for r in rows), *table, "sample_period"], f"{p.name}{kind.upper()}")
    _unique([p.u.name, *(s[0] for s in p.states), *(x.name for x in p.plant.parameters),
             *(f"{s[0]}0" for s in p.states), "max_substep"], p.name)
    pkg = f"{p.snake}"
    src_c, src_f = f"src/controllers/designed/{pkg}", f"src/fmus/designed/{pkg}"
    generated = f"generated by fmus.design (orchestrate design) from {p.source}"
    texts = {
        "src/controllers/designed/__init__.py": '"""Laws of plants made by ``orchestrate design``: one package per plant."""\n',
        f"{src_c}/__init__.py": f'"""{p.name}: the generated laws (law.py) and their FMU tables (params.py); {generated}."""\n',
        f"{src_c}/law.py": law_module(p.der),
        f"{src_c}/params.py": _params_module(p, tables),
        "src/fmus/designed/__init__.py": '"""Plant FMUs made by ``orchestrate design``: one package per plant."""\n',
        f"{src_f}/__init__.py": f'"""{p.name} on the FMU side: physics.py, plant.py, controller.py, fmi2/; {generated}."""\n',
        f"{src_f}/physics.py": plant_module(p.der),
        f"{src_f}/plant.py": _plant_adapter(p),
        f"{src_f}/controller.py": _controller_adapter(p, outputs),
        **{f"{src_f}/fmi2/{p.name}{suffix}.py": _script(p, suffix, kind) for suffix, kind in KINDS.items()},
        **{f"{p.snake}_{kind}.toml": _system(p, kind) for kind in ("nstsmc", "smc", "lqr")},
        "sweep.toml": _sweep(p, folder),
        "tune.toml": _tune(p, folder, tables),
        f"{p.snake}_derivation.md": report(p.der),
    }
    return texts


_PROJECT = Path(__file__).resolve().parents[1]


def _ignore_in_project(folder: Path) -> None:
    """A design folder inside the project's own git checkout ignores itself there: it is build output, not source."""
    if (_PROJECT / ".git").exists() and folder.resolve().is_relative_to(_PROJECT):
        replace_text(folder / ".gitignore", "# written by orchestrate design: a design folder inside the project's "
                                            "checkout is build output\n*\n")


def _keep_input(description: Path, written: list[Path]) -> None:
    """Refuse a design that would write over its own description (by resolved path, or inode: a hard link)."""
    for path in written:
        if path.resolve() == description.resolve() or (path.exists() and path.samefile(description)):
            raise DesignError(f"--out {path.parent}: the design would overwrite its description {description} with "
                              f"its {path.name}; expected a design folder that does not hold the description there "
                              f"(give another --out, or move the description)")


def native_texts(p: _Plant, folder: str) -> dict[str, str]:
    """The files of ``DIR/native/`` beside the native FMUs: the same systems, sweep and tune file.

    Their FMU paths are relative and the FMUs keep their names, so the texts are the pythonfmu
    folder's; only the commands in their comments name the native folder.
    """
    tables = _tables(p)
    return {**{f"{p.snake}_{kind}.toml": _system(p, kind) for kind in ("nstsmc", "smc", "lqr")},
            "sweep.toml": _sweep(p, f"{folder}/native"), "tune.toml": _tune(p, f"{folder}/native", tables)}


def build_native(p: _Plant, folder: Path, pythonfmus: tuple[Path, ...], platforms: tuple[str, ...] = ()) -> tuple[Path, ...]:
    """The native twins of the four FMUs in ``folder/native/`` with their systems, sweep and tune file."""
    native = folder / "native"
    native.mkdir(parents=True, exist_ok=True)
    for rel, text in native_texts(p, folder.as_posix()).items():
        replace_text(native / rel, text)
    return tuple(build_twin(p, kind, fmu, native, platforms) for kind, fmu in zip(KINDS.values(), pythonfmus))


SHIPPED_NATIVE = ("cart_pendulum",)
"""The design examples whose native twins ``orchestrate build --native`` puts in fmus/dist/native/ (the
quadcopter is no plant of the designer's class and stays pythonfmu)."""


def native_dist(dest: Path | None = None, platforms: tuple[str, ...] = ()) -> list[tuple[Path, str]]:
    """Build the shipped plants' native twins and their system files into ``dest`` (fmus/dist/native/).

    Through the same path as ``orchestrate design``: each example description is designed into a
    temporary folder and its ``native/`` folder copied. Keyed by a hash of what they are made
    from (the descriptions, the designer, the C back-end and runtime), so an unchanged build is
    not redone. Returns (path, why) per file, why "" when it was up to date.
    """
    import hashlib
    import shutil
    import tempfile

    from fmus.build import DIST, ROOT

    dest = dest or DIST / "native"
    examples = Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples"
    inputs = sorted([*(examples / f"{name}.toml" for name in SHIPPED_NATIVE), *(ROOT / "controllers" / "design").glob("*.py"),
                     Path(__file__), *(ROOT / "fmus" / "native").rglob("*.[chp]*")])
    key = hashlib.sha256(repr(platforms).encode() + b"".join(p.read_bytes() for p in inputs if p.is_file())).hexdigest()
    stamp = dest / ".key"
    if stamp.exists() and stamp.read_text() == key:
        return [(path, "") for path in sorted(dest.iterdir()) if path.name != ".key"]
    dest.mkdir(parents=True, exist_ok=True)
    built = []
    for name in SHIPPED_NATIVE:
        with tempfile.TemporaryDirectory(prefix="nstsmc-native-design-") as tmp:
            design(examples / f"{name}.toml", Path(tmp), platforms=platforms)
            for path in sorted((Path(tmp) / "native").iterdir()):
                shutil.copyfile(path, dest / path.name)
                built.append((dest / path.name, f"native twin from {name}.toml"))
    replace_text(stamp, key)
    return built


def design(description: str | Path, out: str | Path | None = None, *, native: bool = True,
           platforms: tuple[str, ...] = (), progress: Progress | None = None) -> Design:
    """Derive the design of ``description`` and write its folder (module docstring), FMUs built.

    Args:
        description: the plant description file (TOML).
        out: the design folder; None means ``./<snake name>/``. Existing files of a design are
            replaced; a file where the folder should be is refused.
        native: also write the native twins (C FMUs) in ``DIR/native/`` (fmus/native).
        platforms: FMI 2 platforms to cross-compile the twins for besides this machine's
            (``linux64``, ``win64``, ``darwin64``; zig).
        progress: where each step reports itself and its time (default: nothing printed).

    Raises:
        DesignError: the description is refused, ``out`` is empty or not a folder, or the design
            would overwrite the description; nothing is written.
    """
    if out is not None and str(out) == "":  # Path("") would be the current folder
        raise DesignError("--out: received an empty path; expected a folder name for the design")
    plant = load(description)
    folder = Path(out) if out is not None else Path(_snake(plant.name))
    if folder.exists() and not folder.is_dir():
        raise DesignError(f"--out {folder}: expected a folder for the design, received a file; give another "
                               f"location")
    progress = progress if progress is not None else Progress(enabled=False)
    p = _Plant(plant, derive(plant, progress))
    with progress.step("generated modules, systems, sweep, tune file and report"):
        texts = _texts(p, folder.as_posix())
    check_generated(texts, plant.name)
    scripts = [folder / f"src/fmus/designed/{p.snake}/fmi2/{p.name}{suffix}.py" for suffix in KINDS]
    written = [*(folder / rel for rel in texts), *(folder / f"{s.stem}.fmu" for s in scripts)]
    if native:
        written += [folder / "native" / rel for rel in [*native_texts(p, folder.as_posix()), *(f"{s.stem}.fmu" for s in scripts)]]
    _keep_input(Path(plant.source), written)
    for rel, text in texts.items():
        (folder / rel).parent.mkdir(parents=True, exist_ok=True)
        replace_text(folder / rel, text)
    _ignore_in_project(folder)
    fmus = tuple(build_script(s, folder, strict=True, handles_state=True, overlay=folder / "src")
                 for s in progress.loop(scripts, "FMUs"))
    twins = build_native(p, folder, fmus, platforms) if native else ()
    return Design(
        name=p.name, folder=folder, fmus=fmus,
        systems={kind: folder / f"{p.snake}_{kind}.toml" for kind in ("nstsmc", "smc", "lqr")},
        sweep=folder / "sweep.toml", tune=folder / "tune.toml", report=folder / f"{p.snake}_derivation.md",
        initial=dict(zip(plant.state_names, plant.initial)),
        tracking="controller.xi1", unactuated=f"plant.{p.z.name}", z_target=plant.equilibrium[1],
        units=(p.y_unit, p.z_unit), bands=_bands(p),
        gains="the description's gains" if plant.gains_given else "the default gains", native=twins,
    )
