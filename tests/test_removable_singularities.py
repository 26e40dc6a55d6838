"""Removable singularities (0/0) never reach the regular form, the design or the emitted code.

The friction cart-pendulum of issue 12 used to come out with H1 = (-2 bp x4/(l m sin 2x3) + ...) sin x3,
nan at the equilibrium, so that b was nan there and A5 failed.  Forms written with sin(2x)/sin(x)
quotients must give the controller of the plain form.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import sympy

from ibismc_sym.core.errors import AssumptionError, RegularFormError
from ibismc_sym.core.symbols import CHI, ETA, KAPPA, R, X, Z
from ibismc_sym.model.loading import load_model, load_model_text
from ibismc_sym.synthesis.design import check_removable
from ibismc_sym.synthesis.regular_form import derive_regular_form, without_removable
from ibismc_sym.synthesis.simplify import _factored_by, cancel_trig, compact
from ibismc_sym.synthesis.singularities import find_removable, sample_points
from ibismc_sym.synthesis.stages import synthesize

ROOT = Path(__file__).resolve().parents[1]
FRICTION = ROOT / "tests" / "models" / "hand_derived" / "cart_pendulum_friction.yaml"  # the M-form it edits
x1, x2, x3, x4 = X
LAW_SYMBOLS = (*X, *CHI, Z, *R[:5])


@pytest.fixture(scope="module")
def friction():
    return synthesize(load_model(str(FRICTION)))


def issue_model_text() -> str:
    """Issue 12's model: examples/cart_pendulum.yaml (its gains) with the two friction terms."""
    text = (ROOT / "examples" / "cart_pendulum.yaml").read_text()
    for old, new in (
            ("parameters: {m: 0.23, M: 2.5, l: 0.36, g: 9.81}",
             "parameters: {m: 0.23, M: 2.5, l: 0.36, g: 9.81, bc: 0.1, bp: 0.005}"),
            ("drift: -m*g*cos(theta)*sin(theta)/Xi",
             "drift: (-m*g*cos(theta)*sin(theta) - 4/3*bc*dx + bp*cos(theta)*dtheta/l)/Xi"),
            ("drift: (M + m)*g*sin(theta)/(l*Xi)",
             "drift: ((M + m)*g*sin(theta) + bc*cos(theta)*dx - (M + m)*bp*dtheta/(m*l))/(l*Xi)")):
        assert old in text
        text = text.replace(old, new)
    return text


def _numeric(s, expr):
    values = dict(s.model.parameter_values())
    values.update({k: s.model.gains[str(k)] for k in (*KAPPA, *ETA)})
    return sympy.lambdify(LAW_SYMBOLS, sympy.sympify(expr).xreplace(values), modules="numpy")


def _law_points(n=40, seed=3):
    rng = np.random.default_rng(seed)
    p = rng.uniform(-0.4, 0.4, size=(len(LAW_SYMBOLS), n))
    p[:, 0] = 0.0  # the equilibrium
    p[2, 1:6] = 0.0  # x3 = 0 with the rest nonzero: where sin(x3) denominators vanish
    return p


@pytest.mark.slow
def test_friction_model_synthesizes_with_a_certificate(friction):
    assert all(c.holds for c in friction.certificate)
    assert not [r for r in friction.assumptions if r.status == "fail"]


def test_friction_H1_has_no_zero_over_zero_at_the_equilibrium(friction):
    rf = friction.regular_form
    at = {x1: 0, x2: 0, x3: 0, x4: 0.7}
    values = friction.model.parameter_values()
    assert sympy.sympify(rf.H1).subs(at).subs(values).is_finite
    # H1 = r'' at U = 0 straight from the model (no simplification): the same function
    p1, dp1, p2, dp2 = friction.model.state_symbols
    m = friction.model
    gp = m.M12 / m.M22
    raw = (m.M11 - sympy.diff(gp, p2) * dp2**2 - gp * m.M21).xreplace(dict(zip((p1, dp1, p2, dp2), rf.x_to_q)))
    f_raw = sympy.lambdify(X, raw.subs(values))
    f_rf = sympy.lambdify(X, sympy.sympify(rf.H1).subs(values))
    rng = np.random.default_rng(0)
    for p in rng.uniform(-1, 1, size=(20, 4)):
        assert f_rf(*p) == pytest.approx(f_raw(*p), rel=1e-10, abs=1e-12)


@pytest.mark.slow
def test_issue_model_synthesizes_and_b_at_the_equilibrium_is_the_issues_limit():
    s = synthesize(load_model_text(issue_model_text(), "issue12.yaml"))
    assert all(c.holds for c in s.certificate)
    b0 = float(_numeric(s, s.design.b)(*np.zeros(len(LAW_SYMBOLS))))
    assert b0 == pytest.approx(-0.7964, abs=5e-5)  # the issue: nan at 0, -0.7964 at 1e-6


def test_b_at_the_equilibrium_is_finite_and_equals_its_limit(friction):
    b = _numeric(friction, friction.design.b)
    zero = np.zeros(len(LAW_SYMBOLS))
    b0 = float(b(*zero))
    assert np.isfinite(b0) and b0 < 0
    for k in range(4):
        for h in (1e-6, -1e-6):
            near = zero.copy()
            near[k] = h
            assert float(b(*near)) == pytest.approx(b0, rel=1e-5)


def test_every_design_expression_is_finite_at_the_equilibrium(friction):
    d = friction.design
    for name, expr in {"x2*": d.x2_star, "x3*": d.x3_star, "x4*": d.x4_star, "sigma": d.sigma, "a": d.a,
                       "b": d.b, "U": d.U, "e4": d.e[3]}.items():
        assert np.isfinite(_numeric(friction, expr)(*np.zeros(len(LAW_SYMBOLS)))), name


@pytest.mark.slow
def test_emitted_python_law_is_not_singular_at_the_equilibrium(friction, tmp_path):
    from ibismc_sym.codegen import write_code
    from ibismc_sym.codegen.pyloader import import_module_from_path
    folder = tmp_path / friction.model.name
    folder.mkdir()
    write_code(friction, folder)
    module = import_module_from_path(folder / f"{friction.model.name}.py")
    c = module.Controller()
    c.reset([0.0, 0.0, 0.0, 0.0])
    u = c.step([0.0, 0.0, 0.0, 0.0], dt=1e-3)
    assert np.isfinite(u) and u == 0.0
    assert not c.status & module.STATUS_SINGULAR


VARIANTS = [
    # M21's sin(theta) as sin(2 theta)/(2 cos(theta)): 0/0 only at +-pi/2, outside the domain
    ("(M + m)*g*sin(theta) + bc", "(M + m)*g*sin(2*theta)/(2*cos(theta)) + bc"),
    # M11 written with 0/0 at the equilibrium itself: sin^2/tan and sin(2 theta)/(2 sin(theta))
    ("(-m*g*cos(theta)*sin(theta) - 4/3*bc*dx + bp*cos(theta)*dtheta/l)/Xi",
     "(-m*g*sin(theta)**2/tan(theta) - 4/3*bc*dx + bp*sin(2*theta)*dtheta/(2*l*sin(theta)))/Xi"),
]


@pytest.mark.slow
@pytest.mark.parametrize("plain, quotient", VARIANTS)
def test_forms_with_trig_quotients_give_the_same_controller(friction, plain, quotient):
    text = FRICTION.read_text()
    assert plain in text
    s = synthesize(load_model_text(text.replace(plain, quotient), "variant.yaml"))
    assert all(c.holds for c in s.certificate)
    points = _law_points()
    for name in ("b", "U", "sigma", "x4_star"):
        ours = np.asarray(_numeric(s, getattr(s.design, name))(*points), dtype=float) * np.ones(points.shape[1])
        ref = np.asarray(_numeric(friction, getattr(friction.design, name))(*points), dtype=float) \
            * np.ones(points.shape[1])
        assert np.all(np.isfinite(ours)), name
        np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-9, err_msg=name)


def test_compact_does_not_pull_a_factor_out_of_terms_that_lack_it():
    l, m, bp, g = sympy.symbols("l m bp g", real=True)
    s, c = sympy.sin(x3), sympy.cos(x3)
    expr = -bp * x4 / (l * m * c) + g * s / c**2
    assert _factored_by(expr, s) is None  # the first term has no sin(x3)
    assert _factored_by(expr, sympy.tan(x3)) is None
    out = compact(expr)
    assert out.subs({x3: 0, x4: 1, l: 1, m: 1, bp: 1, g: 1}) == -1


def test_compact_still_factors_a_common_trig_factor():
    l, g = sympy.symbols("l g", real=True)
    expr = g * sympy.tan(x3) + 4 * l * x4**2 * sympy.tan(x3) / (3 * sympy.cos(x3))
    assert _factored_by(expr, sympy.tan(x3)) is not None


@pytest.mark.parametrize("expr, expected", [
    (sympy.sin(2 * x3) / sympy.sin(x3), 2 * sympy.cos(x3)),
    ((1 - sympy.cos(x3) ** 2) / sympy.sin(x3), sympy.sin(x3)),
    (sympy.sin(x3) ** 2 / sympy.tan(x3), sympy.sin(x3) * sympy.cos(x3)),
    (sympy.tan(x3) / sympy.sin(x3), 1 / sympy.cos(x3)),
])
def test_cancel_trig_cancels_trigonometric_common_factors(expr, expected):
    out = cancel_trig(expr)
    assert sympy.simplify(out - expected) == 0
    assert out.subs(x3, 0).is_finite


def _model():
    return load_model(str(ROOT / "examples" / "cart_pendulum.yaml"))


BOX = {x1: (-1.0, 1.0), x2: (-1.0, 1.0), x3: (-1.2, 1.2), x4: (-1.0, 1.0)}


def test_without_removable_repairs_a_trig_zero_over_zero():
    out = without_removable({"H2": sympy.sin(2 * x3) / (2 * sympy.sin(x3)) + x4}, _model(), BOX)
    assert out["H2"].subs({x3: 0, x4: 0}) == 1
    assert sympy.simplify(out["H2"] - sympy.cos(x3) - x4) == 0


def test_a_zero_over_zero_that_cannot_be_cancelled_is_refused_with_name_and_point():
    refused = r"H2 = \(exp\(x3\) - 1\)/x3 is 0/0 at the equilibrium: .*its limit there is 1 "
    with pytest.raises(RegularFormError, match=refused):
        without_removable({"H2": (sympy.exp(x3) - 1) / x3}, _model(), BOX)


def test_a_genuine_pole_is_not_a_removable_singularity():
    exprs = {"pole": 1 / x3, "pole2": 1 / sympy.sin(x3) ** 2, "fine": sympy.cos(x3)}
    points = sample_points(list(exprs.values()), X, BOX)
    assert find_removable(exprs, X, points) == []


def test_a_zero_over_zero_away_from_the_equilibrium_is_found_at_the_zero_of_the_denominator():
    # limit 1/2 at x3 = 1/2, where floating point gives 0/0 = nan
    exprs = {"q": (x3 - sympy.Rational(1, 2)) / (2 * x3 - 1) + x4}
    points = sample_points(list(exprs.values()), X, BOX)
    found = find_removable(exprs, X, points)
    assert [f.name for f in found] == ["q"]
    assert found[0].point["x3"] == 0.5
    assert found[0].limit == pytest.approx(0.5 + found[0].point["x4"], rel=1e-6)


def test_a_direction_dependent_zero_over_zero_is_not_called_removable():
    exprs = {"ratio": x4 / sympy.sin(x3) + 0 * x1}
    points = sample_points(list(exprs.values()), X, BOX)
    # 0/0 at x3 = x4 = 0 but no limit (x4/x3 depends on the direction); a pole elsewhere on x3 = 0
    assert find_removable(exprs, X, points) == []


@pytest.mark.slow
def test_design_check_refuses_a_zero_over_zero_in_b(friction):
    d = friction.design
    bad = dataclasses.replace(d, b=d.b * sympy.sin(2 * x3) / (2 * sympy.sin(x3) * sympy.cos(x3)))
    with pytest.raises(AssumptionError, match=r"^b is 0/0 at the equilibrium"):
        check_removable(friction.model, friction.regular_form, bad, friction.factorization, friction.domain)
    check_removable(friction.model, friction.regular_form, d, friction.factorization, friction.domain)


def test_bundled_regular_forms_are_unchanged_by_the_check():
    rf = derive_regular_form(_model())
    assert str(rf.H1) == "(g + 4*l*x4**2/(3*cos(x3)))*tan(x3)"
    assert str(rf.delta2) == "4*l*x4**2*tan(x3)/(3*cos(x3))"
