"""The regular-form transformation (paper eq. 3-4, docs/method.md, section 2).

    G'(p2) = M12/M22,  G(0) = 0,  x = (p1 - G(p2), p1' - G'(p2) p2', p2, p2')
    x1' = x2,  x2' = H1(x),  x3' = x4,  x4' = H2(x) + G2(x) U
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import sympy

from ibismc_sym.core.budget import note_size
from ibismc_sym.core.errors import RegularFormError
from ibismc_sym.core.plain import plain
from ibismc_sym.core.symbols import U_SYM, X
from ibismc_sym.model.loading import Model
from ibismc_sym.synthesis.antiderivative import ChebyshevG, antiderivative
from ibismc_sym.synthesis.degenerate import check_finite
from ibismc_sym.synthesis.simplify import bounded_simplify, cancel_trig, compact, is_zero
from ibismc_sym.synthesis.singularities import describe, find_removable, sample_points
from ibismc_sym.synthesis.smoothness import check_smooth

__all__ = ["SEARCH_BOUND", "DEFAULT_HALF_WIDTH", "RegularForm", "g_prime_of", "singular_mask",
           "actuated_interval", "sampling_box", "without_removable", "invert_input_map",
           "derive_regular_form"]


# Where no domain is given, G is checked on the largest interval around 0 on
# which G' stays finite, searched up to this bound.
SEARCH_BOUND = 2 * np.pi
# Unactuated coordinate and velocities are sampled in +-DEFAULT_HALF_WIDTH
# where the model's domain does not bound them.
DEFAULT_HALF_WIDTH = 1.0


@dataclass(frozen=True)
class RegularForm:
    """Regular form of a model, every expression in x1..x4 and the parameters.

    Parameters
    ----------
    p2 : sympy.Symbol
        The actuated coordinate G is a function of.
    G : sympy.Expr
        In p2, real on the domain, G(0) = 0.
    G_prime : sympy.Expr
        M12/M22, in p2.
    H1, H2, G2 : sympy.Expr
        x2' = H1, x4' = H2 + G2 U.
    H1d : sympy.Expr
        H1 at x4 = 0 (assumption 3).
    delta2 : sympy.Expr
        H1 - H1d.
    q_to_x : tuple of sympy.Expr
        x in (p1, p1', p2, p2').
    x_to_q : tuple of sympy.Expr
        (p1, p1', p2, p2') in x.
    physical_input : sympy.Expr
        u in x, U and the parameters.
    G_check : str
        How G was checked real, and the largest deviation from quadrature.
    notes : tuple of str
        Remarks for the report.
    transformed_input : sympy.Expr or None, optional
        U in q, u and the parameters (the model's symbols).
    G_series : ChebyshevG or None, optional
        Where G has no closed form: its Chebyshev series (G is then a `SeriesG`), with its error bound.
    """

    p2: sympy.Symbol  # the actuated coordinate G is a function of
    G: sympy.Expr  # in p2, real on the domain, G(0) = 0
    G_prime: sympy.Expr  # M12/M22, in p2
    H1: sympy.Expr
    H2: sympy.Expr
    G2: sympy.Expr
    H1d: sympy.Expr  # H1 at x4 = 0 (assumption 3)
    delta2: sympy.Expr  # H1 - H1d
    q_to_x: tuple[sympy.Expr, sympy.Expr, sympy.Expr, sympy.Expr]  # x in (p1, p1', p2, p2')
    x_to_q: tuple[sympy.Expr, sympy.Expr, sympy.Expr, sympy.Expr]  # (p1, p1', p2, p2') in x
    physical_input: sympy.Expr  # u in x, U and the parameters
    G_check: str  # how G was checked real, and the largest deviation from quadrature
    notes: tuple[str, ...]
    transformed_input: sympy.Expr | None = None  # U in q, u and the parameters (the model's symbols)
    G_series: ChebyshevG | None = None  # G's series where it has no closed form


def _numeric(expr: sympy.Expr, arg: sympy.Symbol, model: Model) -> Callable[..., Any]:
    return sympy.lambdify(arg, expr.subs(model.parameter_values()), modules="numpy")


def g_prime_of(model: Model) -> sympy.Expr:
    """M12/M22 as a function of p2 alone, or RegularFormError naming what it depends on.

    Parameters
    ----------
    model : Model
        The model, with the input coefficients M12 and M22 of eq. 2.

    Returns
    -------
    sympy.Expr
        G'(p2) = M12/M22 (eq. 3), in p2 and the parameters; 0 where M12 = 0.

    Raises
    ------
    RegularFormError
        Where M22 is identically 0, M12/M22 depends on anything but the actuated
        coordinate p2 and the parameters (docs/method.md, section 2), is infinite or divides by a
        factor the parameter values make 0 (`ibismc_sym.synthesis.degenerate.check_finite`), or
        is not finite at rest.
    """
    p2 = model.symbol(model.actuated.name)
    if model.M22 == 0:
        raise RegularFormError("dynamics.M22: M22 is identically 0: the actuated coordinate is not driven by U")
    if model.M12 == 0:
        return sympy.Integer(0)
    ratio = bounded_simplify(model.M12 / model.M22)
    offending = sorted(ratio.free_symbols - {p2} - set(model.parameter_symbols), key=str)
    if offending:
        names = ", ".join(f"'{s}'" for s in offending)
        raise RegularFormError(
            f"dynamics.M12, dynamics.M22: no regular form: M12/M22 = {plain(ratio)} depends on {names}, "
            f"it may depend on the actuated coordinate '{p2}' alone (docs/method.md, section 2)")
    # a parameter value that makes M22 vanish everywhere is named as such, before the equilibrium's check;
    # the M keys are told at the file's own keys (ibismc_sym.model.located), in either form
    check_finite({"G' = M12/M22": ratio}, model, "dynamics.M12, dynamics.M22: no regular form")
    at_rest = ratio.xreplace({p2: 0, **model.parameter_values()})
    if at_rest.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
        raise RegularFormError(
            f"dynamics.M12, dynamics.M22: no regular form at rest: M22 is 0 at {p2} = 0 (U does not drive "
            f"'{p2}' there), so M12/M22 = {plain(ratio)} is {plain(at_rest)} at the equilibrium")
    return ratio


def singular_mask(values: np.ndarray) -> np.ndarray:
    """Grid points at or next to a pole of a sampled function: not finite, far larger than at
    the first point, or a sign change between two large values.

    Parameters
    ----------
    values : numpy.ndarray
        A function sampled on a grid, ordered outwards from the first point (the reference
        scale).

    Returns
    -------
    numpy.ndarray
        Boolean mask, True where a value is not finite, exceeds 1e4 times the scale
        max(1, |values[0]|), or is one of two consecutive values larger than 100 times the
        scale with opposite signs (the first of the pair).
    """
    scale = max(1.0, abs(values[0])) if np.isfinite(values[0]) else 1.0
    with np.errstate(invalid="ignore"):
        big = np.abs(values) > 100.0 * scale
        flip = np.sign(values[1:]) != np.sign(values[:-1])
        pole = np.append(flip & big[1:] & big[:-1], False)
        return ~np.isfinite(values) | (np.abs(values) > 1e4 * scale) | pole


def _finite_interval(f: Callable[..., Any], lo: float, hi: float) -> tuple[float, float]:
    """Largest interval around 0 inside [lo, hi] on which f has no pole, found on a fine grid."""
    def edge(bound: float) -> float:
        grid = np.linspace(0.0, bound, 4001)
        with np.errstate(all="ignore"):
            vals = np.asarray(f(grid), dtype=float) * np.ones_like(grid)
        bad = np.flatnonzero(singular_mask(vals))
        return float(grid[bad[0] - 1]) * 0.98 if bad.size else float(grid[-1])
    return edge(lo), edge(hi)


def actuated_interval(g_prime: sympy.Expr, p2: sympy.Symbol, model: Model) -> tuple[float, float]:
    """The model's interval of p2 (else +-SEARCH_BOUND), cut to where G' is finite.

    A domain reaching a singularity of G' is the assumption checks' to report (G2 or
    H12' vanish there too).

    Parameters
    ----------
    g_prime : sympy.Expr
        G'(p2) = M12/M22 (eq. 3).
    p2 : sympy.Symbol
        The actuated coordinate G' is a function of.
    model : Model
        Gives the domain of the actuated coordinate and the parameter values.

    Returns
    -------
    tuple of float
        (lo, hi): the model's interval, or +-SEARCH_BOUND, each end cut, where G' has a pole
        on that side, to 98% of the last grid point before the first pole found from 0;
        unchanged where G' = 0.
    """
    lo, hi = model.domain.get(model.actuated.name, (-SEARCH_BOUND, SEARCH_BOUND))
    if g_prime == 0:
        return float(lo), float(hi)
    return _finite_interval(_numeric(g_prime, p2, model), lo, hi)


def sampling_box(model: Model, p2_interval: tuple[float, float]) -> dict[sympy.Symbol, tuple[float, float]]:
    """x1..x4 -> interval where removable singularities are looked for: the model's domain of
    p1, p1', p2' (else +-DEFAULT_HALF_WIDTH) and the interval of p2.

    Parameters
    ----------
    model : Model
        Gives the domain of the unactuated coordinate and of both velocities.
    p2_interval : tuple of float
        The interval of the actuated coordinate p2 = x3, e.g. from `actuated_interval`.

    Returns
    -------
    dict
        Each of the symbols x1..x4 -> its (lo, hi) interval.
    """
    names = (model.unactuated.name, model.unactuated.velocity, None, model.actuated.velocity)
    box = {x: tuple(model.domain.get(n, (-DEFAULT_HALF_WIDTH, DEFAULT_HALF_WIDTH)))
           for x, n in zip(X, names) if n is not None}
    box[X[2]] = p2_interval
    return box  # type: ignore[return-value]  # tuple() of a (lo, hi) pair is a pair


def without_removable(exprs: dict[str, sympy.Expr], model: Model,
                      box: dict[sympy.Symbol, tuple[float, float]], extra: tuple[sympy.Symbol, ...] = (),
                      error: type[Exception] = RegularFormError) -> dict[str, sympy.Expr]:
    """exprs, with each one found 0/0 somewhere in the box (where its limit is finite)
    rewritten by cancelling common factors; the error names what no rewrite cures.

    Parameters
    ----------
    exprs : name -> expression in x1..x4, the `extra` symbols and the parameters.
    model : gives the parameter values.
    box : interval of each of x1..x4 and of the extra symbols.
    extra : further variables (e.g. U), bounded in `box`.
    error : the exception raised for a removable singularity that survives.

    Returns
    -------
    dict
        The same names, every expression finite wherever its limit is, on the checked points.
    """
    symbols = (*X, *extra)
    values = model.parameter_values()
    numeric = {k: sympy.sympify(e).subs(values) for k, e in exprs.items()}
    points = sample_points(list(numeric.values()), symbols, box)
    scale = np.array([max(abs(box[s][0]), abs(box[s][1]), 1e-3) for s in symbols])
    found = find_removable(numeric, symbols, points, scale)
    if not found:
        return exprs
    repaired = dict(exprs)
    for r in found:
        candidate = compact(cancel_trig(exprs[r.name]))
        retry = find_removable({r.name: candidate.subs(values)}, symbols, points, scale)
        if retry:
            raise error(describe(retry[0], exprs[r.name]) + "; cancelling the common factors of its "
                        "numerator and denominator (trigonometric ones included) did not remove it: "
                        "write the model without the 0/0")
        repaired[r.name] = candidate
    return repaired


def _check_finite_at_rest(model: Model) -> None:
    """M11..M22 must be finite at the equilibrium with the model's parameter values.

    A vanishing mass or length makes the inertia matrix singular: refused here, naming the key,
    before anything divides by it.
    """
    at_rest = {**model.parameter_values(), **{s: 0 for s in model.state_symbols}}
    for key in ("M11", "M12", "M21", "M22"):
        value = sympy.sympify(getattr(model, key)).xreplace(at_rest)
        if value is sympy.nan:
            continue  # 0/0 at rest: a removable singularity, cancelled by without_removable below
        try:
            finite = bool(value.is_finite) and math.isfinite(float(value))
        except (TypeError, ValueError):
            finite = False
        if not finite:
            raise RegularFormError(f"dynamics.{key} is {plain(value)} at the equilibrium with these parameter "
                                   "values (a mass, inertia or length of 0?): the model has no regular form there")


def invert_input_map(model: Model, U: sympy.Symbol) -> sympy.Expr:
    """U from the physical input: input.u solved for U, which must be unique.

    The simulation and the saturation recompute U from the held u.

    Parameters
    ----------
    model : Model
    U : sympy.Symbol
        The model's transformed-input symbol.

    Returns
    -------
    sympy.Expr
        U in q, u and the parameters.

    Raises
    ------
    RegularFormError
        When input.u has no unique solution for U.
    """
    u = model.symbol(model.physical_input)
    expr = sympy.sympify(model.physical_input_expr)
    slope = sympy.diff(expr, U)
    if U not in slope.free_symbols and not is_zero(slope):
        # affine in U (every `mechanics` model, and most written by hand): one division, not a solve
        return sympy.expand((u - expr.subs(U, 0)) / slope)
    try:
        solutions = sympy.solve(sympy.Eq(u, model.physical_input_expr), U, dict=True)
    except NotImplementedError:
        solutions = []
    if len(solutions) != 1:
        raise RegularFormError(f"input.u = {plain(model.physical_input_expr)} is not uniquely invertible for "
                               f"{model.transformed_input} ({len(solutions)} solutions): write u as a function "
                               f"of {model.transformed_input} that can be solved for it, e.g. affine in it")
    return solutions[0][U]


def derive_regular_form(model: Model) -> RegularForm:
    """Derive G, H1, H2, G2 (docs/method.md, section 2) and check that U has cancelled from H1.

    Refuses (ModelError, located) sign() and abs() of the state in the plant, and returns
    every expression without a removable 0/0 on the domain (RegularFormError where one
    cannot be cancelled).

    Parameters
    ----------
    model : Model
        The model: the dynamics p1'' = M11 + M12 U, p2'' = M21 + M22 U (eq. 2), the physical
        input map u(U), the domain and the parameter values.

    Returns
    -------
    RegularForm
        G, G', H1, H1d, delta2, H2, G2 (eq. 3-4), the maps between x and the physical
        coordinates, and u in x and U.

    Raises
    ------
    ModelError
        Where the plant uses sign() or abs() of the state.
    RegularFormError
        Where M11..M22 are not finite at the equilibrium, input.u cannot be solved uniquely
        for U, M12/M22 is not a function of p2 alone or not finite and real on the interval (G
        has then neither a closed form nor a series), U does not cancel from H1, or a removable
        0/0 cannot be cancelled.
    """
    check_smooth(model)
    plant = "mechanics" if model.mechanics is not None else "dynamics"
    check_finite({key: getattr(model, key) for key in ("M11", "M12", "M21", "M22")}, model, plant)
    check_finite({"input.u": model.physical_input_expr}, model,
                 "mechanics.input" if plant == "mechanics" else "input.u")
    _check_finite_at_rest(model)
    p1, dp1, p2, dp2 = model.state_symbols
    U = model.symbol(model.transformed_input)
    U_of_u = invert_input_map(model, U)
    g_prime = g_prime_of(model)  # checked finite there
    G, G_check, G_series = antiderivative(g_prime, p2, model, actuated_interval(g_prime, p2, model))
    notes = ("M12 = 0: the model is already in regular form (G = 0)",) if g_prime == 0 else ()

    x_to_q = (X[0] + G.subs(p2, X[2]), X[1] + g_prime.subs(p2, X[2]) * X[3], X[2], X[3])
    q_to_x = (p1 - G, dp1 - g_prime * dp2, p2, dp2)
    to_x = dict(zip((p1, dp1, p2, dp2), x_to_q))

    # r'' = p1'' - G'' p2'^2 - G' p2'' along eq. 2 (docs/method.md, section 2)
    r_ddot = (model.M11 + model.M12 * U - sympy.diff(g_prime, p2) * dp2**2
              - g_prime * (model.M21 + model.M22 * U))
    H1_with_U = r_ddot.xreplace(to_x) if to_x else r_ddot
    note_size("H1 = r'' (regular form)", sympy.count_ops(H1_with_U))
    if not is_zero(sympy.diff(H1_with_U, U)):
        raise RegularFormError("dynamics.M12, dynamics.M22: U does not cancel from H1 = r'': M12/M22 is not G'")
    box = sampling_box(model, actuated_interval(g_prime, p2, model))
    H1 = without_removable({"H1": compact(H1_with_U.subs(U, 0))}, model, box)["H1"]
    H1d = compact(H1.subs(X[3], 0))
    forms = without_removable({
        "G": G.subs(p2, X[2]), "G'": g_prime.subs(p2, X[2]), "H1d": H1d, "delta2": compact(H1 - H1d),
        "H2": compact(model.M21.xreplace(to_x)), "G2": compact(model.M22.xreplace(to_x)),
        "u": model.physical_input_expr.xreplace(to_x),
    }, model, {**box, U: (-1.0, 1.0)}, extra=(U,))
    check_finite({"H1": H1, **{k: forms[k] for k in ("H1d", "delta2", "H2", "G2", "u")}}, model,
                 f"{plant}: the regular form")
    return RegularForm(
        p2=p2, G=forms["G"].subs(X[2], p2), G_prime=forms["G'"].subs(X[2], p2),
        H1=H1, H2=forms["H2"], G2=forms["G2"], H1d=forms["H1d"], delta2=forms["delta2"],
        q_to_x=q_to_x, x_to_q=x_to_q,
        physical_input=forms["u"].xreplace({U: U_SYM}),  # the design's own U, whatever the file calls it
        G_check=G_check, notes=notes, transformed_input=U_of_u, G_series=G_series,
    )
