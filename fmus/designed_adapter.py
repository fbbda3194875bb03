"""The FMU adapters of every plant made by ``orchestrate design``: one plant FMU, three controller FMUs.

Fed by data only: the plant's generated laws module (``controllers.designed.<plant>.law``:
its ``COORDINATES``, ``INPUT``, ``PARAMETERS``) and its generated ``dynamics``. The plant FMU
is a :class:`fmus.slave.PlantAdapter` (the description's parameters, each with its declared
range as min/max, checked when initialization ends); the controller FMUs are
:class:`fmus.controller_adapter.ControllerAdapter` s around :func:`controllers.regular_form.law`,
whose table gives every parameter its unit, range and default. The four FMUs are declared by
:func:`declarations` (in the design's ``fmus/designed/<plant>/declared.py``, a copy of
``fmus/templates/designed.py``), and their scripts rendered from the project FMUs' one template
(:mod:`fmus.builder.scripts`).
"""

from __future__ import annotations

from functools import partial
from types import ModuleType
from typing import Any, Callable, Mapping

from controllers import regular_form
from controllers.domain import Interval
from fmus.controller_adapter import ControllerAdapter, Output
from fmus.declared import FmuDeclaration, catalogue
from fmus.slave import Kit, PlantAdapter, Var

__all__ = ["STEP", "KINDS", "AUTHOR", "states", "sliding_outputs", "lqr_outputs", "plant", "controller",
           "declarations"]

STEP = 1e-3  # [s] the designed plants' RK4 substep and their systems' communication step, as the hand-written ones


def states(laws: ModuleType) -> tuple[Var, ...]:
    """The plant's outputs, which are also every controller's inputs: (q1, q1', qn, qn')."""
    return tuple(v for name, rate, unit, description in laws.COORDINATES for v in (
        Var(name, unit, description),
        Var(rate, regular_form.per_second(unit), f"rate of {name}: {description}")))


def _held(laws: ModuleType) -> Output:
    u, unit, description = laws.INPUT
    return Var(u, unit, f"{description}, held over the step (after {u}_max)"), lambda o: o.u


def _read(field: str) -> Callable[[Any], float]:
    return lambda out: getattr(out, field)


def sliding_outputs(laws: ModuleType) -> tuple[Output, ...]:
    """The NSTSMC's and the SMC's outputs: the input, then the sliding chain's variables."""
    (q1, _, yu, _), (z, _, zu, _) = laws.COORDINATES
    u_unit = laws.INPUT[1]
    per = regular_form.per_second
    rows = (
        ("y", yu, f"output y = {q1} - psi_1({z}) of the regular form (4)", "y"),
        ("xi1", yu, "tracking error xi = y - y* (6)", "xi"),
        ("varpi1", per(yu), "manifold varpi = xi' + phi_1(xi) (8)", "varpi"),
        ("ups1", zu, "attractor Upsilon_1 = v - y*''/Phi_0 + varpi (13)", "ups1"),
        ("ups2", per(zu), "attractor Upsilon_2 (15), the outermost sliding variable", "ups2"),
        ("reaching", per(zu, 2), "Upsilon_2' the reaching law asks for (17)", "reaching"),
        ("residual_gain", "1", "d: Upsilon_2' - reaching = d z'' on the nominal model (the paper's form)", "d"),
        ("feedforward_error", per(yu, 2), "E: xi'' = Phi (Upsilon_1 - varpi) + E on the nominal model", "e"),
        ("f_hat", per(zu, 2), "estimate of Fbar_n (nominal, or RBF-corrected) (29)", "f_hat"),
        ("g_hat", f"{per(zu, 2)}/({u_unit})", "estimate of Gbar_n (nominal, or RBF-corrected) (29)", "g_hat"),
    )
    return (_held(laws), *((Var(name, unit, text), _read(field)) for name, unit, text, field in rows))


def lqr_outputs(laws: ModuleType) -> tuple[Output, ...]:
    """The LQR's outputs: the input and q_1 - y*."""
    (q1, _, yu, _), _ = laws.COORDINATES
    return _held(laws), (Var("error", yu, f"{q1} - y*, the LQR's first state error"), _read("error"))


def plant(slave: Any, kit: Kit, laws: ModuleType, dynamics: Callable) -> PlantAdapter:
    """The adapter of a designed plant FMU: its input in, its state out, the description's parameters.

    Args:
        slave: the FMU object, in its ``__init__``.
        kit: the FMI version's variable registration (``fmus.fmi.FMI2``).
        laws: the plant's generated laws module (the declarations).
        dynamics: the plant's generated ``dynamics(t, state, u, params)``.
    """
    u, unit, description = laws.INPUT
    params = [Var(name, par.unit, f"{par.description}, in {par.valid}", par.valid)
              for name, par in laws.PARAMETERS.items()]
    return PlantAdapter(slave, dynamics, regular_form.parameter_type(f"{laws.NAME}Params", laws.PARAMETERS),
                        inputs=[Var(u, unit, description)], states=states(laws), params=params, max_substep=STEP,
                        kit=kit)


def controller(slave: Any, kit: Kit, laws: ModuleType, kind: str) -> ControllerAdapter:
    """The adapter of a designed controller FMU of ``kind`` (``nstsmc``, ``smc``, ``lqr``).

    Args:
        slave: the FMU object, in its ``__init__``.
        kit: the FMI version's variable registration (``fmus.fmi.FMI2``).
        laws: the plant's generated laws module.
        kind: the controller kind.
    """
    outputs = lqr_outputs(laws) if kind == "lqr" else sliding_outputs(laws)
    domain = {name: Interval(low, high, low_open=False, high_open=False) for name, (low, high) in laws.DOMAIN.items()}
    return ControllerAdapter(slave, partial(regular_form.law, laws, kind), regular_form.parameters(laws, kind),
                             states(laws), outputs, kit, domain=domain)


KINDS = {"": None, "NSTSMC": "nstsmc", "SMC": "smc", "LQR": "lqr"}
"""FMU name suffix -> controller kind (None: the plant FMU)."""
AUTHOR = "nstsmc-cosim (orchestrate design)"
"""The model description's author of the designed FMUs."""
_WHAT = {None: "the plant (3) from the description",
         "nstsmc": "fixed-time non-singular terminal SMC (8)-(18) on the regular form (4)-(5)",
         "smc": "linear SMC with a boundary layer on the regular form (4)-(5)",
         "lqr": "LQR on the linearisation at the equilibrium"}
_SAMPLED = "the plant's state sampled in do_step, the input held over the step"


def declarations(laws: ModuleType, dynamics: Callable, stop_time: float) -> Mapping[str, FmuDeclaration]:
    """The four FMUs of a designed plant: the plant, then its NSTSMC, SMC and LQR controllers (:data:`KINDS`).

    Args:
        laws: the plant's generated laws module (its ``NAME`` names the FMUs).
        dynamics: the plant's generated ``dynamics(t, state, u, params)``.
        stop_time: the description's stop time [s], every FMU's default experiment (step :data:`STEP`).
    """
    def one(suffix: str, kind: str | None) -> FmuDeclaration:
        what = _WHAT[kind]
        summary = (f"{laws.NAME}'s plant: its input in, its state out, RK4 substeps of at most {STEP} s." if kind is None
                   else f"{what[0].upper()}{what[1:]}; {_SAMPLED}.")
        return FmuDeclaration(f"{laws.NAME}{suffix}", f"{laws.NAME}: {what}", summary,
                              plant if kind is None else controller, (laws, dynamics) if kind is None else (laws, kind),
                              stop_time=stop_time, step_size=STEP, author=AUTHOR)

    return catalogue(*(one(suffix, kind) for suffix, kind in KINDS.items()))
