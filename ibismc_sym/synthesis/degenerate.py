"""Degenerate plants named: an expression that is infinite, undefined or divided by an identical 0
with the model's parameter values, and what causes it.

A model can load and still degenerate once its numbers are in: a pendulum of mass 0 makes G' =
M12/M22 = -(Jp + l^2 m)/(l m cos(theta)) a division by 0.  Every symbolic stage passes the
expressions it is about to evaluate numerically through `check_finite` first, which refuses zoo, oo
and nan (as built, or once the parameter values are substituted) and a denominator that vanishes
identically, and names the factor of the denominator and the parameters (or coordinates) in it.
"""

from __future__ import annotations

from typing import Mapping

import sympy

from ibismc_sym.core.errors import IbismcError, RegularFormError
from ibismc_sym.core.plain import plain
from ibismc_sym.model.loading import Model
from ibismc_sym.synthesis.zero_test import zero_test

__all__ = ["BAD_VALUES", "check_finite"]

BAD_VALUES = (sympy.zoo, sympy.oo, -sympy.oo, sympy.nan)


def _bad(expr: sympy.Expr) -> bool:
    return any(expr.has(v) for v in BAD_VALUES)


def _names(symbols: set[sympy.Basic], values: Mapping[sympy.Symbol, float]) -> str:
    parts = []
    for s in sorted(symbols, key=str):
        parts.append(f"{s} = {float(values[s]):g}" if s in values else f"{s}")
    return ", ".join(parts)


def _vanishes(factor: sympy.Expr, values: Mapping[sympy.Symbol, sympy.Expr]) -> bool:
    numeric = factor.xreplace(values)
    if numeric.is_number:
        return bool(numeric.is_zero)
    verdict = zero_test(numeric)
    return verdict is not None and verdict.zero


def _vanishing_factors(expr: sympy.Expr, values: Mapping[sympy.Symbol, sympy.Expr],
                       known: dict[sympy.Expr, bool] | None = None) -> list[sympy.Expr]:
    """Factors of expr's denominators (bases of negative powers) that are identically 0 with the values;
    `known` keeps each factor's verdict for the next expression (a design's share their factors)."""
    known = {} if known is None else known
    found = []
    for power in expr.atoms(sympy.Pow):
        if not power.exp.is_negative:
            continue
        for factor in sympy.Mul.make_args(power.base):
            if factor.is_number or factor in found:
                continue
            if factor not in known:
                known[factor] = _vanishes(factor, values)
            if known[factor]:
                found.append(factor)
    return found


def _bad_atoms(expr: sympy.Expr, values: Mapping[sympy.Symbol, sympy.Expr],
               known: dict[sympy.Expr, bool] | None = None) -> list[sympy.Expr]:
    """The powers and function values of expr that are infinite or undefined with the values: sums and
    products of finite terms are finite, so these are the only places zoo or nan can arise; `known`
    keeps each atom's verdict for the next expression."""
    known = {} if known is None else known
    bad = []
    for atom in expr.atoms(sympy.Pow, sympy.Function):
        if atom not in known:
            known[atom] = bool(atom.free_symbols & values.keys()) and _bad(atom.xreplace(values))
        if known[atom]:
            bad.append(atom)
    return bad


def check_finite(exprs: Mapping[str, sympy.Expr], model: Model, where: str,
                 values: Mapping[sympy.Symbol, float] | None = None,
                 error: type[IbismcError] = RegularFormError) -> None:
    """Raise `error` naming the first expression that is zoo, oo or nan, or divides by an identical 0.

    Parameters
    ----------
    exprs : mapping of str to sympy.Expr
        Name (as the user reads it, e.g. "G' = M12/M22") -> expression.
    model : Model
        Gives the parameter values.
    where : str
        The model keys the expressions come from, the message's prefix (e.g. "dynamics.M12, dynamics.M22").
    values : mapping, optional
        Further values (the gains) substituted with the parameters'.
    error : type, optional
        The exception raised (exit status 3 for RegularFormError and AssumptionError).

    Raises
    ------
    IbismcError
        Of type `error`, naming the expression, the vanishing factor and the parameters in it.
    """
    numbers = {k: sympy.sympify(v) for k, v in {**model.parameter_values(), **(values or {})}.items()}
    vanishing: dict[sympy.Expr, bool] = {}
    infinite: dict[sympy.Expr, bool] = {}
    for name, expr in exprs.items():
        expr = sympy.sympify(expr)
        if _bad(expr):
            raise error(f"{where}: {name} = {plain(expr)} is infinite or undefined for every value of the parameters "
                        "(a division by an expression that is identically 0)")
        factors = _vanishing_factors(expr, numbers, vanishing)
        if factors:
            params = set().union(*(f.free_symbols for f in factors)) & set(numbers)
            states = set().union(*(f.free_symbols for f in factors)) - set(numbers)
            culprit = f" with {_names(params, numbers)}" if params else ""
            also = f" (for every {', '.join(sorted(map(str, states)))})" if states else ""
            raise error(f"{where}: {name} divides by {plain(factors[0])}, which is 0{culprit}{also}: the model "
                        "degenerates with these parameter values (a mass, inertia or length of 0, or parameters "
                        "that cancel)")
        bad = _bad_atoms(expr, numbers, infinite)
        if bad:
            raise error(f"{where}: {name} is infinite or undefined with these parameter values: {plain(bad[0])} with "
                        f"{_names(bad[0].free_symbols & set(numbers), numbers)}")
