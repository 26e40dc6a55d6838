"""The cart-pendulum law derived a second, independent way and compared with the synthesis.

Here the regular form is typed in from the note's closed forms (section 3,
erratum 1), and every time derivative is taken by CasADi's algorithmic
differentiation (jtimes along the augmented field), not by sympy. The only
thing shared with the synthesis is the note's recipe.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import sympy
from synth_models import CART

from ibismc_sym.core.symbols import CHI, ETA, KAPPA, R, X, Z
from ibismc_sym.model.loading import load_model_text
from ibismc_sym.synthesis.stages import synthesize

PARAMS = {"m": 0.23, "M": 2.5, "l": 0.36, "g": 9.81}
GAINS = {"kappa1": 5.65, "kappa2": 2.65, "kappa3": 4.35, "kappa4": 2.09, "kappa5": 0.003,
         "eta1": 0.05, "eta2": 0.05, "eta3": 0.05, "eta4": 5.0}


def casadi_law():
    """U(x, chi, z, r) for the cart-pendulum, straight from docs/method.md, section 3."""
    m, M, l, g = (PARAMS[k] for k in ("m", "M", "l", "g"))
    k1, k2, k3, k4, k5 = (GAINS[f"kappa{i}"] for i in range(1, 6))
    h1, h2, h3, h4 = (GAINS[f"eta{i}"] for i in range(1, 5))
    x = ca.SX.sym("x", 4)
    chi = ca.SX.sym("chi", 3)
    z = ca.SX.sym("z")
    r = ca.SX.sym("r", 6)
    U = ca.SX.sym("U")
    Xi = 4.0 / 3.0 * (M + m) - m * ca.cos(x[2]) ** 2
    H1 = ca.tan(x[2]) * (g + 4 * l * x[3] ** 2 / (3 * ca.cos(x[2])))
    H2 = (M + m) * g * ca.sin(x[2]) / (l * Xi)
    G2 = -ca.cos(x[2]) / (l * Xi)

    e1 = x[0] - r[0]
    x2s = r[1] - k1 * e1 - h1 * chi[0]
    e2 = x[1] - x2s
    v = r[2] - k1 * (x[1] - r[1]) - h1 * e1 - e1 - k2 * e2 - h2 * chi[1]
    zeta = v / g  # H10 = 0, H11 = g
    e3 = ca.tan(x[2]) - zeta
    state = ca.vertcat(x, chi, z, r[:5])

    def field(U_value, z_dot):
        return ca.vertcat(x[1], H1, x[3], H2 + G2 * U_value, e1, e2, e3, z_dot, r[1:6])

    def ddt(expr, f):
        return ca.jtimes(expr, state, f)

    f0 = field(0, 0)
    x4s = (ddt(zeta, f0) - g * e2 - k3 * e3 - h3 * chi[2]) / (1 + ca.tan(x[2]) ** 2)
    e4 = x[3] - x4s
    e4_dot = ddt(e4, field(U, 0))
    b = ca.jacobian(e4_dot, U)
    a = ca.substitute(e4_dot, U, 0)
    sigma = e4 + z
    law = -(h4 * e4 + a + k4 * (sigma + k5 * ca.sign(sigma))) / b
    return ca.Function("law", [x, chi, z, r], [law, sigma, e4, b])


@pytest.fixture(scope="module")
def synthesis():
    return synthesize(load_model_text(CART))


@pytest.mark.slow
def test_synthesized_law_equals_the_independent_derivation(synthesis):
    s = synthesis
    constants = dict(s.model.parameter_values())
    constants.update({k: s.model.gains[str(k)] for k in (*KAPPA, *ETA)})
    args = [*X, *CHI, Z, *R[:5]]
    ours = sympy.lambdify(args, [e.subs(constants) for e in (s.design.U, s.design.sigma, s.design.e[3], s.design.b)],
                          modules="numpy", cse=True)
    theirs = casadi_law()
    rng = np.random.default_rng(7)
    n = 1000
    pts = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-1.2, 1.2, n),
                           rng.uniform(-1, 1, n), rng.uniform(-1, 1, (n, 3)), rng.uniform(-1, 1, n),
                           rng.uniform(-1, 1, (n, 5))])
    mine = np.array([np.asarray(v, dtype=float) * np.ones(n) for v in ours(*pts.T)])
    batch = theirs.map(n)
    ref = batch(pts[:, :4].T, pts[:, 4:7].T, pts[:, 7][None, :], np.vstack([pts[:, 8:].T, np.zeros(n)]))
    ref = np.vstack([np.asarray(r).ravel() for r in ref])
    well_posed = np.abs(ref[3]) > 1e-3  # b, the divisor of the law
    assert well_posed.sum() > 900
    rel = np.abs(mine - ref)[:, well_posed] / (1 + np.abs(ref[:, well_posed]))
    assert rel.max() < 1e-10
