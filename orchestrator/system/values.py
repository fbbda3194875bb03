"""Start values: the one conversion of a value to a variable's FMI type, and its checks.

Every start value passes :func:`check_start` once, where it comes in, whatever its source
(system file, SSP parameter set, sweep axis, tuning bound, ``--set``): settable, of its type,
inside its type's range and its declared min/max. What comes later trusts it
(:func:`typed_start`: the conversion alone, docs/design.md). Text is parsed by :func:`parse_text` where text is
what the source holds (the command line, an SSP parameter set); a sweep file's strings are
String values, never numbers in disguise (``strings="refuse"``).
"""

from __future__ import annotations

import math
import numbers
from typing import Any, Literal

from fmpy.model_description import ScalarVariable

from ..errors import ConfigError
from .fmu import Model
from .model import INT32, StartValue
from .ranges import declared_range, range_text

__all__ = ["EXPECTED", "parse_text", "coerce", "check_start", "typed_start"]

EXPECTED = {"Real": "a number", "Integer": "an integer", "Enumeration": "an integer",
            "Boolean": "true or false", "String": "a string"}
"""What a value of each settable FMI type looks like, for messages."""


def _settable(variable: ScalarVariable) -> bool:
    if variable.variability == "constant":
        return False
    return variable.causality in ("parameter", "input") or variable.initial in ("exact", "approx")


def parse_text(kind: str, text: str) -> StartValue | None:
    """A value of FMI type ``kind`` written as text (``"0.3"``, ``"7"``, ``"true"``), or None if it is not one."""
    if kind == "String":
        return text
    text = text.strip()
    try:
        if kind == "Real":
            return float(text)
        if kind in ("Integer", "Enumeration"):
            return int(text)
    except ValueError:
        return None
    if kind == "Boolean" and text.lower() in ("true", "false", "1", "0"):
        return text.lower() in ("true", "1")
    return None


def _converted(kind: str, value: object, strings: Literal["parse", "refuse"]) -> StartValue | None:
    """``value`` as a value of FMI type ``kind``, or None if it is not one (:func:`coerce` says why)."""
    if isinstance(value, str) and kind != "String":
        return parse_text(kind, value) if strings == "parse" else None
    # numbers.Real and numbers.Integral: numpy's scalars too (a value taken from an array or a
    # DataFrame), which are not Python ints; neither counts bool (nor numpy's) as a number here.
    if kind == "Real" and isinstance(value, numbers.Real) and not isinstance(value, bool):
        return float(value)
    if kind in ("Integer", "Enumeration") and isinstance(value, numbers.Integral) and not isinstance(value, bool):
        return int(value)
    if (kind in ("Integer", "Enumeration") and isinstance(value, numbers.Real) and not isinstance(value, bool)
            and math.isfinite(value) and float(value).is_integer()):
        return int(value)
    if kind == "Boolean" and (isinstance(value, bool) or value in (0, 1)):
        return bool(value)
    if kind == "String" and isinstance(value, str):
        return value
    return None


def coerce(kind: str, value: object, qualified: str, strings: Literal["parse", "refuse"] = "parse") -> StartValue:
    """``value`` as a value of FMI type ``kind`` (exactly: an integral float becomes an int, never a rounded one).

    Args:
        kind: the variable's FMI type.
        value: the value as given.
        qualified: ``instance.variable``, for messages.
        strings: ``"parse"`` reads a string as text for a non-String variable (the command
            line); ``"refuse"`` refuses it (a sweep file, where a string is a String).

    Raises:
        ConfigError: a type that cannot be set, or a value that is not of ``kind``.
    """
    expected = EXPECTED.get(kind)
    if expected is None:
        raise ConfigError(f"start value of {qualified}: variables of type {kind} cannot be set; expected "
                          f"Real/Float64, Integer/Int32, Enumeration, Boolean or String")
    if isinstance(value, str) and kind != "String" and strings == "refuse":
        raise ConfigError(f"{qualified} is {kind}; expected {expected}, received the string {value!r}")
    converted = _converted(kind, value, strings)
    if converted is None:
        raise ConfigError(
            f"start value of {qualified} ({kind}): expected {expected}, received {value!r} ({type(value).__name__})"
        )
    return converted


def _check_range(variable: ScalarVariable, value: StartValue, qualified: str) -> None:
    """Refuse a number that the FMU would wrap, round or reject: outside its type's range or its declared min/max."""
    kind = variable.type
    if kind == "Real":
        if not math.isfinite(value):
            raise ConfigError(f"start value of {qualified} (Real): expected a finite number, received {value!r}")
        parse: Any = float
    elif kind in ("Integer", "Enumeration"):
        if not INT32[0] <= value <= INT32[1]:
            raise ConfigError(f"start value of {qualified} ({kind}): expected an integer in [{INT32[0]}, {INT32[1]}] "
                              f"(FMI {kind} values are 32-bit), received {value!r}")
        parse = int
    else:
        return
    try:
        low, high = declared_range(variable, parse)
    except ValueError:  # a malformed bound in the model description limits nothing that can be checked
        return
    if (low is not None and value < low) or (high is not None and value > high):
        raise ConfigError(f"start value of {qualified} ({kind}): expected a value in {range_text(low, high)} (its "
                          f"declared min and max), received {value!r}")


def check_start(model: Model, instance: str, name: str, value: object, where: str = "",
                strings: Literal["parse", "refuse"] = "parse") -> tuple[ScalarVariable, StartValue]:
    """Check a start value against the model and convert it to the variable's FMI type (:func:`coerce`).

    Numbers outside the type's range (Integer: 32 bits; Real: finite) or the variable's
    declared min/max are refused, as the FMU would otherwise wrap or reject them unseen.

    Returns:
        The variable and the converted value.
    """
    variable = model.variable(instance, name, where)
    if not _settable(variable):
        raise ConfigError(
            f"{instance}.{name} cannot be given a start value: expected a parameter, an input or "
            f"initial='exact'/'approx', received causality={variable.causality!r}, "
            f"variability={variable.variability!r}, initial={variable.initial!r}"
        )
    converted = coerce(variable.type, value, f"{instance}.{name}", strings)
    _check_range(variable, converted, f"{instance}.{name}")
    return variable, converted


def typed_start(model: Model, name: str, value: StartValue) -> tuple[ScalarVariable, StartValue]:
    """A start value that :func:`check_start` accepted already, as its variable's FMI type; nothing is checked.

    A System keeps its start values as they were written (its fingerprint hashes them), so
    the engine converts a checked system's values to their FMI types here, the conversion
    :func:`check_start` made, without its checks.
    """
    variable = model.variables[name]
    return variable, _converted(variable.type, value, "parse")
