"""The method's assumptions (paper assumptions 2 to 5), checked on the domain.

Each check returns pass, warn or fail with a detail that says where.  The
working domain is fixed here: the model's, or, where the model gives none
for the actuated coordinate, the largest interval around 0 on which the
assumptions hold.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np
import sympy

from ibismc_sym.core.plain import plain_number
from ibismc_sym.core.symbols import W, X
from ibismc_sym.model.loading import Model
from ibismc_sym.synthesis.regular_form import DEFAULT_HALF_WIDTH, SEARCH_BOUND, RegularForm, singular_mask
from ibismc_sym.synthesis.simplify import bounded_simplify, compact, tan_as_sin_cos

__all__ = ["GRID_POINTS", "INVERSE_MAX_OPS", "ZERO_TOL", "VELOCITY_SCAN", "AssumptionResult", "Factorization",
           "Domain", "check_equilibrium", "check_velocity_free", "factorize", "working_domain",
           "check_factorization", "check_input_channel", "check_design_gain"]

GRID_POINTS = 2001
INVERSE_MAX_OPS = 20  # the largest H12 whose inverse x3* = H12^-1(zeta*) is sought (the bundled ones: 1-6)
ZERO_TOL = 1e-9
# The sign of b is scanned with velocities up to VELOCITY_SCAN times the sampling box where
# the model does not bound them: a pendulum swinging at a few rad/s is ordinary.
VELOCITY_SCAN = 10.0


@dataclass(frozen=True)
class AssumptionResult:
    """The verdict on one of the method's assumptions (paper assumptions 2 to 5).

    Parameters
    ----------
    id : str
        "A2".."A5".
    status : str
        "pass", "warn" or "fail".
    detail : str
        Why, and where on the domain.
    """

    id: str  # "A2".."A5"
    status: str  # "pass", "warn" or "fail"
    detail: str


@dataclass(frozen=True)
class Factorization:
    """H1d = H10(x1,x2) + H11(x1,x2) H12(x3) (A4), or the acceleration-level path.

    Parameters
    ----------
    kind : str
        "product" or "acceleration".
    H10, H11 : sympy.Expr
        In x1, x2.
    H12 : sympy.Expr
        In x3; for "acceleration": H1d itself (H11 = 1, H10 = 0).
    H12_inverse : sympy.Expr or None
        H12^-1 at the symbol W, where sympy finds it.
    """

    kind: str  # "product" or "acceleration"
    H10: sympy.Expr
    H11: sympy.Expr
    H12: sympy.Expr  # for "acceleration": H1d itself (H11 = 1, H10 = 0)
    H12_inverse: sympy.Expr | None  # H12^-1 at the symbol W, where sympy finds it


@dataclass(frozen=True)
class Domain:
    """Where the controller is valid, in the physical coordinates and velocities.

    `limits` holds the real bounds: the model's, plus the actuated coordinate's
    interval found where the model gives none.  `box` bounds every coordinate
    and velocity for sampling: `limits`, else +-DEFAULT_HALF_WIDTH.

    Parameters
    ----------
    box : mapping of str to (float, float)
        The sampling box, by coordinate and velocity name.
    limits : mapping of str to (float, float)
        The real bounds, by name.
    note : str
        How the actuated coordinate's interval was found, for the report.
    """

    box: Mapping[str, tuple[float, float]]
    limits: Mapping[str, tuple[float, float]]
    note: str




def _fn(expr: sympy.Expr, args: Sequence[sympy.Symbol], model: Model) -> Callable:
    return sympy.lambdify(args, sympy.sympify(expr).subs(model.parameter_values()), modules="numpy")


def _along_x3(expr: sympy.Expr, model: Model, grid: np.ndarray) -> np.ndarray:
    """expr at (0, 0, x3, 0) for x3 on the grid."""
    with np.errstate(all="ignore"):
        values = _fn(expr, X, model)(0.0 * grid, 0.0 * grid, grid, 0.0 * grid)
    return np.asarray(values, dtype=float) * np.ones_like(grid)


def _obstructions(values: np.ndarray, grid: np.ndarray, zeros_matter: bool = True) -> dict[int, float]:
    """For each side of 0 (+1, -1), the first grid point outwards where values have a pole
    or, where zeros matter, vanish or change sign."""
    found = {}
    for side in (1, -1):
        half = side * grid >= 0
        order = np.argsort(np.abs(grid[half]), kind="stable")
        g, v = grid[half][order], values[half][order]
        bad = singular_mask(v)
        if zeros_matter:
            with np.errstate(invalid="ignore"):
                bad |= (np.abs(v) < ZERO_TOL) | (np.sign(v) != np.sign(v[0]))
        idx = np.flatnonzero(bad)
        if idx.size:
            found[side] = float(g[idx[0]])
    return found


def _first_bad(values: np.ndarray, grid: np.ndarray) -> float | None:
    """The obstruction nearest to 0, the positive side first on a tie."""
    found = _obstructions(values, grid)
    return min(found.values(), key=lambda p: (round(abs(p), 9), -p)) if found else None


def _refined_obstruction(expr: sympy.Expr, model: Model, grid: np.ndarray, point: float) -> float:
    """The obstruction at grid point `point` moved, by bisection from the grid point before it, to
    where expr(0, 0, x3, 0) first vanishes or changes sign: a wide domain's grid is coarse."""
    f = _fn(expr, X, model)
    good, fine = point - np.sign(point) * float(grid[1] - grid[0]), point
    sign = np.sign(float(f(0.0, 0.0, good, 0.0)))
    if good * point < 0 or sign == 0:
        return point
    for _ in range(60):
        mid = 0.5 * (good + fine)
        v = float(f(0.0, 0.0, mid, 0.0))
        good, fine = (mid, fine) if np.isfinite(v) and np.sign(v) == sign and abs(v) >= ZERO_TOL else (good, mid)
    return fine


def _narrower_domain(model: Model, obstruction: float) -> str:
    """Where the file's own domain of the actuated coordinate reaches past an obstruction: the
    interval about 0 that the assumption holds on, for the message to propose."""
    name = model.actuated.name
    if name not in model.domain:
        return ""
    lo, hi = model.domain[name]
    bound = abs(obstruction)
    return (f", inside the file's domain {name} in [{lo:g}, {hi:g}]; the assumption holds for |{name}| < "
            f"{bound:.4g} about 0: a domain for {name} inside that keeps this order of the coordinates")


def _exact_zero_near(expr: sympy.Expr, model: Model, point: float) -> str:
    """Name a zero or pole of expr(x3) near a numerically found point exactly, where sympy can."""
    x3 = X[2]
    e = sympy.sympify(expr).subs({X[0]: 0, X[1]: 0, X[3]: 0})
    if e.free_symbols - {x3} - set(model.parameter_symbols):
        return f"{point:.6g}"
    numerator, denominator = sympy.fraction(sympy.together(tan_as_sin_cos(e.subs(model.parameter_values()))))
    factors = [base for part in (numerator, denominator)
               for base in (sympy.Mul.make_args(part)) if base.has(x3)]
    for part in (f.base if isinstance(f, sympy.Pow) else f for f in factors):
        try:
            root = float(sympy.nsolve(part, x3, point))
        except (ValueError, TypeError, ZeroDivisionError):
            continue
        if abs(root - point) > 0.05:
            continue
        for k in range(-4, 5):
            if k and abs(k * np.pi / 2 - root) < 1e-9:
                exact = {1: "pi/2", -1: "-pi/2", 2: "pi", -2: "-pi"}.get(k, f"{k}*pi/2")
                return f"{exact} ({root:.6g})"
        return f"{root:.6g}"
    return f"{point:.6g}"


def check_equilibrium(model: Model, rf: RegularForm) -> AssumptionResult:
    """A2: x = 0 with U = 0 is an equilibrium, H1(0) = H2(0) = 0.

    Parameters
    ----------
    model : Model
        Gives the parameter values at which H1 and H2 are evaluated.
    rf : RegularForm
        The regular form (eq. 3-4) whose H1 and H2 are evaluated at x = 0.

    Returns
    -------
    AssumptionResult
        "A2": "pass" where |H1(0)| and |H2(0)| are at most ZERO_TOL, else "fail" naming the
        values that are not 0.
    """
    origin = {s: 0 for s in X}
    values = {name: sympy.nsimplify(sympy.sympify(e).subs(origin).subs(model.parameter_values()))
              for name, e in (("H1", rf.H1), ("H2", rf.H2))}
    off = {k: float(v) for k, v in values.items() if abs(float(v)) > ZERO_TOL}
    if off:
        what = ", ".join(f"{k}(0) = {plain_number(v)}" for k, v in off.items())
        return AssumptionResult("A2", "fail", f"the origin is not an equilibrium: {what}")
    return AssumptionResult("A2", "pass", "H1(0) = H2(0) = 0: the origin is an equilibrium with U = 0")


def check_velocity_free(rf: RegularForm) -> AssumptionResult:
    """A3: H1 does not depend on x4; where it does, the design uses H1d = H1(x4 = 0).

    Parameters
    ----------
    rf : RegularForm
        The regular form (eq. 3-4), with H1, H1d and delta2 = H1 - H1d.

    Returns
    -------
    AssumptionResult
        "A3": "pass" where H1 does not contain x4, else "warn" naming H1d and the residual
        delta2 left to the certificate.
    """
    if not rf.H1.has(X[3]):
        return AssumptionResult("A3", "pass", "H1 does not depend on x4")
    return AssumptionResult(
        "A3", "warn",
        f"H1 depends on x4; the design uses H1d = H1(x4 = 0) = {rf.H1d}, "
        f"and delta2 = H1 - H1d = {rf.delta2} is left to the certificate (docs/method.md, section 3)")


def factorize(rf: RegularForm) -> Factorization | None:
    """H1d = H10(x1,x2) + H11(x1,x2) H12(x3) with H12(0) = 0 and no constant factor in H12.

    The factorization of assumption 4: H10 = H1d(x3 = 0), H12 is H1d - H10 at x1 = x2 = 0
    with its constant factor moved into H11.

    Parameters
    ----------
    rf : RegularForm
        The regular form (eq. 3-4) whose H1d is factored.

    Returns
    -------
    Factorization or None
        A "product" Factorization, with H12_inverse the branch of H12^-1 (at the symbol W)
        through 0 where sympy finds one (else None); None where H1d does not factor so
        (H1d - H10 is 0 or free of x3, its x3 part depends on x1 or x2, or the ratio to it
        depends on x3): the design then takes the acceleration-level path.
    """
    x1, x2, x3, _ = X
    H10 = bounded_simplify(rf.H1d.subs(x3, 0))
    rest = bounded_simplify(rf.H1d - H10)
    if rest == 0 or not rest.has(x3):
        return None
    H12_raw = rest.subs({x1: 0, x2: 0})
    if H12_raw == 0 or H12_raw.has(x1, x2):
        return None
    ratio = bounded_simplify(rest / H12_raw)
    if ratio.has(x3):
        return None
    coeff, H12 = H12_raw.as_independent(x3, as_Add=False)
    H11 = compact(ratio * coeff)
    inverse = None
    # sympy.solve can run for minutes on a transcendental H12 (exp(sin x3), a series G): the inverse
    # is only reported (x3*), so it is sought for small trigonometric-polynomial forms alone
    solvable = sympy.count_ops(H12) <= INVERSE_MAX_OPS and not (
        H12.atoms(sympy.Function) - H12.atoms(sympy.sin, sympy.cos, sympy.tan))
    try:
        for sol in (sympy.solve(sympy.Eq(H12, W), x3) if solvable else ()):
            if sympy.simplify(sol.subs(W, 0)) == 0:
                inverse = sol
                break
    except NotImplementedError:
        inverse = None
    return Factorization("product", H10, H11, H12, inverse)


def working_domain(model: Model, rf: RegularForm, fact: Factorization | None) -> Domain:
    """The model's domain, with the actuated coordinate's interval found where not given.

    Where the model bounds the actuated coordinate, that interval is used as given.  Otherwise
    the interval of x3 is searched within +-SEARCH_BOUND (at x1 = x2 = x4 = 0) and ends 2%
    inside the first point on each side where G' is singular, or where G2 or dH12/dx3
    (dH1d/dx3 on the acceleration path) vanishes, changes sign or is singular.

    Parameters
    ----------
    model : Model
        The model: its domain, coordinate names and parameter values.
    rf : RegularForm
        The regular form (eq. 3-4) with G', G2 and H1d.
    fact : Factorization or None
        The factorization of H1d (assumption 4), or None for the acceleration-level path.

    Returns
    -------
    Domain
        The sampling box of every coordinate and velocity (unbounded ones +-DEFAULT_HALF_WIDTH),
        the real limits, and a note saying how the actuated interval was fixed.
    """
    box: dict[str, tuple[float, float]] = {}
    for name in (model.unactuated.name, model.unactuated.velocity, model.actuated.velocity):
        box[name] = tuple(model.domain.get(name, (-DEFAULT_HALF_WIDTH, DEFAULT_HALF_WIDTH)))  # type: ignore[assignment]
    p2 = model.actuated.name
    if p2 in model.domain:
        box[p2] = tuple(model.domain[p2])  # type: ignore[assignment]  # tuple() of a (lo, hi) pair is a pair
        return Domain(box, {k: tuple(v) for k, v in model.domain.items()},  # type: ignore[misc]
                      f"{p2} in [{box[p2][0]:.6g}, {box[p2][1]:.6g}] as given")
    grid = np.linspace(-SEARCH_BOUND, SEARCH_BOUND, 2 * GRID_POINTS + 1)
    watched = [("G'", rf.G_prime.subs(rf.p2, X[2]), False), ("G2", rf.G2, True)]
    if fact is not None:
        watched.append(("dH12/dx3", sympy.diff(fact.H12, X[2]), True))
    else:
        watched.append(("dH1d/dx3", sympy.diff(rf.H1d, X[2]), True))
    edges = {-1: -SEARCH_BOUND, 1: SEARCH_BOUND}
    why = []
    for label, expr, zeros_matter in watched:
        for side, point in _obstructions(_along_x3(expr, model, grid), grid, zeros_matter).items():
            if abs(0.98 * point) < abs(edges[side]):
                edges[side] = 0.98 * point
                why.append(f"{label} {'vanishes or ' if zeros_matter else ''}is singular at {point:.6g}")
    lo, hi = edges[-1], edges[1]
    box[p2] = (lo, hi)
    limits: dict[str, tuple[float, float]] = {k: tuple(v) for k, v in model.domain.items()}  # type: ignore[misc]
    limits[p2] = (lo, hi)
    reason = "; ".join(dict.fromkeys(why)) or f"no obstruction within +-{SEARCH_BOUND:.6g}"
    return Domain(box, limits, f"{p2} in [{lo:.6g}, {hi:.6g}], found: the largest interval around 0 "
                       f"where the assumptions hold, 2% inside the first obstruction ({reason})")


def check_factorization(model: Model, rf: RegularForm, fact: Factorization | None,
                        domain: Domain) -> AssumptionResult:
    """A4: H11 != 0 and H12 invertible on the domain, or the acceleration-level path.

    Parameters
    ----------
    model : Model
        Gives the coordinate names and parameter values.
    rf : RegularForm
        The regular form (eq. 3-4) with H1d.
    fact : Factorization or None
        The factorization of H1d from `factorize`; None for the acceleration-level path.
    domain : Domain
        The working domain; H11 is sampled on its box of (x1, x2), H12' (or dH1d/dx3) on
        the interval of the actuated coordinate.

    Returns
    -------
    AssumptionResult
        "A4": "pass" where H11 keeps a nonzero sign and H12 is monotone on the domain;
        "warn" where H1d does not factor but dH1d/dx3 does not vanish (the acceleration-level
        error e3 = H1d - v is used); "fail" where H11 vanishes, H12 is not invertible, or,
        unfactored, dH1d/dx3 vanishes or is singular.
    """
    lo, hi = domain.box[model.actuated.name]
    grid = np.linspace(lo, hi, GRID_POINTS)
    if fact is None:
        slope = sympy.diff(rf.H1d, X[2])
        bad = _first_bad(_along_x3(slope, model, grid), grid)
        if slope == 0 or bad is not None:
            if slope == 0:
                return AssumptionResult("A4", "fail", f"H1d = {rf.H1d} does not factor and dH1d/dx3 = 0 "
                                                      "everywhere: x3 cannot steer x2'")
            assert bad is not None
            bad = _refined_obstruction(slope, model, grid, bad)
            return AssumptionResult("A4", "fail",
                                    f"H1d = {rf.H1d} does not factor and dH1d/dx3 = 0 at x3 = "
                                    f"{_exact_zero_near(slope, model, bad)}: x3 cannot steer x2'"
                                    + _narrower_domain(model, bad))
        return AssumptionResult(
            "A4", "warn",
            f"H1d = {rf.H1d} does not factor as H10(x1,x2) + H11(x1,x2) H12(x3); "
            "the design takes the acceleration-level error e3 = H1d - v (docs/method.md, section 3)")
    H11_at = _fn(fact.H11, X[:2], model)
    pts = np.random.default_rng(0).uniform(-1, 1, size=(2, 500))
    pts[0] *= max(abs(v) for v in domain.box[model.unactuated.name])
    pts[1] *= max(abs(v) for v in domain.box[model.unactuated.velocity])
    with np.errstate(all="ignore"):
        h11 = np.asarray(H11_at(pts[0], pts[1]), dtype=float) * np.ones(pts.shape[1])
    if fact.H11 == 0 or np.any(~np.isfinite(h11) | (np.abs(h11) < ZERO_TOL)) or np.ptp(np.sign(h11)) > 0:
        return AssumptionResult("A4", "fail", f"H11 = {fact.H11} vanishes on the domain")
    slope = sympy.diff(fact.H12, X[2])
    bad = _first_bad(_along_x3(slope, model, grid), grid)
    if bad is not None:
        return AssumptionResult(
            "A4", "fail",
            f"H12 = {fact.H12} is not invertible on the domain: dH12/dx3 = {sympy.simplify(slope)} "
            f"vanishes or is singular at x3 = {_exact_zero_near(slope, model, bad)}")
    return AssumptionResult(
        "A4", "pass",
        f"H1d = H10 + H11 H12 with H10 = {fact.H10}, H11 = {fact.H11}, H12 = {fact.H12}; "
        f"H12 is monotone on [{lo:.6g}, {hi:.6g}]")


def check_input_channel(model: Model, rf: RegularForm, domain: Domain) -> AssumptionResult:
    """A5, first part: G2 != 0 on the domain.

    Parameters
    ----------
    model : Model
        Gives the actuated coordinate's name and the parameter values.
    rf : RegularForm
        The regular form (eq. 3-4) whose input gain G2 is checked.
    domain : Domain
        The working domain; G2 is sampled (at x1 = x2 = x4 = 0) on its interval of x3.

    Returns
    -------
    AssumptionResult
        "A5": "pass" where G2 neither vanishes nor changes sign nor is singular on the
        interval, else "fail" naming the point.
    """
    lo, hi = domain.box[model.actuated.name]
    if rf.G2 == 0:
        return AssumptionResult("A5", "fail", "G2 is identically 0")
    grid = np.linspace(lo, hi, GRID_POINTS)
    bad = _first_bad(_along_x3(rf.G2, model, grid), grid)
    if bad is not None:
        return AssumptionResult(
            "A5", "fail",
            f"G2 = {rf.G2} vanishes at x3 = {model.actuated.name} = {_exact_zero_near(rf.G2, model, bad)}, "
            f"inside the domain [{lo:.6g}, {hi:.6g}]")
    return AssumptionResult("A5", "pass", f"G2 != 0 on [{lo:.6g}, {hi:.6g}]")


def check_design_gain(model: Model, rf: RegularForm, b: sympy.Expr, domain: Domain,
                      result: AssumptionResult, points: int = 2000) -> AssumptionResult:
    """A5, second part: the coefficient b of U in sigma' is nonzero at the equilibrium;
    a warning names the point nearest to it, in the domain box, where b changes sign.

    Integrators and reference are 0 for this check (b does not depend on them for the
    bundled models; where it does, the law checks |b| at run time).

    Parameters
    ----------
    model : Model
        Gives the parameter values, the gains kappa1..kappa5 and eta1..eta4 substituted in b,
        and the coordinate names.
    rf : RegularForm
        The regular form (eq. 3-4); its q_to_x maps the sampled physical states to x.
    b : sympy.Expr
        The coefficient of U in sigma' (Design.b), in x1..x4, the gains and the parameters.
    domain : Domain
        The working domain; the sign of b is scanned on its limits, else on its box (the
        velocities VELOCITY_SCAN times wider).
    result : AssumptionResult
        The first part of A5 from `check_input_channel`; returned as it is where it failed
        (and b is nonzero at the equilibrium).
    points : int, optional
        Number of points sampled in the box (default 2000).

    Returns
    -------
    AssumptionResult
        "A5": "fail" where b is 0 or not finite at the equilibrium; `result` where it
        failed; "warn" naming the sampled point nearest the equilibrium where b changes sign
        or is not finite; else `result`'s status with the value of b added to its detail.
    """
    values = dict(model.parameter_values())
    values.update({sympy.Symbol(f"kappa{i}", real=True): model.gains[f"kappa{i}"] for i in range(1, 6)})
    values.update({sympy.Symbol(f"eta{i}", real=True): model.gains[f"eta{i}"] for i in range(1, 5)})
    b_num = sympy.sympify(b).subs(values)
    b_num = b_num.subs({s: 0 for s in b_num.free_symbols - set(X)})
    b0 = complex(b_num.subs({x: 0 for x in X}).evalf())
    if not np.isfinite(b0.real) or abs(b0) < ZERO_TOL:
        return AssumptionResult("A5", "fail",
                                f"b = {plain_number(b0.real)} at the equilibrium: U does not enter sigma'")
    if result.status == "fail":
        return result
    detail = f"{result.detail}; b = {b0.real:.6g} at the equilibrium"
    names = model.state_names
    box = {n: domain.limits.get(n, tuple(VELOCITY_SCAN * v for v in domain.box[n])
                                if n in names[1::2] else domain.box[n]) for n in names}
    rng = np.random.default_rng(1)
    q = np.array([rng.uniform(*box[n], size=points) for n in names])  # type: ignore[call-overload]  # box[n]: (lo, hi)
    with np.errstate(all="ignore"):
        x = [np.asarray(_fn(e, model.state_symbols, model)(*q), dtype=float) * np.ones(points) for e in rf.q_to_x]
        bv = np.asarray(_fn(b_num, X, model)(*x), dtype=float) * np.ones(points)
    flipped = np.flatnonzero(~np.isfinite(bv) | (np.sign(bv) != np.sign(b0.real)))
    if flipped.size == 0:
        return AssumptionResult("A5", result.status, f"{detail}, and keeps its sign on the scanned box")
    half = np.array([max(abs(lo), abs(hi)) for lo, hi in (box[n] for n in names)])
    nearest = flipped[np.argmin(np.linalg.norm(q[:, flipped] / half[:, None], axis=0))]
    where = ", ".join(f"{n} = {q[i, nearest]:.3g}" for i, n in enumerate(names))
    return AssumptionResult(
        "A5", "warn",
        f"{detail}, but b changes sign in the scanned box ({flipped.size} of {points} sampled "
        f"points, the nearest at {where}): the law is singular there and the controller reports it; "
        "bound the velocities in `domain` or change the gains")
