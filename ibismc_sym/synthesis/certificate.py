"""The certificate: the Lyapunov identities of docs/method.md, section 3, proved along the closed loop.

Each identity lhs = rhs is proved exactly first, cheapest method first: the residual is evaluated
exactly at random points modulo a prime, each sin(a), cos(a) written in tan(a/2)
(ibismc_sym.synthesis.zero_test: Schwartz-Zippel, with the degree bound and the probability of error
stated in the method). Where that does not show it zero (atoms related otherwise, sin(2a) beside
sin(a)), the residual, with tan written as sin/cos, is brought over one denominator and its
numerator, a polynomial in sin(a), cos(a) and the other atoms, is reduced modulo sin(a)^2 + cos(a)^2
- 1 ("symbolic").  Where the residual is too large for that (more than SYMBOLIC_MAX_OPS operations,
or a numerator of more than SYMBOLIC_MAX_TERMS terms), or the reduction is inconclusive, the
residual is evaluated at random points of the domain. The decision depends on the size of the
problem alone, never on a clock, so a model gets the same methods on every machine (and so the same
synthesis.json), and the proof runs in the calling process: a dask worker, which cannot start
children, certifies too.  The run's symbolic budget (ibismc_sym.core.budget) bounds the time of a
proof that is attempted.

Numerical tolerance (relative): every term is a float64 evaluation of an
expression of at most a few thousand operations; its rounding error is about
(operations) * 2.2e-16 relative to the largest intermediate, below 1e-12 in
practice.  RELATIVE_TOLERANCE = 1e-8 leaves four orders of margin for
ill-conditioned points and still catches any design error whose size is more
than 1e-8 of the terms it is compared with; a wrong sign or a missing term is
of the order of those terms (relative residual ~ 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np
import sympy

from ibismc_sym.core.symbols import CHI, ETA, KAPPA, SIGMA, R, X, Z
from ibismc_sym.model.loading import Model
from ibismc_sym.synthesis.assumptions import Domain
from ibismc_sym.synthesis.design import Design, augmented_field, lie
from ibismc_sym.synthesis.regular_form import RegularForm
from ibismc_sym.synthesis.simplify import tan_as_sin_cos
from ibismc_sym.synthesis.zero_test import zero_test

__all__ = ["RELATIVE_TOLERANCE", "NUMERIC_POINTS", "SYMBOLIC_MAX_OPS", "SYMBOLIC_MAX_TERMS", "IdentityResult",
           "Identity", "identities", "lyapunov_identity", "prove_symbolically", "sample_points",
           "check_numerically", "certify"]

RELATIVE_TOLERANCE = 1e-8
NUMERIC_POINTS = 1000
# The exact proof is attempted where the residual has at most SYMBOLIC_MAX_OPS operations
# (sympy.count_ops).  The largest residual of the bundled examples has 2278 (ball_and_beam_friction's
# sigma'), proved in 0.8 s; the proof's time grows about linearly with the size there (0.35 ms
# per operation), so the bound keeps one proof to a few seconds and leaves four times the
# largest example's size.
SYMBOLIC_MAX_OPS = 10_000
# ... and where the numerator, over one denominator and expanded, has at most this many terms:
# the reduction modulo sin^2 + cos^2 - 1 is a Groebner-basis division whose cost grows with the
# terms.  The bundled examples' numerators cancel to 0 or 2 terms.
SYMBOLIC_MAX_TERMS = 2_000


@dataclass(frozen=True)
class IdentityResult:
    """The outcome of checking one identity of the certificate.

    Parameters
    ----------
    identity : str
        The identity as written, e.g. ``"e1' = e2 - kappa1 e1 - eta1 chi1"``.
    holds : bool
        Proved symbolically, or its largest relative residual is within `RELATIVE_TOLERANCE`.
    method : str
        ``"symbolic"``, or ``"numeric (N points, float64)"``.
    max_residual : float
        0 for a symbolic proof; otherwise the largest relative residual over the sample
        (inf where a residual was not finite or a symbolic check failed).
    """

    identity: str
    holds: bool
    method: str  # "symbolic" or "numeric (N points)"
    max_residual: float  # 0 for a symbolic proof; largest relative residual otherwise


@dataclass(frozen=True)
class Identity:
    """One identity lhs = rhs to prove along the closed loop.

    Parameters
    ----------
    name : str
        The identity as written in the report.
    lhs, rhs : sympy.Expr
        Its two sides; `lhs` is a Lie derivative along the closed-loop field (or, for the
        abstract identity, V' by the chain rule).
    abstract : bool, optional
        The sides are in abstract symbols (e_i, chi_i, sigma, H11, H12', delta2, sign(sigma)):
        proved by expansion alone, never sampled.
    """

    name: str
    lhs: sympy.Expr
    rhs: sympy.Expr
    abstract: bool = False  # in abstract symbols: proved by algebra alone, never sampled


def identities(rf: RegularForm, d: Design) -> list[Identity]:
    """The identities of docs/method.md, section 3 for the design d (Case I keeps those that apply).

    Along the closed loop with Delta = 0 (the design's U and z' in the augmented field):
    e1' and e2' (Case II only), e3', sigma' = -kappa4 (sigma + kappa5 sign(sigma)),
    e4' = -eta4 e4 on sigma = 0, and V' from `lyapunov_identity` (the design of paper eq. 20-36;
    Case I: eq. 7-18).

    Parameters
    ----------
    rf : RegularForm
        The regular form the design was derived on (H1, H2, G2 and delta2 = H1 - H1d).
    d : Design
        The designed law.

    Returns
    -------
    list of Identity
        In the order the report lists them, the abstract V' identity last.
    """
    e1, e2, e3, e4 = d.e
    k1, k2, k3, k4, k5 = KAPPA
    h1, h2, h3, h4 = ETA
    closed = augmented_field(rf, (e1, e2, e3), d.U, d.z_dot)
    sw = d.switch.subs(SIGMA, d.sigma)
    sigma_rhs = -k4 * (d.sigma + k5 * sw)
    on_surface = {Z: -e4}
    e4_on_surface = lie(e4, closed).xreplace(on_surface)
    ids = []
    if d.case == "II":
        ids += [
            Identity("e1' = e2 - kappa1 e1 - eta1 chi1", lie(e1, closed), e2 - k1 * e1 - h1 * CHI[0]),
            Identity("e2' = -e1 - kappa2 e2 - eta2 chi2 + H11 e3 + delta2", lie(e2, closed),
                     -e1 - k2 * e2 - h2 * CHI[1] + d.H11 * e3 + rf.delta2),
        ]
    ids += [
        Identity("e3' = -H11 e2 - kappa3 e3 - eta3 chi3 + H12'(x3) e4", lie(e3, closed),
                 -d.H11 * e2 - k3 * e3 - h3 * CHI[2] + d.e3_slope * e4),
        Identity("sigma' = -kappa4 (sigma + kappa5 sign(sigma))", lie(d.sigma, closed), sigma_rhs),
        Identity("e4' = -eta4 e4 on sigma = 0", e4_on_surface, -h4 * e4),
    ]
    ids.append(lyapunov_identity(d.case))
    return ids


def lyapunov_identity(case: str) -> Identity:
    """V' from the error identities, by the chain rule, in abstract symbols.

    V = sum e_i^2/2 + sum eta_i chi_i^2/2 + sigma^2/2, so V' = sum e_i e_i' +
    sum eta_i chi_i e_i + sigma sigma'; with e_i' and sigma' replaced by the
    right-hand sides proved above, V' is a polynomial identity in e, chi,
    sigma, H11, H12', delta2 and sign(sigma) as independent symbols.

    Parameters
    ----------
    case : str
        ``"II"`` (all three outer errors e1..e3) or ``"I"`` (e3 only, no coupling H11).

    Returns
    -------
    Identity
        With ``abstract=True``: proved by expanding lhs - rhs, never sampled.
    """
    E = sympy.symbols("e1:5", real=True)
    H11, H12p, delta2, sw = sympy.symbols("H11 H12p delta2 sw", real=True)
    k1, k2, k3, k4, k5 = KAPPA
    h1, h2, h3, _ = ETA
    e_dot = [E[1] - k1 * E[0] - h1 * CHI[0],
             -E[0] - k2 * E[1] - h2 * CHI[1] + H11 * E[2] + delta2,
             -H11 * E[1] - k3 * E[2] - h3 * CHI[2] + H12p * E[3]]
    kept = range(3) if case == "II" else range(2, 3)
    lhs = (sum(E[i] * e_dot[i] + (h1, h2, h3)[i] * CHI[i] * E[i] for i in kept)
           + SIGMA * (-k4 * (SIGMA + k5 * sw)))
    rhs = -sum((k1, k2, k3)[i] * E[i] ** 2 for i in kept) - k4 * SIGMA**2 - k4 * k5 * SIGMA * sw + H12p * E[2] * E[3]
    if case == "II":
        rhs += E[1] * delta2
    else:  # Case I has no outer loops: e2 = 0 and no coupling into e3'
        lhs = lhs.subs(H11, 0)
    return Identity("V' = -sum kappa_i e_i^2 - kappa4 sigma^2 - kappa4 kappa5 sigma sign(sigma) "
                    "+ e2 delta2 + H12' e3 e4 (chain rule on the identities above)", lhs, rhs, abstract=True)


def _trig_polynomial_is_zero(expr: sympy.Expr, max_terms: int | None = None) -> bool | None:
    """Exact zero test for rational expressions in trigonometric atoms of independent arguments;
    None where the expanded numerator has more than `max_terms` terms (the reduction is not tried)."""
    expr = tan_as_sin_cos(expr)
    atoms: dict[sympy.Expr, sympy.Symbol] = {}
    relations = []
    for k, arg in enumerate(sorted({f.args[0] for f in expr.atoms(sympy.sin, sympy.cos)}, key=sympy.default_sort_key)):
        s, c = sympy.symbols(f"_s{k} _c{k}")
        atoms[sympy.sin(arg)] = s
        atoms[sympy.cos(arg)] = c
        relations.append(s**2 + c**2 - 1)
    for k, f in enumerate(sorted(expr.atoms(sympy.Function) - set(atoms), key=sympy.default_sort_key)):
        atoms[f] = sympy.Symbol(f"_f{k}")
    poly_expr = expr.xreplace(atoms)
    if poly_expr.atoms(sympy.Function):
        return False
    numerator = sympy.numer(sympy.together(poly_expr))
    numerator = sympy.expand(numerator)
    if numerator == 0:
        return True
    if not relations:
        return False
    if max_terms is not None and len(sympy.Add.make_args(numerator)) > max_terms:
        return None
    gens = sorted(numerator.free_symbols | {g for r in relations for g in r.free_symbols}, key=str)
    _, remainder = sympy.reduced(numerator, relations, *gens, order="grevlex")
    return sympy.expand(remainder) == 0


def prove_symbolically(residual: sympy.Expr, max_ops: int = SYMBOLIC_MAX_OPS,
                       max_terms: int = SYMBOLIC_MAX_TERMS) -> bool | None:
    """True if the residual is exactly zero; None where it is too large to try, or the test is inconclusive.

    The residual, with tan written as sin/cos, is brought over one denominator and its
    numerator is reduced modulo sin(a)^2 + cos(a)^2 - 1 for every angle a.  It is tried only
    where the residual has at most `max_ops` operations and the expanded numerator at most
    `max_terms` terms: the same residual gets the same answer on every machine, whatever its
    load.  The proof runs in the calling process, under the run's symbolic budget.

    Parameters
    ----------
    residual : sympy.Expr
        lhs - rhs of an identity.
    max_ops : int, optional
        The largest ``sympy.count_ops`` of a residual the proof is tried on.
    max_terms : int, optional
        The most terms of the expanded numerator the reduction is tried on.

    Returns
    -------
    True or None
        True: the residual is identically zero.  None: not proved (too large, an error, or a
        nonzero remainder).  Never False: functions other than sin and cos are reduced as
        independent symbols, so a nonzero remainder does not show that the identity fails; the
        numerical check decides.
    """
    if residual == 0:
        return True
    if sympy.count_ops(residual) > max_ops:
        return None
    try:
        return True if _trig_polynomial_is_zero(residual, max_terms) else None
    except Exception:  # noqa: BLE001 -- sympy failing on an odd residual just means "not proved"
        return None


def sample_points(model: Model, rf: RegularForm, domain: Domain, n: int,
                  seed: int = 0) -> dict[sympy.Symbol, np.ndarray]:
    """n random points: the state uniform in the domain box (mapped to x), integrators and
    reference in [-1, 1], gains and parameters at the model's values.

    Parameters
    ----------
    model : Model
        Supplies the coordinate names and the parameter values of the map q -> x.
    rf : RegularForm
        Supplies the map q -> x.
    domain : Domain
        Its `box` bounds each physical coordinate and velocity.
    n : int
        Number of points.
    seed : int, optional
        Seed of the random generator (the certificate is reproducible).

    Returns
    -------
    dict of sympy.Symbol to numpy.ndarray
        Arrays of length n for x1..x4, chi1..chi3, z and r0..r4.  Parameters and gains are
        not in it: `check_numerically` substitutes the model's values.
    """
    rng = np.random.default_rng(seed)
    names = model.state_names
    q = {model.symbol(nm): rng.uniform(*domain.box[nm], size=n) for nm in names}
    points: dict[sympy.Symbol, np.ndarray] = {}
    for xi, expr in zip(X, rf.q_to_x):
        f = sympy.lambdify(list(q), expr.subs(model.parameter_values()), modules="numpy")
        points[xi] = np.asarray(f(*q.values()), dtype=float) * np.ones(n)
    for s in (*CHI, Z, *R[:5]):
        points[s] = rng.uniform(-1.0, 1.0, size=n)
    return points


def _constants(model: Model) -> dict[sympy.Symbol, float]:
    values = dict(model.parameter_values())
    values.update({k: model.gains[str(k)] for k in KAPPA})
    values.update({h: model.gains[str(h)] for h in ETA})
    return values


def _vectorized(expr: sympy.Expr, args: list[sympy.Symbol], constants: Mapping) -> Callable:
    return sympy.lambdify(args, expr.subs(constants), modules="numpy", cse=True)


def check_numerically(identity: Identity, model: Model, points: Mapping[sympy.Symbol, np.ndarray],
                      valid: np.ndarray) -> float:
    """Largest relative residual |lhs - rhs| / (1 + |lhs| + sum |rhs terms|) over the valid points.

    Parameters
    ----------
    identity : Identity
        The identity to evaluate.
    model : Model
        Supplies the parameter and gain values.
    points : mapping of sympy.Symbol to numpy.ndarray
        The sample, as returned by `sample_points`.
    valid : numpy.ndarray of bool
        The points to judge (those off the singular set b = 0).

    Returns
    -------
    float
        The largest relative residual, compared with `RELATIVE_TOLERANCE` by `certify`; inf
        if any residual at a valid point is not finite.
    """
    args = list(points)
    constants = _constants(model)
    n = valid.size
    values = [np.asarray(_vectorized(e, args, constants)(*points.values()), dtype=float) * np.ones(n)
              for e in (identity.lhs, *sympy.Add.make_args(identity.rhs))]
    lhs, terms = values[0], values[1:]
    scale = 1.0 + np.abs(lhs) + np.sum(np.abs(terms), axis=0)
    rel = np.abs(lhs - np.sum(terms, axis=0)) / scale
    rel = rel[valid]
    return float(np.max(rel)) if np.all(np.isfinite(rel)) else float("inf")


def certify(model: Model, rf: RegularForm, d: Design, domain: Domain,
            max_ops: int | None = None, points: int = NUMERIC_POINTS) -> list[IdentityResult]:
    """Prove every identity; symbolic where the residual is small enough and that proves it, else numerically.

    The numerical check drops the points where |b| is below 1e-6 of its median: b -> 0 is the
    design's singular set (Assumption 5), where U is undefined rather than wrong.

    Parameters
    ----------
    model : Model
        The model (parameter and gain values for the numerical check).
    rf : RegularForm
        Its regular form.
    d : Design
        The designed law.
    domain : Domain
        Where points are sampled.
    max_ops : int, optional
        The largest residual (``sympy.count_ops``) an exact proof is tried on; 0 samples
        every identity whose residual is not 0 as built.  Default: the evaluation at random
        points modulo a prime at any size, the reduction up to `SYMBOLIC_MAX_OPS`.
    points : int, optional
        Number of random points of the numerical check.

    Returns
    -------
    list of IdentityResult
        One per identity of `identities`, in that order.  A failed identity is reported
        (``holds=False``), not raised; `ibismc_sym.synthesis.synthesize` raises on it.
    """
    results = []
    sample = None
    valid = None
    for identity in identities(rf, d):
        if identity.abstract:
            holds = sympy.expand(identity.lhs - identity.rhs) == 0
            results.append(IdentityResult(identity.name, holds, "symbolic", 0.0 if holds else float("inf")))
            continue
        residual = identity.lhs - identity.rhs
        if residual == 0:  # cancels as built
            results.append(IdentityResult(identity.name, True, "symbolic", 0.0))
            continue
        exact = zero_test(residual) if max_ops is None or (
            max_ops > 0 and sympy.count_ops(residual) <= max_ops) else None
        if exact is not None and exact.zero:
            results.append(IdentityResult(identity.name, True, exact.method, 0.0))
            continue
        if prove_symbolically(residual, SYMBOLIC_MAX_OPS if max_ops is None else max_ops):
            results.append(IdentityResult(identity.name, True, "symbolic", 0.0))
            continue
        if sample is None:
            sample = sample_points(model, rf, domain, points)
            b = _vectorized(d.b, list(sample), _constants(model))(*sample.values())
            b = np.asarray(b, dtype=float) * np.ones(points)
            # b -> 0 is the design's singular set (A5): U is undefined there, not wrong.
            valid = np.isfinite(b) & (np.abs(b) > 1e-6 * np.median(np.abs(b)))
        assert valid is not None  # set with the sample
        worst = check_numerically(identity, model, sample, valid)
        results.append(IdentityResult(identity.name, worst <= RELATIVE_TOLERANCE,
                                      f"numeric ({int(valid.sum())} points, float64)", worst))
    return results
