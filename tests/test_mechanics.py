"""The `mechanics` section: the Euler-Lagrange derivation, the transformed input's rule, and its
problems, each located; a system outside the method's class exits 3 in one line."""

from __future__ import annotations

import pytest
import sympy

from ibismc_sym.cli import main
from ibismc_sym.core.errors import MethodModelError, ModelError
from ibismc_sym.model.loading import load_model_text

BASE = """\
name: cart
coordinates:
  unactuated: {name: x, velocity: dx}
  actuated: {name: theta, velocity: dtheta}
parameters: {m: 0.23, M: 2.5, l: 0.36, g: 9.81, bc: 0.1}
mechanics:
  kinetic: (M + m)*dx**2/2 + m*l*cos(theta)*dx*dtheta + 2/3*m*l**2*dtheta**2
  potential: m*g*l*cos(theta)
  forces: {x: -bc*dx}
  input: {x: u}
input: {transformed: U, physical: u, limit: 100}
domain: {theta: [-1.2, 1.2]}
design:
  case: II
  gains: {kappa1: 1, kappa2: 1, kappa3: 1, kappa4: 1, kappa5: 1}
"""

# a pendubot: the input on the shoulder q1, the elbow q2 unactuated
PENDUBOT = """\
name: pendubot
coordinates:
  unactuated: {name: q2, velocity: dq2}
  actuated: {name: q1, velocity: dq1}
parameters: {a: 0.03, b: 0.01, c: 0.008, d: 0.5, e: 0.2, g: 9.81}
mechanics:
  kinetic: (a + b + 2*c*cos(q2))*dq1**2/2 + (b + c*cos(q2))*dq1*dq2 + b*dq2**2/2
  potential: d*g*cos(q1) + e*g*cos(q1 + q2)
  input: {q1: tau}
input: {transformed: U, physical: tau}
design:
  case: II
  gains: {kappa1: 1, kappa2: 1, kappa3: 1, kappa4: 1, kappa5: 1}
"""


def problems(text: str):
    with pytest.raises(ModelError) as info:
        load_model_text(text, "m.yaml")
    return info.value.problems


def test_cart_pendulum_derived_with_the_centrifugal_term_in_U():
    model = load_model_text(BASE)
    x, dx, th, dth, U, m, M, l, g, bc = (model.symbol(n) for n in "x dx theta dtheta U m M l g bc".split())
    xi = sympy.Rational(4, 3) * (M + m) - m * sympy.cos(th)**2
    expected = {"M11": (-m * g * sympy.cos(th) * sympy.sin(th) - sympy.Rational(4, 3) * bc * dx) / xi,
                "M12": 4 / (3 * xi),
                "M21": ((M + m) * g * sympy.sin(th) + bc * sympy.cos(th) * dx) / (l * xi),
                "M22": -sympy.cos(th) / (l * xi)}
    for key, value in expected.items():
        assert sympy.simplify(getattr(model, key) - value) == 0, key
    assert sympy.simplify(model.physical_input_expr - (U - m * l * dth**2 * sympy.sin(th))) == 0
    d = model.mechanics
    assert d.driven == "x" and sympy.simplify(d.absorbed + m * l * dth**2 * sympy.sin(th)) == 0


def test_coriolis_terms_of_the_driven_coordinate_stay_in_the_dynamics():
    text = BASE.replace("(M + m)*dx**2/2", "(M + m + m*theta**2)*dx**2/2")
    model = load_model_text(text)
    dx, dth, th = (model.symbol(n) for n in ("dx", "dtheta", "theta"))
    # the x equation's velocity terms: 2 m theta dx dtheta (vanishes with dx) stays; -m l dtheta^2 sin moves
    assert dx not in model.mechanics.absorbed.free_symbols and dth in model.mechanics.absorbed.free_symbols
    assert (model.M11.subs({dth: 0}).diff(dx) != 0)
    assert th in model.M12.free_symbols


def test_input_force_with_velocity_terms_goes_into_U():
    model = load_model_text(BASE.replace("input: {x: u}", "input: {x: 2*u - 3*dx}"))
    U, dx, dth, th, m, l = (model.symbol(n) for n in ("U", "dx", "dtheta", "theta", "m", "l"))
    assert sympy.simplify(model.physical_input_expr - (U + 3 * dx - m * l * dth**2 * sympy.sin(th)) / 2) == 0


def test_pendubot_exits_3_in_one_located_line(tmp_path, capsys):
    with pytest.raises(MethodModelError) as info:
        load_model_text(PENDUBOT, "pendubot.yaml")
    [p] = info.value.problems
    assert info.value.exit_status == 3
    assert (p.line, p.column, p.where) == (7, 12, "mechanics.kinetic")
    assert "not in the method's class" in p.message and "depends on q2" in p.message
    assert "d2T/d" in p.message  # said in terms of the kinetic energy
    path = tmp_path / "pendubot.yaml"
    path.write_text(PENDUBOT)
    assert main([str(path), "-o", str(tmp_path / "out"), "--no-simulate", "-q"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{path}:7:12: mechanics.kinetic: not in the method's class")


def test_other_problems_come_first_and_exit_2():
    text = PENDUBOT.replace("d: 0.5", "d: 0.5, kappa1: 1")
    with pytest.raises(ModelError) as info:
        load_model_text(text)
    assert info.value.exit_status == 2


@pytest.mark.parametrize("old, new, where, fragment", [
    ("mechanics:", "dynamics: {M11: 0, M12: 1, M21: 0, M22: 1}\nmechanics:", "mechanics", "either 'dynamics' or"),
    ("input: {transformed: U, physical: u, limit: 100}", "input: {transformed: U, physical: u, u: U}", "input.u",
     "derived from the 'mechanics' section"),
    ("input: {x: u}", "input: {x: u**2}", "mechanics.input", "affine in 'u'"),
    ("input: {x: u}", "input: {x: 3}", "mechanics.input", "appears in no generalized force"),
    ("input: {x: u}", "input: {x: u, theta: u}", "mechanics.input", "drives both coordinates"),
    ("input: {x: u}", "input: {y: u}", "mechanics.input.y", "'y' is not a coordinate"),
    ("input: {x: u}", "input: {x: U}", "mechanics.input.x", "the input 'U' must not appear"),
    ("forces: {x: -bc*dx}", "forces: {x: -bc*dx + u}", "mechanics.forces.x", "the input 'u' must not appear"),
    ("potential: m*g*l*cos(theta)", "potential: m*g*l*cos(theta)*dx", "mechanics.potential", "velocities"),
    ("potential: m*g*l*cos(theta)", "potential: m*g*l*cos(thta)", "mechanics.potential", "unknown name 'thta'"),
    ("(M + m)*dx**2/2", "(M + m)*dx**4/2", "mechanics.kinetic", "quadratic in the velocities"),
    ("(M + m)*dx**2/2", "-(M + m)*dx**2/2", "mechanics.kinetic", "positive definite"),
    ("  input: {x: u}\n", "", "mechanics", "missing required key 'input'"),
    ("  kinetic: (M + m)*dx**2/2 + m*l*cos(theta)*dx*dtheta + 2/3*m*l**2*dtheta**2\n", "", "mechanics",
     "missing required key 'kinetic'"),
])
def test_problems_are_located(old, new, where, fragment):
    text = BASE.replace(old, new)
    assert text != BASE
    found = problems(text)
    hits = [p for p in found if fragment in p.message]
    assert hits, [str(p) for p in found]
    assert hits[0].where == where, str(hits[0])
    assert hits[0].line >= 1 and hits[0].column >= 1


def test_missing_both_dynamics_and_mechanics():
    start = BASE.index("mechanics:")
    end = BASE.index("input: {transformed")
    found = problems(BASE[:start] + BASE[end:])
    assert any(p.message.startswith("missing required key 'dynamics'") for p in found)


def test_not_real_energy_is_refused_at_its_call():
    found = problems(BASE.replace("potential: m*g*l*cos(theta)", "potential: m*g*l*sqrt(theta)"))
    assert any(p.where == "mechanics.potential" and "not real" in p.message for p in found), found


def test_a_bad_input_section_is_one_problem():
    found = problems(BASE.replace("input: {x: u}", "input: [u]"))
    assert [p.where for p in found] == ["mechanics.input"], found
