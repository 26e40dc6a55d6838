"""sympy -> C99 and sympy -> Python printers for the controller expressions.

The C printer emits precision-neutral code: every numeric constant goes
through the `<NAME>_R(...)` macro (appends `f` under `-D<NAME>_SINGLE`) and
every libm call through a `<NAME>_SIN`-style macro (`sinf` or `sin`), so one
source file serves both precisions.  Symbols are mapped to the names of the
generated function (`p->m`, `p->kappa[0]`, `q[2]`, `chi[1]`, `ref[0]`, locals).
"""

from __future__ import annotations

from typing import Callable, Mapping

import sympy
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import PRECEDENCE
from sympy.printing.pycode import PythonCodePrinter

from ibismc_sym.synthesis.antiderivative import ChebyshevG, SeriesG

__all__ = ["MAX_UNROLLED_POWER", "C_FUNCTIONS", "float_literal", "series_of", "series_context", "CPrinter",
           "PyPrinter"]

# Largest |integer exponent| printed as repeated multiplication.
MAX_UNROLLED_POWER = 8

# sympy function -> C libm base name (the single-precision variant appends f).
C_FUNCTIONS = {
    "sin": "sin", "cos": "cos", "tan": "tan", "asin": "asin", "acos": "acos", "atan": "atan",
    "atan2": "atan2", "sinh": "sinh", "cosh": "cosh", "tanh": "tanh", "asinh": "asinh",
    "acosh": "acosh", "atanh": "atanh", "exp": "exp", "log": "log", "Abs": "fabs",
    "sqrt": "sqrt", "pow": "pow", "fmax": "fmax", "fmin": "fmin",
}


def float_literal(value: float) -> str:
    """Shortest round-trip decimal of a double, always with a '.' or an exponent.

    Parameters
    ----------
    value : float
        Anything `float` accepts (int, numpy scalar, sympy number).

    Returns
    -------
    str
        ``repr(float(value))``, e.g. ``"1.0"``, ``"0.1"``, ``"1e-08"``.

    Raises
    ------
    ValueError
        `value` is infinite or NaN (C has no literal for it).
    """
    text = repr(float(value))
    if "inf" in text or "nan" in text:
        raise ValueError(f"non-finite constant {value}")
    return text


def series_of(exprs) -> ChebyshevG | None:
    """The Chebyshev series of G in the expressions (a `SeriesG`), or None where G has a closed form.

    Parameters
    ----------
    exprs : iterable of sympy.Expr

    Returns
    -------
    ChebyshevG or None
        Without its error bounds (the regular form keeps those).
    """
    for e in exprs:
        for g in sympy.sympify(e).atoms(SeriesG):
            return g.series
    return None


def series_context(s: ChebyshevG | None) -> dict | None:
    """G's Chebyshev series for the templates' _g_series.*.j2 (None where G has a closed form): the
    map to [-1, 1] and the coefficients, each as `float_literal` prints it.

    Parameters
    ----------
    s : ChebyshevG or None

    Returns
    -------
    dict or None
        ``mid``, ``scale``, ``coefficients`` (texts), ``bound`` (the error bound, "-" where not
        known), ``degree``, ``lo`` and ``hi``.
    """
    if s is None:
        return None
    return {"mid": float_literal(s.mid), "scale": float_literal(s.scale),
            "coefficients": [float_literal(c) for c in s.coefficients],
            "bound": f"{s.error_bound:.3g}" if s.error_bound == s.error_bound else "-",
            "degree": len(s.coefficients) - 1, "lo": f"{s.lo:.6g}", "hi": f"{s.hi:.6g}"}


class _ControllerPrinting:
    """What the C and Python printers share: symbol names, constants through `_constant`,
    functions through `_call(base, *args)` with libm base names, nested fmax/fmin."""

    language = ""
    names: dict[sympy.Symbol, str]
    _print: Callable[..., str]  # sympy's Printer._print, from the printer this is mixed into

    def _constant(self, value) -> str:
        raise NotImplementedError

    def _call(self, base: str, *args: str) -> str:
        raise NotImplementedError

    def _print_Symbol(self, expr):
        try:
            return self.names[expr]
        except KeyError:
            raise ValueError(f"no {self.language} name for symbol {expr}") from None

    _print_Dummy = _print_Symbol  # the internal symbols (ibismc_sym.core.symbols) are Dummies

    def _print_Integer(self, expr):
        return self._constant(int(expr))

    def _print_Rational(self, expr):
        return self._constant(float(expr))

    _print_Float = _print_NumberSymbol = _print_Rational
    _print_Pi = _print_E = _print_Exp1 = _print_NumberSymbol

    def _print_Zero(self, expr):
        return self._constant(0.0)

    def _print_One(self, expr):
        return self._constant(1.0)

    def _print_NegativeOne(self, expr):
        return "-" + self._constant(1.0)

    def _print_Half(self, expr):
        return self._constant(0.5)

    def _print_Function(self, expr):
        name = type(expr).__name__
        if name not in C_FUNCTIONS:
            raise ValueError(f"no {self.language} function for {name}")
        return self._call(C_FUNCTIONS[name], *(self._print(a) for a in expr.args))

    _print_sin = _print_cos = _print_tan = _print_asin = _print_acos = _print_atan = _print_Function
    _print_atan2 = _print_sinh = _print_cosh = _print_tanh = _print_asinh = _print_Function
    _print_acosh = _print_atanh = _print_exp = _print_log = _print_Abs = _print_Function

    def _nested(self, base: str, args) -> str:
        args = sorted(args, key=sympy.default_sort_key)
        text = self._print(args[-1])
        for a in reversed(args[:-1]):
            text = self._call(base, self._print(a), text)
        return text

    def _print_Max(self, expr):
        return self._nested("fmax", expr.args)

    def _print_Min(self, expr):
        return self._nested("fmin", expr.args)


def _split_sum(text: str) -> list[tuple[str, str]]:
    """A printed sum as (sign, term) pairs: split at the top-level " + " and " - " (the spaces
    sympy puts around a binary sign; a unary minus and `p->x` have none), the leading sign kept."""
    parts, depth, start, sign = [], 0, 0, ""
    if text.startswith("-"):
        sign, start = "-", 1
    i = start
    while i < len(text):
        c = text[i]
        if c == "(":
            depth += 1
        elif c == ")":
            depth -= 1
        elif depth == 0 and text.startswith((" + ", " - "), i):
            parts.append((sign, text[start:i]))
            sign, start = text[i:i + 3], i + 3
            i += 3
            continue
        i += 1
    parts.append((sign, text[start:]))
    return parts


def _is_product(term: str) -> bool:
    """Whether a printed term's outermost operator is * or / (outside every parenthesis)."""
    depth = 0
    for c in term:
        if c == "(":
            depth += 1
        elif c == ")":
            depth -= 1
        elif depth == 0 and c in "*/":
            return True
    return False


class CPrinter(_ControllerPrinting, C99CodePrinter):
    """C99 printer with precision-neutral constants and math macros.

    Parameters
    ----------
    prefix : str
        The controller's C prefix (its macros are ``<PREFIX>_...``).
    names : mapping of sympy.Symbol to str
        The C expression each symbol prints as.
    own_atanh : bool, optional
        atanh as the controller template's ``<prefix>_atanh`` (see `_print_atanh`).
    sign_function : bool, optional
        sign(v) as a call of the controller template's ``<prefix>_sign`` (`uses_sign` records it).
    """

    language = "C"

    def __init__(self, prefix: str, names: Mapping[sympy.Symbol, str], own_atanh: bool = False,
                 sign_function: bool = False):
        super().__init__({"contract": False})
        self.sign_function = sign_function
        self.uses_sign = False
        self.own_atanh = own_atanh  # atanh as the controller template's <prefix>_atanh (see _print_atanh)
        self.prefix = prefix.upper()
        self.names = dict(names)
        self.used_functions: set[str] = set()
        self.own_atanh_functions: set[str] = set()  # what the template's own atanh calls besides fabs

    def _constant(self, value) -> str:
        return f"{self.prefix}_R({float_literal(value)})"

    # --- functions ----------------------------------------------------------
    def _call(self, base: str, *args) -> str:
        self.used_functions.add(base)
        return f"{self.prefix}_{base.upper()}({', '.join(args)})"

    def _print_sign(self, expr):
        if self.sign_function:
            # the controller template's <prefix>_sign: +1, -1 or 0 (0 for NaN), the same operations
            # as below without a boolean in arithmetic (MISRA C:2012 rules 10.1, 10.8)
            self.uses_sign = True
            return f"{self.prefix.lower()}_sign({self._print(expr.args[0])})"
        a = self.parenthesize(expr.args[0], PRECEDENCE["Relational"] + 1)
        return f"(({self.prefix.lower()}_real)(({a} > 0) - ({a} < 0)))"

    def _print_Add(self, expr, order=None):
        # sympy's order and signs (the C sums exactly as before), each product or quotient in
        # parentheses: the precedence is explicit (MISRA C:2012 rule 12.1)
        text = super()._print_Add(expr, order=order)
        out = []
        for sign, term in _split_sum(text):
            if not _is_product(term):
                out.append(sign + term)
            elif sign == "-":  # a leading unary minus stays inside: (-a*b) parses as before
                out.append(f"(-{term})")
            else:
                out.append(f"{sign}({term})")
        return "".join(out)

    def _print_atanh(self, expr):
        if not self.own_atanh:
            return self._print_Function(expr)
        # the controller template's <name>_atanh: its own through log (the default in double) or
        # libm's, by <NAME>_OWN_ATANH; the template defines it wherever "atanh" is a used function
        self.used_functions.update({"atanh", "fabs"})
        self.own_atanh_functions.update({"log", "copysign"})
        return f"{self.prefix.lower()}_atanh({self._print(expr.args[0])})"

    def _print_SeriesG(self, expr):
        # the controller template defines <name>_g_series, Clenshaw's recurrence on G's Chebyshev series
        return f"{self.prefix.lower()}_g_series({self._print(expr.args[0])})"

    def _print_FloorB(self, expr):
        # the template defines the macro (design.singular floor): b, or +-b_min where |b| < b_min
        self.used_functions.add("fabs")
        return f"{self.prefix}_FLOOR_B({self._print(expr.args[0])}, {self._print(expr.args[1])})"

    def _den(self, text: str) -> str:
        """A denominator, guarded: exact 0 becomes NaN, so no division by zero ever executes."""
        return f"{self.prefix}_DEN({text})"

    def _power(self, base, n: int) -> str:
        b = self.parenthesize(base, PRECEDENCE["Mul"], strict=True)
        return "*".join([b] * n)

    def _print_Pow(self, expr):
        base, exp = expr.args
        if exp.is_Integer and 0 < abs(int(exp)) <= MAX_UNROLLED_POWER:
            product = self._power(base, abs(int(exp)))
            if int(exp) > 0:
                return product if int(exp) == 1 else f"({product})"
            return f"{self._constant(1.0)}/{self._den(product)}"
        if exp == sympy.S.Half:
            return self._call("sqrt", self._print(base))
        if exp == -sympy.S.Half:
            return f"{self._constant(1.0)}/{self._den(self._call('sqrt', self._print(base)))}"
        return self._call("pow", self._print(base), self._print(exp))

    def _print_Mul(self, expr):
        c, rest = expr.as_coeff_Mul()
        sign = ""
        if c.is_number and c < 0:
            c, sign = -c, "-"
        num, den = [], []
        for f in rest.as_ordered_factors():
            if f.is_Pow and f.exp.is_Rational and f.exp.is_negative and (
                    f.exp.is_Integer and abs(int(f.exp)) <= MAX_UNROLLED_POWER or f.exp == -sympy.S.Half):
                den.append(sympy.Pow(f.base, -f.exp, evaluate=False) if f.exp != -1 else f.base)
            else:
                num.append(f)
        parts = [] if c == 1 else [self._print(c)]
        parts += [self.parenthesize(f, PRECEDENCE["Mul"], strict=False) for f in num]
        text = "*".join(parts) or self._constant(1.0)
        if den:
            d = "*".join(self.parenthesize(f, PRECEDENCE["Mul"], strict=False) for f in den)
            text = f"{text}/{self._den(d)}"
        return sign + text


class PyPrinter(_ControllerPrinting, PythonCodePrinter):
    """Python printer for scalars (`math`) or numpy arrays (`np`), the same numeric choices as the C.

    Parameters
    ----------
    names : mapping of sympy.Symbol to str
        The Python expression each symbol prints as.
    numpy : bool
        Print for numpy arrays (else for floats, with `math`).
    """

    language = "Python"

    def __init__(self, names: Mapping[sympy.Symbol, str], numpy: bool):
        super().__init__({"fully_qualified_modules": True, "standard": "python3"})
        self.names = dict(names)
        self.numpy = numpy

    def _constant(self, value) -> str:
        return float_literal(value)

    def _call(self, base: str, *args: str) -> str:
        if base in ("fmax", "fmin") and not self.numpy:
            return f"_{base}({', '.join(args)})"  # math has no fmax: the module defines _fmax
        return self._fn(base, *args)

    def _fn(self, name: str, *args) -> str:
        if self.numpy:
            npname = {"asin": "arcsin", "acos": "arccos", "atan": "arctan", "atan2": "arctan2",
                      "asinh": "arcsinh", "acosh": "arccosh", "atanh": "arctanh", "fabs": "abs"}.get(name, name)
            return f"np.{npname}({', '.join(args)})"
        return f"math.{name}({', '.join(args)})"

    def _print_sign(self, expr):
        a = self._print(expr.args[0])
        return f"np.sign({a})" if self.numpy else f"_sign({a})"

    def _print_SeriesG(self, expr):
        # the module defines _g_series (Clenshaw's recurrence on G's Chebyshev series, floats and arrays)
        return f"_g_series({self._print(expr.args[0])})"

    def _print_FloorB(self, expr):
        # the module defines _floor_b and _floor_b_np (design.singular floor)
        b, m = (self._print(a) for a in expr.args)
        return f"_floor_b_np({b}, {m})" if self.numpy else f"_floor_b({b}, {m})"

    def _print_Pow(self, expr, rational=False):
        base, exp = expr.args
        if exp.is_Integer and 0 < abs(int(exp)) <= MAX_UNROLLED_POWER:
            b = self.parenthesize(base, PRECEDENCE["Mul"], strict=True)
            product = "*".join([b] * abs(int(exp)))
            if int(exp) > 0:
                return product if int(exp) == 1 else f"({product})"
            return f"1.0/{product if int(exp) == -1 else '(' + product + ')'}"
        if exp == sympy.S.Half:
            return self._fn("sqrt", self._print(base))
        if exp == -sympy.S.Half:
            return f"1.0/{self._fn('sqrt', self._print(base))}"
        if self.numpy:
            return f"np.power({self._print(base)}, {self._print(exp)})"
        return f"math.pow({self._print(base)}, {self._print(exp)})"

    def _print_Mul(self, expr):
        c, rest = expr.as_coeff_Mul()
        if c.is_Rational and not c.is_Integer and rest is not sympy.S.One:
            sign = "-" if c < 0 else ""
            return f"{sign}{float_literal(abs(float(c)))}*{self.parenthesize(rest, PRECEDENCE['Mul'])}"
        return super()._print_Mul(expr)
