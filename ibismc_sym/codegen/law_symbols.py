"""What generated code can express beyond the model's own symbols: the law's vocabulary.

The names of the law stage's outputs; the dummies the structured law is written in (e4, b,
e1, e2 and the parameter b_min) with their printed names; `FloorB`, the floored denominator
of ``design.singular: floor``; which functions the generators print (and which of them are
inline expressions rather than library calls); `checked_expr`, which refuses an expression
outside all that; and `CodegenError`, what a synthesis the generators cannot emit raises.
"""

from __future__ import annotations

import sympy

from ibismc_sym.core import interface
from ibismc_sym.core.errors import ExitStatus, IbismcError
from ibismc_sym.core.symbols import SIGMA, U_SYM
from ibismc_sym.synthesis.antiderivative import SeriesG

__all__ = ["LAW_OUTPUTS", "CodegenError", "E4", "B", "ERRORS", "B_MIN", "INTERNAL_NAMES", "FloorB",
           "INLINE_FUNCTIONS", "SUPPORTED_FUNCTIONS", "checked_expr"]

# Names of the outputs of the law stage (the law's outputs after x1..x4), in evaluation order.
LAW_OUTPUTS = tuple(o.name for o in interface.LAW_OUTPUTS[4:])


class CodegenError(IbismcError):
    """The synthesis cannot be emitted as code (e.g. a parameter name the C API cannot carry)."""

    exit_status = ExitStatus.INTERNAL


# Dummies: no model symbol can be any of them (a model may call a parameter b).
E4 = sympy.Dummy("e4", real=True)  # stands for the output e4 inside sigma, U and z'
B = sympy.Dummy("b", real=True)  # stands for the output b inside U
# e1, e2 as atoms (ibismc_sym.codegen.structured_law.error_coordinates)
ERRORS = (sympy.Dummy("e1", real=True), sympy.Dummy("e2", real=True))
B_MIN = sympy.Dummy("b_min", real=True)  # the parameter b_min, which the floor law reads
# The printed names of the internal symbols (locals of the generated law, never a model name:
# model parameters are printed as p->name or p_name, coordinates as q[i]).
INTERNAL_NAMES = {U_SYM: "U", SIGMA: "sigma", E4: "e4", B: "b", ERRORS[0]: "e1", ERRORS[1]: "e2"}


class FloorB(sympy.Function):
    """FloorB(b, b_min): b where |b| >= b_min, else b_min with the sign of b (+b_min for b = 0).

    The denominator of U under ``design.singular: floor``; every backend prints it as a
    comparison and a choice (C macro ``<NAME>_FLOOR_B``, Python ``_floor_b``, CasADi ``if_else``).

    Parameters
    ----------
    b, b_min : sympy.Expr
    """

    nargs = 2
    is_real = True

    @classmethod
    def eval(cls, b, b_min):  # stays unevaluated: it is evaluated by the generated code
        return None


# Printed as expressions, not library calls.
INLINE_FUNCTIONS = (sympy.sign, sympy.Abs, FloorB)
SUPPORTED_FUNCTIONS = (FloorB, SeriesG, sympy.sin, sympy.cos,
                       sympy.tan, sympy.asin, sympy.acos, sympy.atan, sympy.atan2,
                       sympy.sinh, sympy.cosh, sympy.tanh, sympy.asinh, sympy.acosh, sympy.atanh,
                       sympy.exp, sympy.log, sympy.Abs, sympy.sign, sympy.Max, sympy.Min)


def checked_expr(expr, label: str, allowed: set) -> sympy.Expr:
    """`expr` as a sympy expression, once the generated code is known to be able to compute it.

    Parameters
    ----------
    expr : sympy.Expr or str
        The expression.
    label : str
        What it is, for the error.
    allowed : set of sympy.Symbol
        The symbols the generated code can supply.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    CodegenError
        It depends on another symbol, or contains a function outside `SUPPORTED_FUNCTIONS`
        or a constant that is not real.
    """
    expr = sympy.sympify(expr)
    extra = expr.free_symbols - allowed
    if extra:
        raise CodegenError(f"{label} depends on {sorted(map(str, extra))}, which the generated code cannot supply")
    for node in sympy.preorder_traversal(expr):
        if isinstance(node, sympy.Function) and not isinstance(node, SUPPORTED_FUNCTIONS):
            raise CodegenError(f"{label} contains {type(node).__name__}, which the code generators do not support")
        if node.is_number and not node.is_real:
            raise CodegenError(f"{label} contains the non-real constant {node}")
    return expr
