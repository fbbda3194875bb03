"""The data model of a system: components, connections and master settings as frozen, validated objects.

The dataclasses check on construction everything that needs no FMU (names, times, the order,
one source per input); what needs the FMUs' model descriptions is
:func:`orchestrator.system.check.check_system`. Nothing here reads a file.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ..errors import ConfigError, unknown_name
from ..tables import check_keys

__all__ = [
    "COUPLINGS",
    "MAX_OUTPUTS",
    "FMI_VERSIONS",
    "TRANSFER_TYPES",
    "INT32",
    "SETTING_KEYS",
    "StartValue",
    "SettingsError",
    "MasterSettings",
    "Component",
    "Connection",
    "System",
    "split_name",
    "check_instance_name",
]

StartValue = float | int | bool | str
INT32 = (-2**31, 2**31 - 1)
"""The range of an FMI Integer (and of an FMI 3.0 Int32): what the FMU's C API holds."""
COUPLINGS = ("gauss-seidel", "jacobi")
MAX_OUTPUTS = 10_000_000
"""Recorded rows of one run at most: the recording is allocated before the first step (8 bytes per signal per row)."""
FMI_VERSIONS = ("2.0", "3.0")
# FMI types the engine can connect and record; Enumeration travels through the Integer API.
TRANSFER_TYPES = ("Real", "Integer", "Enumeration", "Boolean")

# Ratios such as 0.01 / 0.001 come out as 9.999999999999998; anything closer than this to an
# integer is that integer.
_RATIO_TOL = 1e-9
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
SETTING_KEYS = ("start_time", "stop_time", "step_size", "output_interval", "coupling", "order")
"""The keys of a [simulation] table: the keyword arguments of :class:`MasterSettings`."""


def _number(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{what}: expected a number, received {value!r} ({type(value).__name__})")
    if not math.isfinite(value):
        raise ConfigError(f"{what}: expected a finite number, received {value!r}")
    return float(value)


def _integer_ratio(numerator: float, denominator: float) -> tuple[int, bool]:
    """Return (n, exact): n = round(ratio) if the ratio is an integer, else floor(ratio)."""
    ratio = numerator / denominator
    nearest = round(ratio)
    if abs(ratio - nearest) <= _RATIO_TOL * max(1.0, abs(ratio)):
        return nearest, True
    return math.floor(ratio), False


class SettingsError(ConfigError):
    """Settings given by a caller (a sweep's ``[simulation]``) make a system invalid that is valid with
    its own; the message says what is wrong with them."""


@dataclass(frozen=True)
class MasterSettings:
    """Master algorithm settings.

    The run covers t_k = start_time + k*step_size for k = 0..n_steps, where n_steps is the
    largest multiple of ``output_every`` with t_k <= stop_time; outputs are recorded every
    ``output_every`` steps, at start_time too.

    Attributes:
        stop_time: end of the run (s).
        step_size: communication step h (s), > 0.
        start_time: t0 (s).
        output_interval: recording interval (s), an integer multiple of h; None means h.
        coupling: ``"gauss-seidel"`` or ``"jacobi"``.
        order: Gauss-Seidel order of the instances; empty means declaration order.
        output_every: recording interval in steps (derived).
        n_steps: number of communication steps of a run (derived).
    """

    stop_time: float
    step_size: float
    start_time: float = 0.0
    output_interval: float | None = None
    coupling: str = "gauss-seidel"
    order: tuple[str, ...] = ()
    output_every: int = field(init=False, repr=False, compare=False)
    n_steps: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        start = _number(self.start_time, "start_time")
        stop = _number(self.stop_time, "stop_time")
        h = _number(self.step_size, "step_size")
        if h <= 0:
            raise ConfigError(f"step_size must be > 0, received {h!r}")
        if stop <= start:
            raise ConfigError(f"stop_time must be > start_time = {start!r}, received {stop!r}")
        interval = h if self.output_interval is None else _number(self.output_interval, "output_interval")
        if interval <= 0:
            raise ConfigError(f"output_interval must be > 0, received {interval!r}")
        every, exact = _integer_ratio(interval, h)
        if not exact or every < 1:
            raise ConfigError(
                f"output_interval must be an integer multiple of step_size = {h!r}, "
                f"received {interval!r} (ratio {interval / h:.6g})"
            )
        steps, _ = _integer_ratio(stop - start, h)
        if steps < every:
            raise ConfigError(
                f"stop_time - start_time must be >= output_interval = {interval!r}, received {stop - start!r}"
            )
        if (rows := (steps - steps % every) // every + 1) > MAX_OUTPUTS:  # the recording is allocated up front
            raise ConfigError(f"stop_time: a run of {rows:,} recorded rows (from {start!r} to {stop!r} s every "
                              f"{interval!r} s); expected at most {MAX_OUTPUTS:,} (a shorter run or a longer "
                              f"output_interval)")
        if self.coupling not in COUPLINGS:
            raise unknown_name("coupling", str(self.coupling), COUPLINGS)
        if isinstance(self.order, str) or not all(isinstance(n, str) for n in self.order):
            raise ConfigError(f"order: expected a list of instance names, received {self.order!r}")
        for name, value in (("start_time", start), ("stop_time", stop), ("step_size", h),
                            ("order", tuple(self.order)), ("output_every", every),
                            ("n_steps", steps - steps % every)):
            object.__setattr__(self, name, value)
        if self.output_interval is not None:
            object.__setattr__(self, "output_interval", float(self.output_interval))

    @property
    def end_time(self) -> float:
        """Time of the last communication point, t0 + n_steps*h."""
        return self.start_time + self.n_steps * self.step_size

    @property
    def n_outputs(self) -> int:
        """Number of recorded rows, t0 included."""
        return self.n_steps // self.output_every + 1


def check_instance_name(name: object) -> None:
    """Refuse an instance name that is not an identifier (it is the first part of every ``instance.variable``)."""
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ConfigError(f"instance name must be an identifier (letters, digits, '_'; no '.'), received {name!r}")


@dataclass(frozen=True)
class Component:
    """One FMU instance.

    Attributes:
        name: instance name (an identifier: letters, digits, underscores).
        fmu: path of the FMU file.
        start: start values by variable name, set during initialization of every run.
    """

    name: str
    fmu: Path
    start: Mapping[str, StartValue] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_instance_name(self.name)
        object.__setattr__(self, "fmu", Path(self.fmu))
        start = dict(self.start)
        for key, value in start.items():
            if not isinstance(key, str) or not key:
                raise ConfigError(f"start value of {self.name}: expected a variable name, received {key!r}")
            if not isinstance(value, bool | int | float | str):
                raise ConfigError(
                    f"start value of {self.name}.{key}: expected a number, boolean or string, "
                    f"received {value!r} ({type(value).__name__})"
                )
        object.__setattr__(self, "start", MappingProxyType(start))


def split_name(qualified: object, what: str) -> tuple[str, str]:
    """``instance.variable`` as ``(instance, variable)``, every way a name is addressed here.

    Raises:
        ConfigError: not a string, or either part empty or missing.
    """
    if isinstance(qualified, str):
        instance, dot, variable = qualified.partition(".")
        if dot and instance and variable:
            return instance, variable
    raise ConfigError(f"{what}: expected 'instance.variable', received {qualified!r}")


@dataclass(frozen=True)
class Connection:
    """A connection from an output to an input, both as ``instance.variable``."""

    source: str
    target: str

    def __post_init__(self) -> None:
        split_name(self.source, "connection source")
        split_name(self.target, "connection target")

    @property
    def source_instance(self) -> str:
        """Instance of the source."""
        return self.source.partition(".")[0]

    @property
    def source_variable(self) -> str:
        """Variable name of the source inside its FMU."""
        return self.source.partition(".")[2]

    @property
    def target_instance(self) -> str:
        """Instance of the target."""
        return self.target.partition(".")[0]

    @property
    def target_variable(self) -> str:
        """Variable name of the target inside its FMU."""
        return self.target.partition(".")[2]

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}"


@dataclass(frozen=True)
class System:
    """Components, connections and master settings.

    Attributes:
        components: the FMU instances, in declaration order.
        connections: output -> input connections.
        settings: master algorithm settings.
        name: a label for messages and reports.
    """

    components: tuple[Component, ...]
    connections: tuple[Connection, ...]
    settings: MasterSettings
    name: str = "system"

    def __post_init__(self) -> None:
        components = tuple(self.components)
        connections = tuple(self.connections)
        object.__setattr__(self, "components", components)
        object.__setattr__(self, "connections", connections)
        if not components:
            raise ConfigError(f"system {self.name!r}: expected at least one component, received none")
        names = [c.name for c in components]
        for name in names:
            if names.count(name) > 1:
                raise ConfigError(f"system {self.name!r}: instance name {name!r} is used twice; expected unique names")
        sources_of: dict[str, str] = {}
        for connection in connections:
            for instance in (connection.source_instance, connection.target_instance):
                if instance not in names:
                    raise unknown_name("instance", instance, names, f"in connection {connection}")
            if connection.target in sources_of:
                raise ConfigError(
                    f"input {connection.target} is connected twice, from {sources_of[connection.target]} "
                    f"and from {connection.source}; expected one source per input"
                )
            sources_of[connection.target] = connection.source
        order = self.settings.order
        for instance in order:
            if instance not in names:
                raise unknown_name("instance", instance, names, "in order")
            if order.count(instance) > 1:
                raise ConfigError(f"order lists {instance!r} twice; expected every instance exactly once")
        if order and len(order) != len(names):
            missing = [n for n in names if n not in order]
            raise ConfigError(f"order {list(order)} misses {missing}; expected every instance exactly once")

    @property
    def order(self) -> tuple[str, ...]:
        """Instance names in execution order (declaration order unless settings.order is given)."""
        return self.settings.order or tuple(c.name for c in self.components)

    def component(self, name: str) -> Component:
        """Return the component named ``name``."""
        for component in self.components:
            if component.name == name:
                return component
        raise unknown_name("instance", name, [c.name for c in self.components])

    def with_settings(self, **changes: Any) -> System:
        """Return a copy with some master settings replaced (keys as in the [simulation] table)."""
        check_keys(changes, SETTING_KEYS, "in the settings")
        if isinstance(changes.get("order"), list):  # a string stays one, for MasterSettings to refuse
            changes["order"] = tuple(changes["order"])
        return dataclasses.replace(self, settings=dataclasses.replace(self.settings, **changes))

