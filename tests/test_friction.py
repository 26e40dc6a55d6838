"""Friction: what it does to the design (matched / unmatched, delta2), and Coulomb friction refused."""

from __future__ import annotations

from pathlib import Path

import pytest
import sympy

from ibismc_sym.core.errors import ModelError
from ibismc_sym.core.symbols import X
from ibismc_sym.model.loading import load_model
from ibismc_sym.synthesis.friction import friction_effects, viscous_terms
from ibismc_sym.synthesis.regular_form import derive_regular_form
from ibismc_sym.synthesis.smoothness import nonsmooth_problems

ROOT = Path(__file__).resolve().parents[1]
FRICTION = ROOT / "examples" / "cart_pendulum_friction.yaml"
# the same plant in the M-form it had before the example was rewritten in the mechanics form: what the
# tests of a located sign() in dynamics.M11 edit
FRICTION_M_FORM = Path(__file__).resolve().parent / "models" / "hand_derived" / "cart_pendulum_friction.yaml"
x1, x2, x3, x4 = X


@pytest.fixture(scope="module")
def friction():
    model = load_model(str(FRICTION))
    return model, derive_regular_form(model)


@pytest.mark.slow
def test_cart_friction_is_matched_and_pivot_friction_is_not(friction):
    model, rf = friction
    terms = {t.velocity: t for t in viscous_terms(model, rf)}
    assert set(terms) == {"dx", "dtheta"}
    assert terms["dx"].matched and terms["dx"].role == "unactuated"
    assert not terms["dtheta"].matched
    # by hand: bp dtheta/(l Xi) (cos - 4 (M+m)/(3 m cos)) = -bp x4/(l m cos x3)
    l, m, bp = (model.symbol(n) for n in ("l", "m", "bp"))
    expected = -bp * x4 / (l * m * sympy.cos(x3))
    assert sympy.simplify(terms["dtheta"].residual - expected) == 0
    assert sympy.simplify(terms["dtheta"].to_delta2 - expected) == 0
    assert terms["dtheta"].to_H1d == 0


def test_friction_effects_sentences(friction):
    model, rf = friction
    sentences = friction_effects(model, rf)
    assert len(sentences) == 3
    cart, pivot, delta2 = sentences
    assert cart.startswith("The viscous terms in dx") and "are matched" in cart and "cancel from H1" in cart
    assert pivot.startswith("The viscous terms in dtheta") and "are unmatched" in pivot
    assert "-bp*x4/(l*m*cos(x3)) goes into delta2" in pivot
    assert delta2.startswith(f"delta2 = {rf.delta2}")
    assert "-bp*x4/(l*m*cos(x3)) from friction" in delta2
    # the remaining term of delta2 is the cart-pendulum's centripetal one, 4 l x4^2 tan x3 / (3 cos x3)
    l, m, bp = (model.symbol(n) for n in ("l", "m", "bp"))
    centripetal = 4 * l * x4**2 * sympy.tan(x3) / (3 * sympy.cos(x3))
    assert sympy.simplify(rf.delta2 - centripetal + bp * x4 / (l * m * sympy.cos(x3))) == 0
    assert " and 4*l*x4**2*sin(x3)/(3*cos(x3)**2) from the velocity-quadratic" in delta2


def test_no_friction_in_the_paper_model():
    model = load_model(str(ROOT / "examples" / "cart_pendulum.yaml"))
    sentences = friction_effects(model, derive_regular_form(model))
    assert sentences[0] == "The dynamics have no term linear in a velocity: no viscous friction."
    assert len(sentences) == 2


@pytest.mark.slow
def test_motor_back_emf_is_reported_as_compensated_through_the_input_map():
    model = load_model(str(ROOT / "examples" / "cart_pendulum_dc_motor.yaml"))
    sentences = friction_effects(model, derive_regular_form(model))
    assert any(s.startswith("input.u depends on dx at rest") for s in sentences)


# --- Coulomb friction and abs(): refused where they are written ------------------------------

def _write(tmp_path, old, new, name="coulomb.yaml", source=FRICTION_M_FORM):
    text = source.read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return path


def _line_col(path, needle):
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        if needle in line and not line.lstrip().startswith("#"):
            return number, line.index(needle) + 1
    raise AssertionError(needle)


def test_coulomb_friction_is_refused_at_the_call_with_the_smooth_form(tmp_path):
    path = _write(tmp_path, "- 4/3*bc*dx +", "- 4/3*(bc*dx + 0.3*sign(dx)) +")
    model = load_model(str(path))  # the loader accepts it: sign() is a function of the language
    with pytest.raises(ModelError) as err:
        derive_regular_form(model)
    [p] = err.value.problems
    assert (p.line, p.column) == _line_col(path, "sign(dx)")
    assert p.where == "dynamics.M11"
    assert "Coulomb friction" in p.message and "tanh(dx/0.01)" in p.message
    assert "2.65*0.01" in p.message and "docs/friction.md" in p.message
    assert str(p).startswith(f"{path}:{p.line}:{p.column}: dynamics.M11: sign(dx) is not smooth")


def test_abs_of_the_state_is_refused_in_a_definition_and_abs_of_a_parameter_is_not(tmp_path):
    path = _write(tmp_path, "Xi: 4/3*(M + m) - m*cos(theta)**2",
                  "Xi: 4/3*(M + m) - m*cos(theta)**2 + 0*abs(l) + 1e-3*abs(dtheta)")
    problems = nonsmooth_problems(load_model(str(path)))
    assert [(p.where, p.line, p.column) for p in problems] == \
        [("definitions.Xi", *_line_col(path, "abs(dtheta)"))]
    assert "sqrt(dtheta**2 + 0.01**2)" in problems[0].message


def test_abs_written_as_sqrt_of_a_square_is_refused_at_the_key(tmp_path):
    path = _write(tmp_path, "u: U - m*l*dtheta**2*sin(theta)", "u: U - m*l*dtheta**2*sin(theta) + 0.1*sqrt(dx**2)")
    problems = nonsmooth_problems(load_model(str(path)))
    assert [p.where for p in problems] == ["input.u"]
    line, _ = _line_col(path, "sqrt(dx**2)")
    assert problems[0].line == line
    assert "abs(dx)" in problems[0].message and "physical input would jump or kink" in problems[0].message


def test_sign_in_a_simulated_disturbance_is_accepted(tmp_path):
    path = _write(tmp_path, "disturbance: {theta: x1 + 3*sin(x3)}", "disturbance: {theta: x1 + 0.1*sign(x4)}")
    assert nonsmooth_problems(load_model(str(path))) == []


def test_cli_reports_coulomb_friction_with_exit_status_2(tmp_path, capsys):
    from ibismc_sym.cli import main
    path = _write(tmp_path, "- 4/3*bc*dx +", "- 4/3*bc*tanh(dx/0.01) - sign(dx) +")
    status = main([str(path), "-o", str(tmp_path / "out"), "--no-simulate", "-q"])
    assert status == 2
    err = capsys.readouterr().err
    line, column = _line_col(path, "sign(dx)")
    assert f"{path}:{line}:{column}: dynamics.M11: sign(dx) is not smooth" in err
    assert not (tmp_path / "out").exists()


def test_coulomb_friction_in_a_mechanics_section_is_refused_where_it_is_written(tmp_path):
    path = _write(tmp_path, "dissipation: bc*dx**2/2 + bp*dtheta**2/2",
                  "dissipation: bc*dx**2/2 + bp*dtheta**2/2\n  forces: {x: -0.3*sign(dx)}", source=FRICTION)
    problems = nonsmooth_problems(load_model(str(path)))
    assert [(p.where, p.line, p.column) for p in problems] == [("mechanics.forces.x", *_line_col(path, "sign(dx)"))]
    assert "Coulomb friction" in problems[0].message


def test_friction_doc_gives_the_smooth_forms():
    text = (ROOT / "docs" / "friction.md").read_text()
    assert "tanh(dx/w)" in text and "sqrt(dx**2 + w**2)" in text and "2.65 w" in text
