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
import difflib
import math
import warnings
from dataclasses import dataclass
from fractions import Fraction
from types import MappingProxyType
from typing import Callable, Iterable, Mapping

import sympy

__all__ = ["MAX_LENGTH", "MAX_DEPTH", "MAX_CALL_DEPTH", "MAX_EXPONENT", "MAX_DIGITS",
           "MAX_LITERAL_EXPONENT", "MAX_NUMBER_BITS", "FUNCTIONS", "ARITY", "DOMAIN_FUNCTIONS",
           "ExpressionError", "DomainCall", "ParsedExpression", "parse_expression", "parse_with_calls",
           "parse_number", "function_depth", "NONSMOOTH_WIDTH", "nonsmooth_message", "nonsmooth_calls"]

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


# --- refused constructs -------------------------------------------------------------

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


# --- literals -----------------------------------------------------------------------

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


# --- building -------------------------------------------------------------------------

def _bits(value: sympy.Rational) -> int:
    return max(int(value.p).bit_length(), int(value.q).bit_length())


def _check_value(value: sympy.Basic, where: int) -> sympy.Basic:
    if value in _BAD_VALUES:
        raise ExpressionError("expression is undefined or infinite (e.g. a division by zero)", where)
    if isinstance(value, sympy.Rational) and _bits(value) > MAX_NUMBER_BITS:
        raise ExpressionError("number is too large", where)
    return value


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


# --- non-smooth functions ----------------------------------------------------------------

# The design differentiates the dynamics (x4*, then sigma'), so the plant's expressions must be
# smooth in the state; these two are accepted by the parser (a reference or a simulated
# disturbance may use them) and refused in the dynamics, the definitions and input.u.
NONSMOOTH_WIDTH = "0.01"


def _wrapped(argument: str) -> str:
    return argument if argument.replace("_", "").isalnum() else f"({argument})"


def nonsmooth_message(name: str, argument: str, in_input: bool = False) -> str:
    """Why sign() or abs() of a state-dependent argument is refused, and the smooth form to write.

    Parameters
    ----------
    name : "sign" or "abs".
    argument : the argument's text.
    in_input : the call is in the physical input map (input.u) rather than the dynamics.

    Returns
    -------
    str
        One sentence: the reason and the smooth replacement, with its width.
    """
    a, w = _wrapped(argument), NONSMOOTH_WIDTH
    why = (f"the physical input would jump or kink where {argument} = 0 (chatter at rest with a "
           f"measured velocity; its derivative du/dq is undefined there)" if in_input else
           f"the design differentiates the dynamics (x4*, sigma'), so the law would be undefined "
           f"where {argument} = 0")
    if name == "sign":
        return (f"sign({argument}) is not smooth: Coulomb friction Fc*sign(v) jumps at v = 0, and "
                f"{why}; write the smooth form tanh({a}/{w}) (width {w} in the units of "
                f"{argument}: within 1% of sign({argument}) for |{argument}| > 2.65*{w}; choose the width "
                f"from the rig's stiction data), see docs/friction.md")
    return (f"abs({argument}) is not smooth at {argument} = 0, and {why}; write sqrt({a}**2 + {w}**2) "
            f"(within {w} of |{argument}|) or {a}*tanh({a}/{w}), see docs/friction.md")


def nonsmooth_calls(text: str) -> list[tuple[str, int, str]]:
    """Calls of sign() and abs() in an expression's text, as (name, 0-based column, argument text).

    The text is assumed to parse (it was accepted by parse_expression); otherwise the list is
    empty.

    Parameters
    ----------
    text : str
        The expression's text (an int or float gives no calls).

    Returns
    -------
    list of tuple of (str, int, str)
        One (name, column, argument text) per call of sign() or abs() with one argument,
        sorted by column; empty where the text does not parse.
    """
    try:
        source = _prepare(text)
    except ExpressionError:
        return []
    line = source.translate(str.maketrans("\t\n\r\f\v", "     "))
    stripped = line.lstrip(" ")
    base = len(line) - len(stripped)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tree = ast.parse(stripped, mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError, OverflowError):
        return []
    found = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id in ("sign", "abs") and len(node.args) == 1):
            argument = ast.get_source_segment(stripped, node.args[0]) or "..."
            found.append((node.func.id, base + node.col_offset, argument))
    return sorted(found, key=lambda f: f[1])
