"""The syntax a model file's expression may use, checked on Python's own syntax tree before anything is built.

``ast.parse(text, mode="eval")`` gives the tree; `_check_tree` refuses every node that is not a
numeric literal, ``+ - * / **``, a unary sign, a known name, ``pi`` or a call of `FUNCTIONS` with
its arity, and bounds the tree's depth and its nested calls; `_literal` reads a numeric literal
exactly (a decimal literal as the rational it spells).  Every refusal is an `ExpressionError`
with the 0-based column of the problem.  `ibismc_sym.model.expressions` builds the sympy
expression from a tree these checks passed.
"""

from __future__ import annotations

import ast
import difflib
import math
from fractions import Fraction
from types import MappingProxyType
from typing import Callable, Iterable, Mapping

import sympy

__all__ = ["ARITY", "DOMAIN_FUNCTIONS", "ExpressionError", "FUNCTIONS", "MAX_CALL_DEPTH", "MAX_DEPTH",
           "MAX_DIGITS", "MAX_EXPONENT", "MAX_LENGTH", "MAX_LITERAL_EXPONENT", "MAX_NUMBER_BITS"]

MAX_LENGTH = 4000  # characters of one expression
MAX_DEPTH = 60  # nesting depth of the syntax tree (a chain like a+b+c counts once)
# Nested function calls, counting those of the definitions an expression uses.  The bundled
# models nest at most two (tanh(dx/w) of a friction term inside a definition; the sin(theta) of
# cos(theta)**2), and a physical model rarely more than three (sin(q1 - atan(q2/l))).  Every
# level multiplies the work of the synthesis, which differentiates the dynamics three times (the
# chain rule turns an n-deep chain into n factors per derivative) and solves H12 = W for x3
# (sympy.solve of a chain takes minutes); 8 leaves room for any model and refuses a hostile chain
# (sin(sin(...)) 55 deep) at once instead of after minutes of sympy.
MAX_CALL_DEPTH = 8
MAX_EXPONENT = 64  # bound of a numeric exponent (and of its denominator)
MAX_DIGITS = 30  # digits of one numeric literal
MAX_LITERAL_EXPONENT = 308  # |e| of a literal such as 1e-5
MAX_NUMBER_BITS = 2048  # size of an exact rational built from numeric constants

FUNCTIONS: Mapping[str, Callable[..., sympy.Expr]] = MappingProxyType({
    "sin": sympy.sin, "cos": sympy.cos, "tan": sympy.tan,
    "asin": sympy.asin, "acos": sympy.acos, "atan": sympy.atan, "atan2": sympy.atan2,
    "sinh": sympy.sinh, "cosh": sympy.cosh, "tanh": sympy.tanh,
    "asinh": sympy.asinh, "acosh": sympy.acosh, "atanh": sympy.atanh,
    "exp": sympy.exp, "log": sympy.log, "sqrt": sympy.sqrt,
    "abs": sympy.Abs, "sign": sympy.sign,
})
ARITY: Mapping[str, int] = MappingProxyType({name: (2 if name == "atan2" else 1) for name in FUNCTIONS})
# The functions that are real only on part of the real line (ibismc_sym.model.realness checks their
# arguments on the domain); "**" stands for a power with an exponent that is not an integer.
DOMAIN_FUNCTIONS = ("sqrt", "log", "asin", "acos", "acosh", "atanh", "**")

_BAD_VALUES = (sympy.zoo, sympy.nan, sympy.oo, -sympy.oo)


class ExpressionError(ValueError):
    """An expression is refused.

    Parameters
    ----------
    message : str
    offset : int, optional
        The 0-based column of the problem in the text.
    """

    def __init__(self, message: str, offset: int = 0):
        super().__init__(message)
        self.message = message
        self.offset = max(0, int(offset))

    def __str__(self) -> str:
        return self.message


_REFUSED_NODES: dict[type, str] = {
    ast.Attribute: "attribute access is not allowed",
    ast.Subscript: "subscripts are not allowed",
    ast.Slice: "slices are not allowed",
    ast.Lambda: "lambda is not allowed",
    ast.ListComp: "comprehensions are not allowed",
    ast.SetComp: "comprehensions are not allowed",
    ast.DictComp: "comprehensions are not allowed",
    ast.GeneratorExp: "generator expressions are not allowed",
    ast.List: "lists are not allowed",
    ast.Tuple: "tuples are not allowed",
    ast.Dict: "dicts are not allowed",
    ast.Set: "sets are not allowed",
    ast.Compare: "comparisons are not allowed",
    ast.BoolOp: "boolean operators ('and', 'or') are not allowed",
    ast.IfExp: "conditional expressions are not allowed",
    ast.NamedExpr: "assignment expressions (':=') are not allowed",
    ast.Starred: "starred expressions are not allowed",
    ast.JoinedStr: "f-strings are not allowed",
    ast.FormattedValue: "f-strings are not allowed",
    ast.Await: "'await' is not allowed",
    ast.Yield: "'yield' is not allowed",
    ast.YieldFrom: "'yield' is not allowed",
}
_BINOPS: dict[type, str | None] = {
    ast.Add: None, ast.Sub: None, ast.Mult: None, ast.Div: None, ast.Pow: None,
    ast.FloorDiv: "floor division '//' is not allowed",
    ast.Mod: "the modulo operator '%' is not allowed",
    ast.MatMult: "matrix multiplication '@' is not allowed",
    ast.LShift: "the bitwise operator '<<' is not allowed",
    ast.RShift: "the bitwise operator '>>' is not allowed",
    ast.BitOr: "the bitwise operator '|' is not allowed",
    ast.BitXor: "the bitwise operator '^' is not allowed (use '**' for powers)",
    ast.BitAnd: "the bitwise operator '&' is not allowed",
}
_UNARYOPS: dict[type, str | None] = {
    ast.UAdd: None, ast.USub: None,
    ast.Not: "the boolean operator 'not' is not allowed",
    ast.Invert: "the bitwise operator '~' is not allowed",
}
_ADDITIVE = (ast.Add, ast.Sub)
_MULTIPLICATIVE = (ast.Mult, ast.Div)


def _chain_group(node: ast.AST) -> tuple[type[ast.operator], ...] | None:
    if isinstance(node, ast.BinOp):
        if isinstance(node.op, _ADDITIVE):
            return _ADDITIVE
        if isinstance(node.op, _MULTIPLICATIVE):
            return _MULTIPLICATIVE
    return None


def _chain(node: ast.BinOp) -> tuple[ast.AST, list[tuple[ast.operator, ast.AST]]]:
    """Flatten a left-nested chain of one precedence group: a-b+c -> a, [(-, b), (+, c)]."""
    group = _chain_group(node)
    rest: list[tuple[ast.operator, ast.AST]] = []
    while _chain_group(node) is group:
        rest.append((node.op, node.right))
        node = node.left  # type: ignore[assignment]  # a BinOp again while the loop's test holds
    rest.reverse()
    return node, rest


def _children(node: ast.AST) -> list[ast.AST]:
    """The expression children of a node, in source order (a chain is one level)."""
    if _chain_group(node) is not None:
        first, rest = _chain(node)  # type: ignore[arg-type]
        return [first] + [operand for _, operand in rest]
    return [child for child in ast.iter_child_nodes(node)
            if not isinstance(child, (ast.expr_context, ast.operator, ast.unaryop,
                                      ast.boolop, ast.cmpop))]


def _offset(node: ast.AST, base: int) -> int:
    return base + getattr(node, "col_offset", 0)


def _suggest(name: str, candidates: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, sorted(candidates), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _operator_offset(text: str, left: ast.AST, right: ast.AST, base: int) -> int:
    """The column of the operator between two operands (after any closing parentheses)."""
    start = getattr(left, "end_col_offset", None)
    end = getattr(right, "col_offset", None)
    if start is None or end is None or getattr(left, "end_lineno", 1) != 1:
        return base + getattr(left, "col_offset", 0)
    for index in range(start, min(end, len(text))):
        if text[index] not in " )":
            return base + index
    return base + start


def _check_tree(tree: ast.Expression, names: Mapping[str, object], base: int, text: str) -> None:
    """Check depth and every construct, without building anything (iterative)."""
    known = set(names) | {"pi"}
    stack: list[tuple[ast.AST, int, int]] = [(tree.body, 1, 0)]
    while stack:
        node, depth, calls = stack.pop()
        where = _offset(node, base)
        if depth > MAX_DEPTH:
            raise ExpressionError(f"expression is nested too deeply (more than {MAX_DEPTH} levels)", where)
        kind = type(node)
        if kind in _REFUSED_NODES:
            raise ExpressionError(_REFUSED_NODES[kind], where)
        children = _children(node)
        if isinstance(node, ast.Constant):
            _literal(node, base)  # checks only, cheap
        elif isinstance(node, ast.Name):
            _check_name(node.id, known, where)
        elif isinstance(node, ast.BinOp):
            if _chain_group(node) is not None:
                first, rest = _chain(node)
            else:
                first, rest = node.left, [(node.op, node.right)]
            left = first
            for op, right in rest:
                message = _BINOPS.get(type(op), f"the operator {type(op).__name__} is not allowed")
                if message is not None:
                    raise ExpressionError(message, _operator_offset(text, left, right, base))
                left = right
        elif isinstance(node, ast.UnaryOp):
            message = _UNARYOPS.get(type(node.op), f"the operator {type(node.op).__name__} is not allowed")
            if message is not None:
                raise ExpressionError(message, where)
        elif isinstance(node, ast.Call):
            _check_call(node, names, base)
            children = list(node.args)  # func is a checked bare name
            calls += 1
            if calls > MAX_CALL_DEPTH:
                raise ExpressionError(_CALL_DEPTH_MESSAGE, where)
        else:
            raise ExpressionError(f"{kind.__name__} is not allowed", where)
        for child in reversed(children):
            stack.append((child, depth + 1, calls))


_CALL_DEPTH_MESSAGE = (f"function calls are nested too deeply (more than {MAX_CALL_DEPTH} levels); "
                       f"no physical model needs that many: simplify the expression")


def _check_name(name: str, known: set[str], where: int) -> None:
    if name.startswith("__"):
        raise ExpressionError(f"name '{name}' is not allowed (dunder names are refused)", where)
    if name in known:
        return
    if name in FUNCTIONS:
        raise ExpressionError(f"function '{name}' must be called, e.g. {name}(x)", where)
    raise ExpressionError(f"unknown name '{name}'" + _suggest(name, known | set(FUNCTIONS)), where)


def _check_call(node: ast.Call, names: Mapping[str, object], base: int) -> None:
    where = _offset(node, base)
    func = node.func
    if not isinstance(func, ast.Name):
        if type(func) in _REFUSED_NODES:
            raise ExpressionError(_REFUSED_NODES[type(func)], _offset(func, base))
        raise ExpressionError("only the functions " + ", ".join(FUNCTIONS)
                              + " may be called, by their bare name", where)
    name = func.id
    if name.startswith("__"):
        raise ExpressionError(f"call of '{name}' is not allowed (dunder names are refused)", where)
    if name not in FUNCTIONS:
        if name in names or name == "pi":
            raise ExpressionError(f"'{name}' is not a function", where)
        raise ExpressionError(f"unknown function '{name}'" + _suggest(name, FUNCTIONS), where)
    if node.keywords:
        raise ExpressionError(f"keyword arguments are not allowed (in the call of {name})",
                              _offset(node.keywords[0], base))
    for arg in node.args:
        if isinstance(arg, ast.Starred):
            raise ExpressionError("starred arguments are not allowed", _offset(arg, base))
    arity = ARITY[name]
    if len(node.args) != arity:
        plural = "argument" if arity == 1 else "arguments"
        raise ExpressionError(f"{name}() takes {arity} {plural} ({len(node.args)} given)", where)


def _literal(node: ast.Constant, base: int) -> sympy.Rational:
    """The exact value of a numeric literal; the text of floats is read as a decimal."""
    where = _offset(node, base)
    value = node.value
    if isinstance(value, bool):
        raise ExpressionError("booleans are not allowed", where)
    if value is None:
        raise ExpressionError("None is not allowed", where)
    if isinstance(value, str):
        raise ExpressionError("strings are not allowed", where)
    if isinstance(value, bytes):
        raise ExpressionError("bytes are not allowed", where)
    if isinstance(value, complex):
        raise ExpressionError("complex numbers are not allowed", where)
    if value is Ellipsis:
        raise ExpressionError("'...' is not allowed", where)
    if isinstance(value, int):
        if abs(value) >= 10 ** MAX_DIGITS:
            raise ExpressionError(f"integer literal has more than {MAX_DIGITS} digits", where)
        return sympy.Integer(value)
    if isinstance(value, float):
        text = getattr(node, "_ibismc_text", None)
        if text is None:
            raise ExpressionError("number literal could not be read", where)
        return _decimal(text, where)
    raise ExpressionError(f"constant {type(value).__name__} is not allowed", where)


def _decimal(text: str, where: int) -> sympy.Rational:
    text = text.replace("_", "").lower()
    mantissa, _, exponent_text = text.partition("e")
    try:
        exponent = int(exponent_text) if exponent_text else 0
    except ValueError:
        raise ExpressionError(f"malformed number '{text}'", where) from None
    digits = mantissa.replace(".", "").lstrip("0")
    if len(digits) > MAX_DIGITS:
        raise ExpressionError(f"number literal has more than {MAX_DIGITS} digits", where)
    if abs(exponent) > MAX_LITERAL_EXPONENT:
        raise ExpressionError(f"number literal exponent is out of range (|e| > {MAX_LITERAL_EXPONENT})", where)
    try:
        fraction = Fraction(mantissa or "0") * Fraction(10) ** exponent
    except (ValueError, ZeroDivisionError):
        raise ExpressionError(f"malformed number '{text}'", where) from None
    return sympy.Rational(fraction.numerator, fraction.denominator)


def _annotate_float_texts(tree: ast.AST, text: str) -> None:
    """Attach the source text of each float literal (ASCII, one line, so offsets are columns)."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, float):
            start, end = node.col_offset, getattr(node, "end_col_offset", None)
            if end is not None and getattr(node, "end_lineno", 1) == getattr(node, "lineno", 1):
                node._ibismc_text = text[start:end]  # type: ignore[attr-defined]


def _bits(value: sympy.Rational) -> int:
    return max(int(value.p).bit_length(), int(value.q).bit_length())


def _check_value(value: sympy.Basic, where: int) -> sympy.Basic:
    if value in _BAD_VALUES:
        raise ExpressionError("expression is undefined or infinite (e.g. a division by zero)", where)
    if isinstance(value, sympy.Rational) and _bits(value) > MAX_NUMBER_BITS:
        raise ExpressionError("number is too large", where)
    return value


def _prepare(text: str | int | float) -> str:
    if isinstance(text, bool):
        raise ExpressionError("expected an expression, got a boolean")
    if text is None:
        raise ExpressionError("expected an expression, got nothing (null)")
    if isinstance(text, int):
        if abs(text) >= 10 ** MAX_DIGITS:
            raise ExpressionError(f"integer has more than {MAX_DIGITS} digits")
        return str(text)
    if isinstance(text, float):
        if not math.isfinite(text):
            raise ExpressionError("number is not finite")
        return repr(text)
    if not isinstance(text, str):
        raise ExpressionError(f"expected an expression, got {type(text).__name__}")
    return text
