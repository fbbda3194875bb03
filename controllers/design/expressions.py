"""A whitelist parser from expression text to sympy, with dimension checking on the way.

Grammar (nothing else is accepted; nothing of the text ever reaches ``eval``, ``sympify``
or ``parse_expr``, which evaluate Python):

    expr  := term (('+' | '-') term)*
    term  := unary (('*' | '/') unary)*
    unary := ('-' | '+') unary | power
    power := atom ('^' unary)?                 right-associative: -x^2 = -(x^2), 2^-1 = 1/2
    atom  := number | symbol | function '(' expr ')' | '(' expr ')'

with the functions sin cos tan exp log sqrt tanh atanh abs. Numbers become exact sympy
Rationals (0.5 is 1/2), so the derivation is exact in the file's constants. Every node
carries its dimension: terms of a sum must agree, function arguments and exponents must be
dimensionless, sqrt halves the dimension. A bare literal 0 fits any dimension.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from fractions import Fraction
from typing import Mapping

import sympy as sp

from .errors import DimensionError, ExpressionError, closest
from .limits import MAX_DEPTH, check_expression_text, check_number, check_power
from .units import DIMENSIONLESS, Dim

__all__ = ["FUNCTIONS", "Quantity", "parse_expression"]

FUNCTIONS = {
    "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "exp": sp.exp, "log": sp.log,
    "sqrt": sp.sqrt, "tanh": sp.tanh, "atanh": sp.atanh, "abs": sp.Abs,
}

_TOKEN = re.compile(r"\s*(?:(?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)|(?P<name>[A-Za-z_][A-Za-z_0-9]*)"
                    r"|(?P<op>\*\*|[-+*/^()]))")


@dataclass(frozen=True)
class Quantity:
    """A parsed expression and its dimension (None: a literal zero, which fits any dimension)."""

    expr: sp.Expr
    dim: Dim | None


class _Parser:
    def __init__(self, text: str, symbols: Mapping[str, Quantity], where: str) -> None:
        self.text, self.symbols, self.where = text, symbols, where
        self.tokens: list[tuple[str, str, int]] = []
        pos = 0
        while pos < len(text):
            if text[pos:].strip() == "":
                break
            match = _TOKEN.match(text, pos)
            if not match:
                self.fail(f"unexpected character {text[pos:].lstrip()[0]!r}", pos + len(text[pos:]) - len(text[pos:].lstrip()))
            kind = match.lastgroup
            value = match.group(kind)
            if value == "**":
                self.fail("'**' is not accepted; write powers with '^'", match.start(kind))
            self.tokens.append((kind, value, match.start(kind)))
            pos = match.end()
        self.i = 0
        self.depth = 0  # levels of unary(): every nesting (parentheses, signs, powers) passes through it

    def fail(self, message: str, column: int | None = None, cls: type = ExpressionError) -> None:
        at = f", column {column + 1}" if column is not None else ""
        shown = self.text if len(self.text) <= 80 else f"{self.text[:60]}...{self.text[-10:]}"  # one readable line
        raise cls(f"{self.where}{at} of {shown!r}: {message}")

    def peek(self) -> tuple[str, str, int] | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def take(self, value: str | None = None) -> tuple[str, str, int]:
        token = self.peek()
        if token is None:
            self.fail(f"expression ends early; expected {repr(value) if value else 'a number, a symbol or ('}")
        if value is not None and token[1] != value:
            self.fail(f"expected {value!r}, found {token[1]!r}", token[2])
        self.i += 1
        return token

    def parse(self) -> Quantity:
        if not self.tokens:
            self.fail("empty expression")
        q = self.expr()
        token = self.peek()
        if token is not None:
            self.fail(f"unexpected {token[1]!r} after a complete expression", token[2])
        return q

    def same(self, a: Quantity, b: Quantity, op: str, column: int) -> Dim | None:
        if a.dim is None:
            return b.dim
        if b.dim is None or a.dim == b.dim:
            return a.dim
        self.fail(f"'{op}' joins terms of different dimensions, {a.dim} and {b.dim}", column, DimensionError)
        return None  # unreachable: fail raises

    def expr(self) -> Quantity:
        q = self.term()
        while (token := self.peek()) is not None and token[1] in "+-":
            self.take()
            r = self.term()
            dim = self.same(q, r, token[1], token[2])
            q = Quantity(q.expr + r.expr if token[1] == "+" else q.expr - r.expr, dim)
        return q

    def term(self) -> Quantity:
        q = self.unary()
        while (token := self.peek()) is not None and token[1] in "*/":
            self.take()
            r = self.unary()
            if token[1] == "/" and r.expr == 0:
                self.fail("division by a literal zero", token[2])
            if q.dim is None or r.dim is None:
                dim = None if q.expr == 0 else r.dim if q.dim is None else q.dim
                q = Quantity(q.expr * r.expr if token[1] == "*" else q.expr / r.expr, dim)
            elif token[1] == "*":
                q = Quantity(q.expr * r.expr, q.dim * r.dim)
            else:
                q = Quantity(q.expr / r.expr, q.dim / r.dim)
        return q

    def unary(self) -> Quantity:
        self.depth += 1
        try:
            return self.signed()
        finally:
            self.depth -= 1

    def signed(self) -> Quantity:
        token = self.peek()
        if self.depth > MAX_DEPTH:
            self.fail(f"nested more than {MAX_DEPTH} levels deep (parentheses, signs and powers); expected at most "
                      f"{MAX_DEPTH}", None if token is None else token[2])
        if token is not None and token[1] in "+-":
            self.take()
            q = self.unary()
            return Quantity(-q.expr if token[1] == "-" else q.expr, q.dim)
        return self.power()

    def power(self) -> Quantity:
        base = self.atom()
        token = self.peek()
        if token is None or token[1] != "^":
            return base
        self.take()
        exponent = self.unary()
        if exponent.dim not in (None, DIMENSIONLESS):
            self.fail(f"an exponent must be dimensionless, this one is {exponent.dim}", token[2], DimensionError)
        try:
            check_power(base.expr, exponent.expr, "")
        except ExpressionError as exc:
            self.fail(str(exc).removeprefix(": "), token[2])
        if base.dim in (None, DIMENSIONLESS):
            return Quantity(base.expr**exponent.expr, base.dim)
        if not exponent.expr.is_Rational:
            self.fail(f"a base of dimension {base.dim} needs a constant rational exponent, "
                      f"received {exponent.expr}", token[2], DimensionError)
        p = Fraction(int(exponent.expr.p), int(exponent.expr.q))
        return Quantity(base.expr**exponent.expr, base.dim**p)

    def atom(self) -> Quantity:
        kind, value, column = self.take()
        if kind == "number":
            try:
                check_number(value, "")
            except ExpressionError as exc:
                self.fail(str(exc).removeprefix(": "), column)
            fraction = Fraction(value)
            return Quantity(sp.Rational(fraction.numerator, fraction.denominator), None if fraction == 0 else DIMENSIONLESS)
        if value == "(":
            q = self.expr()
            self.take(")")
            return q
        if kind != "name":
            self.fail(f"expected a number, a symbol or '(', found {value!r}", column)
        following = self.peek()
        if following is not None and following[1] == "(":
            if value not in FUNCTIONS:
                self.fail(f"unknown function {value!r}{closest(value, FUNCTIONS)}; valid functions: "
                          f"{', '.join(FUNCTIONS)}", column)
            self.take("(")
            arg = self.expr()
            self.take(")")
            if value == "sqrt":
                return Quantity(sp.sqrt(arg.expr), None if arg.dim is None else arg.dim ** Fraction(1, 2))
            if value == "abs":
                return Quantity(sp.Abs(arg.expr), arg.dim)
            if arg.dim not in (None, DIMENSIONLESS):
                self.fail(f"the argument of {value} must be dimensionless, this one is {arg.dim}", column, DimensionError)
            return Quantity(FUNCTIONS[value](arg.expr), DIMENSIONLESS)
        if value not in self.symbols:
            self.fail(f"unknown symbol {value!r}{closest(value, self.symbols)}; declared symbols: "
                      f"{', '.join(sorted(self.symbols))}", column)
        return self.symbols[value]


def parse_expression(text: str, symbols: Mapping[str, Quantity], where: str) -> Quantity:
    """Parse ``text`` into a sympy expression over ``symbols``, checking dimensions.

    Args:
        text: the expression as written in the file.
        symbols: every name the expression may use, with its sympy symbol and dimension.
        where: the expression's place in the file (e.g. ``"dynamics.kinetic"``), for errors.

    Raises:
        ExpressionError: a syntax error, an unknown symbol or function (with the closest names).
        DimensionError: a sum of different dimensions, a dimensional function argument or exponent.
    """
    if not isinstance(text, str):
        raise ExpressionError(f"{where}: expected an expression as a string, received {type(text).__name__} {text!r}")
    check_expression_text(text, where)
    return _Parser(text, symbols, where).parse()
