"""Tests of the model loader (ibismc_sym.model.load_model)."""

from __future__ import annotations

import pathlib
import time

import pytest
import sympy

from ibismc_sym.core.errors import ModelError, Problem
from ibismc_sym.model.loading import GAIN_NAMES, Model, load_model, load_model_text

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "tests" / "models" / "paper_cart_pendulum.yaml"
MODELS = pathlib.Path(__file__).resolve().parent / "models"
BASE = EXAMPLE.read_text(encoding="utf-8")


def R(*names):
    return [sympy.Symbol(n, real=True) for n in names]


def problems_of(text: str, path: str = "m.yaml") -> list[Problem]:
    with pytest.raises(ModelError) as info:
        load_model_text(text, path)
    problems = info.value.problems
    assert problems and all(isinstance(p, Problem) for p in problems)
    return problems


def edit(old: str, new: str, text: str = BASE) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def line_of(text: str, fragment: str) -> int:
    for number, line in enumerate(text.splitlines(), start=1):
        if fragment in line:
            return number
    raise AssertionError(fragment)


def one(problems: list[Problem], fragment: str) -> Problem:
    found = [p for p in problems if fragment in p.message]
    assert len(found) == 1, [str(p) for p in problems]
    return found[0]


# --- the example ------------------------------------------------------------------

def test_example_loads():
    model = load_model(EXAMPLE)
    assert isinstance(model, Model)
    assert model.path == str(EXAMPLE)
    assert model.name == "cart_pendulum"
    assert model.description.startswith("Cart with an inverted rod pendulum")
    assert (model.unactuated.name, model.unactuated.velocity) == ("x", "dx")
    assert (model.actuated.name, model.actuated.velocity) == ("theta", "dtheta")
    assert dict(model.parameters) == {"m": 0.23, "M": 2.5, "l": 0.36, "g": 9.81}
    assert list(model.parameters) == ["m", "M", "l", "g"]
    assert model.case == "II"
    assert dict(model.gains) == {"kappa1": 5.65, "kappa2": 2.65, "kappa3": 4.35, "kappa4": 2.09,
                                 "kappa5": 0.003, "eta1": 0.05, "eta2": 0.05, "eta3": 0.05, "eta4": 5.0}
    assert model.switching == "sign" and model.boundary_layer is None
    assert dict(model.domain) == {"theta": (-1.2, 1.2)}
    assert model.input_limit == 100.0
    assert model.transformed_input == "U" and model.physical_input == "u"
    assert model.reference_coordinate == "x" and model.reference == 0
    sim = model.simulation
    assert sim.duration == 10.0 and sim.controller_period == 0.001
    assert dict(sim.initial) == pytest.approx({"x": 0.2, "dx": 0.0, "theta": 0.7853981633974483, "dtheta": 0.0})
    x1, x3 = R("x1", "x3")
    assert sympy.simplify(sim.disturbance["theta"] - (x1 + 3 * sympy.sin(x3))) == 0
    assert set(sim.disturbance) == {"theta"}


def test_example_expressions():
    model = load_model(str(EXAMPLE))
    x, dx, theta, dtheta, m, M, l, g, U, t = R("x", "dx", "theta", "dtheta", "m", "M", "l", "g", "U", "t")
    Xi = sympy.Rational(4, 3) * (M + m) - m * sympy.cos(theta)**2
    assert sympy.simplify(model.definitions["Xi"] - Xi) == 0
    assert sympy.simplify(model.M12 - 4 / (3 * Xi)) == 0
    assert sympy.simplify(model.M11 + m * g * sympy.cos(theta) * sympy.sin(theta) / Xi) == 0
    assert sympy.simplify(model.M22 + sympy.cos(theta) / (l * Xi)) == 0
    assert model.physical_input_expr == U - m * l * dtheta**2 * sympy.sin(theta)
    assert set(model.symbols) == {"x", "dx", "theta", "dtheta", "m", "M", "l", "g", "U", "u", "t"}
    assert "Xi" not in model.symbols
    assert model.symbols["theta"] == theta and model.symbols["theta"].is_real
    assert model.state_symbols == (x, dx, theta, dtheta)
    assert model.parameter_values() == {m: 0.23, M: 2.5, l: 0.36, g: 9.81}
    for expr in (model.M11, model.M12, model.M21, model.M22):
        assert expr.free_symbols <= {x, dx, theta, dtheta, m, M, l, g}
        assert U not in expr.free_symbols


def test_example_with_numeric_expressions_and_defaults():
    text = edit("parameters: {m: 0.23, M: 2.5, l: 0.36, g: 9.81}", "parameters: {m: 0.23, M: 5/2, l: 0.36, g: 2*4.905}")
    text = edit("  duration: 10\n  controller_period: 0.001\n", "", text)
    text = edit("initial: {x: 0.2, dx: 0, theta: pi/4, dtheta: 0}", "initial: {theta: pi/4}", text)
    model = load_model_text(text, "t.yaml")
    assert model.parameters["M"] == 2.5 and model.parameters["g"] == pytest.approx(9.81)
    assert model.simulation.duration == 10.0 and model.simulation.controller_period == 0.001
    assert dict(model.simulation.initial) == pytest.approx({"x": 0, "dx": 0, "theta": 0.785398163, "dtheta": 0})
    assert model.path == "t.yaml"


def test_case_I_defaults_and_sat():
    text = edit("case: II", "case: I")
    text = edit("gains: {kappa1: 5.65, kappa2: 2.65, kappa3: 4.35", "gains: {kappa3: 4.35", text)
    text = edit("eta1: 0.05, eta2: 0.05, eta3: 0.05, eta4: 5.0}", "eta4: 5.0}", text)
    text = edit("switching: sign", "switching: sat\n  boundary_layer: 0.01", text)
    text = edit("reference: {x: 0}", "reference: {theta: 0.1*sin(t) + l}", text)
    model = load_model_text(text)
    assert model.case == "I"
    assert set(model.gains) == set(GAIN_NAMES)
    assert model.gains["kappa1"] == 0 and model.gains["kappa2"] == 0 and model.gains["eta1"] == 0
    assert model.gains["eta4"] == 5.0
    assert model.switching == "sat" and model.boundary_layer == 0.01
    t, l = R("t", "l")
    assert model.reference_coordinate == "theta"
    assert model.reference == sympy.sin(t) / 10 + l


def test_optional_sections_absent():
    text = "\n".join(line for line in BASE.splitlines()
                     if not line.startswith(("domain", "reference", "description", "definitions", "  Xi")))
    text = text.replace("/Xi", "").replace("/(3*Xi)", "").replace("*Xi", "")
    cut = text.index("simulation:")
    model = load_model_text(text[:cut])
    assert model.description == "" and dict(model.domain) == {} and dict(model.definitions) == {}
    assert model.reference == 0 and model.reference_coordinate == "x"
    assert dict(model.simulation.disturbance) == {}
    assert set(model.simulation.initial) == {"x", "dx", "theta", "dtheta"}


MINIMAL = """\
name: m0
coordinates:
  unactuated: {name: x, velocity: dx}
  actuated: {name: q, velocity: dq}
parameters: {}
dynamics: {M11: -sin(q), M12: 1, M21: 0, M22: 2 + cos(q)**2}
input: {transformed: U, physical: u, u: 2*U}
design:
  case: II
  gains: {kappa1: 1, kappa2: 1, kappa3: 1, kappa4: 1, kappa5: 1}
"""


def test_empty_parameters_allowed():
    model = load_model_text(MINIMAL)
    assert dict(model.parameters) == {}
    x, q, U = R("x", "q", "U")
    assert model.M22 == 2 + sympy.cos(q)**2 and model.physical_input_expr == 2 * U
    assert model.input_limit is None and model.gains["eta1"] == 0.0


# --- the rules ---------------------------------------------------------------------

def test_unknown_key_with_suggestion_and_location():
    text = edit("dynamics:", "dynamcs:")
    problems = problems_of(text)
    p = one(problems, "unknown key 'dynamcs'")
    assert p.message == "unknown key 'dynamcs' (did you mean 'dynamics'?)"
    assert (p.line, p.column) == (line_of(text, "dynamcs:"), 1)
    missing = one(problems, "missing required key 'dynamics'")
    assert (missing.line, missing.column) == (1, 1)


def test_unknown_nested_key():
    text = edit("  switching: sign", "  swiching: sign")
    p = one(problems_of(text), "unknown key")
    assert p.message == "unknown key 'swiching' (did you mean 'switching'?)"
    assert p.where == "design.swiching"
    assert (p.line, p.column) == (line_of(text, "swiching"), 3)


def test_unknown_gain():
    text = edit("kappa5: 0.003", "kapa5: 0.003")
    problems = problems_of(text)
    assert "(did you mean 'kappa5'?)" in one(problems, "unknown key 'kapa5'").message
    one(problems, "missing required key 'kappa5'")


def test_duplicate_key():
    text = edit("  M12: 4/(3*Xi)\n", "  M12: 4/(3*Xi)\n  M11: 1\n")
    p = one(problems_of(text), "duplicate key")
    assert p.message == f"duplicate key 'M11' (first at line {line_of(text, 'M11: -m')})"
    assert (p.line, p.column) == (line_of(text, "M11: 1"), 3)
    assert p.where == "dynamics.M11"


def test_missing_required_key_at_parent():
    text = edit("  M22: -cos(theta)/(l*Xi)\n", "")
    p = one(problems_of(text), "missing required key")
    assert p.message == "missing required key 'M22'"
    assert p.where == "dynamics"
    assert (p.line, p.column) == (line_of(text, "M11:"), 3)


def test_missing_coordinate_velocity():
    text = edit("actuated: {name: theta, velocity: dtheta}", "actuated: {name: theta}")
    p = one(problems_of(text), "missing required key 'velocity'")
    assert p.where == "coordinates.actuated"
    assert (p.line, p.column) == (5, 13)


@pytest.mark.parametrize("old, new, fragment", [
    ("{m: 0.23,", "{lambda: 0.23,", "Python keyword"),
    ("{m: 0.23,", "{volatile: 0.23,", "C keyword"),
    ("{m: 0.23,", "{while: 0.23,", "keyword"),
    ("{m: 0.23,", "{restrict: 0.23,", "C keyword"),
    ("{m: 0.23,", "{sigma: 0.23,", "reserved"),
    ("{m: 0.23,", "{t: 0.23,", "reserved"),
    ("{m: 0.23,", "{pi: 0.23,", "reserved"),
    ("{m: 0.23,", "{sin: 0.23,", "function"),
    ("{m: 0.23,", "{_m: 0.23,", "underscore"),
    ("{m: 0.23,", "{__m: 0.23,", "underscore"),
    ("{m: 0.23,", "{2m: 0.23,", "not a valid name"),
    ("velocity: dx}", "velocity: x}", "declared twice in coordinates"),
    ("transformed: U", "transformed: dx", "declared twice: coordinates and input"),
    ("transformed: U", "transformed: 'True'", "Python keyword"),
    ("transformed: U", "transformed: true", "expected a name, got a boolean"),
])
def test_bad_names(old, new, fragment):
    one(problems_of(edit(old, new)), fragment)


def test_name_declared_twice_across_categories():
    text = edit("  Xi: 4/3*(M + m)", "  m: 1\n  Xi: 4/3*(M + m)")
    p = one(problems_of(text), "declared twice")
    assert p.message == "name 'm' is declared twice: parameters and definitions"
    assert p.where == "definitions.m"
    assert (p.line, p.column) == (line_of(text, "  m: 1"), 3)


@pytest.mark.parametrize("value", ["int", "main", "while", "1abc", "a-b", "x" * 41, "None", "_x"])
def test_bad_model_name(value):
    p = one(problems_of(edit("name: cart_pendulum", f"name: '{value}'")), "")
    assert p.where == "name"


def test_unknown_name_rendered_line(tmp_path):
    path = str(MODELS / "unknown_name.yaml")
    with pytest.raises(ModelError) as info:
        load_model(path)
    assert [str(p) for p in info.value.problems] == [
        f"{path}:9:17: dynamics.M11: unknown name 'thetaa' (did you mean 'theta'?)"]
    assert str(info.value) == f"{path}:9:17: dynamics.M11: unknown name 'thetaa' (did you mean 'theta'?)"


def test_expression_error_column_in_quoted_scalar_is_node_column():
    text = edit("  M12: 4/(3*Xi)", "  M12: '4/(3*Xii)'")
    p = one(problems_of(text), "unknown name 'Xii'")
    assert (p.line, p.column) == (line_of(text, "M12"), 8)


def test_transformed_input_in_dynamics():
    text = edit("  M21: (M + m)*g*sin(theta)/(l*Xi)", "  M21: (M + m)*g*sin(theta)/(l*Xi) + U")
    p = one(problems_of(text), "must not appear")
    assert p.where == "dynamics.M21"
    assert "'U'" in p.message


def test_transformed_input_in_definition_is_unknown():
    one(problems_of(edit("  Xi: 4/3*(M + m)", "  Xi: U + 4/3*(M + m)")), "unknown name 'U'")


def test_definition_used_before_defined():
    text = edit("  Xi: 4/3*(M + m) - m*cos(theta)**2", "  Xi: 4/3*(M + m) - m*cos(theta)**2 + Y\n  Y: 1")
    one(problems_of(text), "'Y' is used before it is defined")


def test_input_must_depend_on_U():
    one(problems_of(edit("u: U - m*l*dtheta**2*sin(theta)", "u: m*l*dtheta**2*sin(theta)")), "must depend")


@pytest.mark.parametrize("old, new, where", [
    ("m: 0.23,", "m: true,", "parameters.m"),
    ("m: 0.23,", "m: abc,", "parameters.m"),
    ("m: 0.23,", "m: 1/0,", "parameters.m"),
    ("m: 0.23,", "m: .inf,", "parameters.m"),
    ("m: 0.23,", "m: [1],", "parameters.m"),
    ("m: 0.23,", "m: ,", "parameters.m"),
    ("m: 0.23,", "m: sqrt(-1),", "parameters.m"),
    ("limit: 100", "limit: -5", "input.limit"),
    ("limit: 100", "limit: 0", "input.limit"),
    ("duration: 10", "duration: 0", "simulation.duration"),
    ("duration: 10", "duration: yes", "simulation.duration"),
    ("controller_period: 0.001", "controller_period: 20", "simulation.controller_period"),
    ("controller_period: 0.001", "controller_period: -0.001", "simulation.controller_period"),
    ("kappa3: 4.35", "kappa3: 0", "design.gains.kappa3"),
    ("kappa3: 4.35", "kappa3: -1", "design.gains.kappa3"),
    ("eta2: 0.05", "eta2: -0.05", "design.gains.eta2"),
    ("theta: pi/4", "theta: pi/", "simulation.initial.theta"),
    ("dx: 0,", "dx: false,", "simulation.initial.dx"),
    ("case: II", "case: 2", "design.case"),
    ("case: II", "case: III", "design.case"),
    ("switching: sign", "switching: sgn", "design.switching"),
])
def test_bad_numbers_and_values(old, new, where):
    problems = problems_of(edit(old, new))
    assert [p.where for p in problems] == [where], [str(p) for p in problems]


def test_bad_number_column():
    text = edit("l: 0.36,", "l: 2*foo,")
    p = one(problems_of(text), "unknown name 'foo'")
    assert (p.line, p.column) == (line_of(text, "parameters"), text.splitlines()[5].index("2*foo") + 3)


@pytest.mark.parametrize("domain, fragment", [
    ("{theta: [1.2, -1.2]}", "below"),
    ("{theta: [1, 1]}", "below"),
    ("{theta: [-1.2]}", "[low, high]"),
    ("{theta: 1.2}", "[low, high]"),
    ("{theta: [-1.2, .inf]}", "finite"),
    ("{theta: [a, 1]}", "unknown name 'a'"),
    ("{thetaa: [-1, 1]}", "(did you mean 'theta'?)"),
    ("[1, 2]", "expected a mapping"),
])
def test_bad_domain(domain, fragment):
    one(problems_of(edit("domain: {theta: [-1.2, 1.2]}", f"domain: {domain}")), fragment)


def test_wrong_reference_coordinate_for_case():
    p = one(problems_of(edit("reference: {x: 0}", "reference: {theta: 0}")), "reference applies to")
    assert "unactuated" in p.message and "'x'" in p.message
    text = edit("case: II", "case: I")
    text = edit("gains: {kappa1: 5.65, kappa2: 2.65,", "gains: {", text)
    one(problems_of(text), "for case I the reference applies to the actuated coordinate 'theta'")


@pytest.mark.parametrize("reference, fragment", [
    ("{x: 0, theta: 0}", "exactly one key"),
    ("{}", "exactly one key"),
    ("{x: dx}", "unknown name 'dx'"),
    ("{dx: 0}", "not a coordinate"),
])
def test_bad_reference(reference, fragment):
    one(problems_of(edit("reference: {x: 0}", f"reference: {reference}")), fragment)


def test_sat_without_boundary_layer():
    for switching in ("sat", "tanh"):
        p = one(problems_of(edit("switching: sign", f"switching: {switching}")), "boundary_layer")
        assert p.message.startswith("missing required key 'boundary_layer'")
        assert p.where == "design"


def test_boundary_layer_refused_with_sign():
    p = one(problems_of(edit("switching: sign", "switching: sign\n  boundary_layer: 0.1")), "only used")
    assert p.where == "design.boundary_layer"


def test_boundary_layer_must_be_positive():
    one(problems_of(edit("switching: sign", "switching: tanh\n  boundary_layer: 0")), "positive")


def test_case_II_requires_kappa1():
    one(problems_of(edit("kappa1: 5.65, ", "")), "missing required key 'kappa1'")


@pytest.mark.parametrize("old, new, fragment", [
    ("disturbance: {theta: x1 + 3*sin(x3)}", "disturbance: {theta: x5}", "unknown name 'x5'"),
    ("disturbance: {theta: x1 + 3*sin(x3)}", "disturbance: {theta: U}", "unknown name 'U'"),
    ("disturbance: {theta: x1 + 3*sin(x3)}", "disturbance: {dx: 1}", "not a coordinate"),
    ("initial: {x: 0.2,", "initial: {y: 0.2,", "not a coordinate or velocity"),
    ("  duration: 10", "  duraton: 10", "unknown key 'duraton' (did you mean 'duration'?)"),
])
def test_bad_simulation(old, new, fragment):
    one(problems_of(edit(old, new)), fragment)


def test_disturbance_may_use_t_and_state():
    text = edit("disturbance: {theta: x1 + 3*sin(x3)}", "disturbance: {x: sin(t)*dx + m*x4}")
    model = load_model_text(text)
    t, dx, m, x4 = R("t", "dx", "m", "x4")
    assert model.simulation.disturbance["x"] == sympy.sin(t) * dx + m * x4


def test_invalid_yaml():
    path = str(MODELS / "invalid.yaml")
    with pytest.raises(ModelError) as info:
        load_model(path)
    [p] = info.value.problems
    assert p.file == path and p.message.startswith("invalid YAML")
    assert p.line == 3


@pytest.mark.parametrize("text, fragment", [
    ("", "empty"),
    ("- 1\n- 2\n", "expected a mapping"),
    ("just a string", "expected a mapping"),
    ("a: 1\n---\nb: 2\n", "invalid YAML"),
    ("a: \x07\n", "invalid YAML"),
    ("a: [" * 5000, "nested too deeply"),
    ("[" * 5000 + "]" * 5000, "nested too deeply"),
    ("a: !!python/object:os.system {}\n", "unsupported YAML value"),
    ("a: !foo bar\n", "unsupported YAML value"),
    ("1: a\n", "keys must be strings"),
    ("yes: a\n", "keys must be strings"),
    ("<<: {name: x}\n", "merge keys"),
])
def test_bad_yaml_documents(text, fragment):
    problems = problems_of(text)
    assert any(fragment in p.message for p in problems), [str(p) for p in problems]


def test_aliases_refused_and_no_bomb():
    start = time.perf_counter()
    with pytest.raises(ModelError) as info:
        load_model(MODELS / "alias_bomb.yaml")
    assert time.perf_counter() - start < 2.0
    messages = [p.message for p in info.value.problems]
    assert any("aliases" in m for m in messages)
    assert any("anchors" in m for m in messages)


def test_alias_in_model_refused():
    text = edit("parameters: {m: 0.23, M: 2.5,", "parameters: {m: &mass 0.23, M: *mass,")
    problems = problems_of(text)
    p = one(problems, "aliases")
    assert (p.line, p.column) == (line_of(text, "parameters"), text.splitlines()[5].index("*mass") + 1)


def test_unreadable_and_non_utf8_and_large_files(tmp_path):
    missing = tmp_path / "missing.yaml"
    with pytest.raises(ModelError) as info:
        load_model(missing)
    [p] = info.value.problems
    assert p.file == str(missing) and "cannot read" in p.message

    latin = tmp_path / "latin.yaml"
    latin.write_bytes(b"name: x\ndescription: caf\xe9\n")
    with pytest.raises(ModelError) as info:
        load_model(latin)
    [p] = info.value.problems
    assert "UTF-8" in p.message and (p.line, p.column) == (2, 17)

    large = tmp_path / "large.yaml"
    large.write_bytes(b"# " + b"x" * (1 << 20) + b"\n")
    with pytest.raises(ModelError) as info:
        load_model(large)
    [p] = info.value.problems
    assert "larger than" in p.message


def test_several_problems_reported_together():
    text = edit("dynamics:", "dynamcs:")
    text = edit("limit: 100", "limit: -1", text)
    text = edit("theta: [-1.2, 1.2]", "theta: [1.2, -1.2]", text)
    text = edit("kappa1: 5.65", "kappa1: 0", text)
    text = edit("  duration: 10", "  duration: 10\n  duration: 11", text)
    problems = problems_of(text)
    messages = " | ".join(p.message for p in problems)
    for fragment in ("unknown key 'dynamcs'", "missing required key 'dynamics'", "must be positive, got -1",
                     "below", "must be positive, got 0", "duplicate key 'duration'"):
        assert fragment in messages, messages
    assert len(problems) == 6
    assert problems == sorted(problems, key=lambda p: (p.line, p.column))


def test_model_error_exit_status_and_text():
    with pytest.raises(ModelError) as info:
        load_model_text(edit("dynamics:", "dynamcs:"), "cart.yaml")
    assert info.value.exit_status == 2
    assert "cart.yaml:9:1: dynamcs: unknown key 'dynamcs' (did you mean 'dynamics'?)" in str(info.value)


# --- one reader per section: what each reports, where, and in which order ------------

def test_every_section_reports_its_own_problem_at_its_place():
    # One mistake (or two) in every section; the whole list, in order, is the loader's contract.
    path = MODELS / "every_section_wrong.yaml"
    with pytest.raises(ModelError) as info:
        load_model(path)
    shown = [str(p).removeprefix(f"{path}:") for p in info.value.problems]
    assert shown == [
        "1:7: name: '9lives' is not a valid model name (letters, digits and '_', starting with a letter;"
        " it becomes a C prefix)",
        "2:14: description: expected a string, got a list",
        "5:20: coordinates.actuated.name: name 'x' is declared twice in coordinates",
        "5:33: coordinates.actuated.velocity: name 'sigma' is reserved",
        "6:26: parameters.M: unknown name 'abc' (did you mean 'abs'?)",
        "8:6: definitions.A: 'B' is used before it is defined (definitions are evaluated in order)",
        "11:3: dynamics: missing required key 'M22'",
        "11:8: dynamics.M11: the transformed input 'U' must not appear in the dynamics",
        "13:8: dynamics.M21: unknown name 'foo'",
        "17:6: input.u: the physical input 'u' must not appear in its own expression",
        "18:10: input.limit: must be positive, got -3",
        "19:10: domain.theta: 'theta' is not a coordinate or velocity",
        "19:34: domain.dx: the low bound must be below the high bound, got [2, 1]",
        "21:3: design: missing required key 'boundary_layer' (needed with switching sat)",
        "21:9: design.case: expected 'I' or 'II', got the string 'III'",
        "22:33: design.gains.kappa3: must be positive, got 0",
        "24:13: reference.y: 'y' is not a coordinate",
        "26:21: simulation.initial.q: 'q' is not a coordinate or velocity",
        "28:22: simulation.controller_period: the controller period (2) is longer than the duration (1)",
        "29:20: simulation.disturbance.x: unknown name 'bar'",
    ]


def test_problems_at_one_place_keep_the_order_they_were_found():
    # Both are reported at the `design` node: the gains' reader's (case I has no proposal), then the
    # switching reader's, which runs after it.
    text = edit("  gains: {kappa1: 5.65, kappa2: 2.65, kappa3: 4.35, kappa4: 2.09, kappa5: 0.003,\n"
                "          eta1: 0.05, eta2: 0.05, eta3: 0.05, eta4: 5.0}\n", "")
    text = edit("switching: sign", "switching: tanh", text)
    text = edit("case: II", "case: I", text)
    design = line_of(text, "design:")
    at_design = [(p.line, p.column, p.message) for p in problems_of(text) if p.where.startswith("design")]
    assert [(line, column) for line, column, _ in at_design] == [(design + 1, 3)] * 2
    assert at_design[0][2].startswith("case I needs its gains")
    assert at_design[1][2] == "missing required key 'boundary_layer' (needed with switching tanh)"


def test_a_forward_use_in_definitions_is_named_as_such_and_later_ones_still_load():
    text = edit("  Xi: 4/3*(M + m) - m*cos(theta)**2",
                "  A: Xi*2\n  Xi: 4/3*(M + m) - m*cos(theta)**2\n  C: A + Xi")
    p = one(problems_of(text), "used before it is defined")
    assert (p.where, p.line) == ("definitions.A", line_of(text, "A: Xi*2"))
    assert p.message == "'Xi' is used before it is defined (definitions are evaluated in order)"
    # C, after both, parses: the only problem is the forward use
    assert len(problems_of(text)) == 1


def test_module_lists_its_public_names():
    import ibismc_sym.model.loading as module
    assert set(module.__all__) == {"Coordinate", "GAIN_NAMES", "MAX_FILE_SIZE", "Model", "RESERVED_NAMES",
                                   "Simulation", "load_model", "load_model_text", "model_text"}
    for name in module.__all__:
        assert hasattr(module, name), name


# --- expressions that are not real on the domain ------------------------------------------

M21 = "M21: (M + m)*g*sin(theta)/(l*Xi)"


def column_of(text: str, fragment: str) -> tuple[int, int]:
    """1-based line and column of the first occurrence of fragment."""
    number = line_of(text, fragment)
    return number, text.splitlines()[number - 1].index(fragment) + 1


@pytest.mark.parametrize("old, new, call, where, message", [
    (M21, M21 + "*sqrt(theta)", "sqrt(theta)", "dynamics.M21",
     "sqrt(theta) is not real for theta < 0, inside the domain theta in [-1.2, 1.2]"),
    ("M11: -m*g*cos(theta)*sin(theta)/Xi", "M11: -m*g*cos(theta)*sin(theta)/Xi + 0.1*log(theta + 1)",
     "log(theta + 1)", "dynamics.M11",
     "log(theta + 1) is not real where theta + 1 <= 0: for theta <= -1, inside the domain theta in [-1.2, 1.2]"),
    (M21, M21 + "*acos(2*theta)", "acos(2*theta)", "dynamics.M21",
     "acos(2*theta) is not real where |2*theta| > 1: for theta < -0.5 or theta > 0.5, "
     "inside the domain theta in [-1.2, 1.2]"),
    (M21, M21 + "*(1 + theta**(1/3))", "theta**(1/3)", "dynamics.M21",
     "theta**(1/3) is not real for theta < 0, inside the domain theta in [-1.2, 1.2]; a power with an "
     "exponent that is not an integer is real only for a base >= 0"),
    (M21, M21 + "*(1 + theta**0.5)", "theta**0.5", "dynamics.M21",
     "theta**0.5 is not real for theta < 0, inside the domain theta in [-1.2, 1.2]; a power with an "
     "exponent that is not an integer is real only for a base >= 0"),
    (M21, M21 + "*atanh(theta)", "atanh(theta)", "dynamics.M21",
     "atanh(theta) is not real for theta <= -1 or theta >= 1, inside the domain theta in [-1.2, 1.2]"),
    (M21, M21 + "*acosh(2 + theta)", "acosh(2 + theta)", "dynamics.M21",
     "acosh(2 + theta) is not real where 2 + theta < 1: for theta < -1, inside the domain theta in [-1.2, 1.2]"),
    (M21, M21 + "*asin(dx)", "asin(dx)", "dynamics.M21",
     "asin(dx) is not real for dx < -1 or dx > 1 (dx is not bounded by the domain)"),
    (M21, M21 + "*sqrt(m - 1)", "sqrt(m - 1)", "dynamics.M21",
     "sqrt(m - 1) is not real: its argument m - 1 is -0.77 with the parameters' values (sqrt needs an argument >= 0)"),
    ("Xi: 4/3*(M + m) - m*cos(theta)**2", "Xi: 4/3*(M + m) - m*cos(theta)**2*sqrt(1 + theta)", "sqrt(1 + theta)",
     "definitions.Xi", "sqrt(1 + theta) is not real where 1 + theta < 0: for theta < -1, inside the domain theta in "
     "[-1.2, 1.2]"),
    ("u: U - m*l*dtheta**2*sin(theta)", "u: U - m*l*sqrt(dtheta)*sin(theta)", "sqrt(dtheta)", "input.u",
     "sqrt(dtheta) is not real for dtheta < 0 (dtheta is not bounded by the domain)"),
    ("reference: {x: 0}", "reference: {x: 0.1*sqrt(t - 2)}", "sqrt(t - 2)", "reference.x",
     "sqrt(t - 2) is not real where t - 2 < 0: for t < 2, inside the run t in [0, 10]"),
    ("disturbance: {theta: x1 + 3*sin(x3)}", "disturbance: {theta: x1 + 3*sin(x3) + log(x3)}", "log(x3)",
     "simulation.disturbance.theta", "log(x3) is not real for x3 <= 0, inside the domain x3 in [-1.2, 1.2]"),
])
def test_an_expression_not_real_on_the_domain_is_refused_at_the_call(old, new, call, where, message):
    text = edit(old, new)
    start = time.perf_counter()
    problems = problems_of(text, "cart.yaml")
    assert time.perf_counter() - start < 10.0  # at load, not after the symbolic stages' budget
    assert [(p.where, p.message) for p in problems] == [(where, message)]
    assert (problems[0].line, problems[0].column) == column_of(text, call)
    assert str(problems[0]) == f"cart.yaml:{problems[0].line}:{problems[0].column}: {where}: {message}"


def test_a_quoted_expression_not_real_is_located_at_its_value():
    text = edit(M21, f"M21: '{M21[5:]}*sqrt(theta)'")
    p = one(problems_of(text), "sqrt(theta) is not real")
    assert (p.line, p.column) == column_of(text, f"'{M21[5:]}")


@pytest.mark.parametrize("old, new", [
    (M21, M21 + "*sqrt(M/m)"),  # parameters only, and positive
    (M21, M21 + "*sqrt(dx**2 + 1)"),  # positive for every real dx
    (M21, M21 + "*sqrt(1 - sin(theta)**2)"),  # >= 0, < 0 only by float rounding
    (M21, M21 + "*sqrt(theta + 1.2)*log(1.3 - theta)"),  # in range up to the domain's edge
    (M21, M21 + "*(M + theta)**0.5*exp(theta)**(1/3)"),  # bases positive on the domain
    (M21, M21 + "*acos(theta/2)*atanh(sin(theta)/1.01)"),  # arguments inside (-1, 1)
    (M21, M21 + "*theta**(m/m*2)"),  # an integer exponent once the parameters are substituted
    ("Xi: 4/3*(M + m) - m*cos(theta)**2", "Xi: 4/3*(M + m) - m*cos(theta)**2\n  unused: sqrt(theta)"),
    ("domain: {theta: [-1.2, 1.2]}", "domain: {theta: [0.1, 1.2]}\n# theta >= 0 here"),
])
def test_an_expression_real_on_the_domain_loads(old, new):
    text = edit(old, new)
    if "[0.1, 1.2]" in new:
        text = edit(M21, M21 + "*sqrt(theta)", text)
    assert isinstance(load_model_text(text), Model)


def test_an_unbounded_actuated_coordinate_ranges_over_the_interval_searched():
    text = edit("domain: {theta: [-1.2, 1.2]}", "domain: {x: [-1, 1]}")
    p = one(problems_of(edit(M21, M21 + "*sqrt(theta)", text)), "sqrt(theta)")
    assert p.message == ("sqrt(theta) is not real for theta < 0, inside theta in [-6.28319, 6.28319], "
                         "where the interval of the actuated coordinate is searched (the domain does not bound it)")


def test_sympys_own_imaginary_values_are_refused():
    p = one(problems_of(edit(M21, M21 + "*sqrt(-theta**2 - 1)")), "not real")
    assert p.where == "dynamics.M21" and "for every theta" in p.message


def test_a_reference_not_real_is_said_once():
    problems = problems_of(edit("reference: {x: 0}", "reference: {x: log(t)}"))
    assert [p.message for p in problems] == ["log(t) is not real for t = 0, inside the run t in [0, 10]"]


def test_the_interval_searched_is_the_regular_forms():
    from ibismc_sym.model.realness import ACTUATED_SEARCH_BOUND
    from ibismc_sym.synthesis.regular_form import SEARCH_BOUND
    assert ACTUATED_SEARCH_BOUND == SEARCH_BOUND
