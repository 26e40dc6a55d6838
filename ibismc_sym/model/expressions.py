"""A safe parser for the expressions of a model file.

User text never reaches eval, exec, sympify, parse_expr or S(str): it is parsed
with ``ast.parse(text, mode="eval")`` and the sympy expression is built from
the tree here, accepting only numeric literals, ``+ - * / **``, unary signs,
parentheses, the given names, ``pi`` and calls of the functions in FUNCTIONS.

Every refusal raises ExpressionError, which carries the 0-based column of the
problem in the text. Sizes are bounded before anything expensive is built:
text length, nesting depth, nested function calls, literal size, exponents and
the size of exact numeric intermediates.

`parse_with_calls` also returns the calls whose argument must stay inside a
real interval (sqrt, log, asin, acos, acosh, atanh and non-integer powers), each
with its column, so that the model's loader can check them on the domain
(ibismc_sym.model.realness).
"""

from __future__ import annotations

import ast
import math
import warnings
from dataclasses import dataclass
from types import MappingProxyType
from typing import Callable, Mapping

import sympy

from ibismc_sym.model.expression_syntax import (  # the syntax's limits and names, shown here too
    _ADDITIVE,
    _BAD_VALUES,
    _CALL_DEPTH_MESSAGE,
    ARITY,
    DOMAIN_FUNCTIONS,
    FUNCTIONS,
    MAX_CALL_DEPTH,
    MAX_DEPTH,
    MAX_DIGITS,
    MAX_EXPONENT,
    MAX_LENGTH,
    MAX_LITERAL_EXPONENT,
    MAX_NUMBER_BITS,
    ExpressionError,
    _annotate_float_texts,
    _bits,
    _chain,
    _check_tree,
    _check_value,
    _literal,
    _offset,
    _prepare,
)
from ibismc_sym.model.nonsmooth import NONSMOOTH_WIDTH, nonsmooth_calls, nonsmooth_message

__all__ = ["MAX_LENGTH", "MAX_DEPTH", "MAX_CALL_DEPTH", "MAX_EXPONENT", "MAX_DIGITS",
           "MAX_LITERAL_EXPONENT", "MAX_NUMBER_BITS", "FUNCTIONS", "ARITY", "DOMAIN_FUNCTIONS",
           "ExpressionError", "DomainCall", "ParsedExpression", "parse_expression", "parse_with_calls",
           "parse_number", "function_depth", "NONSMOOTH_WIDTH", "nonsmooth_message", "nonsmooth_calls"]


# The float counterpart of each function the parser builds (sympy.sqrt builds a Pow).
_MATH: Mapping[type, Callable[..., float]] = MappingProxyType({
    sympy.sin: math.sin, sympy.cos: math.cos, sympy.tan: math.tan, sympy.asin: math.asin,
    sympy.acos: math.acos, sympy.atan: math.atan, sympy.atan2: math.atan2, sympy.sinh: math.sinh,
    sympy.cosh: math.cosh, sympy.tanh: math.tanh, sympy.asinh: math.asinh, sympy.acosh: math.acosh,
    sympy.atanh: math.atanh, sympy.exp: math.exp, sympy.log: math.log, sympy.Abs: abs,
    sympy.sign: lambda v: math.copysign(1.0, v) if v else 0.0,
})


def _float_value(expr: sympy.Expr) -> float:
    """The value of a number expression the parser built, in double precision (no eval, no evalf):
    an overflow raises at once instead of sympy evaluating a tower of exponentials."""
    if expr.is_Number or expr.is_NumberSymbol:
        return float(expr)
    if type(expr) not in _MATH and not (expr.is_Add or expr.is_Mul or expr.is_Pow):
        raise ValueError(f"not a real number: {expr}")  # e.g. I from sqrt(-1)
    args = [_float_value(a) for a in expr.args]
    if expr.is_Add:
        return math.fsum(args)
    if expr.is_Mul:
        return math.prod(args)
    if expr.is_Pow:
        return math.pow(args[0], args[1])
    return float(_MATH[type(expr)](*args))


@dataclass(frozen=True)
class DomainCall:
    """A call (or a power) in an expression's text that is real only where its argument is in range.

    Parameters
    ----------
    function : str
        One of `DOMAIN_FUNCTIONS`: "sqrt", "log", "asin", "acos", "acosh", "atanh", or "**"
        for a power whose exponent is not an integer (then `argument` is the base).
    argument : sympy.Expr
        The argument (the base of a power), as built, in the names the text was parsed with.
    exponent : sympy.Expr or None
        The exponent of a power; None for a call.
    text : str
        The call as written, e.g. ``"sqrt(theta)"`` or ``"x**0.5"``.
    argument_text : str
        The argument (the base) as written.
    offset : int
        The 0-based column of the call in the text.
    """

    function: str
    argument: sympy.Expr
    exponent: sympy.Expr | None
    text: str
    argument_text: str
    offset: int


@dataclass(frozen=True)
class ParsedExpression:
    """An expression with what the loader checks beyond its syntax.

    Parameters
    ----------
    expr : sympy.Expr
        The expression, as `parse_expression` returns it.
    calls : tuple of DomainCall
        The calls and powers whose argument must stay in range, in the order they are built.
    names : frozenset of str
        The names the text uses (declared names and ``pi``).
    """

    expr: sympy.Expr
    calls: tuple[DomainCall, ...]
    names: frozenset[str]


def function_depth(expr: sympy.Basic, cache: dict | None = None) -> int:
    """How deeply functions nest in a sympy expression (a power with a non-integer exponent counts).

    Parameters
    ----------
    expr : sympy.Basic
        The expression.
    cache : dict, optional
        Depths of subexpressions already measured, shared between calls (the walk is then linear
        in the size of everything measured).

    Returns
    -------
    int
        0 for an expression without functions; sin(cos(x)) gives 2, sqrt(x) 1.
    """
    cache = {} if cache is None else cache
    stack: list[tuple[sympy.Basic, bool]] = [(expr, False)]
    while stack:  # iterative: a deep tree must not exhaust Python's recursion
        node, expanded = stack.pop()
        if node in cache:
            continue
        if not expanded:
            stack.append((node, True))
            stack.extend((arg, False) for arg in node.args if arg not in cache)
            continue
        inner = max((cache[arg] for arg in node.args), default=0)
        level = isinstance(node, sympy.Function) or (node.is_Pow and not node.exp.is_integer)
        cache[node] = inner + (1 if level else 0)
    return cache[expr]


# --- building -------------------------------------------------------------------------


class _Builder:
    def __init__(self, names: Mapping[str, sympy.Basic], base: int, text: str):
        self.names = names
        self.base = base
        self.text = text
        self.calls: list[DomainCall] = []
        self.used: set[str] = set()
        self.depths: dict = {}  # function_depth's cache, shared by the calls of one expression

    def segment(self, node: ast.AST) -> str:
        return ast.get_source_segment(self.text, node) or "..."

    def record(self, function: str, node: ast.AST, argument: sympy.Basic, argument_node: ast.AST,
               exponent: sympy.Basic | None = None) -> None:
        self.calls.append(DomainCall(function, argument, exponent, self.segment(node),
                                     self.segment(argument_node), _offset(node, self.base)))

    def build(self, node: ast.AST) -> sympy.Basic:
        where = _offset(node, self.base)
        if isinstance(node, ast.Constant):
            return _literal(node, self.base)
        if isinstance(node, ast.Name):
            self.used.add(node.id)
            if node.id in self.names:
                return self.names[node.id]
            return sympy.pi  # checked: the only other known name
        if isinstance(node, ast.UnaryOp):
            operand = self.build(node.operand)
            return _check_value(-operand if isinstance(node.op, ast.USub) else operand, where)
        if isinstance(node, ast.BinOp):
            if isinstance(node.op, ast.Pow):
                return self.power(node)
            first, rest = _chain(node)
            items = [self.build(first)]
            if isinstance(node.op, _ADDITIVE):
                for op, operand in rest:
                    value = self.build(operand)
                    items.append(-value if isinstance(op, ast.Sub) else value)
                return _check_value(sympy.Add(*items), where)
            for op, operand in rest:
                value = self.build(operand)
                if isinstance(op, ast.Div):
                    if value == 0:
                        raise ExpressionError("division by zero", _offset(operand, self.base))
                    value = sympy.Pow(value, -1)
                items.append(value)
            return _check_value(sympy.Mul(*items), where)
        if isinstance(node, ast.Call):
            name = node.func.id  # type: ignore[attr-defined]
            args = [self.build(arg) for arg in node.args]
            # the syntax tree's depth is checked already; a definition brings its own depth
            if max(function_depth(a, self.depths) for a in args) + 1 > MAX_CALL_DEPTH:
                raise ExpressionError(_CALL_DEPTH_MESSAGE.replace("levels)", "levels, counting the definitions "
                                                                  "it uses)"), where)
            if name in DOMAIN_FUNCTIONS:
                self.record(name, node, args[0], node.args[0])
            return _check_value(FUNCTIONS[name](*args), where)
        raise ExpressionError(f"{type(node).__name__} is not allowed", where)  # pragma: no cover

    def power(self, node: ast.BinOp) -> sympy.Basic:
        where = _offset(node, self.base)
        exponent_where = _offset(node.right, self.base)
        exponent = self.build(node.right)
        if exponent.is_number:
            if isinstance(exponent, sympy.Rational):
                if abs(exponent) > MAX_EXPONENT or exponent.q > MAX_EXPONENT:
                    raise ExpressionError(
                        f"exponent {exponent} is out of range (a numeric exponent must be at most "
                        f"{MAX_EXPONENT} in magnitude, with a denominator of at most {MAX_EXPONENT})",
                        exponent_where)
            else:
                approx = exponent.evalf(15)
                if not (approx.is_real and approx.is_finite and abs(float(approx)) <= MAX_EXPONENT):
                    raise ExpressionError(
                        f"exponent is out of range (a numeric exponent must be at most "
                        f"{MAX_EXPONENT} in magnitude)", exponent_where)
        base = self.build(node.left)
        if exponent.is_integer is not True:
            self.record("**", node, base, node.left, exponent)
        if base.is_number and exponent.is_number:
            if base == 0 and exponent.is_negative:
                raise ExpressionError("division by zero (zero to a negative power)", where)
            if isinstance(base, sympy.Rational) and isinstance(exponent, sympy.Rational):
                if _bits(base) * abs(exponent) > MAX_NUMBER_BITS:
                    raise ExpressionError("number is too large", where)
        return _check_value(sympy.Pow(base, exponent), where)


# --- entry points -----------------------------------------------------------------------


def parse_expression(text: str | int | float, names: Mapping[str, sympy.Expr]) -> sympy.Expr:
    """Parse text into a sympy expression over the given names (name -> sympy object).

    Parameters
    ----------
    text : str, int or float
        The expression; an int or a finite float is read as its literal.
    names : Mapping of str to sympy.Expr
        The names the expression may use (besides ``pi`` and the functions in FUNCTIONS),
        each mapped to the sympy object it stands for.

    Returns
    -------
    sympy.Expr
        The expression, built from the syntax tree (never by eval or sympify of the text).

    Raises
    ------
    ExpressionError
        Where the text is refused: not a string or number, too long, a disallowed character,
        construct, name or call, a syntax error, too deep (the syntax tree, or function calls
        nested more than MAX_CALL_DEPTH levels) or too large, or a value that is undefined or
        infinite (e.g. a division by zero).  Its offset is the 0-based column of the problem.
    """
    return parse_with_calls(text, names).expr


def parse_with_calls(text: str | int | float, names: Mapping[str, sympy.Expr]) -> ParsedExpression:
    """Parse text as `parse_expression` does, and return the calls whose argument must stay in range.

    Parameters
    ----------
    text : str, int or float
        The expression; an int or a finite float is read as its literal.
    names : Mapping of str to sympy.Expr
        The names the expression may use, each mapped to the sympy object it stands for.

    Returns
    -------
    ParsedExpression
        The expression, its calls of sqrt, log, asin, acos, acosh, atanh and its powers with an
        exponent that is not an integer (each with its column), and the names it uses.

    Raises
    ------
    ExpressionError
        Where `parse_expression` refuses the text.
    """
    source = _prepare(text)
    if len(source) > MAX_LENGTH:
        raise ExpressionError(f"expression is too long ({len(source)} characters, at most {MAX_LENGTH})")
    for index, char in enumerate(source):
        if not (char.isascii() and (char.isprintable() or char in "\t\n\r\f\v")):
            raise ExpressionError(f"character {char!r} is not allowed", index)
        if char == "#":
            raise ExpressionError("comments ('#') are not allowed", index)
    # one line with the same columns: whitespace of any kind becomes a space
    line = source.translate(str.maketrans("\t\n\r\f\v", "     "))
    stripped = line.lstrip(" ")
    base = len(line) - len(stripped)
    if not stripped.strip():
        raise ExpressionError("expected an expression, got an empty text", base)
    try:
        with warnings.catch_warnings():  # e.g. SyntaxWarning "invalid decimal literal"
            warnings.simplefilter("ignore")
            tree = ast.parse(stripped, mode="eval")
    except SyntaxError as error:
        message = error.msg or "invalid syntax"
        if "too many nested" in message:
            raise ExpressionError(f"expression is nested too deeply (more than {MAX_DEPTH} levels)") from None
        offset = (error.offset or 1) - 1 if error.lineno in (None, 1) else 0
        raise ExpressionError(f"syntax error: {message}", base + max(0, offset)) from None
    except (RecursionError, MemoryError):
        raise ExpressionError(f"expression is nested too deeply (more than {MAX_DEPTH} levels)") from None
    except (ValueError, OverflowError) as error:
        raise ExpressionError(f"syntax error: {error}") from None
    try:
        _annotate_float_texts(tree, stripped)
        _check_tree(tree, names, base, stripped)
        builder = _Builder(names, base, stripped)
        result = builder.build(tree.body)
        if not isinstance(result, sympy.Basic):
            raise ExpressionError("expression did not give a sympy expression")
        if result.has(*_BAD_VALUES):
            raise ExpressionError("expression is undefined or infinite (e.g. a division by zero)", base)
    except ExpressionError:
        raise
    except (RecursionError, MemoryError):
        raise ExpressionError("expression is too complex") from None
    except Exception as error:  # sympy failing on an odd but valid expression
        raise ExpressionError(f"expression could not be evaluated: {type(error).__name__}: {error}",
                              base) from None
    return ParsedExpression(result, tuple(builder.calls), frozenset(builder.used))


def parse_number(text: str | int | float) -> float:
    """A numeric expression (e.g. "pi/4", 0.23) as a finite real float.

    Parameters
    ----------
    text : str, int or float
        The expression, with no names (``pi`` and the functions in FUNCTIONS are allowed).

    Returns
    -------
    float
        Its value.

    Raises
    ------
    ExpressionError
        Where `parse_expression` refuses the text, or the value is not a finite real number
        in double precision.
    """
    expr = parse_expression(text, {})
    if expr.free_symbols:  # pragma: no cover - no names are given
        raise ExpressionError("expected a number")
    try:  # floats first: a number too large for a double is refused at once, not evaluated
        quick = _float_value(expr)
    except (OverflowError, ValueError, ZeroDivisionError, TypeError, RecursionError):
        raise ExpressionError("does not evaluate to a finite real number in double precision") from None
    if not math.isfinite(quick):
        raise ExpressionError("does not evaluate to a finite real number in double precision")
    try:
        value = expr.evalf(30)
        if not (value.is_real and value.is_finite):
            raise ExpressionError("expected a finite real number")
        number = float(value)
    except ExpressionError:
        raise
    except Exception:
        raise ExpressionError("expected a finite real number") from None
    if not math.isfinite(number):
        raise ExpressionError("expected a finite real number")
    return number
