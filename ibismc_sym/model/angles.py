"""Which coordinates are angles: the one rule every layer uses.

A coordinate is an angle where it enters the dynamics through sin, cos or tan: a pendulum's
angle is, a cart's position is not, and neither is a reaction wheel's angle, which no equation
reads.  The loader flags a bare number beyond 2 pi on an angle (`ibismc_sym.model.plausibility`),
the reports show angles in degrees.
"""

from __future__ import annotations

from typing import Iterable, Mapping

import sympy

__all__ = ["ANGLE_FUNCTIONS", "angle_coordinates"]

ANGLE_FUNCTIONS = (sympy.sin, sympy.cos, sympy.tan)


def angle_coordinates(expressions: Iterable[sympy.Expr | None], coordinates: Mapping[str, sympy.Symbol]) -> set[str]:
    """The coordinates that enter any of the expressions through sin, cos or tan.

    Parameters
    ----------
    expressions : iterable of sympy.Expr or None
        The plant's expressions (M11..M22; None entries are skipped).
    coordinates : mapping of str to sympy.Symbol
        The coordinates by name.

    Returns
    -------
    set of str
    """
    found: set[str] = set()
    for expr in expressions:
        if expr is None:
            continue
        for call in sympy.sympify(expr).atoms(*ANGLE_FUNCTIONS):
            found.update(name for name, symbol in coordinates.items() if symbol in call.free_symbols)
    return found
