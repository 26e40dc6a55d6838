"""The law's outputs written for the CSE: the named values e4, sigma, b and U, in error coordinates.

The design gives e1..e4, sigma, b and U as closed forms in the state; written as they are,
sigma inside sign(sigma), b inside U and e1, e2 in their several sympy forms are each
computed more than once.  `structured_law` writes the outputs with the symbols e4, sigma, b
and U where the design has them (checked against the design at random points), and
`error_coordinates` writes x1, x2 in e1, e2, so that the CSE sees each of them as one atom;
`expand_named` undoes the naming, for the outputs before the CSE.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import sympy

from ibismc_sym.codegen.law_symbols import B_MIN, E4, ERRORS, LAW_OUTPUTS, B, CodegenError, FloorB
from ibismc_sym.core.symbols import CHI, ETA, KAPPA, SIGMA, U_SYM, R, X, Z
from ibismc_sym.synthesis.zero_test import zero_test

__all__ = ["error_coordinates", "expand_named", "structured_law"]


def error_coordinates(design) -> tuple[dict[sympy.Symbol, sympy.Expr], dict[sympy.Symbol, sympy.Expr]]:
    """The law in the error coordinates of the outer loops: x1 = e1 + r0, x2 = e2 + x2*(e1, chi1, r1).

    e1 and e2 = x2 - x2* appear in the design in several sympy forms ((x1 - r0), (r0 - x1),
    k1 (x1 - r0) + x2 - r1, ...) that CSE cannot match; with x1, x2 written in e1, e2 they
    become atoms, computed once.  Applied to e_i = x_i - x_i* while x_i* is free of x_i..x4
    (in case I e1 = e2 = 0 and nothing changes).

    Parameters
    ----------
    design : Design
        The synthesis's design (its errors e1..e4).

    Returns
    -------
    tuple of dict
        (x_i -> e_i + x_i*, e_i -> definition), e_i the dummies `law_symbols.ERRORS`.
    """
    subs: dict[sympy.Symbol, sympy.Expr] = {}
    defs: dict[sympy.Symbol, sympy.Expr] = {}
    for i, (x, e, err) in enumerate(zip(X, design.e, ERRORS)):
        star = sympy.sympify(x - e).xreplace(subs)
        if star.has(*X[i:]):
            break
        defs[err] = x - star
        subs[x] = err + star
    return subs, defs


def expand_named(expr: sympy.Expr, design) -> sympy.Expr:
    """`expr` with U, sigma, e4 and b written out as the design has them.

    Parameters
    ----------
    expr : sympy.Expr
        An output of `structured_law`.
    design : Design
        The synthesis's design.

    Returns
    -------
    sympy.Expr
    """
    return expr.xreplace({U_SYM: design.U, SIGMA: E4 + Z}).xreplace({E4: design.e[3], B: design.b})


def structured_law(model, rf, design, floor: bool = False) -> tuple[list[sympy.Expr], dict[sympy.Symbol, int]]:
    """The law outputs written with the symbols e4, sigma, b and U where the design has them.

    design.U is U0 + U1 with sigma substituted everywhere; written as
    -(eta4 e4 + a + kappa4 (sigma + kappa5 switch(sigma))) / b (design.py, eq. 34-36)
    and u = u(U), the CSE computes e4, sigma, b and U once and sign() sees exactly the
    output sigma.
    The structured form is checked against design.U at random points; where it
    disagrees (the design changed), the plain expressions are used.  With `floor`
    (design.singular floor) the denominator is FloorB(b, b_min); the check is then made
    with FloorB(b, b_min) = b, what it is wherever |b| >= b_min, and the plain form (no
    floor) is refused: the floor law needs the structured one.

    Parameters
    ----------
    model : Model
        The model (its parameters and gains, for the check).
    rf : RegularForm
        The regular form (the physical input in U).
    design : Design
        The design.
    floor : bool, optional
        The denominator of U is FloorB(b, b_min) (``design.singular: floor``).

    Returns
    -------
    tuple of (list of sympy.Expr, dict of sympy.Symbol to int)
        The outputs in the order of `law_symbols.LAW_OUTPUTS`, and each named symbol's
        output index (empty for the plain expressions).

    Raises
    ------
    CodegenError
        `floor` with a design whose U is not -(...)/b.
    """
    plain_u = sympy.sympify(rf.physical_input).xreplace({U_SYM: design.U})
    plain = [*design.e, design.sigma, design.b, design.U, plain_u, *design.e[:3], design.z_dot]
    den = FloorB(B, B_MIN) if floor else B
    U_s = -(ETA[3] * E4 + design.a + KAPPA[3] * (SIGMA + KAPPA[4] * design.switch)) / den
    structured = [*design.e, E4 + Z, design.b, U_s, sympy.sympify(rf.physical_input),
                  *design.e[:3], sympy.sympify(design.z_dot).xreplace({design.e[3]: E4})]
    unfloored = [e.replace(lambda n: isinstance(n, FloorB), lambda n: n.args[0]) for e in structured]
    if _agree([expand_named(e, design) for e in unfloored], plain, model):
        return structured, {E4: LAW_OUTPUTS.index("e4"), SIGMA: LAW_OUTPUTS.index("sigma"),
                            B: LAW_OUTPUTS.index("b"), U_SYM: LAW_OUTPUTS.index("U")}
    if floor:
        raise CodegenError("design.singular floor needs U = -(...)/b, which this design does not have; "
                           "use design.singular zero or lqr")
    return plain, {}


def _agree(a: Sequence[sympy.Expr], b: Sequence[sympy.Expr], model, points: int = 16) -> bool:
    # exactly first (ibismc_sym.synthesis.zero_test, milliseconds); at random floats where that
    # does not show a difference zero
    verdicts = [zero_test(sympy.sympify(x) - sympy.sympify(y)) for x, y in zip(a, b)]
    if all(v is not None and v.zero for v in verdicts):
        return True
    syms = (*X, *CHI, Z, *R[:5], *model.parameter_symbols, *KAPPA, *ETA)
    rng = np.random.default_rng(1)
    fa = sympy.lambdify(syms, list(a), modules="numpy")
    fb = sympy.lambdify(syms, list(b), modules="numpy")
    base = np.array([0.0] * (len(syms) - len(model.parameter_symbols) - 9)
                    + list(model.parameters.values()) + [model.gains[str(k)] for k in (*KAPPA, *ETA)])
    for _ in range(points):
        v = base + rng.uniform(-0.3, 0.3, size=base.shape) * np.maximum(1.0, np.abs(base)) * 0.5
        with np.errstate(all="ignore"):
            ya, yb = np.array(fa(*v), dtype=float), np.array(fb(*v), dtype=float)
        if not np.allclose(ya, yb, rtol=1e-9, atol=1e-9, equal_nan=True):
            return False
    return True
