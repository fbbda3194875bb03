"""What every controller FMU shares: inputs sampled in do_step, a law built from its parameter table.

A controller FMU is a law from :mod:`controllers` plus three lists: the inputs (the plant's
outputs, same names, so connections read ``plant.x -> controller.x``), the outputs read off
the law's step result, and the law's parameter table (name -> default, unit, description).
Sampled-data timing (design.md): ``do_step(t_k, h)`` samples the inputs, computes, and the
outputs hold the result from then on; before the first step every output is 0. The parameter
``sample_period`` T_s (every controller has it; 0, the default, means every step) makes the
controller sample only every T_s, a whole number of communication steps, and hold its outputs
in between, so a sampling-time study needs no change of the host's step; the law is then
stepped with dt = T_s.

A controller may take its reference as an input too (``reference_input``; the hand-written
cart controllers' ``ref_input``): when its law's reference is one that arrives sample by
sample (:class:`controllers.causal_shaping.InputShapedReference`, which the parameters select),
``do_step`` gives it the input's value with the plant's, before the law computes.

Each FMU class (:class:`fmus.declared.Declared`, rendered from its declaration) delegates to
an adapter built as ``adapter(slave, kit, *arguments)``. The adapter works on either FMI version (:class:`fmus.slave.Kit`)
and keeps the FMU state whole, the law's memories included (:func:`fmus.slave.keep_state`).
"""

from __future__ import annotations

import math
from operator import attrgetter
from typing import Any, Callable, Mapping, Sequence

from controllers.causal_shaping import InputShapedReference
from controllers.domain import Domain, domain_message, outside
from controllers.errors import ControllerError, require
from controllers.parameters import NON_NEGATIVE
from fmus.slave import Kit, Var, guard, keep_state, log_error

__all__ = ["Output", "ControllerAdapter"]

Output = tuple[Var, Callable[[Any], float]]
"""An output variable and how to read it off the law's step result."""

SAMPLE_RTOL = 1e-9  # sample_period / h may differ from a whole number by round-off only


class ControllerAdapter:
    """The behaviour of a controller FMU around a law with ``step(t, state, dt) -> result``.

    Args:
        slave: the FMU object, in its ``__init__``.
        build: builds the law from keyword parameter values (raises ValueError naming a bad one).
        table: the law's parameters: name -> :class:`controllers.parameters.Parameter` (its ``valid`` becomes min/max).
        inputs: the sampled inputs, in the order the law's state tuple uses.
        outputs: the outputs and how to read each off a step result.
        kit: the FMI version's variable registration (``fmus.fmi.FMI2``, ``fmus.fmi3.FMI3``).
        hold: with ``sample_period`` > 0, ``hold(law, result, t_k + h)`` gives the result the
            outputs show at t_k + h, at and between samples: the last sample's, with its
            functions of time (a reference) brought to t_k + h. None holds it unchanged.
        domain: where the law is defined, input name -> range (:mod:`controllers.domain`),
            declared beside the law's parameters; every input must be finite besides. A sample
            outside it is logged (which input, its value, the range, the time) and the step
            returns discard, before the law computes anything from it.
        reference_input: the input that carries the reference, read when the law's reference is an
            :class:`~controllers.causal_shaping.InputShapedReference`; None: the controller has none.
    """

    def __init__(self, slave: Any, build: Callable[..., Any], table: Mapping[str, Any],
                 inputs: Sequence[Var], outputs: Sequence[Output], kit: Kit,
                 hold: Callable[[Any, Any, float], Any] | None = None, domain: Domain | None = None,
                 reference_input: Var | None = None) -> None:
        self._slave = slave
        self._domain = {} if domain is None else dict(domain)
        self._build = build
        self._table = table
        self._inputs = tuple(v.name for v in inputs)
        sample = attrgetter(*self._inputs)  # one C call per step; a value, not a tuple, for one name
        self._sample = sample if len(self._inputs) > 1 else lambda slave: (sample(slave),)
        self._law: Any = None
        self._out: Any = None
        self._next_sample = -math.inf  # time of the next sample [s]
        self._hold = hold
        self._reference_input = None if reference_input is None else reference_input.name
        self._fed = False  # whether the law's reference is read from the reference input
        for v in inputs:
            kit.real(slave, v.name, "input", 0.0, v.unit, f"sampled plant output: {v.description}")
        if reference_input is not None:
            kit.real(slave, reference_input.name, "input", 0.0, reference_input.unit, reference_input.description)
        for v, read in outputs:
            # One lambda per output (not a method call inside one): this runs for every recorded
            # output at every step.
            kit.real(slave, v.name, "output", 0.0, v.unit, v.description,
                     getter=lambda read=read: 0.0 if self._out is None else read(self._out))
        kit.real(slave, "sample_period", "parameter", 0.0, "s",
                 "controller sample period T_s, a whole number of communication steps; 0: every step",
                 valid=NON_NEGATIVE)
        for name, par in table.items():
            if isinstance(par.default, bool):
                kit.boolean(slave, name, "parameter", par.default, par.description)
            elif isinstance(par.default, int):
                kit.integer(slave, name, "parameter", par.default, f"{par.description} [{par.unit}]",
                            par.valid)
            else:
                kit.real(slave, name, "parameter", par.default, par.unit, par.description,
                         valid=par.valid)
        # The law carries the RBF weights and the fractional memories: part of the FMU state.
        keep_state(slave, self, ("_law", "_out", "_next_sample", "_fed"))
        kit.fast_reals(slave)

    @property
    def last(self) -> Any:
        """The last step's result (None before the first step)."""
        return self._out

    def initialize(self) -> None:
        """Build the law from the parameters (``exit_initialization_mode``); a bad gain is named in the log."""
        slave = self._slave
        with guard(slave):
            period = slave.sample_period
            require("sample_period", period, math.isfinite(period) and period >= 0.0, ">= 0 and finite (0: every step)")
            self._law = self._build(**{name: getattr(slave, name) for name in self._table})
        self._fed = self._reference_input is not None and isinstance(getattr(self._law, "reference", None),
                                                                     InputShapedReference)

    def _feed(self, current_time: float) -> bool:
        """Give the law's reference the reference input's sample at t_k; False (logged) if it is refused."""
        slave = self._slave
        value = getattr(slave, self._reference_input)
        if not math.isfinite(value):
            log_error(slave, f"{slave.instance_name}: t = {current_time!r} s: {self._reference_input} = {value!r}; "
                             f"expected a finite reference")
            return False
        try:
            self._law.reference.sample(current_time, value)
        except ValueError as err:  # a time before the last sample's
            log_error(slave, f"{slave.instance_name}: {err}")
            return False
        return True

    def step(self, current_time: float, step_size: float) -> bool:
        """Sample the inputs at t_k and expose the law's result for [t_k, t_k + h] (``do_step``).

        With ``sample_period`` T_s > 0: only at t_k >= the next sample time (half a step of slack
        for round-off), the result then held until the next one.
        """
        slave = self._slave
        period = slave.sample_period
        if period > 0.0:
            steps = period / step_size
            if abs(steps - round(steps)) > SAMPLE_RTOL * steps or round(steps) < 1:
                log_error(slave, f"{slave.instance_name}: sample_period = {period!r} s is not a whole number of "
                                 f"communication steps h = {step_size!r} s; expected a multiple of h")
                return False
            if current_time < self._next_sample - 0.5 * step_size:
                if self._hold is not None:
                    self._out = self._hold(self._law, self._out, current_time + step_size)
                return True
            self._next_sample = current_time + period
        state = self._sample(slave)
        left = outside(self._domain, self._inputs, state)
        if left is not None:
            log_error(slave, domain_message(slave.instance_name, *left, current_time))
            return False
        if self._fed and not self._feed(current_time):
            return False
        with guard(slave):
            try:
                out = self._law.step(current_time, state, period if period > 0.0 else step_size)
            except ControllerError as err:  # outside the law's domain: discard, the instance stays usable
                log_error(slave, f"{slave.instance_name}: t = {current_time!r} s: {err}")
                return False
            except ArithmeticError as err:  # the law's numbers left the floats (e.g. a power overflowed)
                log_error(slave, f"{slave.instance_name}: t = {current_time!r} s: the law's arithmetic failed "
                                 f"({type(err).__name__}: {err}); expected finite values: the loop has diverged")
                return False
        if period > 0.0 and self._hold is not None:  # the law's result is for t_k + T_s; shown at t_k + h
            out = self._hold(self._law, out, current_time + step_size)
        self._out = out
        return True
