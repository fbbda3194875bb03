"""Sign decisions over a box of the operating region, proved with interval arithmetic.

The derivation decides signs (|a| -> a or -a in psi_1, Assumption 1's G_n) over the declared
coordinate ranges. A sample grid can miss a zero between its points, and a complex value cast
to real can pick the wrong sign, so the decision here is a proof: mpmath's interval arithmetic
(outward rounding, so every result encloses the true range of the expression over the box)
evaluates the expression on the box, and a box whose enclosure still holds 0 is bisected,
widest side first, until every piece has an enclosure of one strict sign, a point value of the
other sign (or 0) shows that the sign is not constant, or the budget of boxes runs out
(undecided: the caller refuses, naming the expression and the box). Parameters enter at their
default values, which are exact binary numbers, as point intervals. Written here because
neither sympy nor mpmath offers a branch-and-bound sign test over a box; mpmath supplies the
rounding, this module only the recursion over the expression tree and the bisection.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import sympy as sp
from mpmath import iv, libmp

__all__ = ["SignResult", "enclose", "sign_over"]

BOXES = 4096  # enclosures evaluated at most per decision: enough to bisect a 1-D range 12 times everywhere


class _Unsupported(Exception):
    """An expression node without an interval extension here (the decision is then undecided)."""


@dataclass(frozen=True)
class SignResult:
    """The outcome of :func:`sign_over`.

    Attributes:
        sign: +1 or -1 when proved on the whole box, 0 when a point shows that the sign is not
            constant (or the value is 0 there), None when undecided within the budget.
        witness: for sign 0, the point (symbol -> value); for None, the first box left undecided
            (symbol -> (low, high)); else empty.
    """

    sign: int | None
    witness: Mapping


def _monotone(fn, x):
    """An increasing mpmath.libmp function on an interval, rounded outward."""
    a, b = x._mpi_
    return iv.make_mpf((fn(a, iv.prec, "f"), fn(b, iv.prec, "c")))


def _pow(base, exponent: sp.Expr):
    if exponent.is_Integer:
        return base ** int(exponent)
    if exponent == sp.Rational(1, 2):
        if base.a < 0:
            raise _Unsupported("sqrt of an interval reaching below 0")
        return iv.sqrt(base)
    if base.a <= 0:
        raise _Unsupported("a non-integer power of an interval reaching 0 or below")
    return iv.exp(_eval(exponent, {}, {}) * iv.log(base))


def _eval(e: sp.Expr, values: Mapping, memo: dict):
    key = e
    if key in memo:
        return memo[key]
    if e.is_Symbol:
        if e not in values:
            raise _Unsupported(f"no value for {e}")
        out = values[e]
    elif e.is_Integer:
        out = iv.mpf(int(e))
    elif e.is_Rational:
        out = iv.mpf(int(e.p)) / iv.mpf(int(e.q))
    elif e.is_Float:
        out = iv.make_mpf((e._mpf_, e._mpf_))
    elif e is sp.pi:
        out = iv.pi
    elif e is sp.E:
        out = iv.e
    elif e.is_Add:
        out = iv.mpf(0)
        for a in e.args:
            out = out + _eval(a, values, memo)
    elif e.is_Mul:
        out = iv.mpf(1)
        for a in e.args:
            out = out * _eval(a, values, memo)
    elif e.is_Pow:
        out = _pow(_eval(e.base, values, memo), e.exp) if not e.exp.free_symbols else \
            iv.exp(_eval(e.exp, values, memo) * _log(_eval(e.base, values, memo)))
    elif isinstance(e, (sp.sin, sp.cos, sp.exp, sp.tan)):
        x = _eval(e.args[0], values, memo)
        out = {sp.sin: iv.sin, sp.cos: iv.cos, sp.exp: iv.exp, sp.tan: iv.tan}[type(e)](x)
    elif isinstance(e, sp.log):
        out = _log(_eval(e.args[0], values, memo))
    elif isinstance(e, sp.atan):
        out = _monotone(libmp.mpf_atan, _eval(e.args[0], values, memo))
    elif isinstance(e, sp.tanh):
        out = 1 - 2 / (iv.exp(2 * _eval(e.args[0], values, memo)) + 1)  # one occurrence of x: tight
    elif isinstance(e, sp.atanh):
        x = _eval(e.args[0], values, memo)
        if not (x.a > -1 and x.b < 1):
            raise _Unsupported("atanh of an interval reaching |x| >= 1")
        out = _log((1 + x) / (1 - x)) / 2
    elif isinstance(e, sp.Abs):
        x = _eval(e.args[0], values, memo)
        out = x if x.a >= 0 else -x if x.b <= 0 else iv.mpf([0, max(-x.a, x.b)])
    else:
        raise _Unsupported(f"no interval extension for {type(e).__name__}")
    memo[key] = out
    return out


def _log(x):
    if not x.a > 0:
        raise _Unsupported("log of an interval reaching 0 or below")
    return iv.log(x)


def enclose(e: sp.Expr, box: Mapping[sp.Symbol, tuple[float, float]], point: Mapping[sp.Symbol, float]):
    """An interval enclosing ``e`` over ``box`` (symbols -> ranges) with ``point`` symbols fixed, or None."""
    values = {s: iv.mpf([lo, hi]) for s, (lo, hi) in box.items()} | {s: iv.mpf(v) for s, v in point.items()}
    try:
        out = _eval(e, values, {})
    except (_Unsupported, ZeroDivisionError, ValueError, libmp.ComplexResult):
        return None
    if not (out.a > -iv.inf and out.b < iv.inf):
        return None
    return out


def _float_at(e: sp.Expr, point: Mapping[sp.Symbol, float]) -> float | None:
    """The value at a point, enclosed in an interval so its sign is right (None: not decided there)."""
    out = enclose(e, {}, point)
    if out is None:
        return None
    if out.a > 0 or out.b < 0 or (out.a == 0 and out.b == 0):
        return float(out.mid)
    return None


def sign_over(e: sp.Expr, box: Mapping[sp.Symbol, tuple[float, float]], point: Mapping[sp.Symbol, float],
              boxes: int = BOXES) -> SignResult:
    """Prove the sign of ``e`` over ``box`` (``point`` symbols fixed at their values); see the module doc."""
    symbols = sorted(box, key=str)
    pending = [tuple(box[s] for s in symbols)]
    sign = None
    used = 0
    while pending:
        current = pending.pop(0)
        used += 1
        ranges = dict(zip(symbols, current))
        middle = {s: (lo + hi) / 2 for s, (lo, hi) in ranges.items()}
        at = _float_at(e, middle | dict(point))
        if at is not None:
            here = 1 if at > 0 else -1 if at < 0 else 0
            if here == 0 or (sign is not None and here != sign):
                return SignResult(0, middle)
            sign = here
        enclosure = enclose(e, ranges, point)
        if enclosure is not None and (enclosure.a > 0 or enclosure.b < 0):
            proved = 1 if enclosure.a > 0 else -1
            if sign is not None and proved != sign:
                return SignResult(0, middle)
            sign = proved
            continue
        if used + len(pending) >= boxes:
            return SignResult(None, ranges)
        k = max(range(len(symbols)), key=lambda i: current[i][1] - current[i][0]) if symbols else None
        if k is None:
            return SignResult(None, ranges)
        lo, hi = current[k]
        mid = (lo + hi) / 2
        if not lo < mid < hi:  # the box is as small as a float allows
            return SignResult(None, ranges)
        pending += [current[:k] + ((lo, mid),) + current[k + 1:], current[:k] + ((mid, hi),) + current[k + 1:]]
    return SignResult(sign, {})
