"""Removable singularities: find the points of the domain where an expression is 0/0.

A closed form such as (c/(sin(x3) cos(x3))) sin(x3) equals c/cos(x3) everywhere
but at x3 = 0, where floating point gives nan.  At the equilibrium that would
make the controller report SINGULAR with u = 0.  Every expression the
synthesis emits is evaluated here at the equilibrium, on the axes through it,
at the zeros of its denominators inside the domain and at random points of
the domain, and compared with a limit estimate from nearby points: where the
limit is finite and the value is not (or differs from it), the point is a
removable singularity the simplification did not cancel.  A genuine pole
(nearby values grow without bound) is not reported here: the assumption
checks A4 and A5 judge those.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import sympy

from ibismc_sym.core.plain import plain, plain_number

__all__ = ["Removable", "sample_points", "find_removable", "describe"]

# nearby points at these distances, relative to the box's half-widths, along +-d
STEPS = (1e-3, 1e-4)
DIRECTIONS = 3
# a value is wrong where it differs from the limit estimate by more than SPREAD_FACTOR times
# the spread of the nearby values (first order in the step) plus a relative floor
SPREAD_FACTOR = 10.0
RELATIVE_FLOOR = 1e-7
ROOT_GRID = 801


@dataclass(frozen=True)
class Removable:
    """An expression that is 0/0 (or wrongly evaluated) at a point where its limit is finite.

    Parameters
    ----------
    name : str
        The expression's name.
    point : mapping of str to float
        The point: symbol name -> value.
    value : float
        What floating point gives there (nan, inf or a wrong number).
    limit : float
        The limit's estimate from nearby points.
    """

    name: str
    point: Mapping[str, float]  # symbol name -> value
    value: float  # what floating point gives there (nan, inf or a wrong number)
    limit: float  # estimate from nearby points


def _denominators(expr: sympy.Expr) -> list[sympy.Expr]:
    """Bases of negative powers in expr, and cos(a) of each tan(a)."""
    bases = [p.base for p in expr.atoms(sympy.Pow) if p.exp.is_negative]
    return bases + [sympy.cos(t.args[0]) for t in expr.atoms(sympy.tan)]


def _roots(base: sympy.Expr, symbol: sympy.Symbol, lo: float, hi: float) -> list[float]:
    """Zeros of a univariate base inside [lo, hi]: sign changes refined by brentq, exact zeros."""
    f = sympy.lambdify(symbol, base, modules="numpy")
    grid = np.linspace(lo, hi, ROOT_GRID)
    with np.errstate(all="ignore"):
        v = np.asarray(f(grid), dtype=complex) * np.ones_like(grid)
    if np.any(np.abs(v.imag) > 1e-12):
        return []
    v = v.real
    found = [float(g) for g, y in zip(grid, v) if y == 0.0]
    for i in np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0):
        if np.isfinite(v[i]) and np.isfinite(v[i + 1]):
            # scipy.optimize's import costs 0.5-1 s: paid only where a denominator changes sign in
            # the box (no bundled example's does)
            import scipy.optimize
            try:
                found.append(float(scipy.optimize.brentq(lambda s: float(f(s)), grid[i], grid[i + 1])))
            except (ValueError, RuntimeError):
                continue
    return found


def sample_points(exprs: Sequence[sympy.Expr], symbols: Sequence[sympy.Symbol],
                  box: Mapping[sympy.Symbol, tuple[float, float]], random: int = 24,
                  seed: int = 0) -> np.ndarray:
    """Points (len(symbols), P) where exprs are checked.

    Parameters
    ----------
    exprs : expressions in `symbols` only (parameters and gains substituted).
    symbols : the variables, every one of them bounded in `box`.
    box : symbol -> (low, high); each interval contains 0 (the equilibrium).
    random : random points in the box, and as many again with one variable 0 (an axis point).
    seed : seed of the random points.

    Returns
    -------
    numpy.ndarray
        The equilibrium, the axis points, for each zero inside the box of a denominator that
        depends on one variable a point with that variable at the zero (the others random),
        and the random points, as columns.
    """
    rng = np.random.default_rng(seed)
    lo = np.array([box[s][0] for s in symbols], dtype=float)
    hi = np.array([box[s][1] for s in symbols], dtype=float)
    n = len(symbols)

    def uniform(k: int) -> np.ndarray:
        return lo[:, None] + (hi - lo)[:, None] * rng.random((n, k))

    columns = [np.zeros((n, 1)), uniform(random)]
    axis = uniform(random)
    axis[rng.integers(0, n, random), np.arange(random)] = 0.0
    columns.append(axis)
    seen: set[tuple[int, float]] = set()
    roots: dict[tuple[sympy.Expr, int], list[float]] = {}  # the expressions share their denominators
    for expr in exprs:
        bases = [(b, b.free_symbols) for b in _denominators(sympy.sympify(expr))]
        for i, s in enumerate(symbols):
            for base in [b for b, free in bases if free == {s}]:
                if (base, i) not in roots:
                    roots[base, i] = _roots(base, s, lo[i], hi[i])
                for root in roots[base, i]:
                    if (i, round(root, 12)) in seen:
                        continue
                    seen.add((i, round(root, 12)))
                    at = uniform(2)
                    at[i] = root
                    columns.append(at)
    return np.hstack(columns)


def _evaluate(f: Callable[..., Any], points: np.ndarray, count: int) -> np.ndarray:
    """(count, P) real values; non-real or failing evaluations count as nan."""
    with np.errstate(all="ignore"):
        out = f(*points)
        rows = []
        for value in out:
            v = np.asarray(value, dtype=complex) * np.ones(points.shape[1])
            rows.append(np.where(np.abs(v.imag) > 1e-9 * np.maximum(1.0, np.abs(v.real)), np.nan, v.real))
    return np.array(rows).reshape(count, points.shape[1])


def find_removable(exprs: Mapping[str, sympy.Expr], symbols: Sequence[sympy.Symbol],
                   points: np.ndarray, scale: np.ndarray | None = None, seed: int = 1) -> list[Removable]:
    """The first removable singularity of each expression at the given points, if any.

    Parameters
    ----------
    exprs : name -> expression in `symbols` only (parameters and gains substituted).
    symbols : the variables, in the order of the rows of `points`.
    points : (len(symbols), P) points to check.
    scale : per-variable step scale (e.g. the box's half-widths); 1 where not given.
    seed : seed of the directions of the nearby points.

    Returns
    -------
    list of Removable
        One entry per expression that is non-finite, or differs from its limit, at a point
        where the nearby values agree on a finite limit.
    """
    names = list(exprs)
    if not names:
        return []
    n, P = points.shape
    scale = np.ones(n) if scale is None else np.maximum(np.asarray(scale, dtype=float), 1e-12)
    f = sympy.lambdify(list(symbols), [exprs[k] for k in names], modules="numpy", cse=True)
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(DIRECTIONS, n))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    offsets = [sign * h * d[j] * scale for h in STEPS for j in range(DIRECTIONS) for sign in (1, -1)]
    near = np.hstack([points + o[:, None] for o in offsets])
    value = _evaluate(f, points, len(names))
    around = _evaluate(f, near, len(names)).reshape(len(names), len(offsets), P)
    per_step = around.reshape(len(names), len(STEPS), 2 * DIRECTIONS, P)
    with np.errstate(all="ignore"):
        limits = per_step.mean(axis=2)  # symmetric pairs: the first-order terms cancel
        spread = np.abs(per_step - limits[:, :, None, :]).max(axis=2)
        fine, coarse = limits[:, -1], limits[:, 0]
        floor = RELATIVE_FLOOR * np.maximum(1.0, np.abs(fine))
        # at a pole |f| grows like h^-k as the step shrinks (and the symmetric mean of an odd
        # pole is 0); where the limit depends on the direction (x4/x3 at 0) the spread does not
        # shrink: a finite limit keeps the values bounded and their spread shrinking with h
        size = np.abs(per_step).max(axis=2)
        bounded = (size[:, -1] <= 2.0 * size[:, 0] + floor) & (spread[:, -1] <= 0.5 * spread[:, 0] + floor)
        finite_limit = (np.all(np.isfinite(around), axis=1) & bounded
                        & (np.abs(fine - coarse) <= SPREAD_FACTOR * spread[:, 0] + floor))
        wrong = ~np.isfinite(value) | (np.abs(value - fine) > SPREAD_FACTOR * spread[:, -1] + floor)
    found = []
    for k, name in enumerate(names):
        bad = np.flatnonzero(finite_limit[k] & wrong[k])
        if bad.size:
            j = int(bad[0])
            found.append(Removable(name, {str(s): float(points[i, j]) for i, s in enumerate(symbols)},
                                   float(value[k, j]), float(fine[k, j])))
    return found


def describe(r: Removable, expr: sympy.Expr | None = None) -> str:
    """One line for an error message: which expression, where, its value and its limit.

    Parameters
    ----------
    r : Removable
        The 0/0 found.
    expr : sympy.Expr, optional
        The expression, shown when given.

    Returns
    -------
    str
    """
    where = ", ".join(f"{k} = {v:.6g}" for k, v in r.point.items() if v != 0.0) or "the equilibrium"
    zero = [k for k, v in r.point.items() if v == 0.0]
    if zero and where != "the equilibrium":
        where += ", " + ", ".join(zero) + " = 0"
    shown = f" = {plain(expr)}" if expr is not None else ""
    return (f"{r.name}{shown} is 0/0 at {where}: floating point gives {plain_number(r.value)}, its limit there "
            f"is {plain_number(r.limit)} (a removable singularity that was not cancelled)")
