"""G without a closed form (a Chebyshev series with its error bound, G' exact), the exact zero test by
evaluation modulo a prime, and degenerate parameter values named."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy

from ibismc_sym.core.budget import symbolic_budget
from ibismc_sym.core.errors import IbismcError, RegularFormError
from ibismc_sym.core.symbols import CHI, ETA, KAPPA, U_SYM, R, X, Z
from ibismc_sym.model.loading import load_model_text
from ibismc_sym.synthesis.antiderivative import SeriesG, chebyshev_series, quadrature
from ibismc_sym.synthesis.regular_form import actuated_interval, g_prime_of
from ibismc_sym.synthesis.stages import synthesize
from ibismc_sym.synthesis.zero_test import PRIME, zero_test

ROOT = Path(__file__).resolve().parents[1]
BASE = (ROOT / "examples" / "cart_pendulum.yaml").read_text()
# G' = -4 l exp(sin(theta)/5)/(3 cos(theta)): no antiderivative in sympy's tables
SERIES_CART = BASE.replace("gain: 4/(3*Xi)}", "gain: 4*exp(sin(theta)/5)/(3*Xi)}", 1)
assert SERIES_CART != BASE
x, y = sympy.symbols("x y", real=True)


@pytest.fixture(scope="module")
def series_cart():
    with symbolic_budget(600.0):  # a loaded test machine must not turn this into exit 7
        return synthesize(load_model_text(SERIES_CART, "series_cart.yaml"))


def test_zero_test_proves_identities_and_states_its_probability():
    verdict = zero_test(sympy.sin(x) ** 2 + sympy.cos(x) ** 2 - 1)
    assert verdict.zero and verdict.points == 2 and 0 < verdict.probability < 1e-30
    assert verdict.probability == pytest.approx((verdict.degree / PRIME) ** 2)
    assert zero_test(sympy.tan(x) * sympy.cos(x) - sympy.sin(x)).zero
    assert zero_test(1 / (1 + x**2) - 1 / (1 + x**2) + sympy.exp(y) - sympy.exp(y)).zero
    assert "Schwartz-Zippel" in verdict.method and "2^61 - 1" in verdict.method


@pytest.mark.parametrize("expr", [sympy.sin(x) ** 2 - sympy.cos(x) ** 2, x / 10**9,
                                  sympy.sin(x) * sympy.cos(y) - sympy.sin(y) * sympy.cos(x),
                                  (1 + x) ** 3 - (1 + 3 * x + 3 * x**2 + x**3) + sympy.Rational(1, 10**12)])
def test_zero_test_finds_what_is_not_zero(expr):
    verdict = zero_test(expr)
    assert verdict is not None and not verdict.zero


def test_zero_test_treats_related_atoms_as_independent():
    """sin(2x) = 2 sin(x) cos(x) is a relation between atoms the test does not know: not shown zero
    (never a false proof), the certificate then tries the reduction."""
    verdict = zero_test(sympy.sin(2 * x) - 2 * sympy.sin(x) * sympy.cos(x))
    assert verdict is not None and not verdict.zero


def test_series_is_within_its_bound_of_the_closed_form():
    model = load_model_text(BASE)
    p2 = model.symbol("theta")
    g = g_prime_of(model)
    series = chebyshev_series(g, p2, model, actuated_interval(g, p2, model))
    exact = sympy.lambdify(p2, (-4 * model.symbol("l") * sympy.atanh(sympy.sin(p2)) / 3).subs(model.parameter_values()))
    grid = np.linspace(series.lo, series.hi, 1001)
    assert np.max(np.abs(series(grid) - exact(grid))) <= series.error_bound
    assert abs(series(0.0)) <= series.error_bound and series.error_bound < 1e-9


def test_a_G_without_closed_form_is_a_series_with_its_exact_derivative(series_cart):
    s = series_cart
    rf = s.regular_form
    assert isinstance(rf.G, SeriesG) and rf.G_series is not None and "Chebyshev series" in rf.G_check
    assert sympy.diff(rf.G, rf.p2) == rf.G_prime  # G' stays exact
    values = s.model.parameter_values()
    gp = sympy.lambdify(rf.p2, rf.G_prime.subs(values))
    grid = np.linspace(rf.G_series.lo, rf.G_series.hi, 41)
    exact, error = quadrature(gp, grid)
    assert np.all(np.abs(rf.G_series(grid) - exact) <= rf.G_series.error_bound + 10 * error)
    assert all(c.holds for c in s.certificate)


def test_every_backend_evaluates_the_series_alike(series_cart, tmp_path):
    from ibismc_sym.codegen import write_code
    from ibismc_sym.codegen.casadi_export import load
    from ibismc_sym.codegen.cloader import load_c_controller
    from ibismc_sym.codegen.pyloader import import_module_from_path

    s = series_cart
    write_code(s, tmp_path)
    c = load_c_controller(tmp_path, "cart_pendulum")
    py = import_module_from_path(tmp_path / "cart_pendulum.py")
    law = load(tmp_path / "cart_pendulum.casadi")["law"]
    defaults = dict(zip(py.PARAM_NAMES, [py.DEFAULTS[n] for n in py.PARAM_NAMES]))
    m, rf, d = s.model, s.regular_form, s.design
    to_q = dict(zip(X, rf.q_to_x))
    u = sympy.sympify(rf.physical_input).xreplace({U_SYM: d.U})
    constants = {**m.parameter_values(), **{k: m.gains[str(k)] for k in (*KAPPA, *ETA)}}
    args = (*m.state_symbols, *CHI, Z, *R[:5])
    reference = sympy.lambdify(args, [sympy.sympify(e).xreplace(to_q).xreplace(constants)
                                      for e in (*rf.q_to_x, d.U, u)], modules="numpy")
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = [rng.uniform(-0.5, 0.5), rng.uniform(-1, 1), rng.uniform(-1.1, 1.1), rng.uniform(-1, 1)]
        chi, z, ref = list(rng.uniform(-0.3, 0.3, 3)), float(rng.uniform(-0.3, 0.3)), [0.0] * 5
        want = np.array(reference(*q, *chi, z, *ref), dtype=float)
        raw = c.law_raw(q, chi, z, ref)
        got_py = py.law(np.array(q)[:, None], np.array(chi)[:, None], np.array([z]), np.array(ref)[:, None])
        out = law(q, chi, z, ref, np.array([defaults[n] for n in py.PARAM_NAMES]))
        x_ca = np.array(out[4]).ravel()
        x_c = np.array(raw[:4])
        assert np.allclose(x_c, want[:4], rtol=1e-12, atol=1e-12)
        assert np.allclose(x_ca, x_c, rtol=1e-13, atol=1e-14)
        assert np.allclose(np.asarray(got_py["x"], dtype=float).ravel(), x_c, rtol=1e-13, atol=1e-14)
        assert np.isclose(float(np.ravel(out[1])[0]), want[4], rtol=1e-9, atol=1e-9)  # U


def test_a_massless_pendulum_is_named_not_an_internal_error():
    text = (ROOT / "examples" / "cart_pendulum_dc_motor.yaml").read_text()
    massless = text.replace(" m: 0.230,", " m: 0,", 1)
    assert massless != text
    model = load_model_text(massless, "massless.yaml")
    with pytest.raises(RegularFormError) as info:
        synthesize(model)
    message = str(info.value)
    assert "divides by m" in message and "m = 0" in message and isinstance(info.value, IbismcError)
    assert info.value.exit_status == 3
