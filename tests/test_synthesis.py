"""The synthesis core against the note's closed forms, errata, assumptions and certificate."""

from __future__ import annotations

import numpy as np
import pytest
import sympy
from synth_models import CART, IWP, SINE_PLANT, variant

from ibismc_sym.core.errors import AssumptionError, CertificateError, RegularFormError
from ibismc_sym.core.symbols import CHI, ETA, KAPPA, R, X, Z
from ibismc_sym.model.loading import load_model_text
from ibismc_sym.synthesis import design as design_module
from ibismc_sym.synthesis.certificate import identities, prove_symbolically
from ibismc_sym.synthesis.stages import synthesize

x1, x2, x3, x4 = X


@pytest.fixture(scope="module")
def cart():
    return synthesize(load_model_text(CART, "cart_pendulum.yaml"))


def sym(model, name):
    return model.symbol(name)


def same(a, b) -> bool:
    return sympy.simplify(a - b) == 0


# --- regular form: the note's closed forms (section 2, section 3, erratum 1-3) -------------

def test_G_is_the_real_antiderivative(cart):
    l, theta = sym(cart.model, "l"), sym(cart.model, "theta")
    assert same(cart.regular_form.G, -sympy.Rational(4, 3) * l * sympy.atanh(sympy.sin(theta)))
    assert not cart.regular_form.G.has(sympy.I, sympy.log)


def test_H1_is_compact_and_exact_erratum_1(cart):
    """Erratum 1: H1 = tan x3 (g + 4 l x4^2 / (3 cos x3)); no Xi, no m or M left."""
    g, l = sym(cart.model, "g"), sym(cart.model, "l")
    target = sympy.tan(x3) * (g + 4 * l * x4**2 / (3 * sympy.cos(x3)))
    H1 = cart.regular_form.H1
    assert same(H1, target)
    assert sympy.count_ops(H1) <= sympy.count_ops(target)
    assert H1.free_symbols == {g, l, x3, x4}


def test_H1d_and_delta2(cart):
    g, l = sym(cart.model, "g"), sym(cart.model, "l")
    assert same(cart.regular_form.H1d, g * sympy.tan(x3))
    assert same(cart.regular_form.delta2, 4 * l * x4**2 * sympy.tan(x3) / (3 * sympy.cos(x3)))


def test_H2_G2_and_input_channel_sign_erratum_3(cart):
    """Erratum 3: the input channel is -cos x3 / (l Xi), as eq. 37 gives."""
    m, M, l, g = (sym(cart.model, n) for n in ("m", "M", "l", "g"))
    Xi = sympy.Rational(4, 3) * (M + m) - m * sympy.cos(x3) ** 2
    assert same(cart.regular_form.G2, -sympy.cos(x3) / (l * Xi))
    assert same(cart.regular_form.H2, (M + m) * g * sympy.sin(x3) / (l * Xi))
    G2_at_rest = cart.regular_form.G2.subs(x3, 0).subs(cart.model.parameter_values())
    assert float(G2_at_rest) < 0


def test_x1_is_not_the_cart_position_erratum_2(cart):
    """Erratum 2: x1 = r = x + (4 l / 3) atanh(sin theta), not x."""
    x, theta, l = (sym(cart.model, n) for n in ("x", "theta", "l"))
    assert same(cart.regular_form.q_to_x[0], x + sympy.Rational(4, 3) * l * sympy.atanh(sympy.sin(theta)))
    assert not same(cart.regular_form.q_to_x[0], x)


def test_regular_form_round_trip(cart):
    """x_to_q inverts q_to_x: the transformation is what the design assumes."""
    m = cart.model
    q = dict(zip(m.state_symbols, (0.3, -0.2, 0.7, 0.4)))
    x = [float(e.subs(q).subs(m.parameter_values())) for e in cart.regular_form.q_to_x]
    back = [float(e.subs(dict(zip(X, x))).subs(m.parameter_values())) for e in cart.regular_form.x_to_q]
    assert np.allclose(back, list(q.values()), rtol=0, atol=1e-13)


def test_U_has_cancelled_from_H1(cart):
    assert not cart.regular_form.H1.has(sym(cart.model, "U"))


def test_no_regular_form_names_the_variable():
    text = variant(CART, ("M12: 4/(3*Xi)", "M12: 4*(1 + x**2)/(3*Xi)"))
    with pytest.raises(RegularFormError, match=r"M12/M22 .* depends on 'x'"):
        synthesize(load_model_text(text))


def test_already_regular_model_has_G_zero():
    s = synthesize(load_model_text(SINE_PLANT))
    assert s.regular_form.G == 0
    assert s.regular_form.notes


# --- assumptions --------------------------------------------------------------------------

def status(s, aid):
    return next(r for r in s.assumptions if r.id == aid)


def test_cart_assumptions(cart):
    assert status(cart, "A2").status == "pass"
    a3 = status(cart, "A3")
    assert a3.status == "warn" and "delta2" in a3.detail
    a4 = status(cart, "A4")
    assert a4.status == "pass" and "H11 = g" in a4.detail and "H12 = tan(x3)" in a4.detail
    a5 = status(cart, "A5")
    assert a5.status == "warn" and "b = -0.814598 at the equilibrium" in a5.detail
    assert cart.design.path == "product"


@pytest.mark.slow
def test_A5_warns_where_b_changes_sign(cart):
    """With the published gains b = G2 (1 + 8 l (kappa1 + kappa2) x4 tan x3 / (3 g sec x3 ...))
    vanishes at moderate pendulum speeds: the warning must name such a point."""
    detail = status(cart, "A5").detail
    assert "b changes sign" in detail
    import re
    point = dict(re.findall(r"(\w+) = (-?[\d.]+)", detail.split("nearest at ")[1]))
    theta, dtheta = float(point["theta"]), float(point["dtheta"])
    g, l, k12 = 9.81, 0.36, 5.65 + 2.65
    # the sign change lies on the far side of x4 sin x3 = -3 g / (8 l (kappa1 + kappa2))
    assert dtheta * np.sin(theta) < -3 * g / (8 * l * k12)


def test_A2_fails_when_the_origin_is_no_equilibrium():
    text = variant(CART, ("M21: (M + m)*g*sin(theta)/(l*Xi)", "M21: (M + m)*g*sin(theta)/(l*Xi) + 0.5"))
    with pytest.raises(AssumptionError, match=r"A2 fails: .*H2\(0\) = 0\.5"):
        synthesize(load_model_text(text))


def test_A4_fails_where_H12_is_not_invertible():
    text = variant(SINE_PLANT, ("theta: [-1, 1]", "theta: [-2, 2]"))
    with pytest.raises(AssumptionError, match=r"A4 fails: H12 = sin\(x3\) is not invertible.*pi/2"):
        synthesize(load_model_text(text))


def test_A4_fails_when_x3_cannot_steer_x2():
    text = variant(SINE_PLANT, ("M11: g*sin(theta)", "M11: -g*x"))
    with pytest.raises(AssumptionError, match=r"A4 fails"):
        synthesize(load_model_text(text))


def test_A5_fails_at_the_zero_of_G2():
    text = variant(CART, ("theta: [-1.2, 1.2]", "theta: [-2, 2]"))
    with pytest.raises(AssumptionError, match=r"A5 fails: G2 = .* vanishes at x3 = theta = pi/2"):
        synthesize(load_model_text(text))


def test_default_domain_stops_short_of_pi_over_2():
    s = synthesize(load_model_text(variant(CART, ("domain: {theta: [-1.2, 1.2]}", ""))))
    lo, hi = s.domain.limits["theta"]
    assert 1.45 < hi < np.pi / 2 and -np.pi / 2 < lo < -1.45
    assert "largest interval" in s.domain.note


@pytest.mark.slow
def test_non_factorable_H1d_takes_the_acceleration_path():
    s = synthesize(load_model_text(IWP))
    assert status(s, "A4").status == "warn" and "acceleration-level" in status(s, "A4").detail
    assert s.design.path == "acceleration"
    assert all(c.holds for c in s.certificate)
    assert status(s, "A5").status == "pass" and "keeps its sign" in status(s, "A5").detail


# --- design ---------------------------------------------------------------------------------

def test_case_II_virtual_controls(cart):
    d = cart.design
    k1, h1 = KAPPA[0], ETA[0]
    assert same(d.x2_star, R[1] - k1 * (x1 - R[0]) - h1 * CHI[0])
    g = sym(cart.model, "g")
    assert d.x3_star.has(sympy.atan)
    assert not d.x4_star.has(sym(cart.model, "U"))
    assert same(d.sigma - Z, d.e[3])
    # z(0) = -e4(0) gives sigma(0) = 0: no reaching phase
    assert same(d.sigma.subs(Z, -d.e[3]), 0)
    assert g in d.b.free_symbols


def test_b_matches_its_formula(cart):
    """b = G2 (1 - d x4*/d x4) (docs/method.md, section 3)."""
    d = cart.design
    assert same(d.b, cart.regular_form.G2 * (1 - sympy.diff(d.x4_star, x4)))


def test_operation_count_after_cse(cart):
    assert cart.operation_count_U() <= 200


@pytest.mark.slow
def test_time_varying_reference_is_differentiated_exactly():
    text = variant(CART, ("reference: {x: 0}", "reference: {x: 0.1*sin(2*t)}"))
    s = synthesize(load_model_text(text))
    t = sympy.Symbol("t", real=True)
    chain = s.design.reference_chain
    expected = [sympy.Rational(1, 10) * sympy.sin(2 * t) * 2**k if k % 4 == 0 else None for k in range(5)]
    assert same(chain[0], expected[0]) and same(chain[4], expected[4])
    assert same(chain[1], sympy.Rational(2, 10) * sympy.cos(2 * t))
    assert all(c.holds for c in s.certificate)


def test_case_I():
    text = variant(CART, ("case: II", "case: I"), ("reference: {x: 0}", "reference: {theta: 0}"))
    s = synthesize(load_model_text(text))
    assert s.design.path == "case I"
    assert s.design.e[0] == 0 and s.design.e[1] == 0
    assert same(s.design.x4_star, R[1] - KAPPA[2] * (x3 - R[0]) - ETA[2] * CHI[2])
    assert all(c.holds for c in s.certificate)


# --- certificate ----------------------------------------------------------------------------

def exact(method: str) -> bool:
    """A proof, not a sample: the reduction modulo sin^2 + cos^2 - 1, or the exact evaluation at random
    points modulo a prime (Schwartz-Zippel, its probability of error stated)."""
    return method == "symbolic" or method.startswith("exact (Schwartz-Zippel")


def test_certificate_holds_symbolically_for_the_cart(cart):
    assert len(cart.certificate) == 6
    assert all(c.holds and exact(c.method) for c in cart.certificate)


def test_numeric_fallback_agrees(cart):
    """With no residual small enough for symbolic work every identity is sampled, and still holds."""
    from ibismc_sym.synthesis.certificate import certify
    results = certify(cart.model, cart.regular_form, cart.design, cart.domain, max_ops=0, points=500)
    sampled = [r for r in results if r.method.startswith("numeric")]
    # e1' cancels on construction (residual exactly 0); V' is algebra in abstract symbols
    assert {r.identity.split(" =")[0] for r in sampled} == {"e2'", "e3'", "sigma'", "e4'"}
    assert all(r.holds and r.max_residual < 1e-11 for r in sampled)


def paper_eq42(zeta_star_dot, e2, e3, H11, slope):
    """The paper's eq. 42: +e2 instead of -H11 e2 (erratum 6)."""
    return (zeta_star_dot + e2 - KAPPA[2] * e3 - ETA[2] * CHI[2]) / slope


@pytest.mark.parametrize("max_ops", [None, 0], ids=["symbolic", "numeric"])
def test_the_papers_eq42_is_caught(monkeypatch, max_ops):
    monkeypatch.setattr(design_module, "virtual_velocity", paper_eq42)
    with pytest.raises(CertificateError, match=r"e3' = -H11 e2") as err:
        synthesize(load_model_text(CART), symbolic_max_ops=max_ops)
    failed = [c for c in err.value.synthesis.certificate if not c.holds]
    assert [c.identity.split(" =")[0] for c in failed] == ["e3'"]


def test_the_papers_eq23_is_caught(monkeypatch):
    """Erratum 5: kappa1 (e2 - kappa1 e1) for kappa1 e1' drops -eta1 chi1 from d/dt(x2*)."""
    real = design_module._outer_loops

    def wrong(rf, fact):
        e1, x2_star, e2, e3, zeta_star, x3_star, H11, slope = real(rf, fact)
        # the paper's d/dt(x2*) misses -eta1 e1
        zeta_star = zeta_star + ETA[0] * e1 / H11
        e3 = fact.H12 - zeta_star
        return e1, x2_star, e2, e3, zeta_star, x3_star, H11, slope

    monkeypatch.setattr(design_module, "_outer_loops", wrong)
    with pytest.raises(CertificateError, match=r"e2' ="):
        synthesize(load_model_text(CART))


def test_prove_symbolically_refuses_a_nonzero_residual():
    assert prove_symbolically(sympy.sin(x3) ** 2 + sympy.cos(x3) ** 2 - 1) is True
    assert prove_symbolically(sympy.sin(x3) ** 2 - sympy.cos(x3) ** 2) is None
    assert prove_symbolically(sympy.tan(x3) * sympy.cos(x3) - sympy.sin(x3)) is True


def test_identities_cover_the_note(cart):
    names = [i.name.split(" =")[0] for i in identities(cart.regular_form, cart.design)]
    assert names == ["e1'", "e2'", "e3'", "sigma'", "e4'", "V'"]


@pytest.mark.slow
@pytest.mark.parametrize("example", ["cart_pendulum", "inertia_wheel_pendulum", "tora", "ball_and_beam"])
def test_every_bundled_example_synthesizes_with_a_symbolic_certificate(examples, example):
    s = examples(example)
    assert all(c.holds and exact(c.method) for c in s.certificate)
    assert not [r for r in s.assumptions if r.status == "fail"]
    # the law is finite at the equilibrium with the model's gains
    constants = dict(s.model.parameter_values())
    constants.update({k: s.model.gains[str(k)] for k in (*KAPPA, *ETA)})
    at_rest = {v: 0 for v in (*X, *CHI, Z, *R)}
    assert float(s.design.U.subs(at_rest).subs(constants)) == 0.0


def test_default_domain_of_an_already_regular_model_is_not_empty():
    """G' = 0 everywhere is no obstruction: only G2 and H12' zeros and poles are."""
    s = synthesize(load_model_text(variant(SINE_PLANT, ("domain: {theta: [-1, 1]}\n", ""))))
    lo, hi = s.domain.limits["theta"]
    assert hi == pytest.approx(0.98 * np.pi / 2, abs=5e-3) and lo == pytest.approx(-hi)
