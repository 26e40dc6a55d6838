"""Tests of the safe expression parser (ibismc_sym.model.expressions)."""

from __future__ import annotations

import re
import time

import pytest
import sympy
from hypothesis import given, settings
from hypothesis import strategies as st

from ibismc_sym.model.expressions import (
    FUNCTIONS,
    MAX_CALL_DEPTH,
    MAX_DEPTH,
    MAX_EXPONENT,
    MAX_LENGTH,
    ExpressionError,
    parse_expression,
    parse_number,
)

x, y, Xi, theta = sympy.symbols("x y Xi theta", real=True)
NAMES = {"x": x, "y": y, "Xi": Xi, "theta": theta}


def parse(text):
    return parse_expression(text, NAMES)


@pytest.mark.parametrize("text, expected", [
    ("4/(3*Xi)", 4 / (3 * Xi)),
    ("x + y*2 - 3", x + 2 * y - 3),
    ("-x**2", -x**2),
    ("+x", x),
    ("(x + 1)**3", (x + 1)**3),
    ("sin(theta)*cos(theta)", sympy.sin(theta) * sympy.cos(theta)),
    ("atan2(y, x)", sympy.atan2(y, x)),
    ("abs(x) + sign(y)", sympy.Abs(x) + sympy.sign(y)),
    ("sqrt(x) + exp(x) + log(y)", sympy.sqrt(x) + sympy.exp(x) + sympy.log(y)),
    ("tanh(x) + asinh(y) + acosh(x) + atanh(y)",
     sympy.tanh(x) + sympy.asinh(y) + sympy.acosh(x) + sympy.atanh(y)),
    ("pi/4", sympy.pi / 4),
    ("x**0.5", sympy.sqrt(x)),
    ("x**(1/3)", x**sympy.Rational(1, 3)),
    ("2**x", 2**x),
    ("x - y - x", -y),
    ("x/y/2", x / (2 * y)),
    ("  x +\n 1", x + 1),
])
def test_ordinary_expressions(text, expected):
    result = parse(text)
    assert isinstance(result, sympy.Basic)
    assert result == expected


@pytest.mark.parametrize("text, expected", [
    ("0.23", sympy.Rational(23, 100)),
    ("1e-3", sympy.Rational(1, 1000)),
    ("2.5E2", sympy.Integer(250)),
    (".5", sympy.Rational(1, 2)),
    ("1_000.25", sympy.Rational(4001, 4)),
    ("0.1 + 0.2", sympy.Rational(3, 10)),
    (0.23, sympy.Rational(23, 100)),
    (7, sympy.Integer(7)),
])
def test_exact_rationals(text, expected):
    result = parse(text)
    assert result == expected
    assert isinstance(result, sympy.Rational)


def test_names_map_to_given_objects():
    expr = 4 * x + 1
    assert parse_expression("2*Y", {"Y": expr}) == 8 * x + 2


def test_pi_can_be_shadowed_by_names():
    assert parse_expression("pi", {"pi": x}) == x
    assert parse_expression("pi", {}) == sympy.pi


def test_functions_table():
    assert set(FUNCTIONS) == {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh",
                              "tanh", "asinh", "acosh", "atanh", "exp", "log", "sqrt", "abs", "sign"}
    assert FUNCTIONS["abs"] is sympy.Abs and FUNCTIONS["sign"] is sympy.sign


MARKER_CODE = [
    "__import__('os').system('touch {m}')",
    "__import__('os')",
    "open('{m}', 'w')",
    "exec(\"open('{m}', 'w')\")",
    "eval(\"open('{m}', 'w')\")",
    "().__class__.__base__.__subclasses__()",
    "sin.__globals__",
    "[open('{m}', 'w') for i in x]",
    "(lambda: open('{m}', 'w'))()",
    "x if open('{m}', 'w') else y",
]


@pytest.mark.parametrize("template", MARKER_CODE)
def test_code_is_refused_without_side_effect(template, tmp_path):
    marker = tmp_path / "pwned"
    with pytest.raises(ExpressionError):
        parse(template.format(m=marker))
    assert not marker.exists()


@pytest.mark.parametrize("text, fragment", [
    ("().__class__", "attribute"),
    ("x.real", "attribute"),
    ("a[0]", "subscript"),
    ("x[0]", "subscript"),
    ("lambda: 1", "lambda"),
    ("[i for i in x]", "comprehension"),
    ("{}", "dict"),
    ("[x]", "list"),
    ("(x, y)", "tuple"),
    ("{x}", "set"),
    ('"s"', "string"),
    ("b'x'", "bytes"),
    ("f'{x}'", "f-string"),
    ("sin(x=1)", "keyword"),
    ("sin(*x)", "starred"),
    ("x if y else x", "conditional"),
    ("x < y", "comparison"),
    ("x and y", "boolean"),
    ("not x", "not"),
    ("(y := 1)", "':='"),
    ("2j", "complex"),
    ("x // y", "'//'"),
    ("x % y", "'%'"),
    ("x @ y", "'@'"),
    ("x ^ y", "'^'"),
    ("x | y", "'|'"),
    ("x & y", "'&'"),
    ("x << y", "'<<'"),
    ("~x", "'~'"),
    ("__import__", "dunder"),
    ("__import__('os')", "dunder"),
    ("x(1)", "not a function"),
    ("(x + 1)(2)", "may be called"),
    ("sin", "must be called"),
    ("sin(x, y)", "takes 1 argument"),
    ("atan2(x)", "takes 2 arguments"),
    ("True", "boolean"),
    ("None", "None"),
    ("...", "'...'"),
    ("1" * 31, "30 digits"),
    ("1e999", "out of range"),
    ("x +", "syntax error"),
    ("", "empty"),
    ("   ", "empty"),
    ("x # comment", "comment"),
    ("\u03b8", "not allowed"),
    ("x\x00", "not allowed"),
])
def test_refused_constructs(text, fragment):
    with pytest.raises(ExpressionError) as info:
        parse(text)
    assert fragment in info.value.message
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("value", [True, False, None])
def test_yaml_booleans_and_null_are_refused(value):
    with pytest.raises(ExpressionError, match="expected an expression"):
        parse(value)


def test_boolean_message():
    with pytest.raises(ExpressionError) as info:
        parse(True)
    assert info.value.message == "expected an expression, got a boolean"


def test_unknown_name_suggestion_and_offset():
    with pytest.raises(ExpressionError) as info:
        parse("-m + thetaa")
    # 'm' comes first
    assert info.value.message == "unknown name 'm'"
    assert info.value.offset == 1
    with pytest.raises(ExpressionError) as info:
        parse("2*x + cos(thetaa)")
    assert info.value.message == "unknown name 'thetaa' (did you mean 'theta'?)"
    assert info.value.offset == 10


def test_unknown_name_without_suggestion():
    with pytest.raises(ExpressionError) as info:
        parse("foo")
    assert info.value.message == "unknown name 'foo'"


def test_unknown_function_suggestion():
    with pytest.raises(ExpressionError) as info:
        parse("x + sinn(x)")
    assert info.value.message == "unknown function 'sinn' (did you mean 'sin'?)"
    assert info.value.offset == 4


def test_syntax_error_offset():
    with pytest.raises(ExpressionError) as info:
        parse("x + (y")
    assert info.value.message.startswith("syntax error")
    with pytest.raises(ExpressionError) as info:
        parse("x y")
    assert info.value.offset == 0 or info.value.offset == 2


def test_operator_offset():
    with pytest.raises(ExpressionError) as info:
        parse("(x) % y")
    assert info.value.offset == 4


def test_leading_space_offset():
    with pytest.raises(ExpressionError) as info:
        parse("   foo")
    assert info.value.offset == 3


@pytest.mark.parametrize("text", ["1/0", "x/(x - x)", "0**-1", "log(0)", "atan2(0, 0)", "1/(2*0)"])
def test_division_by_zero_and_undefined(text):
    with pytest.raises(ExpressionError):
        parse(text)


def test_division_by_zero_message():
    with pytest.raises(ExpressionError) as info:
        parse("x + 1/0")
    assert info.value.message == "division by zero"
    assert info.value.offset == 6


@pytest.mark.parametrize("text", ["9**9**9**9", "2**1000", "x**65", "x**(-65)", "x**(1/65)",
                                  "(10**29)**64", "((9**64)**64)**64", "x**(2**7)", "x**(7*pi*pi)"])
def test_power_bounds_refused_quickly(text):
    start = time.perf_counter()
    with pytest.raises(ExpressionError):
        parse(text)
    assert time.perf_counter() - start < 1.0


@pytest.mark.parametrize("text, expected", [
    ("x**64", x**64), ("x**-64", x**-64), ("2**64", sympy.Integer(2)**64),
    ("x**(63/64)", x**sympy.Rational(63, 64)), ("x**y", x**y), ("x**pi", x**sympy.pi),
])
def test_power_bounds_accepted(text, expected):
    assert parse(text) == expected


@pytest.mark.parametrize("text", [
    "(" * 10000 + "1" + ")" * 10000,
    "(x + " * 150 + "x" + ")" * 150,
    "-" * 100000 + "1",
    "-" * 3000 + "1",
    "-" * (MAX_DEPTH + 5) + "x",
    "sin(" * (MAX_DEPTH + 5) + "x" + ")" * (MAX_DEPTH + 5),
    "x**" * 1000 + "x",
])
def test_deep_nesting_refused(text):
    with pytest.raises(ExpressionError):
        parse(text)


def test_redundant_parentheses_are_harmless():
    assert parse("(" * 150 + "x" + ")" * 150) == x


def test_nesting_within_bound_accepted():
    depth = MAX_DEPTH // 2 - 1
    assert parse("-(" * depth + "x" + ")" * depth) is not None


def test_function_calls_nested_within_the_bound_are_accepted():
    assert parse("sin(" * MAX_CALL_DEPTH + "x" + ")" * MAX_CALL_DEPTH) is not None


@pytest.mark.parametrize("depth", [MAX_CALL_DEPTH + 1, 55])
def test_function_calls_nested_too_deeply_are_refused_at_the_first_call_too_deep(depth):
    text = "2*" + "sin(" * depth + "x" + ")" * depth
    too_deep = rf"function calls are nested too deeply \(more than {MAX_CALL_DEPTH}"
    with pytest.raises(ExpressionError, match=too_deep) as err:
        parse(text)
    assert err.value.offset == 2 + 4 * MAX_CALL_DEPTH  # the sin( one level beyond the bound


def test_function_calls_nested_through_definitions_count():
    """A chain split into definitions is as deep as the chain: each definition brings its depth."""
    inner = parse("sin(" * 5 + "x" + ")" * 5)
    names = {"D": inner, "x": x}
    assert parse_expression("cos(cos(cos(D)))", names) is not None
    with pytest.raises(ExpressionError, match="counting the definitions it uses") as err:
        parse_expression("1 + cos(cos(cos(cos(D))))", names)
    assert err.value.offset == 4


def test_long_chains_are_not_deep():
    assert parse(" + ".join(["x"] * 500)) == 500 * x
    assert parse("*".join(["x"] * 30)) == x**30


def test_very_long_input_refused():
    text = "+".join(["x"] * (MAX_LENGTH // 2 + 10))
    assert len(text) > MAX_LENGTH
    with pytest.raises(ExpressionError, match="too long"):
        parse(text)
    with pytest.raises(ExpressionError):
        parse("1" * 10**6)


def test_constants_are_bounded():
    assert MAX_EXPONENT == 64 and MAX_DEPTH == 60 and MAX_LENGTH == 4000
    with pytest.raises(ExpressionError):
        parse(10**40)
    with pytest.raises(ExpressionError):
        parse(float("inf"))
    with pytest.raises(ExpressionError):
        parse(float("nan"))


def test_parse_number():
    assert parse_number("pi/4") == pytest.approx(0.7853981633974483)
    assert parse_number(0.23) == 0.23
    assert parse_number("2*3") == 6.0
    assert parse_number(5) == 5.0
    assert isinstance(parse_number(5), float)
    assert parse_number("-sqrt(2)") == pytest.approx(-1.4142135623730951)


@pytest.mark.parametrize("value", ["x", "sqrt(-1)", True, None, "1/0", "exp(exp(exp(exp(10))))", "", "[1]"])
def test_parse_number_refuses(value):
    with pytest.raises(ExpressionError):
        parse_number(value)


TOKENS = ["x", "y", "theta", "sin", "atan2", "pi", "(", ")", "**", "*", "/", "+", "-", "9", "0", "1",
          ".", "e", "_", " ", ",", "[", "]", "'", "\"", "=", ":", "lambda", "if", "else", "//", "%",
          "j", "__", "import", "\n", "\\", "{", "}", "@", "<", "!", "#", "&", "|", "~", ";"]


@settings(max_examples=300, deadline=None)
@given(st.text())
def test_arbitrary_text_raises_only_expression_error(text):
    try:
        result = parse(text)
    except ExpressionError:
        return
    assert isinstance(result, sympy.Basic)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(TOKENS), max_size=40).map("".join))
def test_token_soup_raises_only_expression_error(text):
    try:
        result = parse(text)
    except ExpressionError:
        return
    assert isinstance(result, sympy.Basic)
    assert not result.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.sampled_from(TOKENS), max_size=40).map("".join))
def test_token_soup_parse_number_raises_only_expression_error(text):
    try:
        value = parse_number(text)
    except ExpressionError:
        return
    assert isinstance(value, float)


def test_no_eval_reaches_user_text(monkeypatch):
    import builtins
    import pathlib

    def refuse(*args, **kwargs):
        raise AssertionError("eval/exec called")

    monkeypatch.setattr(builtins, "eval", refuse)
    monkeypatch.setattr(builtins, "exec", refuse)
    assert parse("sin(x)**2 + 0.5*y/Xi - pi") == sympy.sin(x)**2 + y / (2 * Xi) - sympy.pi
    source = (pathlib.Path(__file__).parents[1] / "ibismc_sym" / "model" / "expressions.py").read_text()
    code = source.split('"""', 2)[2]  # after the module docstring
    code = code.replace("ast.parse(", "").replace(".evalf(", "")
    for forbidden in (r"\bsympify\(", r"\bparse_expr\(", r"\beval\(", r"\bexec\(", r"\bS\("):
        assert not re.search(forbidden, code), forbidden
