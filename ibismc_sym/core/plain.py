"""Values and expressions in a message, in the user's terms rather than sympy's.

sympy prints a division by zero as `zoo`, an undefined value as `nan`, its internal symbols
(Dummies) with a leading underscore and a set of points as `{0}`; floating point prints `nan` and
`inf`. A message the tool shows says "infinite (a division by zero)", "undefined (0/0)", the
symbol's own name and "t = 0" instead.
"""

from __future__ import annotations

import math

import sympy
from sympy.printing.str import StrPrinter

__all__ = ["plain", "plain_number", "plain_points"]

INFINITE = "infinite (a division by zero)"
UNDEFINED = "undefined (0/0)"


class _PlainPrinter(StrPrinter):
    """sympy's str() with the special values and internal symbols in words a user reads."""

    def _print_ComplexInfinity(self, expr: sympy.Basic) -> str:
        return "1/0"

    def _print_NaN(self, expr: sympy.Basic) -> str:
        return "0/0"

    def _print_Infinity(self, expr: sympy.Basic) -> str:
        return "infinity"

    def _print_NegativeInfinity(self, expr: sympy.Basic) -> str:
        return "-infinity"

    def _print_Dummy(self, expr: sympy.Dummy) -> str:
        return expr.name


_PRINTER = _PlainPrinter()


def plain(expr: object) -> str:
    """An expression or value as a message shows it.

    Parameters
    ----------
    expr : sympy expression, number or str

    Returns
    -------
    str
        "infinite (a division by zero)" for sympy's zoo and for an infinite float, "undefined
        (0/0)" for nan; otherwise sympy's str() with zoo as 1/0, nan as 0/0 and an internal
        symbol by its name.
    """
    if isinstance(expr, float):
        return plain_number(expr)
    if expr is sympy.zoo or expr is sympy.oo or expr is sympy.S.NegativeInfinity:
        return INFINITE if expr is sympy.zoo else _PRINTER.doprint(expr)
    if expr is sympy.nan:
        return UNDEFINED
    if isinstance(expr, sympy.Basic):
        return _PRINTER.doprint(expr)
    return str(expr)


def plain_number(value: float, digits: int = 6) -> str:
    """A float as a message shows it: `digits` significant digits, or what a non-finite value means.

    Parameters
    ----------
    value : float
    digits : int, optional

    Returns
    -------
    str
    """
    if math.isnan(value):
        return UNDEFINED
    if math.isinf(value):
        return "infinite" if value > 0 else "-infinite"
    return f"{value:.{digits}g}"


def plain_points(points: sympy.Set, name: str = "t") -> str:
    """A set of values of one variable, as "t = 0", "t = 1, 2" or "t in [0, 1)".

    Parameters
    ----------
    points : sympy.Set
    name : str, optional
        The variable's name.

    Returns
    -------
    str
    """
    if isinstance(points, sympy.FiniteSet):
        return f"{name} = " + ", ".join(plain(p) for p in sorted(points, key=lambda p: float(p)))
    if isinstance(points, sympy.Interval):
        lo, hi = ("(" if points.left_open else "["), (")" if points.right_open else "]")
        return f"{name} in {lo}{plain(points.start)}, {plain(points.end)}{hi}"
    if isinstance(points, sympy.Union):
        return " and ".join(plain_points(part, name) for part in points.args)
    return f"{name} in {plain(points)}"
