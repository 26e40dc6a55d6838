"""The closed loop at rest: its equilibrium by Newton's method, with or without a constant
disturbance, smooth or (sign switching) sliding on sigma = 0."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
import sympy

from ibismc_sym.analysis.linearization.loop import LinearizationError, _evaluate, _Loop
from ibismc_sym.core.symbols import X

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["RESIDUAL_TOL"]

# Equilibrium accepted when max |f| is below this times max(1, |d|, max |f(guess)|).
RESIDUAL_TOL = 1e-10


def _damped_newton(fun, w0: np.ndarray, tol: float, steps: int = 60) -> np.ndarray | None:
    """Newton's method with step halving on max |f|; least-squares steps where J is singular.

    It goes on past tol while max |f| still falls, so the root is as exact as round-off allows.
    """
    w = np.asarray(w0, dtype=float)
    f, J = fun(w)
    for _ in range(steps):
        if not np.any(f):
            break
        step = np.linalg.lstsq(J, f, rcond=None)[0]
        for _ in range(30):
            trial = w - step
            ft, Jt = fun(trial)
            if np.all(np.isfinite(ft)) and np.max(np.abs(ft)) < np.max(np.abs(f)):
                break
            step = step / 2
        else:
            break  # no step lowers max |f|: converged, or stuck
        w, f, J = trial, ft, Jt
    return w if np.max(np.abs(f)) <= tol else None


def _newton(fun, w0: np.ndarray, tol: float) -> np.ndarray | None:
    """A root of fun (returning (f, J)) near w0, or None.

    Plain Newton first: MINPACK's first step is bounded by a multiple of |w0|, which stalls it
    from a start of round-off size (1e-32) when the root is at O(1).
    """
    sol = _damped_newton(fun, w0, tol)
    if sol is not None:
        return sol
    # scipy.optimize's import costs 0.5-1 s; plain Newton above finds the bundled models' equilibria
    import scipy.optimize
    for method in ("hybr", "lm"):
        sol = scipy.optimize.root(fun, w0, jac=True, method=method, options={"xtol": 1e-14})
        if np.all(np.isfinite(sol.x)) and np.max(np.abs(fun(sol.x)[0])) <= tol:
            return np.asarray(sol.x, dtype=float)
    return None


def _law_u(loop: _Loop, w: np.ndarray, P, ref) -> float:
    out = loop.outputs(w, P, ref)
    return float(out[0] if isinstance(out, (list, tuple)) else out)


def _guess(synthesis: Synthesis, loop: _Loop, n: int, P, ref) -> np.ndarray:
    """The undisturbed rest state: x = (r0, 0, 0, 0), so p1 = r0 + G(0); integrators 0."""
    w = np.zeros(n)
    x_to_q = [sympy.sympify(e) for e in synthesis.regular_form.x_to_q]
    at = {X[0]: ref[0], X[1]: 0.0, X[2]: 0.0, X[3]: 0.0}
    at.update({s: P[loop.names.index(nm)] for s, nm in zip(synthesis.model.parameter_symbols,
                                                             synthesis.model.parameters)})
    w[:4] = [float(sympy.sympify(e).subs(at)) for e in x_to_q]
    return w


def _sliding_equilibrium(loop: _Loop, w0: np.ndarray, P, ref, dvec, tol: float):
    """Sign switching held on sigma = 0: (p1, p2, chi, u) with e1..e4 = 0 and the plant at rest.

    The equivalent value s of sign(sigma) that U then needs must lie in [-1, 1].  Returns
    (w, u, s, max |residual|) or None.
    """
    y = ca.SX.sym("y", 6)
    q = ca.vertcat(y[0], 0, y[1], 0)
    w = ca.vertcat(q, y[2:5], 0)
    _, _, _, e, _ = loop.outputs(w, P, ref)
    a = loop.acc(q, y[5], P, dvec)
    g = ca.vertcat(a, e)
    G = ca.Function("sliding", [y], [g, ca.jacobian(g, y)])

    def fun(v):
        r, J = G(v)
        return np.asarray(r, dtype=float).ravel(), np.asarray(J, dtype=float)
    u0 = float(loop.outputs(w0, P, ref)[0])
    sol = _newton(fun, np.array([w0[0], w0[2], *w0[4:7], u0]), tol)
    if sol is None:
        return None
    wv = np.array([sol[0], 0.0, sol[1], 0.0, *sol[2:5], 0.0])
    wv[7] = -float(loop.outputs(wv, P, ref)[3][3])  # sigma = e4 + z exactly 0, not round-off
    outs = loop.outputs(wv, P, ref)
    U_law, b = float(outs[1]), float(outs[4])
    U_eq = float(loop.U_of_u(wv[:4], sol[5], P))
    k45 = P[loop.names.index("kappa4")] * P[loop.names.index("kappa5")]
    s = b * (U_law - U_eq) / k45 if k45 else math.inf
    return (wv, float(sol[5]), float(s), float(np.max(np.abs(fun(sol)[0])))) if abs(s) <= 1.0 else None


def _equilibrium(synthesis: Synthesis, loop: _Loop, n: int, P, ref, dvec, w_start: np.ndarray | None = None):
    """(w, regime, residual, u) of the loop at rest; LinearizationError when none is found.

    u is the input the law gives at w, except in the sliding regime (sign switching held on
    sigma = 0), where it is the equivalent input that the chattering averages to.
    """
    w0 = _guess(synthesis, loop, n, P, ref) if w_start is None else w_start
    f0, _, _ = _evaluate(loop, w0, P, ref, dvec)
    tol = RESIDUAL_TOL * max(1.0, float(np.max(np.abs(dvec))), float(np.max(np.abs(f0))))
    if np.max(np.abs(f0)) <= tol:
        return w0, "smooth", float(np.max(np.abs(f0))), _law_u(loop, w0, P, ref)

    def fun(w):
        f, J, _ = _evaluate(loop, w, P, ref, dvec)
        return f, J
    sol = _newton(fun, w0, tol)
    sign = n == 8 and synthesis.model.switching == "sign"
    if sol is not None:
        # a root of the loop with sign(sigma) frozen is one of the true loop only off sigma = 0
        if not sign or float(loop.outputs(sol, P, ref)[2]) != 0.0:
            return sol, "smooth", float(np.max(np.abs(fun(sol)[0]))), _law_u(loop, sol, P, ref)
    if sign and loop.e_free_of_z:
        got = _sliding_equilibrium(loop, w0, P, ref, dvec, tol)
        if got is not None:
            return got[0], "sliding", got[3], got[1]
    raise LinearizationError(
        f"no equilibrium of the closed loop found near {np.array2string(w0, precision=4)} "
        f"(largest residual there {np.max(np.abs(f0)):.3g})")
