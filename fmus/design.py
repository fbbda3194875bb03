"""``orchestrate design``: a plant description file -> a design folder with the plant's FMUs.

:func:`design` derives the paper's design (:mod:`controllers.design`), then writes the plant
in the project's per-plant layout under ``DIR/src/`` and builds its four FMUs into ``DIR``::

    DIR/<Name>.fmu  <Name>NSTSMC.fmu  <Name>SMC.fmu  <Name>LQR.fmu
    DIR/<plant>_nstsmc.toml  <plant>_smc.toml  <plant>_lqr.toml   a system file per controller
    DIR/sweep.toml  DIR/tune.toml                                  examples (relative FMU paths)
    DIR/<plant>_derivation.md                                      the derivation report
    DIR/src/controllers/designed/<plant>/  law.py (generated: declarations, gains, straight-line stages)
    DIR/src/fmus/designed/<plant>/         physics.py (generated: dynamics), declared.py (its FMUs), fmi2/<Name>.py (their scripts)

Why ``designed/`` between the package and the plant: the generated packages travel beside the
project's (``src/`` is the builder's overlay, :func:`fmus.build.build_script`), and a designed
plant may carry the name of a hand-written one (the cart-pendulum through the designer is the
cross-check of both), so they get a namespace of their own and never replace the project's.
The FMUs follow the hand-written ones' conventions: every variable with a unit and a
description, private code per FMU, the plant's physical parameters and initial state on the
plant FMU, the gains and the nominal model on the controller FMUs, all checked when
initialization ends. What is generated is plant-specific only (docs/designer.md, "What is
generated"); the law's machinery is :mod:`controllers.regular_form`, the FMUs' adapters
:mod:`fmus.designed_adapter`, the FMUs' declarations a copy of :data:`TEMPLATE` with the plant's
names, and every FMU script the project FMUs' template rendered from them (:mod:`fmus.builder.scripts`). sympy stays here: the generated modules are plain Python.

Everything is derived and generated before the first file is written, so a refused description
(:class:`DesignError`) writes nothing. This module is left out of every FMU (fmus/build.py).

One module: it writes the files of a design folder that are not code (systems, sweep, tune
file) beside the generated modules and the FMU scripts, and their names (a state, an
output, a parameter, a file) are the ones the others use.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property, partial
from pathlib import Path

from types import ModuleType
from typing import Any

from controllers import regular_form
from controllers.design import DesignError, derive, law_module, load, module_names, plant_module, report
from controllers.design.derivation import Derivation
from controllers.design.description import PlantDescription
from controllers.design.codegen import fmi_unit
from controllers.design.errors import DescriptionError
from controllers.design.limits import check_generated
from controllers.design.progress import Progress
from controllers.parameters import Parameter
from fmus import designed_adapter
from fmus.build import build_script, replace_text
from fmus.builder.scripts import Declaration, render
from fmus.native.build import NativeBuildError, build_twin
from fmus.native.fmi3 import twin_description

__all__ = ["DesignError", "NativeBuildError", "Design", "KINDS", "SETTLED_FOR", "default_folder", "design",
           "build_native", "native_texts", "native_twins", "SHIPPED_NATIVE", "native_dist", "Progress"]

KINDS = designed_adapter.KINDS
"""FMU name suffix -> controller kind (None: the plant FMU)."""
STEP = designed_adapter.STEP  # [s] communication step of the generated systems, as the hand-written ones
TEMPLATE = Path(__file__).resolve().parent / "templates" / "designed.py"
"""The declarations of a designed plant's FMUs (names filled in by :func:`_declared`)."""
BAND_FRACTION = 1e-2  # settled: within 1 % of the signal's scale (_bands) ...
SETTLED_FOR = 1.0  # [s] ... over the run's last second: the check, and the metrics' hold in sweep.toml and tune.toml
_TUNED = ("alpha1", "beta1", "alpha2", "beta2", "alpha_bar", "beta_bar")  # the NSTSMC gains tune.toml searches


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
    derived: Any = field(default=None, repr=False, compare=False)  # the names and derivation (native_twins)


def _snake(name: str) -> str:
    return module_names(name)[0].removesuffix("_plant")


def default_folder(description: str | Path) -> Path:
    """``./<snake name>/`` of the plant of ``description`` (loaded only for its name).

    Raises:
        DesignError: the description does not load.
    """
    return Path(_snake(load(description).name))


class _Plant:
    """The names and units of one description that every generated file uses."""

    def __init__(self, plant: PlantDescription, der: Derivation) -> None:
        self.plant, self.der = plant, der
        self.name, self.snake = plant.name, _snake(plant.name)
        (self.q1, self.z) = plant.coordinates
        self.u = plant.input
        self.u_unit = fmi_unit(plant.input.unit)
        self.y_unit, self.z_unit = fmi_unit(self.q1.unit), fmi_unit(self.z.unit)
        self.states = [s for c in plant.coordinates for s in (
            (c.name, fmi_unit(c.unit), c.description),
            (c.rate, regular_form.per_second(fmi_unit(c.unit)), f"rate of {c.name}: {c.description}"))]
        self.source = Path(plant.source).name if plant.source else "a description"

    @cached_property
    def laws(self) -> ModuleType:
        """The generated laws module (its declarations: what the Python FMUs and the native twins both read)."""
        return _laws(law_module(self.der), self.snake)

    def adapter(self, kind: str | None, slave, kit):
        """The FMU adapter of ``kind`` (None: the plant) on ``slave``, as the declarations of its FMU scripts make it (fmus/designed_adapter.py)."""
        if kind is None:
            return designed_adapter.plant(slave, kit, self.laws, _laws(plant_module(self.der), self.snake).dynamics)
        return designed_adapter.controller(slave, kit, self.laws, kind)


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


def _declared(p: _Plant) -> str:
    """The FMUs' declarations (:data:`TEMPLATE`) with this plant's names: a copy of one tested source file."""
    text = TEMPLATE.read_text(encoding="utf-8")
    for old, new in (("the designed plant designed_plant,", f"the designed plant {p.name},"),
                     ("controllers.designed.designed_plant import", f"controllers.designed.{p.snake} import"),
                     ("fmus.designed.designed_plant import", f"fmus.designed.{p.snake} import"),
                     ("STOP_TIME = 15.0", f"STOP_TIME = {p.plant.stop_time!r}")):
        if text.count(old) != 1:
            raise AssertionError(f"{TEMPLATE}: expected {old!r} once")
        text = text.replace(old, new)
    return text


def _scripts(p: _Plant, laws: ModuleType, physics: str) -> dict[str, str]:
    """FMU name -> its script: the project FMUs' template rendered from the plant's declarations."""
    module = f"fmus.designed.{p.snake}.declared"
    declared = designed_adapter.declarations(laws, _laws(physics, f"{p.snake}_physics").dynamics, p.plant.stop_time)
    return {name: render(Declaration(Path(*module.split(".")).with_suffix(".py"), module, d), "2.0")
            for name, d in declared.items()}


def _laws(text: str, name: str) -> ModuleType:
    """The generated laws module, run from its text (plain Python; sympy is not needed): its tables before any file."""
    module = ModuleType(f"_designed_{name}_laws")
    exec(compile(text, f"<{name} laws>", "exec"), module.__dict__)  # noqa: S102  our own generated code
    return module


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
    law_text = law_module(p.der)
    laws = _laws(law_text, p.snake)
    tables = regular_form.tables(laws)
    for kind, table in tables.items():
        rows = designed_adapter.lqr_outputs(laws) if kind == "lqr" else designed_adapter.sliding_outputs(laws)
        _unique([*(s[0] for s in p.states), *(r[0].name for r in rows), *table, "sample_period"],
                f"{p.name}{kind.upper()}")
    _unique([p.u.name, *(s[0] for s in p.states), *(x.name for x in p.plant.parameters),
             *(f"{s[0]}0" for s in p.states), "max_substep"], p.name)
    src_c, src_f = f"src/controllers/designed/{p.snake}", f"src/fmus/designed/{p.snake}"
    physics = plant_module(p.der)
    generated = f"generated by fmus.design (orchestrate design) from {p.source}"
    return {
        "src/controllers/designed/__init__.py": '"""Laws of plants made by ``orchestrate design``: one package per plant."""\n',
        f"{src_c}/__init__.py": f'"""{p.name}: the plant-specific half of its laws (law.py); {generated}."""\n',
        f"{src_c}/law.py": law_text,
        "src/fmus/designed/__init__.py": '"""Plant FMUs made by ``orchestrate design``: one package per plant."""\n',
        f"{src_f}/__init__.py": f'"""{p.name} on the FMU side: physics.py, declared.py, fmi2/ (their scripts); {generated}."""\n',
        f"{src_f}/physics.py": physics,
        **{f"{src_f}/fmi2/{name}.py": text for name, text in _scripts(p, laws, physics).items()},
        f"{src_f}/declared.py": _declared(p),
        **{f"{p.snake}_{kind}.toml": _system(p, kind) for kind in ("nstsmc", "smc", "lqr")},
        "sweep.toml": _sweep(p, folder),
        "tune.toml": _tune(p, folder, tables),
        f"{p.snake}_derivation.md": report(p.der),
    }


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
    tables = regular_form.tables(p.laws)
    return {**{f"{p.snake}_{kind}.toml": _system(p, kind) for kind in ("nstsmc", "smc", "lqr")},
            "sweep.toml": _sweep(p, f"{folder}/native"), "tune.toml": _tune(p, f"{folder}/native", tables)}


def build_native(p: _Plant, folder: Path, pythonfmus: tuple[Path, ...], platforms: tuple[str, ...] = (),
                 fmi_version: str = "2.0") -> tuple[Path, ...]:
    """The native twins (FMI ``fmi_version``) of the four FMUs in ``folder/native/`` with their systems, sweep and tune file."""
    native = folder / "native"
    native.mkdir(parents=True, exist_ok=True)
    for rel, text in native_texts(p, folder.as_posix()).items():
        replace_text(native / rel, text)
    return tuple(build_twin(p, kind, fmu, native, platforms, fmi_version,
                            twin_description(partial(p.adapter, kind), fmu) if fmi_version == "3.0" else None)
                 for kind, fmu in zip(KINDS.values(), pythonfmus))


def native_twins(made: Design, fmi_version: str, folder: Path, platforms: tuple[str, ...] = ()) -> Design:
    """``made`` with native twins of ``fmi_version`` in ``folder/native/`` (and its systems, sweep and
    tune file), built from the design's derivation and pythonfmu FMUs: nothing is derived again."""
    return replace(made, native=build_native(made.derived, Path(folder), made.fmus, platforms, fmi_version))


SHIPPED_NATIVE = ("cart_pendulum",)
"""The design examples whose native twins ``orchestrate build --native`` puts in fmus/dist/native/ (the
quadcopter is no plant of the designer's class and stays pythonfmu)."""


def native_dist(dest: Path | None = None, platforms: tuple[str, ...] = (), fmi_version: str = "2.0") -> list[tuple[Path, str]]:
    """Build the shipped plants' native twins and their system files into ``dest`` (FMI 2.0:
    fmus/dist/native/, FMI 3.0: fmus/dist/fmi3/native/, beside the pythonfmu FMUs of each version).

    Through the same path as ``orchestrate design``: each example description is designed into a
    temporary folder and its ``native/`` folder copied. Keyed by a hash of what they are made
    from (the descriptions, the designer, the C back-end and runtime), so an unchanged build is
    not redone. Returns (path, why) per file, why "" when it was up to date.
    """
    import hashlib
    import shutil
    import tempfile

    from fmus.build import DIST, ROOT

    dest = dest or DIST / ("native" if fmi_version == "2.0" else "fmi3/native")
    examples = Path(__file__).resolve().parents[1] / "controllers" / "design" / "examples"
    inputs = sorted([*(examples / f"{name}.toml" for name in SHIPPED_NATIVE), *(ROOT / "controllers" / "design").glob("*.py"),
                     Path(__file__), *(ROOT / "fmus" / "native").rglob("*.[chp]*")])
    key = hashlib.sha256(repr((platforms, fmi_version)).encode() + b"".join(p.read_bytes() for p in inputs if p.is_file())).hexdigest()
    stamp = dest / ".key"
    if stamp.exists() and stamp.read_text() == key:
        return [(path, "") for path in sorted(dest.iterdir()) if path.name != ".key"]
    dest.mkdir(parents=True, exist_ok=True)
    built = []
    for name in SHIPPED_NATIVE:
        with tempfile.TemporaryDirectory(prefix="nstsmc-native-design-") as tmp:
            design(examples / f"{name}.toml", Path(tmp), platforms=platforms, fmi_version=fmi_version)
            for path in sorted((Path(tmp) / "native").iterdir()):
                shutil.copyfile(path, dest / path.name)
                built.append((dest / path.name, f"native twin from {name}.toml"))
    replace_text(stamp, key)
    return built


def design(description: str | Path, out: str | Path | None = None, *, native: bool = True,
           platforms: tuple[str, ...] = (), fmi_version: str = "2.0", progress: Progress | None = None) -> Design:
    """Derive the design of ``description`` and write its folder (module docstring), FMUs built.

    Args:
        description: the plant description file (TOML).
        out: the design folder; None means ``./<snake name>/``. Existing files of a design are
            replaced; a file where the folder should be is refused.
        native: also write the native twins (C FMUs) in ``DIR/native/`` (fmus/native).
        platforms: platforms to cross-compile the twins for besides this machine's (zig): FMI 2.0
            ``linux64``, ``win64``, ``darwin64``; FMI 3.0 ``x86_64-linux``, ``x86_64-windows``,
            ``x86_64-darwin``, ``aarch64-darwin`` (fmus.native.build.LAYOUTS).
        fmi_version: the native twins' FMI version, ``"2.0"`` or ``"3.0"``. The pythonfmu FMUs
            are FMI 2.0 either way.
        progress: where each step reports itself and its time (default: nothing printed).

    Raises:
        DesignError: the description is refused, ``out`` is empty or not a folder, or the design
            would overwrite the description; nothing is written.
    """
    if fmi_version not in ("2.0", "3.0"):
        raise DesignError(f"fmi_version: expected 2.0 or 3.0, received {fmi_version!r}")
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
    twins = build_native(p, folder, fmus, platforms, fmi_version) if native else ()
    return Design(
        name=p.name, folder=folder, fmus=fmus,
        systems={kind: folder / f"{p.snake}_{kind}.toml" for kind in ("nstsmc", "smc", "lqr")},
        sweep=folder / "sweep.toml", tune=folder / "tune.toml", report=folder / f"{p.snake}_derivation.md",
        initial=dict(zip(plant.state_names, plant.initial)),
        tracking="controller.xi1", unactuated=f"plant.{p.z.name}", z_target=plant.equilibrium[1],
        units=(p.y_unit, p.z_unit), bands=_bands(p),
        gains="the description's gains" if plant.gains_given else "the default gains", native=twins, derived=p,
    )
