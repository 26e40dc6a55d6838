"""G, the antiderivative of G' = M12/M22 with G(0) = 0 (paper eq. 3): a closed form where one is found,
else a Chebyshev series on the domain with its error bound.

A closed form comes from sympy's table-driven integration (its Risch and heuristic Risch algorithms
are not tried: on an acrobot's G' they run for minutes).  It is written on its real branch (logs of
values negative all over the interval as log(-A) + i pi, c log(k + s) - c log(k - s) as
2 c atanh(s/k)) and checked against Gauss-Legendre quadrature of G' at 41 points of the interval,
within a tolerance from the quadrature's own error estimate (the 48- and 96-node rules' difference)
and from the rounding of the closed form's evaluation.

Where no closed form is found or the check rejects it, G is a Chebyshev series on the interval:
G' is interpolated at Chebyshev points of a degree doubled until its coefficients decay to round-off,
the interpolant is integrated exactly (G(0) = 0), and the error bound is

    |G - G_series| <= max(|lo|, |hi|) * eps'  +  eps_round,

eps' the interpolant's error on G' (the sum of the coefficients of a fit of twice the degree beyond
those kept, and at least its largest deviation on a fine grid), eps_round the rounding of Clenshaw's
recurrence.  G' = M12/M22 and its derivatives stay exact everywhere (`SeriesG.fdiff`): only G's
value is numeric, so x1 = p1 - G(p2) is within the bound of its exact value; every backend of the
generated code evaluates the same series by the same recurrence (`clenshaw`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import sympy

from ibismc_sym.core.errors import RegularFormError
from ibismc_sym.core.plain import plain
from ibismc_sym.model.loading import Model
from ibismc_sym.synthesis.simplify import compact

__all__ = ["CHECK_POINTS", "INTEGRATE_MAX_OPS", "MAX_DEGREE", "ChebyshevG", "SeriesData", "SeriesG", "clenshaw",
           "quadrature", "closed_form", "chebyshev_series", "antiderivative"]

CHECK_POINTS = 41  # points of the interval where G is compared with quadrature
# sympy's table integration is tried on a G' of at most this many operations: on an acrobot's (26) it
# takes seconds to find nothing, and the bundled models' are 0-8.  A bound on the size, not a clock.
INTEGRATE_MAX_OPS = 20
MAX_DEGREE = 1024  # the interpolant's largest degree: beyond, G' is too rough for a series
_EPS = float(np.finfo(float).eps)


def clenshaw(t: Any, coefficients: tuple[float, ...]) -> Any:
    """sum c_k T_k(t) by Clenshaw's recurrence, in the order every generated backend uses.

    Parameters
    ----------
    t : float or numpy.ndarray
        In [-1, 1].
    coefficients : tuple of float
        c_0, c_1, ...

    Returns
    -------
    float or numpy.ndarray
    """
    c = coefficients
    if len(c) == 1:
        return c[0] + 0.0 * t
    t2 = 2.0 * t
    c0, c1 = c[-2], c[-1]
    for k in range(3, len(c) + 1):
        c0, c1 = c[-k] - c1, c0 + c1 * t2
    return c0 + c1 * t


@dataclass(frozen=True)
class ChebyshevG:
    """G on [lo, hi] as sum c_k T_k(t), t = (p2 - mid) * scale, mid = (lo + hi)/2, scale = 2/(hi - lo).

    Parameters
    ----------
    lo, hi : float
        The interval of the actuated coordinate.
    coefficients : tuple of float
        c_0, c_1, ...
    error_bound : float
        A bound of |G - series| on the interval, and so of the error of x1 = p1 - G(p2).
    derivative_error : float
        The interpolant's error on G' (its coefficients' tail, at least its deviation on a grid).
    """

    lo: float
    hi: float
    coefficients: tuple[float, ...]
    error_bound: float
    derivative_error: float

    @property
    def mid(self) -> float:
        """The interval's centre."""
        return 0.5 * (self.lo + self.hi)

    @property
    def scale(self) -> float:
        """2 / (hi - lo): the map to [-1, 1] is t = (p2 - mid) * scale."""
        return 2.0 / (self.hi - self.lo)

    def __call__(self, p2: Any) -> Any:
        """G at p2 (a float or an array), by `clenshaw`."""
        return clenshaw((p2 - self.mid) * self.scale, self.coefficients)

    def as_dict(self) -> dict[str, Any]:
        """For synthesis.json."""
        return {"kind": "chebyshev", "interval": [self.lo, self.hi], "degree": len(self.coefficients) - 1,
                "coefficients": list(self.coefficients), "error_bound": self.error_bound,
                "error_bound_of": "G, and so of x1 = p1 - G(p2)", "derivative_error": self.derivative_error,
                "evaluation": "Clenshaw's recurrence at t = (p2 - (lo + hi)/2) * 2/(hi - lo)"}


class SeriesData(sympy.Atom):
    """What a `SeriesG` needs beyond its argument: G' (in a dummy t) and the series on [lo, hi].

    An atom, so that no traversal (the CSE of lambdify and of the code generators, xreplace of
    parameter values) reaches inside: G' keeps the model's parameter symbols, and the series is for
    their values in the model file.

    Parameters
    ----------
    g_prime : sympy.Expr
        G' in `t`.
    t : sympy.Symbol
    lo, hi : float
    coefficients : tuple of float
    """

    def __new__(cls, g_prime: sympy.Expr, t: sympy.Symbol, lo: float, hi: float,
                coefficients: tuple[float, ...]) -> SeriesData:
        obj = super().__new__(cls)
        obj._data = (g_prime, t, float(lo), float(hi), tuple(float(c) for c in coefficients))
        return obj

    def __getnewargs__(self) -> tuple:
        return self._data

    def _hashable_content(self) -> tuple:
        return self._data

    def _sympystr(self, printer: Any) -> str:
        return f"SeriesData(degree {len(self._data[4]) - 1} on [{self._data[2]:g}, {self._data[3]:g}])"

    def g_prime(self, x: sympy.Expr) -> sympy.Expr:
        """G' at x, exact."""
        return self._data[0].xreplace({self._data[1]: x})

    @property
    def series(self) -> ChebyshevG:
        """The series (its error bounds are kept by the regular form, not here)."""
        return ChebyshevG(self._data[2], self._data[3], self._data[4], float("nan"), float("nan"))


class SeriesG(sympy.Function):
    """G(x) = the Chebyshev series of its `SeriesData`, with the exact derivative G'(x).

    It prints as G(x); the code generators replace it by their own call
    (ibismc_sym.codegen.law_symbols.GSeries), lambdify by numpy's chebval (Clenshaw's recurrence).

    Parameters
    ----------
    *args : sympy.Expr
        (x, data): the argument x and its `SeriesData`.
    """

    nargs = 2
    is_real = True

    @classmethod
    def eval(cls, *args: Any) -> None:  # stays unevaluated: numbers come from `series`
        return None

    @classmethod
    def of(cls, x: sympy.Expr, g_prime: sympy.Expr, p2: sympy.Symbol, series: ChebyshevG) -> SeriesG:
        """SeriesG at x of G' (in p2) and its series.

        Parameters
        ----------
        x : sympy.Expr
        g_prime : sympy.Expr
        p2 : sympy.Symbol
        series : ChebyshevG

        Returns
        -------
        SeriesG
        """
        t = sympy.Dummy("t", real=True)
        return cls(x, SeriesData(g_prime.xreplace({p2: t}), t, series.lo, series.hi, series.coefficients))

    @property
    def series(self) -> ChebyshevG:
        """The series its data holds."""
        return self.args[1].series

    def fdiff(self, argindex: int = 1) -> sympy.Expr:
        """G'(x), exact."""
        return self.args[1].g_prime(self.args[0])

    def _eval_derivative(self, s: sympy.Symbol) -> sympy.Expr:
        # the series is for the model's parameter values: only its argument is differentiated
        return self.fdiff(1) * sympy.diff(self.args[0], s)

    def _eval_evalf(self, prec: int) -> sympy.Expr | None:
        x = self.args[0].evalf(prec)
        if not x.is_number:
            return None
        return sympy.Float(float(self.series(float(x))), prec)

    def _sympystr(self, printer: Any) -> str:
        return f"G({printer._print(self.args[0])})"

    def _latex(self, printer: Any) -> str:
        return rf"G{{\left({printer._print(self.args[0])} \right)}}"

    def _numpycode(self, printer: Any) -> str:
        s = self.series
        return (f"numpy.polynomial.chebyshev.chebval(({printer._print(self.args[0])} - {s.mid!r})*{s.scale!r}, "
                f"{s.coefficients!r})")

    _lambdacode = _numpycode

    def _pythoncode(self, printer: Any) -> str:
        if hasattr(printer, "_print_SeriesG"):  # the generated module's own printer: its _g_series
            return printer._print_SeriesG(self)
        # floats with `math` (lambdify's "math" module): the series' sum, Clenshaw's value to rounding
        s = self.series
        return (f"(lambda t: sum(c*math.cos(k*math.acos(t)) for k, c in enumerate({s.coefficients!r})))"
                f"(({printer._print(self.args[0])} - {s.mid!r})*{s.scale!r})")


def _numeric(expr: sympy.Expr, arg: sympy.Symbol, model: Model) -> Callable[..., Any]:
    return sympy.lambdify(arg, expr.subs(model.parameter_values()), modules="numpy")


def quadrature(gp: Callable[..., Any], points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """int_0^p G' by 96-node Gauss-Legendre at each point, and each value's error estimate.

    Parameters
    ----------
    gp : callable
        G' on numpy arrays.
    points : numpy.ndarray

    Returns
    -------
    tuple of numpy.ndarray
        The integrals and |Q96 - Q48| (a bound of Q48's error, so pessimistic for Q96's).
    """
    values, errors = [], []
    rules = [np.polynomial.legendre.leggauss(n) for n in (48, 96)]
    for p in points:
        q = [0.5 * p * float(np.sum(w * np.asarray(gp(0.5 * p * (x + 1.0)), dtype=float) * np.ones_like(x)))
             for x, w in rules]
        values.append(q[1])
        errors.append(abs(q[1] - q[0]))
    return np.array(values), np.array(errors)


def _log_pairs_to_atanh(expr: sympy.Expr) -> sympy.Expr:
    """c log(k + s) - c log(k - s) -> 2 c atanh(s / k): the real form of a log difference."""
    terms = list(sympy.Add.make_args(sympy.expand(expr)))
    logs = [(t.as_independent(sympy.log)[0], t.as_independent(sympy.log)[1]) for t in terms]
    used: set[int] = set()
    out = []
    for i, (ci, li) in enumerate(logs):
        if i in used or not isinstance(li, sympy.log):
            continue
        for j in range(i + 1, len(logs)):
            cj, lj = logs[j]
            if j in used or not isinstance(lj, sympy.log) or sympy.simplify(ci + cj) != 0:
                continue
            a, b = li.args[0], lj.args[0]
            k = sympy.simplify((a + b) / 2)
            if k.free_symbols - expr.free_symbols == set() and k.is_positive:
                s = sympy.simplify((a - b) / 2)
                out.append(2 * ci * sympy.atanh(sympy.simplify(s / k)))
                used.update((i, j))
                break
    rest = [t for i, t in enumerate(terms) if i not in used]
    return sympy.Add(*out, *rest)


def _realify_logs(expr: sympy.Expr, p2: sympy.Symbol, model: Model, grid: np.ndarray) -> sympy.Expr:
    """Replace log(A) by log(-A) + i pi where A < 0 all over the grid (principal branch)."""
    replacements = {}
    for lg in expr.atoms(sympy.log):
        with np.errstate(all="ignore"):
            values = np.asarray(_numeric(lg.args[0], p2, model)(grid), dtype=complex) * np.ones_like(grid)
        if np.all(np.abs(values.imag) < 1e-12) and np.all(values.real < 0):
            replacements[lg] = sympy.log(sympy.expand(-lg.args[0])) + sympy.I * sympy.pi
    return sympy.expand(expr.xreplace(replacements)) if replacements else expr


def _sample(f: Callable[..., Any], grid: np.ndarray) -> np.ndarray | None:
    """f on the grid as real floats, None where it is not real and finite there."""
    try:
        with np.errstate(all="ignore"):
            values = np.asarray(f(grid), dtype=complex) * np.ones_like(grid)
    except (TypeError, ValueError, AttributeError, ZeroDivisionError, OverflowError):
        return None  # e.g. exact integers too large for a float in a square root
    if np.any(np.abs(values.imag) > 1e-9) or not np.all(np.isfinite(values.real)):
        return None
    return values.real


def closed_form(g_prime: sympy.Expr, p2: sympy.Symbol, model: Model,
                interval: tuple[float, float]) -> tuple[sympy.Expr, str] | None:
    """A real closed-form G checked against quadrature on the interval, or None.

    Parameters
    ----------
    g_prime : sympy.Expr
        G'(p2) = M12/M22.
    p2 : sympy.Symbol
    model : Model
        Gives the parameter values for the check.
    interval : tuple of float
        Where G' is finite.

    Returns
    -------
    tuple of (sympy.Expr, str) or None
        G and how it was checked; None where G' has more than `INTEGRATE_MAX_OPS` operations,
        sympy's table integration (without Risch and Meijer G) finds none, or it is not
        real and finite on the interval, or it departs from quadrature by more than the tolerance.
    """
    if sympy.count_ops(g_prime) > INTEGRATE_MAX_OPS:
        return None
    F = sympy.integrate(g_prime, p2, risch=False, heurisch=False, meijerg=False)
    if F.has(sympy.Integral):
        return None
    G = F - F.subs(p2, 0)
    grid = np.linspace(interval[0], interval[1], CHECK_POINTS)
    if G.has(sympy.log):
        G = _realify_logs(G, p2, model, grid)
        G = _log_pairs_to_atanh(G)
    G = compact(G)
    values = _sample(_numeric(G, p2, model), grid)
    if values is None:
        return None
    gp = _numeric(g_prime, p2, model)
    exact, error = quadrature(gp, grid)
    sampled = _sample(gp, grid)
    slope = np.zeros_like(grid) if sampled is None else np.abs(sampled)
    # the closed form's own rounding: a few ulps of its value and of its argument times G'
    tolerance = 10.0 * error + 64.0 * _EPS * (1.0 + np.abs(exact) + np.abs(grid) * slope)
    if np.any(np.abs(values - exact) > tolerance):
        return None
    return G, (f"closed form, real on [{interval[0]:.6g}, {interval[1]:.6g}], within the tolerance of "
               f"Gauss-Legendre quadrature of M12/M22 at {CHECK_POINTS} points (ten times its own error "
               "estimate, plus the rounding of the closed form)")


def chebyshev_series(g_prime: sympy.Expr, p2: sympy.Symbol, model: Model,
                     interval: tuple[float, float]) -> ChebyshevG:
    """G as a Chebyshev series on the interval, with its error bound (see the module's docstring).

    Parameters
    ----------
    g_prime : sympy.Expr
        G'(p2) = M12/M22.
    p2 : sympy.Symbol
    model : Model
        Gives the parameter values.
    interval : tuple of float
        Where G' is finite; contains 0.

    Returns
    -------
    ChebyshevG

    Raises
    ------
    RegularFormError
        G' is not real and finite on the interval, or no degree up to `MAX_DEGREE` resolves it.
    """
    lo, hi = float(interval[0]), float(interval[1])
    if not lo < hi:
        raise RegularFormError(f"dynamics.M12, dynamics.M22: the interval [{lo:.6g}, {hi:.6g}] of the actuated "
                               "coordinate is empty: no series of G on it")
    gp = _numeric(g_prime, p2, model)
    fine = np.linspace(lo, hi, 4001)
    sampled = _sample(gp, fine)
    if sampled is None:
        raise RegularFormError(f"dynamics.M12, dynamics.M22: M12/M22 = {plain(g_prime)} is not real and finite on "
                               f"[{lo:.6g}, {hi:.6g}]: G has no series there")
    cheb = np.polynomial.chebyshev.Chebyshev
    size = float(np.max(np.abs(sampled))) + 1.0
    degree = 16
    while True:
        fit = cheb.interpolate(gp, 2 * degree, domain=[lo, hi])
        tail = float(np.sum(np.abs(fit.coef[degree + 1:])))
        if tail <= 1e-14 * size or 2 * degree >= MAX_DEGREE:
            break
        degree *= 2
    if tail > 1e-8 * size:
        raise RegularFormError(f"dynamics.M12, dynamics.M22: M12/M22 = {plain(g_prime)} is too rough on "
                               f"[{lo:.6g}, {hi:.6g}] for a series of G (its Chebyshev coefficients beyond "
                               f"degree {degree} still sum to {tail:.3g})")
    kept = cheb(fit.coef[:degree + 1], domain=[lo, hi])
    deviation = float(np.max(np.abs(kept(fine) - sampled)))
    derivative_error = max(tail, deviation) + 16.0 * _EPS * size
    G = kept.integ(lbnd=0.0)
    coefficients = np.asarray(G.coef, dtype=float)
    # drop the trailing coefficients that round-off cannot tell from 0, counting them in the bound
    scale = float(np.sum(np.abs(coefficients)))
    while len(coefficients) > 2 and abs(coefficients[-1]) < _EPS * scale:
        coefficients = coefficients[:-1]
    dropped = float(np.sum(np.abs(np.asarray(G.coef)[len(coefficients):])))
    rounding = 4.0 * len(coefficients) * _EPS * scale
    bound = max(abs(lo), abs(hi)) * derivative_error + dropped + rounding
    series = ChebyshevG(lo, hi, tuple(float(c) for c in coefficients), float(f"{bound:.3g}") * 1.01,
                        float(f"{derivative_error:.3g}"))
    # G(0) = 0 to the bound: the integration constant is fixed at 0 above
    return series


def antiderivative(g_prime: sympy.Expr, p2: sympy.Symbol, model: Model,
                   interval: tuple[float, float]) -> tuple[sympy.Expr, str, ChebyshevG | None]:
    """Real G with G' = g_prime and G(0) = 0 on the interval: a closed form, else a series.

    Parameters
    ----------
    g_prime : sympy.Expr
        G'(p2) = M12/M22.
    p2 : sympy.Symbol
        The actuated coordinate.
    model : Model
        Gives the parameter values for the checks.
    interval : tuple of float
        The interval of p2 where G' is finite (`regular_form.actuated_interval`).

    Returns
    -------
    tuple of (sympy.Expr, str, ChebyshevG or None)
        G in p2 (a `SeriesG` for a series), how it was found and checked, and the series.

    Raises
    ------
    RegularFormError
        G' is not real and finite on the interval, or too rough for a series.
    """
    if g_prime == 0:
        return sympy.Integer(0), "G = 0 (M12 = 0: the model is already regular)", None
    found = closed_form(g_prime, p2, model, interval)
    if found is not None:
        return found[0], found[1], None
    series = chebyshev_series(g_prime, p2, model, interval)
    grid = np.linspace(series.lo, series.hi, CHECK_POINTS)
    exact, error = quadrature(_numeric(g_prime, p2, model), grid)
    worst = float(np.max(np.abs(series(grid) - exact) - 10.0 * error))
    if worst > series.error_bound:
        raise RegularFormError(f"dynamics.M12, dynamics.M22: the series of G departs from quadrature of M12/M22 "
                               f"by {worst:.3g}, more than its error bound {series.error_bound:.3g}")
    return (SeriesG.of(p2, g_prime, p2, series),
            f"no closed form: a Chebyshev series of degree {len(series.coefficients) - 1} on "
            f"[{series.lo:.6g}, {series.hi:.6g}], |G - series| <= {series.error_bound:.3g} there (so x1 is "
            f"within {series.error_bound:.3g} of its exact value), checked against quadrature at {CHECK_POINTS} "
            "points", series)
