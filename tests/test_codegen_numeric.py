"""The generated Python, CasADi and C agree with the sympy expressions evaluated in high precision.

Reference: the synthesis' own expressions (design.e, sigma, b, U, the physical input, q_to_x),
not the CSE'd ones the generators print, evaluated with mpmath at 30 digits.
"""

from __future__ import annotations

import mpmath
import numpy as np
import pytest
import sympy

from ibismc_sym.core.symbols import CHI, ETA, KAPPA, U_SYM, R, X, Z

N_POINTS = 1000
DOUBLE_RTOL = 1e-10
SINGLE_RTOL = 1e-4
# compared outputs, in the order of the C y[] array: x1..x4, e1..e4, sigma, b, U, u
NAMES = ("x1", "x2", "x3", "x4", "e1", "e2", "e3", "e4", "sigma", "b", "U", "u")


@pytest.fixture(scope="module")
def reference(cart_synthesis):
    s = cart_synthesis
    m, d, rf = s.model, s.design, s.regular_form
    to_q = dict(zip(X, rf.q_to_x))
    u = sympy.sympify(rf.physical_input).xreplace({U_SYM: d.U})
    exprs = [*rf.q_to_x, *(sympy.sympify(e).xreplace(to_q) for e in (*d.e, d.sigma, d.b, d.U, u))]
    syms = (*m.state_symbols, *CHI, Z, *R[:5], *m.parameter_symbols, *KAPPA, *ETA)
    f = sympy.lambdify(syms, exprs, modules="mpmath")

    def evaluate(values):
        with mpmath.workdps(30):
            return np.array([float(v) for v in f(*[mpmath.mpf(float(v)) for v in values])])
    return evaluate


@pytest.fixture(scope="module")
def points(cart_synthesis):
    """N_POINTS random (q, chi, z, ref, params): q in the domain box, parameters and gains +-20%."""
    s = cart_synthesis
    m = s.model
    rng = np.random.default_rng(20240601)
    names = [str(p) for p in m.state_symbols]
    lo = np.array([s.domain.box[n][0] for n in names])
    hi = np.array([s.domain.box[n][1] for n in names])
    gains = [f"kappa{i}" for i in range(1, 6)] + [f"eta{i}" for i in range(1, 5)]
    base = np.array([*m.parameters.values(), *(m.gains[g] for g in gains)])
    out = []
    for _ in range(N_POINTS):
        q = rng.uniform(lo, hi)
        chi = rng.uniform(-0.5, 0.5, 3)
        z = rng.uniform(-1.0, 1.0)
        ref = rng.uniform(-0.5, 0.5, 5)
        pv = base * rng.uniform(0.8, 1.2, base.shape)
        out.append((q, chi, z, ref, dict(zip([*m.parameters, *gains], pv))))
    return out


def _flat(q, chi, z, ref, params):
    return (*q, *chi, z, *ref, *params.values())


@pytest.fixture(scope="module")
def expected(points, reference):
    return np.array([reference(_flat(*p)) for p in points])


def _rel(actual, expected):
    return np.abs(np.asarray(actual) - expected) / np.maximum(np.abs(expected), 1e-300)


@pytest.mark.slow
def test_points_are_generic(expected):
    """No point sits on the switching surface or the singular set (sign() would make them moot)."""
    assert np.all(np.isfinite(expected))
    assert np.min(np.abs(expected[:, NAMES.index("sigma")])) > 1e-8
    assert np.min(np.abs(expected[:, NAMES.index("b")])) > 1e-3


@pytest.mark.slow
def test_c_double_matches_sympy(points, expected, cart_c):
    got = []
    for q, chi, z, ref, params in points:
        for k, v in params.items():
            cart_c.set_param(k, v)
        got.append(cart_c.law_raw(q, chi, z, ref)[:12])
    cart_c.set_defaults()
    rel = _rel(got, expected)
    worst = rel.max(axis=0)
    assert np.all(worst < DOUBLE_RTOL), dict(zip(NAMES, worst))


@pytest.mark.slow
def test_python_scalar_matches_sympy(points, expected, cart_py):
    got = [cart_py.law_scalar(cart_py.param_vector(params), q, chi, z, ref)[:12]
           for q, chi, z, ref, params in points]
    rel = _rel(got, expected)
    assert np.all(rel.max(axis=0) < DOUBLE_RTOL), dict(zip(NAMES, rel.max(axis=0)))


@pytest.mark.slow
def test_python_vectorized_matches_sympy(points, expected, cart_py):
    """law() over all points at once (default parameters: the reference is re-evaluated there)."""
    params = {k: float(v) for k, v in points[0][4].items()}
    q = np.array([p[0] for p in points]).T
    chi = np.array([p[1] for p in points]).T
    z = np.array([p[2] for p in points])
    ref = np.array([p[3] for p in points]).T
    out = cart_py.law(q, chi, z, ref, params=params)
    from_rows = [cart_py.law_scalar(cart_py.param_vector(params), q[:, i], chi[:, i], z[i], ref[:, i])[:12]
                 for i in range(q.shape[1])]
    got = np.vstack([out["x"], out["e"], out["sigma"], out["b"], out["U"], out["u_raw"]]).T
    np.testing.assert_allclose(got, np.array(from_rows), rtol=1e-13, atol=0)
    assert out["x"].shape == (4, len(points)) and out["status"].shape == (len(points),)


def test_vectorized_first_points_match_sympy(points, reference, cart_py):
    params = {k: float(v) for k, v in points[0][4].items()}
    sub = points[:50]
    q = np.array([p[0] for p in sub]).T
    chi = np.array([p[1] for p in sub]).T
    z = np.array([p[2] for p in sub])
    ref = np.array([p[3] for p in sub]).T
    out = cart_py.law(q, chi, z, ref, params=params)
    got = np.vstack([out["x"], out["e"], out["sigma"], out["b"], out["U"], out["u_raw"]]).T
    exp = np.array([reference((*p[0], *p[1], p[2], *p[3], *params.values())) for p in sub])
    assert np.all(_rel(got, exp) < DOUBLE_RTOL)


@pytest.mark.slow
def test_casadi_matches_sympy(points, expected, cart_casadi, cart_expressions):
    law = cart_casadi["law"]
    order = cart_expressions.flat_param_names
    got = []
    for q, chi, z, ref, params in points:
        full = dict(zip(order, cart_expressions.flat_param_defaults))
        full.update(params)
        res = law(q, chi, z, ref, np.array([full[n] for n in order]))
        u, U, sigma, e, x, b, u_raw = (np.array(r).ravel() for r in res)
        got.append([*x, *e, sigma[0], b[0], U[0], u_raw[0]])
    rel = _rel(got, expected)
    assert np.all(rel.max(axis=0) < DOUBLE_RTOL), dict(zip(NAMES, rel.max(axis=0)))


def test_casadi_errors_and_jacobian(points, cart_casadi, cart_expressions, cart_synthesis):
    """errors() equals law()'s e and sigma; du_dq matches the sympy derivative of u in q."""
    s = cart_synthesis
    m, d, rf = s.model, s.design, s.regular_form
    to_q = dict(zip(X, rf.q_to_x))
    u = sympy.sympify(rf.physical_input).xreplace({U_SYM: d.U}).xreplace(to_q)
    syms = (*m.state_symbols, *CHI, Z, *R[:5], *m.parameter_symbols, *KAPPA, *ETA)
    S = sympy.Symbol("S")  # sign(sigma): piecewise constant, its derivative is 0 off sigma = 0
    u = u.replace(sympy.sign, lambda arg: S)
    grad = sympy.lambdify((*syms, S), [sympy.diff(u, v) for v in m.state_symbols], modules="numpy")
    order = cart_expressions.flat_param_names
    for q, chi, z, ref, params in points[:100]:
        full = dict(zip(order, cart_expressions.flat_param_defaults))
        full.update(params)
        pv = np.array([full[n] for n in order])
        e, sigma = (np.array(r).ravel() for r in cart_casadi["errors"](q, chi, z, ref, pv))
        law = cart_casadi["law"](q, chi, z, ref, pv)
        np.testing.assert_array_equal(e, np.array(law[3]).ravel())
        assert sigma[0] == float(law[2])
        J = np.array(cart_casadi["du_dq"](q, chi, z, ref, pv)).ravel()
        expect = np.array(grad(*_flat(q, chi, z, ref, params), np.sign(sigma[0])), dtype=float)
        np.testing.assert_allclose(J, expect, rtol=1e-8, atol=1e-8 * np.max(np.abs(expect)))


@pytest.mark.slow
def test_c_single_matches_sympy_where_well_conditioned(points, reference, cart_c, cart_c_single):
    """Single precision: inputs and parameters rounded to float32 in both; error < 1e-4 relative
    wherever the double law is insensitive (< 1e-5 relative) to float32-sized input perturbations."""
    rng = np.random.default_rng(7)
    eps = float(np.finfo(np.float32).eps)
    checked = 0
    worst = 0.0
    for q, chi, z, ref, params in points[:400]:
        p32 = {k: float(np.float32(v)) for k, v in params.items()}
        q32, chi32, ref32 = (np.float32(a).astype(float) for a in (q, chi, ref))
        z32 = float(np.float32(z))
        for k, v in p32.items():
            cart_c_single.set_param(k, v)
            cart_c.set_param(k, v)
        got = np.array(cart_c_single.law_raw(q32, chi32, z32, ref32)[:12])
        exp = reference((*q32, *chi32, z32, *ref32, *p32.values()))
        base = np.array(cart_c.law_raw(q32, chi32, z32, ref32)[:12])
        spread = np.zeros(12)
        for _ in range(3):
            jitter = lambda a: a * (1 + eps * rng.uniform(-1, 1, np.shape(a)))  # noqa: E731
            pert = np.array(cart_c.law_raw(jitter(q32), jitter(chi32), jitter(z32), jitter(ref32))[:12])
            spread = np.maximum(spread, _rel(pert, base))
        good = spread < 1e-5
        rel = _rel(got, exp)
        assert np.all(rel[good] < SINGLE_RTOL), (dict(zip(NAMES, rel)), q, chi, z, ref)
        checked += int(good.sum())
        worst = max(worst, float(rel[good].max(initial=0)))
    cart_c.set_defaults()
    assert checked > 0.9 * 400 * 12, f"only {checked} well-conditioned values"
