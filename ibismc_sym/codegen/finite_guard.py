"""Which values one isfinite() in `<name>_step` must test to prove every input and output finite.

The step promises a finite output or an explicit status for any input.  Testing each of its
~40 inputs and 16 law values costs more than a tenth of the law; but most of them need no
test of their own.  In IEEE arithmetic a NaN or an Inf *propagates* through

    a + b, a - b, a * b (Inf * 0 is NaN), the numerator of a / b, a**k (k > 0),
    sin, cos, tan, asin, acos, sinh, cosh, asinh, acosh, atanh, log, fabs

(each of them is NaN or +-Inf when that argument is), and not through a denominator,
exp(-Inf) = 0, tanh, atan, atan2, sign, fmax/fmin (which drop a NaN) or the floor of b.  So
when the value u = U - ... is computed from e1 through a chain of propagating operations, a
non-finite e1 makes u non-finite, and a test of u covers e1.

`finite_guard` follows these chains through the CSE'd temporaries of `LawExpressions` (the
very expressions the C printer emits, operation for operation) and returns the law values
that no other law value covers (the sinks; for the bundled models u and b) and the inputs
that those cover.  The step sums the sinks, the inputs they do not cover and the parameters
the law does not read into one isfinite(): a sum of finite values is finite or, on overflow,
+-Inf, and a non-finite term makes it non-finite, so a finite sum proves every one of them
finite; a failed test takes the slow path, which tests each value by itself.
tests/test_codegen_guard.py sets each input in turn to NaN and +-Inf and checks the status.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import sympy

from ibismc_sym.core import interface

if TYPE_CHECKING:
    from ibismc_sym.codegen.law import LawExpressions

__all__ = ["PROPAGATING_FUNCTIONS", "FiniteGuard", "propagating_atoms", "finite_guard"]

# Functions that are NaN or +-Inf wherever their argument is (C99 Annex F special values).
PROPAGATING_FUNCTIONS = (sympy.sin, sympy.cos, sympy.tan, sympy.asin, sympy.acos, sympy.sinh, sympy.cosh,
                         sympy.asinh, sympy.acosh, sympy.atanh, sympy.log, sympy.Abs)


def propagating_atoms(expr: sympy.Expr) -> frozenset[sympy.Symbol]:
    """The symbols of `expr` whose being NaN or +-Inf makes `expr` NaN or +-Inf, whatever the others are.

    Parameters
    ----------
    expr : sympy.Expr
        An expression as the code printers emit it: sums, products whose factors with a negative
        exponent form the denominator, powers, functions.

    Returns
    -------
    frozenset of sympy.Symbol
        The symbols reached only through propagating operations (see the module docstring); a
        symbol that appears both in a numerator and elsewhere is included.
    """
    if isinstance(expr, sympy.Symbol):
        return frozenset({expr})
    if expr.is_Add or expr.is_Mul or isinstance(expr, PROPAGATING_FUNCTIONS):
        # a factor with a negative exponent is printed in the denominator: it is a Pow, whose
        # rule below gives nothing for it
        return frozenset().union(*(propagating_atoms(a) for a in expr.args))
    if expr.is_Pow:
        base, exp = expr.args
        return propagating_atoms(base) if exp.is_number and exp.is_positive else frozenset()
    return frozenset()


@dataclass(frozen=True)
class FiniteGuard:
    """What the step's one isfinite() tests.

    Parameters
    ----------
    outputs : tuple of str
        Names (`interface.LAW_OUTPUTS`) of the law values that no other law value is computed
        from through propagating operations, in output order; every law value reaches one of them.
    covered : frozenset of sympy.Symbol
        The input symbols (q, chi, z, ref, parameters, gains) whose non-finiteness reaches one of
        `outputs`; the step tests the others itself.
    """

    outputs: tuple[str, ...]
    covered: frozenset[sympy.Symbol]


def finite_guard(le: LawExpressions) -> FiniteGuard:
    """The law values and inputs whose finiteness the step's fast path tests (module docstring).

    Parameters
    ----------
    le : LawExpressions
        The CSE'd stages that `<name>_law` and `<name>_step` evaluate.

    Returns
    -------
    FiniteGuard
    """
    direct = {sym: propagating_atoms(e) for sym, e in (*le.x_stage.temps, *le.law_stage.temps)}
    reach: dict[sympy.Symbol, frozenset[sympy.Symbol]] = {}

    def closure(sym: sympy.Symbol) -> frozenset[sympy.Symbol]:
        # temporaries are in dependency order, so each closure needs only those of earlier ones
        if sym not in reach:
            reach[sym] = frozenset({sym}).union(*(closure(a) for a in direct.get(sym, ())))
        return reach[sym]

    for sym in direct:  # in order: no deep recursion
        closure(sym)
    exprs = [*le.x_stage.reduced, *le.law_stage.reduced]
    values = [frozenset().union(*(closure(a) for a in propagating_atoms(e))) for e in exprs]
    first: dict[sympy.Expr, int] = {}  # one entry per distinct value (chi1' is e1, ...)
    for i, e in enumerate(exprs):
        first.setdefault(e, i)
    sinks = []
    for e, i in first.items():
        covered_elsewhere = isinstance(e, sympy.Symbol) and any(
            e in values[j] for f, j in first.items() if f != e)
        if not covered_elsewhere:
            sinks.append(i)
    covered = frozenset().union(*(values[i] for i in sinks))
    return FiniteGuard(tuple(interface.LAW_OUTPUTS[i].name for i in sorted(sinks)), covered)
