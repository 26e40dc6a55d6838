"""The IBISMC control law in closed form (paper eq. 7-36, docs/method.md, sections 3 and 4).

Every time derivative is a Lie derivative along the augmented dynamics:
plant (regular form, nominal), integrators chi1..chi3 and z, and the
reference chain r_k' = r_(k+1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np
import sympy

from ibismc_sym.core.budget import note_size
from ibismc_sym.core.errors import AssumptionError
from ibismc_sym.core.plain import plain
from ibismc_sym.core.symbols import CHI, ETA, KAPPA, SIGMA, U_SYM, R, T, W, X, Z
from ibismc_sym.model.loading import Model
from ibismc_sym.synthesis.assumptions import Domain, Factorization
from ibismc_sym.synthesis.degenerate import check_finite
from ibismc_sym.synthesis.regular_form import RegularForm, actuated_interval, sampling_box
from ibismc_sym.synthesis.singularities import describe, find_removable, sample_points

__all__ = ["Design", "augmented_field", "lie", "switching_function", "reference_chain",
           "virtual_velocity", "AUX_HALF_WIDTH", "design_expressions", "check_removable",
           "derive_design"]



@dataclass(frozen=True)
class Design:
    """The designed law and the quantities the certificate and code generation need.

    Parameters
    ----------
    case : str
        "I" or "II".
    path : str
        "product", "acceleration" or "case I".
    e : tuple of sympy.Expr
        e1..e4.
    x2_star : sympy.Expr
    x3_star : sympy.Expr
        H12^-1(zeta*), for the report; x3r in case I.
    zeta_star : sympy.Expr
        (v - H10)/H11, the target of H12(x3); v on the acceleration path; x3r in case I.
    x4_star : sympy.Expr
    sigma : sympy.Expr
        e4 + z.
    switch : sympy.Expr
        sign(sigma), sat or tanh, of the symbol SIGMA.
    a, b : sympy.Expr
        sigma' = a + b U + z'.
    U0, U1, U : sympy.Expr
        U = U0 + U1.
    z_dot : sympy.Expr
        eta4 e4 = -b U0.
    H11 : sympy.Expr
        The coupling coefficient of e3 in e2' (1 on the acceleration path).
    e3_slope : sympy.Expr
        d e3 / d x3, H12'(x3) on the product path.
    reference_chain : tuple of sympy.Expr
        r0..r4 as functions of t.
    """

    case: str  # "I" or "II"
    path: str  # "product", "acceleration" or "case I"
    e: tuple[sympy.Expr, sympy.Expr, sympy.Expr, sympy.Expr]  # e1..e4
    x2_star: sympy.Expr
    x3_star: sympy.Expr  # H12^-1(zeta*), for the report; x3r in case I
    zeta_star: sympy.Expr  # (v - H10)/H11, the target of H12(x3); v on the acceleration path; x3r in case I
    x4_star: sympy.Expr
    sigma: sympy.Expr  # e4 + z
    switch: sympy.Expr  # sign(sigma), sat or tanh, of the symbol SIGMA
    a: sympy.Expr  # sigma' = a + b U + z'
    b: sympy.Expr
    U0: sympy.Expr
    U1: sympy.Expr
    U: sympy.Expr
    z_dot: sympy.Expr  # eta4 e4 = -b U0
    H11: sympy.Expr  # coupling coefficient of e3 in e2' (1 on the acceleration path)
    e3_slope: sympy.Expr  # d e3 / d x3, H12'(x3) on the product path
    reference_chain: tuple[sympy.Expr, ...]  # r0..r4 as functions of t


def augmented_field(rf: RegularForm, e: tuple[sympy.Expr, ...], U: sympy.Expr,
                    z_dot: sympy.Expr) -> dict[sympy.Symbol, sympy.Expr]:
    """Right-hand side of the augmented nominal dynamics (Delta = 0).

    The plant in regular form (eq. 3-4), chi_k' = e_k for the three integrators, z' = z_dot
    and the reference chain r_k' = r_(k+1), k = 0..4.

    Parameters
    ----------
    rf : RegularForm
        The regular form, giving H1, H2 and G2.
    e : tuple of sympy.Expr
        The tracking errors; the first three, e1..e3, drive the integrators chi1..chi3.
    U : sympy.Expr
        The transformed input entering x4' = H2 + G2 U (the symbol U_SYM in the design).
    z_dot : sympy.Expr
        The right-hand side of the integrator z.

    Returns
    -------
    dict
        Each state symbol (x1..x4, z, chi1..chi3, r0..r4) -> its time derivative.
    """
    x1, x2, x3, x4 = X
    f = {x1: x2, x2: rf.H1, x3: x4, x4: rf.H2 + rf.G2 * U, Z: z_dot}
    f.update({chi: err for chi, err in zip(CHI, e[:3])})
    f.update({R[k]: R[k + 1] for k in range(5)})
    return f


def lie(expr: sympy.Expr, field: Mapping[sympy.Symbol, sympy.Expr]) -> sympy.Expr:
    """Time derivative of expr along field.

    Parameters
    ----------
    expr : sympy.Expr
        The expression to differentiate.
    field : Mapping of sympy.Symbol to sympy.Expr
        Each state symbol -> its time derivative, as built by `augmented_field`.

    Returns
    -------
    sympy.Expr
        The Lie derivative, the sum over the symbols expr contains of d(expr)/ds times s'.
    """
    return sympy.Add(*[sympy.diff(expr, s) * f for s, f in field.items() if expr.has(s)])


def switching_function(model: Model) -> sympy.Expr:
    """sign(sigma), or its boundary-layer approximations sat(sigma/phi) and tanh(sigma/phi).

    Parameters
    ----------
    model : Model
        Gives the switching choice ("sign", "sat" or "tanh") and the boundary-layer width phi.

    Returns
    -------
    sympy.Expr
        The switching function of the symbol SIGMA: sign(SIGMA), tanh(SIGMA/phi), or
        Max(-1, Min(1, SIGMA/phi)) for "sat".
    """
    if model.switching == "sign":
        return sympy.sign(SIGMA)
    phi = sympy.nsimplify(model.boundary_layer)
    if model.switching == "tanh":
        return sympy.tanh(SIGMA / phi)
    return sympy.Max(-1, sympy.Min(1, SIGMA / phi))


def reference_chain(model: Model) -> tuple[sympy.Expr, ...]:
    """r0..r4: the reference and its first four time derivatives, exactly.

    Parameters
    ----------
    model : Model
        Gives the reference, an expression in its time symbol t.

    Returns
    -------
    tuple of sympy.Expr
        (r0, r1, r2, r3, r4) as functions of the symbol T.
    """
    chain = [sympy.sympify(model.reference).subs(model.symbol("t"), T)]
    for _ in range(4):
        chain.append(sympy.diff(chain[-1], T))
    return tuple(chain)


def _outer_loops(rf: RegularForm, fact: Factorization | None) -> tuple[sympy.Expr, ...]:
    """Case II, eq. 20-25: e1, x2*, e2, v, then zeta*, x3* and e3 (product or acceleration path)."""
    x1, x2, x3, _ = X
    k1, k2, *_ = KAPPA
    h1, h2, *_ = ETA
    e1 = x1 - R[0]
    x2_star = R[1] - k1 * e1 - h1 * CHI[0]
    e2 = x2 - x2_star
    x2_star_dot = R[2] - k1 * (x2 - R[1]) - h1 * e1
    v = x2_star_dot - e1 - k2 * e2 - h2 * CHI[1]
    if fact is not None:
        zeta_star = (v - fact.H10) / fact.H11
        x3_star = fact.H12_inverse.subs(W, zeta_star) if fact.H12_inverse is not None \
            else sympy.Function("H12_inverse")(zeta_star)
        e3 = fact.H12 - zeta_star
        return e1, x2_star, e2, e3, zeta_star, x3_star, fact.H11, sympy.diff(fact.H12, x3)
    e3 = rf.H1d - v
    return e1, x2_star, e2, e3, v, sympy.Symbol("x3_star_implicit"), sympy.Integer(1), sympy.diff(rf.H1d, x3)


def virtual_velocity(zeta_star_dot: sympy.Expr, e2: sympy.Expr, e3: sympy.Expr,
                     H11: sympy.Expr, slope: sympy.Expr) -> sympy.Expr:
    """x4* of eq. 42 as corrected in docs/method.md, section 5 (errata 5 and 6):
    x4* = (d/dt(zeta*) - H11 e2 - kappa3 e3 - eta3 chi3) / H12'(x3).

    Parameters
    ----------
    zeta_star_dot : sympy.Expr
        The time derivative of zeta* along the augmented dynamics (on the acceleration path,
        less the x1, x2 terms of d(H1d)/dt, which x4* must also cancel).
    e2 : sympy.Expr
        The velocity error e2 = x2 - x2*.
    e3 : sympy.Expr
        The error e3 = H12(x3) - zeta* (H1d - v on the acceleration path).
    H11 : sympy.Expr
        The coupling coefficient of e3 in e2' (1 on the acceleration path, 0 in Case I).
    slope : sympy.Expr
        d e3 / d x3: H12'(x3), or dH1d/dx3 on the acceleration path.

    Returns
    -------
    sympy.Expr
        The virtual velocity x4*.
    """
    return (zeta_star_dot - H11 * e2 - KAPPA[2] * e3 - ETA[2] * CHI[2]) / slope


# integrators, z and the reference chain are sampled in +-AUX_HALF_WIDTH for the 0/0 check
AUX_HALF_WIDTH = 0.5


def design_expressions(design: Design, fact: Factorization | None) -> dict[str, sympy.Expr]:
    """Every expression of the design that is evaluated by the law, by the name a user reads.

    Parameters
    ----------
    design : Design
        The derived law (Case II: eq. 20-36; Case I: eq. 7-18).
    fact : Factorization or None
        The factorization of H1d; where given, H10 and H12 are included too.

    Returns
    -------
    dict
        Name (e.g. "x2*", "e3", "sigma", "U") -> sympy expression, leaving out those that are
        only named, not computed (x3* where H12 has no closed-form inverse, or on the
        acceleration path).
    """
    exprs = {"x2*": design.x2_star, "zeta*": design.zeta_star, "x3*": design.x3_star,
             "x4*": design.x4_star, "e1": design.e[0], "e2": design.e[1], "e3": design.e[2],
             "e4": design.e[3], "sigma": design.sigma, "a": design.a, "b": design.b, "U": design.U,
             "H11": design.H11, "dE/dx3": design.e3_slope}
    if fact is not None:
        exprs.update({"H10": fact.H10, "H12": fact.H12})
    # x3* is only named, not computed, where H12 has no closed-form inverse (or on the
    # acceleration path): nothing to evaluate
    placeholder = {sympy.Symbol("x3_star_implicit")}
    exprs = {k: sympy.sympify(e) for k, e in exprs.items()}
    return {k: e for k, e in exprs.items()
            if not e.atoms(sympy.core.function.AppliedUndef) and not e.free_symbols & placeholder}


def check_removable(model: Model, rf: RegularForm, design: Design, fact: Factorization | None,
                    domain: Domain | None = None) -> None:
    """Raise AssumptionError where an expression of the design is 0/0 at a point of the domain
    (the equilibrium included) at which its limit is finite.

    Parameters
    ----------
    model, rf, design, fact : the synthesis so far.
    domain : the working domain; where None, the model's (with the interval of p2 on which
        G' is finite).
    """
    names = model.state_names
    if domain is not None:
        box: dict[sympy.Symbol, tuple[float, float]] = {x: tuple(domain.box[n]) for x, n in zip(X, names)}  # type: ignore[misc]  # noqa: E501
    else:
        box = sampling_box(model, actuated_interval(rf.G_prime, rf.p2, model))
    aux = (*CHI, Z, *R[:5])
    box.update({s: (-AUX_HALF_WIDTH, AUX_HALF_WIDTH) for s in aux})
    values = dict(model.parameter_values())
    values.update({k: model.gains[f"kappa{i}"] for i, k in enumerate(KAPPA, 1)})
    values.update({k: model.gains[f"eta{i}"] for i, k in enumerate(ETA, 1)})
    exprs = design_expressions(design, fact)
    check_finite(exprs, model, "design (with the model's gains)", values, error=AssumptionError)
    numeric = {k: sympy.sympify(e.xreplace(values)) for k, e in exprs.items()}
    symbols = (*X, *aux)
    points = sample_points(list(numeric.values()), symbols, box)
    scale = np.array([max(abs(box[s][0]), abs(box[s][1]), 1e-3) for s in symbols])
    found = find_removable(numeric, symbols, points, scale)
    if found:
        r = found[0]
        raise AssumptionError(describe(r) + f" in the design with the model's gains; {r.name} = {plain(exprs[r.name])}")


def derive_design(model: Model, rf: RegularForm, fact: Factorization | None,
                  domain: Domain | None = None, check: bool = True) -> Design:
    """Derive x2*, x3*, x4*, sigma and U (Case II: eq. 20-36; Case I: eq. 7-18), and check that
    none of them is 0/0 at a point of the domain where its limit is finite.

    Parameters
    ----------
    model, rf, fact : the model, its regular form and the factorization of H1d (None: the
        acceleration path, or Case I).
    domain : the working domain for the 0/0 check (default: the model's).
    check : bool, optional
        Run the 0/0 check, which reads the model's gains (False: the caller runs
        `check_removable` once the gains are proposed).

    Returns
    -------
    Design
        The law and its intermediate quantities.
    """
    k3, k4, k5 = KAPPA[2], KAPPA[3], KAPPA[4]
    h3, h4 = ETA[2], ETA[3]
    x3, x4 = X[2], X[3]
    if model.case == "II":
        e1, x2_star, e2, e3, zeta_star, x3_star, H11, slope = _outer_loops(rf, fact)
        field = augmented_field(rf, (e1, e2, e3), U_SYM, 0)
        # e3 = E(x) - zeta*; E = H12(x3) on the product path (dE/dt = H12' x4), E = H1d(x1,x2,x3)
        # on the acceleration path, whose x1, x2 terms x4* must also cancel.
        E_dot_without_x4 = lie(e3 + zeta_star, field) - slope * x4
        x4_star = virtual_velocity(lie(zeta_star, field) - E_dot_without_x4, e2, e3, H11, slope)
        path = "product" if fact is not None else "acceleration"
    else:
        e1 = e2 = sympy.Integer(0)
        x2_star = sympy.Integer(0)
        x3_star = zeta_star = R[0]
        e3 = x3 - R[0]
        H11, slope = sympy.Integer(0), sympy.Integer(1)
        x4_star = R[1] - k3 * e3 - h3 * CHI[2]  # eq. 9
        path = "case I"
    e4 = x4 - x4_star
    field = augmented_field(rf, (e1, e2, e3), U_SYM, 0)
    e4_dot = lie(e4, field)  # z' is added separately below
    note_size("e4' = a + b U (design)", sympy.count_ops(e4_dot))
    b = sympy.diff(e4_dot, U_SYM)
    a = e4_dot.subs(U_SYM, 0)
    sigma = e4 + Z
    switch = switching_function(model)
    U0 = -h4 * e4 / b
    U1 = -(a + k4 * (SIGMA + k5 * switch)) / b
    U = (U0 + U1).subs(SIGMA, sigma)
    design = Design(
        case=model.case, path=path, e=(e1, e2, e3, e4),
        x2_star=x2_star, x3_star=x3_star, zeta_star=zeta_star, x4_star=x4_star, sigma=sigma, switch=switch,
        a=a, b=b, U0=U0, U1=U1.subs(SIGMA, sigma), U=U, z_dot=h4 * e4,
        H11=H11, e3_slope=slope, reference_chain=reference_chain(model),
    )
    if check:
        check_removable(model, rf, design, fact, domain)
    return design
