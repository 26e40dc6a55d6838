"""An independent Jacobian of the IBISMC loop, for the test suite: sympy's derivatives of the
design expressions (synthesis.design e1..e4 and U, the regular form's x(q), the input map and the
plant), composed by the chain rule at a point, against which the CasADi one is checked."""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import sympy

from ibismc_sym.analysis.linearization.loop import _ibismc_loop, _param_vector, _reference
from ibismc_sym.core.symbols import CHI, ETA, KAPPA, R, X, Z
from ibismc_sym.synthesis.dynamics import input_maps, plant_accelerations
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["sympy_jacobian"]


def _local_branches(exprs: Sequence[sympy.Expr], args: Sequence[sympy.Symbol], values: Sequence[float]):
    """exprs with every piecewise function replaced by its branch at the point.

    Max/Min become their active argument (sat(sigma/phi) -> sigma/phi inside the layer, a
    constant outside); sign(s) and Abs(s) = sign(s) s get sign(s) as a held symbol: its
    derivative is 0 wherever s != 0, and at s = 0 the discontinuous term is excluded (see the
    package's docstring, ibismc_sym.analysis.linearization).  Returns (exprs, held symbols, their values).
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
    nodes = sorted({n for e in exprs for n in e.atoms(sympy.sign, sympy.Abs)}, key=sympy.default_sort_key)  # type: ignore[assignment]  # noqa: E501  # a list now
    held = list(sympy.symbols(f"held_sign0:{len(nodes)}", real=True))
    table = {n: h if isinstance(n, sympy.sign) else h * n.args[0] for n, h in zip(nodes, held)}
    held_vals = [float(np.sign(value(n.args[0]))) for n in nodes]
    return [e.xreplace(table) for e in exprs], held, held_vals


def sympy_jacobian(synthesis: Synthesis, w: np.ndarray, params: Mapping[str, float] | None = None) -> np.ndarray:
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
