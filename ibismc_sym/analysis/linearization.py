"""The closed loop linearized at its equilibrium, and its steady state under constant disturbances.

IBISMC: the state is w = (q, chi, z) -- the physical state (p1, p1', p2, p2'), the
integrators chi1..chi3 and the integral-sliding state z -- and the continuous-time loop is

    q'   = (p1', p1''(q, u), p2', p2''(q, u))       the model's own equations (nominal)
    chi' = (e1, e2, e3),   z' = eta4 e4              the controller's integrators
    u    = law(q, chi, z, ref)                       the generated code (CasADi `law`), clamped

The Jacobian A = df/dw is taken by CasADi's algorithmic differentiation of that graph, and
checked against an independent one: sympy's derivatives of the design expressions
(synthesis.design e1..e4 and U, the regular form's x(q), the input map and the plant), composed
by the chain rule at the equilibrium.

The switching term kappa4 kappa5 switch(sigma) / b enters A by its derivative as used:

* sat(sigma/phi), tanh(sigma/phi): the boundary layer's slope 1/phi at sigma = 0 (sat: 0 outside
  the layer);
* sign(sigma): its derivative is 0 wherever sigma != 0; at sigma = 0 -- where the undisturbed
  equilibrium lies -- the discontinuous term is excluded.  A then describes the loop without it;
  the sampled loop chatters in a band that kappa5 sets.

LQR (ibismc_sym.synthesis.lqr): the state is q, u = -K (q - q_ref), clamped; the check is
A_plant - B K with (A_plant, B) from sympy (ibismc_sym.synthesis.lqr.plant_linearization).

Constant disturbances: d is added to the unactuated acceleration p1'', to the actuated one p2'',
or "matched", to U through the input channel (p1'' += M12 d, p2'' += M22 d).  The steady state is
the loop's equilibrium with d, found by Newton's method from the linearization's guess
w0 - A^-1 (df/dd) d.  With integral action (eta1 > 0) that equilibrium has e1 = x1 - r = 0
exactly, since chi1' = e1 must vanish; the design regulates x1 = p1 - G(p2), not p1, so the
unactuated coordinate keeps the structural offset G(p2*) - G(0) where p2* is the tilt that
holds the disturbance.  The LQR has no integral action and keeps an offset in both.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import casadi as ca
import numpy as np
import scipy.optimize
import sympy

from ibismc_sym.codegen import law_expressions
from ibismc_sym.codegen.casadi_export import SympyToCasadi, functions
from ibismc_sym.core.cache import per_synthesis
from ibismc_sym.core.errors import ExitStatus, IbismcError
from ibismc_sym.core.symbols import CHI, ETA, KAPPA, R, X, Z
from ibismc_sym.model.scenarios import CHANNELS
from ibismc_sym.simulation.baselines import make_baseline
from ibismc_sym.simulation.closed_loop import reference_function, simulate
from ibismc_sym.simulation.controllers import make_controller
from ibismc_sym.simulation.plant import DEFAULT_SUBSTEPS, Plant
from ibismc_sym.synthesis.dynamics import input_maps, plant_accelerations
from ibismc_sym.synthesis.lqr import lqr_design, plant_linearization

__all__ = ["CHANNELS", "Linearization", "LinearizationError", "SteadyState", "DisturbanceResponse",
           "closed_loop_linearization", "lqr_linearization", "sympy_jacobian", "slowest_mode_warning",
           "disturbance_steady_state", "disturbance_steady_states", "structural_floor",
           "disturbance_response"]

CONTROLLERS = ("ibismc", "lqr")
# |Re lambda| below this fraction of max |A| (or 1) counts as 0: a marginal mode, no time constant.
MARGINAL_FRACTION = 1e-12
# Equilibrium accepted when max |f| is below this times max(1, |d|, max |f(guess)|).
RESIDUAL_TOL = 1e-10


class LinearizationError(IbismcError):
    """The closed loop has no equilibrium the solver can find, or a parameter name is unknown."""

    exit_status = ExitStatus.INTERNAL


# ---------------------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------------------

def _damping(lam: complex) -> float:
    """-Re/|lambda|; a mode at 0 is undamped (0)."""
    mag = abs(lam)
    return 0.0 if mag == 0.0 else float(-lam.real / mag)


def _participation(A: np.ndarray, eigenvalues: np.ndarray) -> np.ndarray:
    """Participation factors |v_ki w_ik| (k state, i mode), each mode's column summing to 1.

    They do not change when a state is rescaled, so the states' units do not bias them.
    """
    lam, V = np.linalg.eig(A)
    order = [int(np.argmin(np.abs(lam - mu))) for mu in eigenvalues]
    V = V[:, order]
    try:
        W = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        return np.full((A.shape[0], len(eigenvalues)), np.nan)
    p = np.abs(V * W.T)
    return p / np.maximum(p.sum(axis=0, keepdims=True), np.finfo(float).tiny)


@dataclass(frozen=True, eq=False)
class Linearization:
    """The closed loop's Jacobian at its equilibrium and what its eigenvalues say.

    Attributes
    ----------
    controller : str
        "IBISMC" or "LQR".
    states : tuple of str
        Names of the state components, in the order of A's rows.
    equilibrium : numpy.ndarray
        The state at which A is taken.
    u_equilibrium : float
        The physical input there.
    A : numpy.ndarray
        df/dw, shape (n, n).
    eigenvalues : numpy.ndarray
        Eigenvalues of A (complex), sorted by real part, then imaginary part.
    check_method : str
        How A was computed a second time ("" where it was not: the check runs in the test suite).
    check_error : float
        max |A - A_check| / max |A| (NaN where A was not computed a second time).
    notes : tuple of str
        How the switching term enters A, a time-varying reference, saturation at the equilibrium.
    """

    controller: str
    states: tuple[str, ...]
    equilibrium: np.ndarray
    u_equilibrium: float
    A: np.ndarray
    eigenvalues: np.ndarray
    check_method: str = ""
    check_error: float = math.nan
    notes: tuple[str, ...] = ()

    @property
    def _marginal(self) -> float:
        return MARGINAL_FRACTION * max(1.0, float(np.max(np.abs(self.A))) if self.A.size else 1.0)

    @property
    def stable(self) -> bool:
        """Every eigenvalue has Re < 0 (beyond round-off)."""
        return bool(np.all(self.eigenvalues.real < -self._marginal))

    @property
    def time_constants(self) -> np.ndarray:
        """-1/Re lambda per mode; inf where Re lambda >= 0."""
        re = self.eigenvalues.real
        with np.errstate(divide="ignore"):
            return np.where(re < -self._marginal, -1.0 / np.where(re < 0, re, -1.0), np.inf)

    @property
    def slowest_time_constant(self) -> float:
        """-1/max Re lambda in seconds; inf when a mode has Re lambda >= 0."""
        return float(np.max(self.time_constants)) if self.eigenvalues.size else 0.0

    @property
    def damping_ratios(self) -> np.ndarray:
        return np.array([_damping(complex(lam)) for lam in self.eigenvalues])

    @property
    def smallest_damping_ratio(self) -> float:
        """min over modes of -Re lambda / |lambda| (1 for a real stable mode, negative if unstable)."""
        return float(np.min(self.damping_ratios)) if self.eigenvalues.size else 1.0

    @property
    def dominant_states(self) -> tuple[str, ...]:
        """For each mode, the state with the largest participation factor."""
        p = _participation(self.A, self.eigenvalues)
        return tuple("?" if np.isnan(p[:, i]).any() else self.states[int(np.argmax(p[:, i]))]
                     for i in range(len(self.eigenvalues)))

    def slowest_mode(self) -> tuple[complex, str]:
        """(eigenvalue, dominant state) of the mode with the largest real part."""
        i = int(np.argmax(self.eigenvalues.real))
        return complex(self.eigenvalues[i]), self.dominant_states[i]

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (no inf or nan: an unbounded time constant is null)."""
        def finite(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None
        modes = [{"re": float(lam.real), "im": float(lam.imag), "time_constant_s": finite(tc),
                  "damping_ratio": float(zeta), "dominant_state": dom}
                 for lam, tc, zeta, dom in zip(self.eigenvalues, self.time_constants, self.damping_ratios,
                                               self.dominant_states)]
        return {
            "controller": self.controller,
            "states": list(self.states),
            "equilibrium": {n: float(v) for n, v in zip(self.states, self.equilibrium)},
            "u_equilibrium": float(self.u_equilibrium),
            "A": [[float(v) for v in row] for row in self.A],
            "eigenvalues": modes,
            "stable": self.stable,
            "slowest_time_constant_s": finite(self.slowest_time_constant),
            "smallest_damping_ratio": float(self.smallest_damping_ratio),
            **({"check": {"method": self.check_method, "max_relative_difference": float(self.check_error)}}
               if self.check_method else {}),
            "notes": list(self.notes),
        }


@dataclass(frozen=True)
class SteadyState:
    """The closed loop at rest under a constant disturbance.

    Attributes
    ----------
    controller : str
        "IBISMC" or "LQR".
    channel : str
        One of CHANNELS.
    d : float
        The disturbance (an acceleration, or for "matched" a value of U).
    q : tuple of float
        (p1, p1', p2, p2') at rest.
    chi, z : tuple of float or None, float or None
        The IBISMC's integrators at rest (None for the LQR).
    u : float
        The physical input that holds the disturbance.
    offset_p1, offset_p2 : float
        p1 - r and p2 - p2 at the undisturbed equilibrium.
    e1 : float
        x1 - r = p1 - G(p2) - r; 0 with integral action.
    structural_floor : float
        G(p2) - G(p2 at the undisturbed equilibrium): the part of offset_p1 that regulating x1
        instead of p1 leaves.
    regime : str
        "smooth", or "sliding" (sign switching held on sigma = 0 by its equivalent value).
    residual : float
        max |f| at the solution.
    """

    controller: str
    channel: str
    d: float
    q: tuple[float, float, float, float]
    chi: tuple[float, float, float] | None
    z: float | None
    u: float
    offset_p1: float
    offset_p2: float
    e1: float
    structural_floor: float
    regime: str
    residual: float

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict of every field."""
        out = dataclasses.asdict(self)
        out["q"] = list(self.q)
        out["chi"] = None if self.chi is None else list(self.chi)
        return out


@dataclass(frozen=True)
class DisturbanceResponse:
    """e1 = x1 - r and p1 - r of a simulated run from rest under a constant disturbance."""

    controller: str
    channel: str
    d: float
    times: tuple[float, ...]
    e1: tuple[float, ...]
    offset_p1: tuple[float, ...]
    offset_p2: tuple[float, ...]
    status: str
    message: str

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict of every field."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(self).items()}


# ---------------------------------------------------------------------------------------
# The closed loop as CasADi Functions (built once per synthesis)
# ---------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class _Loop:
    names: tuple[str, ...]  # flat parameter names (the generated code's)
    defaults: np.ndarray
    F: Any  # (w, P, ref, d) -> (f, df/dw, df/dd)
    outputs: Any  # (w, P, ref) -> (u, U, sigma, e, b)
    acc: Any  # (q, u, P, d) -> (p1'', p2'')
    U_of_u: Any  # (q, u, P) -> U
    e_free_of_z: bool


def _disturbed_accelerations(synthesis) -> tuple[sympy.Expr, sympy.Expr, tuple[sympy.Symbol, ...]]:
    """(p1'', p2'') of the nominal plant in q, u, the parameters and D = (d_unact, d_act, d_matched)."""
    m = synthesis.model
    D = sympy.symbols("d_unactuated d_actuated d_matched", real=True)
    a1, a2 = plant_accelerations(synthesis, with_disturbance=False)
    return a1 + D[0] + m.M12 * D[2], a2 + D[1] + m.M22 * D[2], D


def _plant_functions(synthesis, names: Sequence[str]):
    """CasADi Functions acc(q, u, P, d) and U_of_u(q, u, P) from the model's sympy expressions."""

    m = synthesis.model
    q, u, d = ca.SX.sym("q", 4), ca.SX.sym("u"), ca.SX.sym("d", 3)
    P = ca.SX.sym("P", len(names))
    a1, a2, D = _disturbed_accelerations(synthesis)
    _, U_of_u, _, usym = input_maps(synthesis)
    env = {s: q[i] for i, s in enumerate(m.state_symbols)}
    env[usym] = u
    env.update({s: P[list(names).index(n)] for s, n in zip(m.parameter_symbols, m.parameters)})
    env.update({s: d[i] for i, s in enumerate(D)})
    walk = SympyToCasadi(env)
    acc = ca.Function("acc", [q, u, P, d], [ca.vertcat(walk(a1), walk(a2))])
    U_fn = ca.Function("U_of_u", [q, u, P], [walk(U_of_u)])
    return acc, U_fn


@per_synthesis
def _ibismc_loop(synthesis) -> _Loop:

    le = law_expressions(synthesis)
    names = tuple(le.flat_param_names)
    law = functions(le)["law"]
    acc, U_fn = _plant_functions(synthesis, names)
    w, P, ref, d = ca.SX.sym("w", 8), ca.SX.sym("P", len(names)), ca.SX.sym("ref", 5), ca.SX.sym("d", 3)
    q, chi, z = w[0:4], w[4:7], w[7]
    u, U, sigma, e, _, b, _ = law(q, chi, z, ref, P)
    a = acc(q, u, P, d)
    f = ca.vertcat(q[1], a[0], q[3], a[1], e[0], e[1], e[2], P[names.index("eta4")] * e[3])
    F = ca.Function("closed_loop", [w, P, ref, d], [f, ca.jacobian(f, w), ca.jacobian(f, d)])
    outputs = ca.Function("outputs", [w, P, ref], [u, U, sigma, e, b])
    loop = _Loop(names, np.array(le.flat_param_defaults, dtype=float), F, outputs, acc, U_fn,
                 e_free_of_z=not ca.depends_on(e, z))
    return loop


def _lqr_loop(synthesis, K: np.ndarray, u_limit: float) -> _Loop:
    """The LQR loop u = -K (q - q_ref); P carries the model parameters only."""
    m = synthesis.model
    names = tuple(m.parameters)
    acc, U_fn = _plant_functions(synthesis, names)
    w, P, ref, d = ca.SX.sym("w", 4), ca.SX.sym("P", len(names)), ca.SX.sym("ref", 5), ca.SX.sym("d", 3)
    dq = ca.vertcat(w[0] - ref[0], w[1] - ref[1], w[2], w[3])
    u = -ca.dot(ca.DM(K), dq)
    if math.isfinite(u_limit):
        u = ca.fmin(ca.fmax(u, -u_limit), u_limit)
    a = acc(w, u, P, d)
    f = ca.vertcat(w[1], a[0], w[3], a[1])
    F = ca.Function("lqr_loop", [w, P, ref, d], [f, ca.jacobian(f, w), ca.jacobian(f, d)])
    outputs = ca.Function("outputs", [w, P, ref], [u])
    return _Loop(names, np.array([float(v) for v in m.parameters.values()]), F, outputs, acc, U_fn, True)


def _param_vector(loop: _Loop, params: Mapping[str, float] | None) -> np.ndarray:
    P = loop.defaults.copy()
    for k, v in (params or {}).items():
        if k not in loop.names:
            raise LinearizationError(f"unknown parameter {k!r}; known: {', '.join(loop.names)}")
        P[loop.names.index(k)] = float(v)
    return P


def _reference(synthesis) -> tuple[np.ndarray, tuple[str, ...]]:
    """(r0, 0, 0, 0, 0) of the reference at t = 0, and a note when the reference varies in time."""
    fn = reference_function(synthesis)
    r = np.zeros(5)
    r[0] = fn(0.0)[0]
    if getattr(fn, "constant", False):
        return r, ()
    return r, (f"the reference varies in time: linearized at its value at t = 0 ({r[0]:.6g}) held constant",)


# ---------------------------------------------------------------------------------------
# Equilibria
# ---------------------------------------------------------------------------------------

def _evaluate(loop: _Loop, w, P, ref, d):
    f, J, E = loop.F(w, P, ref, d)
    return np.asarray(f, dtype=float).ravel(), np.asarray(J, dtype=float), np.asarray(E, dtype=float)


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
    for method in ("hybr", "lm"):
        sol = scipy.optimize.root(fun, w0, jac=True, method=method, options={"xtol": 1e-14})
        if np.all(np.isfinite(sol.x)) and np.max(np.abs(fun(sol.x)[0])) <= tol:
            return np.asarray(sol.x, dtype=float)
    return None


def _law_u(loop: _Loop, w: np.ndarray, P, ref) -> float:
    out = loop.outputs(w, P, ref)
    return float(out[0] if isinstance(out, (list, tuple)) else out)


def _guess(synthesis, loop: _Loop, n: int, P, ref) -> np.ndarray:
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


def _equilibrium(synthesis, loop: _Loop, n: int, P, ref, dvec, w_start: np.ndarray | None = None):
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


# ---------------------------------------------------------------------------------------
# The independent Jacobians
# ---------------------------------------------------------------------------------------

def _local_branches(exprs: Sequence[sympy.Expr], args: Sequence[sympy.Symbol], values: Sequence[float]):
    """exprs with every piecewise function replaced by its branch at the point.

    Max/Min become their active argument (sat(sigma/phi) -> sigma/phi inside the layer, a
    constant outside); sign(s) and Abs(s) = sign(s) s get sign(s) as a held symbol: its
    derivative is 0 wherever s != 0, and at s = 0 the discontinuous term is excluded (see the
    module docstring).  Returns (exprs, held symbols, their values).
    """
    at = dict(zip(args, (sympy.Float(v) for v in values)))

    def value(e: sympy.Expr) -> float:
        return float(sympy.sympify(e).xreplace(at).evalf())

    exprs = [sympy.sympify(e) for e in exprs]
    while True:  # outermost first; an active argument may hold further Max/Min
        nodes = {n for e in exprs for n in e.atoms(sympy.Max, sympy.Min)}
        if not nodes:
            break
        table = {}
        for n in nodes:
            vals = [value(a) for a in n.args]
            pick = int(np.argmax(vals)) if isinstance(n, sympy.Max) else int(np.argmin(vals))
            table[n] = n.args[pick]
        exprs = [e.xreplace(table) for e in exprs]
    nodes = sorted({n for e in exprs for n in e.atoms(sympy.sign, sympy.Abs)}, key=sympy.default_sort_key)
    held = list(sympy.symbols(f"held_sign0:{len(nodes)}", real=True))
    table = {n: h if isinstance(n, sympy.sign) else h * n.args[0] for n, h in zip(nodes, held)}
    held_vals = [float(np.sign(value(n.args[0]))) for n in nodes]
    return [e.xreplace(table) for e in exprs], held, held_vals


def sympy_jacobian(synthesis, w: np.ndarray, params: Mapping[str, float] | None = None) -> np.ndarray:
    """df/dw of the IBISMC loop at w from sympy derivatives of the design expressions, by the chain rule.

    An independent derivation of `closed_loop_linearization`'s A (which CasADi differentiates
    from the generated law), for the test suite.

    Parameters
    ----------
    synthesis : Synthesis
    w : numpy.ndarray
        (8,) the state (q, chi, z).
    params : mapping, optional
        Overrides of the flat parameters, as for closed_loop_linearization.

    Returns
    -------
    numpy.ndarray
        (8, 8)
    """
    loop = _ibismc_loop(synthesis)
    P = _param_vector(loop, params)
    ref, _ = _reference(synthesis)
    m, rf, des = synthesis.model, synthesis.regular_form, synthesis.design
    qs = list(m.state_symbols)
    ps = list(m.parameter_symbols)
    names = list(loop.names)
    pv = {s: P[names.index(n)] for s, n in zip(ps, m.parameters)}
    gv = {s: P[names.index(str(s))] for s in (*KAPPA, *ETA)}
    qv = dict(zip(qs, w[:4]))

    def num(expr, extra) -> float:
        values = {k: sympy.Float(float(v), 30) for k, v in {**pv, **gv, **extra}.items()}
        return float(sympy.sympify(expr).xreplace(values).evalf(30))

    Jx = np.array([[num(sympy.diff(xi, s), qv) for s in qs] for xi in rf.q_to_x])  # dx/dq
    xv = {X[i]: num(rf.q_to_x[i], qv) for i in range(4)}
    at = {**xv, **dict(zip(CHI, w[4:7])), Z: w[7], **dict(zip(R[:5], ref))}
    in_x = [*X, *CHI, Z]
    args = [*in_x, *R[:5], *ps, *KAPPA, *ETA]
    vals = [at[s] for s in (*in_x, *R[:5])] + [pv[s] for s in ps] + [gv[s] for s in (*KAPPA, *ETA)]
    exprs, held, held_vals = _local_branches([*des.e, des.U], args, vals)
    grads = [[sympy.diff(ex, v) for v in in_x] for ex in exprs]
    f = sympy.lambdify([*args, *held], [grads, exprs[4]], modules="numpy", cse=True)
    with np.errstate(all="ignore"):
        D, U_val = f(*vals, *held_vals)
    D = np.array(D, dtype=float)  # rows e1..e4, U; columns x1..x4, chi1..3, z
    U_val = float(U_val)

    def to_w(row: np.ndarray) -> np.ndarray:  # d/dw from d/d(x, chi, z)
        return np.concatenate([row[:4] @ Jx, row[4:]])
    de = np.array([to_w(D[i]) for i in range(4)])
    dU = to_w(D[4])
    u_of_U, _, Usym, usym = input_maps(synthesis)
    uq = {**qv, Usym: U_val}
    du = np.concatenate([[num(sympy.diff(u_of_U, s), uq) for s in qs], np.zeros(4)]) \
        + num(sympy.diff(u_of_U, Usym), uq) * dU
    u_val = num(u_of_U, uq)
    limit = P[names.index("u_limit")]
    if limit > 0 and abs(u_val) > limit:  # clamped at the equilibrium: u does not move
        du = np.zeros(8)
    u_val = max(-limit, min(limit, u_val)) if limit > 0 else u_val
    a1, a2 = plant_accelerations(synthesis, with_disturbance=False)
    A = np.zeros((8, 8))
    A[0, 1] = A[2, 3] = 1.0
    for row, acc in ((1, a1), (3, a2)):
        point = {**qv, usym: u_val}
        dq = np.array([num(sympy.diff(acc, s), point) for s in qs])
        A[row] = np.concatenate([dq, np.zeros(4)]) + num(sympy.diff(acc, usym), point) * du
    A[4:7] = de[:3]
    A[7] = P[names.index("eta4")] * de[3]
    return A


def _switching_notes(synthesis, sigma: float, P: np.ndarray, names: Sequence[str]) -> tuple[str, ...]:
    m = synthesis.model
    if m.switching == "sign":
        where = "the equilibrium has sigma = 0, where" if sigma == 0.0 else \
            f"the equilibrium has sigma = {sigma:.3g}; near sigma = 0"
        return (f"switching sign(sigma): its derivative is 0 away from sigma = 0; {where} the discontinuous "
                "term kappa4 kappa5 sign(sigma)/b is excluded from A (the sampled loop chatters in a band "
                "that kappa5 sets)",)
    phi = float(m.boundary_layer)
    k5 = P[list(names).index("kappa5")]
    if m.switching == "sat" and abs(sigma) >= phi:
        return (f"switching sat(sigma/phi) is saturated at the equilibrium (|sigma| >= phi = {phi:g}): "
                "the switching term is constant, its slope 0",)
    return (f"switching {m.switching}(sigma/phi), phi = {phi:g}: the boundary layer's slope is included "
            f"(kappa4 (1 + kappa5/phi) = kappa4 (1 + {k5 / phi:.3g}) on sigma at sigma = 0)",)


# ---------------------------------------------------------------------------------------
# Public API
# ---------------------------------------------------------------------------------------

def _eig_sorted(A: np.ndarray) -> np.ndarray:
    lam = np.linalg.eigvals(A)
    return lam[np.lexsort((lam.imag, lam.real))]


def _relative_difference(A: np.ndarray, B: np.ndarray) -> float:
    return float(np.max(np.abs(A - B)) / max(np.max(np.abs(A)), np.finfo(float).tiny))


def closed_loop_linearization(synthesis, params: Mapping[str, float] | None = None,
                              check: bool = False) -> Linearization:
    """The IBISMC closed loop (q, chi, z) linearized at its equilibrium.

    Parameters
    ----------
    synthesis : Synthesis
        The synthesized controller; its generated CasADi `law` is differentiated.
    params : mapping of str to float, optional
        Overrides of the generated code's flat parameters (model parameters, kappa1..5,
        eta1..4, u_limit, b_min, state_limit); the plant uses the same model parameters.
    check : bool, optional
        Also compute A independently, from sympy's derivatives of the design (`sympy_jacobian`),
        and record the difference (seconds of sympy: the test suite does it).

    Returns
    -------
    Linearization
        A of size 8 in the state (p1, p1', p2, p2', chi1, chi2, chi3, z), its eigenvalues and,
        with `check`, the sympy check.  The equilibrium is solved for (nonzero integrators if the design needs
        them); the switching term enters as described in the module docstring.

    Raises
    ------
    LinearizationError
        When no equilibrium is found or a parameter name is unknown.
    """
    loop = _ibismc_loop(synthesis)
    P = _param_vector(loop, params)
    ref, notes = _reference(synthesis)
    w, _, _, u = _equilibrium(synthesis, loop, 8, P, ref, np.zeros(3))
    _, A, _ = _evaluate(loop, w, P, ref, np.zeros(3))
    sigma = float(loop.outputs(w, P, ref)[2])
    limit = P[loop.names.index("u_limit")]
    if limit > 0 and abs(u) >= limit:
        notes += (f"u = {u:.4g} is at the input limit at the equilibrium: the input does not move in A",)
    m = synthesis.model
    states = tuple(str(s) for s in m.state_symbols) + ("chi1", "chi2", "chi3", "z")
    method, error = "", math.nan
    if check:
        method = ("sympy derivatives of the design's e1..e4 and U, x(q), the input map and the plant, "
                  "by the chain rule")
        error = _relative_difference(A, sympy_jacobian(synthesis, w, params))
    return Linearization("IBISMC", states, w, u, A, _eig_sorted(A), method, error,
                         notes + _switching_notes(synthesis, sigma, P, loop.names))


def _lqr(synthesis, weights=None, params: Mapping[str, float] | None = None):
    """The LQR (designed on the plant with `params`), its input limit (inf: none), its loop and P."""
    model_params = {k: v for k, v in (params or {}).items() if k in synthesis.model.parameters}
    design = lqr_design(synthesis, weights, model_params or None)
    limit = float((params or {}).get("u_limit", synthesis.model.input_limit or 0.0))
    limit = limit if limit > 0 else math.inf
    loop = _lqr_loop(synthesis, np.array(design.K), limit)
    return design, limit, loop, _param_vector(loop, model_params)


def lqr_linearization(synthesis, weights=None, params: Mapping[str, float] | None = None,
                      check: bool = False) -> Linearization:
    """The LQR baseline's closed loop linearized at its equilibrium.

    Parameters
    ----------
    synthesis : Synthesis
        The model the baseline is built for.
    weights : ibismc_sym.synthesis.lqr.LQRWeights, optional
        The LQR weights (the baseline's defaults when None).
    params : mapping of str to float, optional
        Overrides of the model parameters (and u_limit) for the design and the plant.
    check : bool, optional
        Also check A against A_plant - B K with (A_plant, B) of ibismc_sym.synthesis.lqr.plant_linearization
        (sympy), and record the difference.

    Returns
    -------
    Linearization
        A of size 4 in the physical state.
    """
    design, limit, loop, P = _lqr(synthesis, weights, params)
    ref, notes = _reference(synthesis)
    w, _, _, u = _equilibrium(synthesis, loop, 4, P, ref, np.zeros(3))
    _, A, _ = _evaluate(loop, w, P, ref, np.zeros(3))
    method, error = "", math.nan
    if check:
        A_p, B_p = plant_linearization(synthesis, params, tuple(w))
        A_check = A_p - B_p @ np.array(design.K)[None, :] if abs(u) < limit else A_p
        method, error = "A_plant - B K, (A_plant, B) from sympy (ibismc_sym.synthesis.lqr.plant_linearization)", \
            _relative_difference(A, A_check)
    states = tuple(str(s) for s in synthesis.model.state_symbols)
    return Linearization("LQR", states, w, u, A, _eig_sorted(A), method, error, notes)


def slowest_mode_warning(lin: Linearization, duration: float) -> str | None:
    """A warning when the slowest closed-loop mode outlasts the simulation.

    Parameters
    ----------
    lin : Linearization
        The closed loop's linearization.
    duration : float
        The simulation's duration in seconds.

    Returns
    -------
    str or None
        The warning text, or None when every mode's time constant is at most `duration`.
    """
    tau = lin.slowest_time_constant
    if tau <= duration:
        return None
    lam, state = lin.slowest_mode()
    text = f"{lam.real:.3g}" + (f" {'+' if lam.imag >= 0 else '-'} {abs(lam.imag):.3g}i" if lam.imag else "")
    if not math.isfinite(tau):
        return (f"{lin.controller}: the linearized closed loop has a mode with Re lambda >= 0 (lambda = {text} 1/s, "
                f"mostly {state}): the equilibrium is not asymptotically stable and that mode never settles")
    return (f"{lin.controller}: the slowest closed-loop mode (lambda = {text} 1/s, mostly {state}) has a time "
            f"constant of {tau:.3g} s, longer than the simulation's {duration:g} s: the run ends before it settles")


def _disturbance_vector(channel: str, d: float) -> np.ndarray:
    if channel not in CHANNELS:
        raise LinearizationError(f"unknown disturbance channel {channel!r}; choose one of {', '.join(CHANNELS)}")
    v = np.zeros(3)
    v[CHANNELS.index(channel)] = float(d)
    return v


def _numeric_in_q(synthesis, expr: sympy.Expr, P: np.ndarray, names: Sequence[str]):
    m = synthesis.model
    values = {s: P[list(names).index(n)] for s, n in zip(m.parameter_symbols, m.parameters)}
    return sympy.lambdify(list(m.state_symbols), sympy.sympify(expr).xreplace(values), modules="math")


def structural_floor(synthesis, p2: float, params: Mapping[str, float] | None = None) -> float:
    """G(p2) - G(0): where p1 rests when x1 = p1 - G(p2) is regulated to the reference and p2 is held tilted.

    Parameters
    ----------
    synthesis : Synthesis
        The synthesis whose regular form gives G.
    p2 : float
        The actuated coordinate at rest.
    params : mapping of str to float, optional
        Overrides of the model parameters.

    Returns
    -------
    float
        The offset of p1 from the reference that the design leaves by construction.
    """
    m, rf = synthesis.model, synthesis.regular_form
    values = {s: float((params or {}).get(n, v)) for s, n, v in
              zip(m.parameter_symbols, m.parameters, m.parameters.values())}
    G = sympy.sympify(rf.G).xreplace(values)
    return float(G.subs(rf.p2, p2)) - float(G.subs(rf.p2, 0))


def disturbance_steady_state(synthesis, d: float, channel: str, controller: str = "ibismc",
                             params: Mapping[str, float] | None = None) -> SteadyState:
    """The closed loop's equilibrium under a constant disturbance, and its offsets.

    With integral action (eta1 > 0) the IBISMC's equilibrium has e1 = x1 - r = 0 exactly:
    chi1' = e1 vanishes only there.  The design regulates x1 = p1 - G(p2), so p1 keeps the
    structural offset G(p2*) - G(0).  The LQR has no integral action: its offsets are the
    static gain of the loop.

    Parameters
    ----------
    synthesis : Synthesis
        The synthesized controller.
    d : float
        The disturbance: an acceleration on p1'' ("unactuated") or p2'' ("actuated"), or a value
        of U ("matched": p1'' += M12 d, p2'' += M22 d).
    channel : str
        One of CHANNELS.
    controller : str
        "ibismc" (the generated law) or "lqr" (the baseline with its default weights).
    params : mapping of str to float, optional
        Parameter overrides, as for closed_loop_linearization (model parameters only for "lqr").

    Returns
    -------
    SteadyState
        The state at rest, the input, the offsets of p1, p2 and e1, and the structural floor.

    Raises
    ------
    LinearizationError
        When the loop has no equilibrium near the linearization's guess (e.g. the disturbance is
        more than the input can hold), or the channel or controller is unknown.
    """
    if controller not in CONTROLLERS:
        raise LinearizationError(f"unknown controller {controller!r}; choose one of {', '.join(CONTROLLERS)}")
    dvec = _disturbance_vector(channel, d)
    if controller == "ibismc":
        loop, n = _ibismc_loop(synthesis), 8
        P = _param_vector(loop, params)
    else:
        _, _, loop, P = _lqr(synthesis, None, params)
        n = 4
    ref, _ = _reference(synthesis)
    w_eq, _, _, _ = _equilibrium(synthesis, loop, n, P, ref, np.zeros(3))
    _, A, E = _evaluate(loop, w_eq, P, ref, np.zeros(3))
    try:  # the linearization's guess: A dw + E d = 0
        guess = w_eq - np.linalg.solve(A, E @ dvec)
    except np.linalg.LinAlgError:
        guess = w_eq
    w, regime, residual, u = _equilibrium(synthesis, loop, n, P, ref, dvec, guess)
    x1 = _numeric_in_q(synthesis, synthesis.regular_form.q_to_x[0], P, loop.names)
    mp = {n_: P[list(loop.names).index(n_)] for n_ in synthesis.model.parameters}
    floor = structural_floor(synthesis, w[2], mp) - structural_floor(synthesis, w_eq[2], mp)
    return SteadyState(
        controller="IBISMC" if n == 8 else "LQR", channel=channel, d=float(d),
        q=tuple(float(v) for v in w[:4]),  # type: ignore[arg-type]
        chi=tuple(float(v) for v in w[4:7]) if n == 8 else None,  # type: ignore[arg-type]
        z=float(w[7]) if n == 8 else None, u=u,
        offset_p1=float(w[0] - ref[0]), offset_p2=float(w[2] - w_eq[2]),
        e1=float(x1(*w[:4]) - ref[0]), structural_floor=floor, regime=regime, residual=residual)


def disturbance_steady_states(synthesis, d: float, channels: Sequence[str] = CHANNELS,
                              params: Mapping[str, float] | None = None) -> list[SteadyState]:
    """disturbance_steady_state for the IBISMC and the LQR on each channel.

    Parameters
    ----------
    synthesis : Synthesis
        The synthesized controller.
    d : float
        The disturbance (see disturbance_steady_state).
    channels : sequence of str
        Channels from CHANNELS.
    params : mapping of str to float, optional
        Overrides of the IBISMC's parameters (the LQR gets the model parameters among them).

    Returns
    -------
    list of SteadyState
        IBISMC then LQR for each channel in turn.
    """
    lqr_params = {k: v for k, v in (params or {}).items() if k in synthesis.model.parameters}
    return [disturbance_steady_state(synthesis, d, ch, c, params if c == "ibismc" else lqr_params)
            for ch in channels for c in CONTROLLERS]


def _disturbed_plant(synthesis, d: float, channel: str, substeps: int, params: Mapping[str, float] | None):
    """The simulator's Plant with the constant disturbance in place of simulation.disturbance."""
    m = synthesis.model
    p1, p2 = m.unactuated.name, m.actuated.name
    d_ = sympy.Float(d)
    table = {"unactuated": {p1: d_}, "actuated": {p2: d_}, "matched": {p1: m.M12 * d_, p2: m.M22 * d_}}
    if channel not in table:
        raise LinearizationError(f"unknown disturbance channel {channel!r}; choose one of {', '.join(CHANNELS)}")
    model = dataclasses.replace(m, simulation=dataclasses.replace(m.simulation, disturbance=table[channel]))
    return Plant(dataclasses.replace(synthesis, model=model), substeps, params=params)


def disturbance_response(synthesis, d: float, channel: str, controller: str = "ibismc",
                         times: Sequence[float] = (5.0, 10.0, 30.0), backend: str = "c",
                         period: float | None = None, workdir=None,
                         params: Mapping[str, float] | None = None) -> DisturbanceResponse:
    """Simulate from rest under a constant disturbance and sample e1 = x1 - r and p1 - r.

    Parameters
    ----------
    synthesis : Synthesis
        The synthesized controller.
    d : float
        The disturbance (see disturbance_steady_state).
    channel : str
        One of CHANNELS.
    controller : str
        "ibismc" (the generated code through `backend`) or "lqr".
    times : sequence of float
        Sampling instants in seconds; the run lasts until the last one.
    backend : str
        The IBISMC backend for simulate.make_controller ("c", "python", "casadi", "sympy").
    period : float, optional
        The controller period (the model's when None).
    workdir : path, optional
        Where the generated code goes (a temporary folder when None).
    params : mapping of str to float, optional
        Parameter overrides for the controller and the plant, as for closed_loop_linearization
        (the LQR and the plant take the model parameters among them).

    Returns
    -------
    DisturbanceResponse
        e1, p1 - r and p2 at each instant (nan after a run that ended early), and the run's status.
    """
    if controller not in CONTROLLERS:
        raise LinearizationError(f"unknown controller {controller!r}; choose one of {', '.join(CONTROLLERS)}")
    m = synthesis.model
    loop = _ibismc_loop(synthesis)
    P = _param_vector(loop, params)
    model_params = {k: v for k, v in (params or {}).items() if k in m.parameters}
    plant = _disturbed_plant(synthesis, d, channel, DEFAULT_SUBSTEPS, model_params)
    if controller == "ibismc":
        ctrl = make_controller(synthesis, backend, workdir, params)
    else:  # designed on the plant with the model parameters given, as lqr_linearization
        K = lqr_design(synthesis, params=model_params or None).K
        ctrl = make_baseline("lqr", synthesis, {**model_params, **{f"k{i + 1}": k for i, k in enumerate(K)}},
                             backend="c" if backend == "c" else "python")
    r0 = reference_function(synthesis)(0.0)[0]
    q0 = _guess(synthesis, loop, 8, P, np.array([r0, 0, 0, 0, 0]))[:4]
    names = m.state_names
    res = simulate(synthesis, ctrl, duration=float(max(times)), period=period, plant=plant,
                   initial=dict(zip(names, (float(v) for v in q0))))
    x1 = _numeric_in_q(synthesis, synthesis.regular_form.q_to_x[0], P, loop.names)
    samples = []
    for t in times:
        k = int(np.argmin(np.abs(res.t - t)))
        ok = abs(res.t[k] - t) <= 0.5 * (res.t[1] - res.t[0] if len(res.t) > 1 else 1.0)
        q = res.q[k]
        samples.append((x1(*q) - r0, q[0] - r0, q[2] - q0[2]) if ok else (math.nan,) * 3)
    e1, p1, p2 = (tuple(float(s[i]) for s in samples) for i in range(3))
    return DisturbanceResponse("IBISMC" if controller == "ibismc" else "LQR", channel, float(d),
                               tuple(float(t) for t in times), e1, p1, p2, res.status, res.message)
