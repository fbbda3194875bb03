"""What the designer can make into FMUs, stated once: name rules, expression limits, the run's length.

A description that passes :func:`controllers.design.description.loads` is one the designer can
derive, generate and run; these checks refuse, with one message naming the key, what would
otherwise fail later (a traceback, a hang, a half-written design folder):

- names: the plant's name becomes the FMI modelIdentifier (an ASCII C identifier, FMI 2.0
  section 2.2.1), module, class and file names; every name becomes a Python and a C variable.
  So each is ASCII letters, digits and ``_``, not a Python keyword or builtin, and at most
  :data:`MAX_NAME` characters (the longest file name made of it stays far below 255 bytes);
- expressions: at most :data:`MAX_EXPRESSION` characters and :data:`MAX_DEPTH` levels of
  nesting (parentheses, unary signs, powers: the parser and sympy recurse on each level); a
  power of two constants must stay within ``10^±MAX_MAGNITUDE`` (``9^9^9^9`` has a
  370-million-digit exponent, which sympy would compute exactly), and a constant exponent of
  anything else within ``±MAX_EXPONENT`` (sympy expands ``(x + 1)^p`` term by term);
- the run: ``stop_time`` at most :data:`MAX_STOP_TIME` (the generated systems step at 1 ms and
  record every 10 ms; the check runs it once while you wait);
- the initial state inside each coordinate's declared ``range``;
- and, once the modules are generated (before they are written), a name that makes one of
  them invalid Python or lets a class of the plant replace a name it imports
  (:func:`check_generated`).
"""

from __future__ import annotations

import ast
import builtins
import keyword
import math
import re
from pathlib import PurePosixPath
from typing import Any

import sympy as sp

from .errors import DescriptionError, ExpressionError

__all__ = ["MAX_NAME", "MAX_EXPRESSION", "MAX_DEPTH", "MAX_MAGNITUDE", "MAX_EXPONENT", "MAX_STOP_TIME",
           "check_name", "check_expression_text", "check_number", "check_power", "check_description",
           "check_generated"]

MAX_NAME = 64
"""Characters of any name (the plant's, a coordinate's, a rate's, a parameter's, the input's)."""
MAX_EXPRESSION = 10_000
"""Characters of one expression."""
MAX_DEPTH = 100
"""Levels of nesting of one expression: parentheses, function calls, unary signs and powers together."""
MAX_MAGNITUDE = 300
"""A power of two constants, b^p, must have |p log10|b|| <= this (a double holds up to 10^308)."""
MAX_EXPONENT = 100
"""A constant exponent of a non-constant base, |p| <= this."""
MAX_STOP_TIME = 1000.0
"""[s] the longest run of the generated systems: 10^6 steps of 1 ms, 10^5 recorded rows."""

_ASCII_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_BUILTINS = frozenset(dir(builtins))


def check_name(value: str, where: str) -> None:
    """Refuse a name that cannot be a C and Python identifier, or a file name, everywhere it goes.

    Raises:
        DescriptionError: not ASCII letters, digits and ``_``; a Python keyword or builtin; too long.
    """
    if not _ASCII_NAME.fullmatch(value):
        raise DescriptionError(f"{where}: {value!r} is not an ASCII identifier; expected letters A-Z, a-z, digits "
                               f"and _, not starting with a digit (it becomes a C identifier and a file name)")
    if keyword.iskeyword(value) or keyword.issoftkeyword(value) or value in _BUILTINS:
        what = "keyword" if keyword.iskeyword(value) or keyword.issoftkeyword(value) else "builtin"
        raise DescriptionError(f"{where}: {value!r} is a Python {what}, which the generated modules cannot use as "
                               f"a name; choose another name")
    if len(value) > MAX_NAME:
        raise DescriptionError(f"{where}: a name of {len(value)} characters; expected at most {MAX_NAME} (it makes "
                               f"module and file names)")


def check_expression_text(text: str, where: str) -> None:
    """Refuse an expression longer than :data:`MAX_EXPRESSION` characters, before it is parsed."""
    if len(text) > MAX_EXPRESSION:
        raise ExpressionError(f"{where}: an expression of {len(text)} characters; expected at most {MAX_EXPRESSION}")


def check_number(text: str, where: str) -> None:
    """Refuse a number literal beyond the range of a double (``1e999999999`` would be computed exactly)."""
    value = float(text)
    if not math.isfinite(value) or (value == 0 and any(c in "123456789" for c in text.lower().partition("e")[0])):
        raise ExpressionError(f"{where}: the number {text[:40]}{'...' if len(text) > 40 else ''} is beyond the "
                              f"range of a double (about 1e-308 to 1e308 in size); expected a number within it")


def check_power(base: sp.Expr, exponent: sp.Expr, where: str) -> None:
    """Refuse ``base^exponent`` whose value cannot be bounded, before sympy evaluates it.

    Raises:
        ExpressionError: two constants whose power exceeds ``10^MAX_MAGNITUDE`` (or falls below
            its inverse), or a constant exponent beyond ``±MAX_EXPONENT`` on anything else.
    """
    if not exponent.is_Number:
        return
    p = float(exponent)
    if base.is_Number:
        if base == 0 or p == 0:
            return
        magnitude = p * math.log10(abs(float(base)))
        if abs(magnitude) > MAX_MAGNITUDE:
            raise ExpressionError(f"{where}: {base}^{exponent} cannot be bounded: its value is about 10^{magnitude:.3g}; "
                                  f"expected a power of constants within 10^±{MAX_MAGNITUDE}")
    elif abs(p) > MAX_EXPONENT:
        raise ExpressionError(f"{where}: the exponent {exponent} is beyond ±{MAX_EXPONENT}; expected a constant "
                              f"exponent of at most {MAX_EXPONENT} in size")


def check_description(plant: Any) -> None:  # a description.PlantDescription; not imported: description imports this module
    """Refuse a loaded description whose run cannot be made: too long a run, an initial state outside its range.

    Raises:
        DescriptionError: naming the key.
    """
    if plant.stop_time > MAX_STOP_TIME:
        raise DescriptionError(f"stop_time: expected a run length of at most {MAX_STOP_TIME:g} s (10^6 steps of 1 ms), "
                               f"received {plant.stop_time!r}")
    start = dict(zip(plant.state_names, plant.initial))
    for coordinate, at_rest in zip(plant.coordinates, plant.equilibrium):
        if coordinate.range is None:
            continue
        low, high = coordinate.range
        for table, value in (("equilibrium", at_rest), ("initial", start[coordinate.name])):
            if not low <= value <= high:
                raise DescriptionError(f"{table}.{coordinate.name}: expected a value in coordinates.range "
                                       f"[{low:g}, {high:g}] of {coordinate.name!r}, received {value!r}")


def check_generated(texts: dict[str, str], name: str) -> None:
    """Refuse a plant name that makes a generated module invalid: a syntax error (``Import`` names the package
    ``import``), or a class of the plant's that replaces a name the module imports (``Declared``).

    Args:
        texts: relative path -> text of every file of the design folder.
        name: the plant's name.

    Raises:
        DescriptionError: naming the key ``name`` and the module.
    """
    for rel, text in texts.items():
        if not rel.endswith(".py"):
            continue
        module = PurePosixPath(rel).name
        try:
            tree = ast.parse(text, rel)
        except SyntaxError as exc:
            raise DescriptionError(f"name: {name!r} makes the generated {module} invalid Python ({exc.msg}); "
                                   f"choose another name") from None
        imported = {alias.asname or alias.name.split(".")[0] for node in tree.body
                    if isinstance(node, (ast.Import, ast.ImportFrom)) for alias in node.names}
        defined = {node.name for node in tree.body if isinstance(node, (ast.ClassDef, ast.FunctionDef))}
        if clash := sorted(imported & defined):
            raise DescriptionError(f"name: {name!r} makes the generated {module} define {clash[0]!r}, a name it "
                                   f"imports; choose another name")
