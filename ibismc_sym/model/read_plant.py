"""The plant's part of a model file, read step by step: its name, coordinates, parameters,
definitions, inputs, and its dynamics written as M11..M22 (`dynamics`) or derived from its
energies (`mechanics`).

`STEPS` run in this order (names must be declared before the expressions that use them), each
adding its problems to the `Reading` and its results to the `Draft`.
"""

from __future__ import annotations

from typing import Callable, Sequence

import sympy

from ibismc_sym.core.errors import Problem
from ibismc_sym.model.draft import Declared, Draft, Reading, valid
from ibismc_sym.model.mechanics import Lagrangian, MechanicsProblem, derive
from ibismc_sym.model.schema import BadKey
from ibismc_sym.model.tree import Problems

__all__ = ["DYNAMICS_KEYS", "STEPS"]


DYNAMICS_KEYS = ("M11", "M12", "M21", "M22")


def _read_name(rd: Reading, draft: Draft) -> None:
    """`name` (a model name, the C prefix) and the optional `description`."""
    draft.name = rd.doc.name if valid(rd.doc.name) else None
    draft.description = rd.doc.description if valid(rd.doc.description) else ""


def _read_coordinates(rd: Reading, draft: Draft) -> None:
    """`coordinates`: the unactuated (p1) and actuated (p2) name and velocity, declared."""
    section = rd.doc.coordinates
    for role in ("unactuated", "actuated"):
        entry = getattr(section, role) if valid(section) else None
        got: list[str | None] = [None, None]
        for index, key in enumerate(("name", "velocity")):
            if valid(entry) and entry is not None and valid(getattr(entry, key)):
                got[index] = getattr(entry, key)
                where = f"coordinates.{role}.{key}"
                draft.declared.append(Declared(got[index], "coordinates", rd.node("coordinates", role, key), where))  # type: ignore[arg-type]  # noqa: E501  # set just above
        draft.coordinates[role] = (got[0], got[1])


def _read_parameters(rd: Reading, draft: Draft) -> None:
    """`parameters`: name -> number, in file order; the valid names declared."""
    section = rd.doc.parameters
    for key, value in (section.items() if valid(section) else ()):
        if isinstance(key, BadKey):
            continue
        draft.declared.append(Declared(key, "parameters", rd.node("parameters", key, "[key]"), f"parameters.{key}"))
        draft.parameters[key] = value if valid(value) else None


def _declare_definitions(rd: Reading, draft: Draft) -> None:
    """The names of the optional `definitions` (every one is parsed later, a badly named one too)."""
    section = rd.doc.definitions
    for key in (section if valid(section) else ()):
        name = key.text if isinstance(key, BadKey) else key
        if not isinstance(key, BadKey):
            draft.declared.append(Declared(name, "definitions", rd.node("definitions", name, "[key]"),
                                           f"definitions.{name}"))
        draft.definition_nodes[name] = rd.node("definitions", name)


def _declare_inputs(rd: Reading, draft: Draft) -> None:
    """The transformed (U) and physical (u) input names of `input`, declared."""
    section = rd.doc.input
    for key in ("transformed", "physical"):
        if valid(section) and valid(getattr(section, key)):
            draft.inputs[key] = getattr(section, key)
            draft.declared.append(Declared(draft.inputs[key], "input", rd.node("input", key), f"input.{key}"))  # type: ignore[arg-type]  # noqa: E501  # set just above


def _check_unique_names(rd: Reading, draft: Draft) -> None:
    """Report every name declared twice, at its second declaration."""
    seen: dict[str, str] = {}
    for item in draft.declared:
        first = seen.get(item.name)
        if first is None:
            seen[item.name] = item.category
        elif first == item.category:
            rd.add(item.node, item.where, f"name '{item.name}' is declared twice in {item.category}")
        else:
            rd.add(item.node, item.where, f"name '{item.name}' is declared twice: {first} and {item.category}")


def _check_generated_names(rd: Reading, draft: Draft) -> None:
    """Refuse a declared name that starts like the generated identifiers (`<name>_*`, `<NAME>_*`)."""
    if not draft.name:
        return
    prefix = draft.name.lower() + "_"
    for d in draft.declared:
        if d.name.lower().startswith(prefix):
            rd.add(d.node, d.where, f"name '{d.name}' starts like the generated C identifiers "
                   f"({draft.name}_*, {draft.name.upper()}_*); rename it")


def _make_symbols(rd: Reading, draft: Draft) -> None:
    """One real Symbol per declared name (definitions are expanded, not symbols) and t."""
    for item in draft.declared:
        if item.category != "definitions" and item.name not in draft.symbols:
            draft.symbols[item.name] = sympy.Symbol(item.name, real=True)
    draft.symbols["t"] = sympy.Symbol("t", real=True)


def _read_definitions(rd: Reading, draft: Draft) -> None:
    """Parse the definitions in order, each expanded in terms of the earlier ones.

    A later definition used early is reported as such rather than as an unknown name.
    """
    base = draft.named(draft.state_names + draft.parameter_names)
    expanded: dict[str, sympy.Expr] = {}
    order = list(draft.definition_nodes)
    for index, (key, node) in enumerate(draft.definition_nodes.items()):
        before = len(rd.problems.items)
        value = rd.expression(node, f"definitions.{key}", {**base, **expanded})
        _reword_forward_uses(rd.problems, before, order[index:])
        if value is None:
            value = sympy.Symbol(key, real=True)  # placeholder; problems are reported anyway
        else:
            draft.definitions[key] = value
        expanded[key] = value
    draft.with_definitions = {**base, **expanded}


def _reword_forward_uses(problems: Problems, since: int, later: Sequence[str]) -> None:
    """Say 'used before it is defined' for the unknown names, since problem `since`, that are
    this or a later definition."""
    for name in later:
        for position, problem in enumerate(problems.items[since:], start=since):
            if problem.message.startswith(f"unknown name '{name}'"):
                problems.items[position] = Problem(
                    problem.file, problem.line, problem.column, problem.where,
                    f"'{name}' is used before it is defined (definitions are evaluated in order)")


def _inputs_as_names(draft: Draft) -> dict[str, sympy.Expr]:
    # the inputs are known names in the plant's expressions so that using one says so, not "unknown name"
    U_name, u_name = draft.inputs["transformed"], draft.inputs["physical"]
    return {**draft.with_definitions, **draft.named([n for n in (U_name, u_name) if n is not None])}


def _read_dynamics(rd: Reading, draft: Draft) -> None:
    """`dynamics`: M11, M12, M21, M22 (paper eq. 2), free of the inputs; or `mechanics` instead (one of the two)."""
    names = _inputs_as_names(draft)
    section = rd.doc.dynamics
    given = {key for key in ("dynamics", "mechanics") if key in rd.doc.model_fields_set}
    if not given:
        rd.add(rd.root, "", "missing required key 'dynamics' (or 'mechanics', the energies it is derived from)")
        return
    if given == {"dynamics", "mechanics"}:
        rd.add(rd.node("mechanics", "[key]"), "mechanics", "give either 'dynamics' or 'mechanics', not both")
        return
    if "dynamics" not in given:
        return
    for key in DYNAMICS_KEYS:
        draft.dynamics[key] = None
        if not valid(section):
            continue
        where = f"dynamics.{key}"
        value = rd.expression(rd.node("dynamics", key), where, dict(names)) if valid(getattr(section, key)) else None
        if value is not None:
            for role in ("transformed", "physical"):
                input_name = draft.inputs[role]
                if input_name is not None and draft.symbols[input_name] in value.free_symbols:
                    rd.add(rd.node("dynamics", key), where, f"the {role} input '{input_name}' must not appear "
                           "in the dynamics")
                    value = None
                    break
        draft.dynamics[key] = value


def _read_input(rd: Reading, draft: Draft) -> None:
    """`input.u` (u as an expression of U and the state: it must use U, not u) and `input.limit`."""
    section = rd.doc.input
    if not valid(section):
        return
    U_name, u_name = draft.inputs["transformed"], draft.inputs["physical"]
    draft.limit = section.limit if valid(section.limit) else None
    given = "u" in section.model_fields_set
    if "mechanics" in rd.doc.model_fields_set:
        if given:
            rd.add(rd.node("input", "u", "[key]"), "input.u", "input.u is derived from the 'mechanics' section; "
                   "remove it (the input's generalized force goes in mechanics.input)")
        return
    if not given:
        rd.add(rd.node("input"), "input", "missing required key 'u'")
        return
    value = rd.expression(rd.node("input", "u"), "input.u", _inputs_as_names(draft)) if valid(section.u) else None
    if value is not None and u_name is not None and draft.symbols[u_name] in value.free_symbols:
        rd.add(rd.node("input", "u"), "input.u", f"the physical input '{u_name}' must not appear in its own expression")
        value = None
    elif value is not None and U_name is not None and draft.symbols[U_name] not in value.free_symbols:
        rd.add(rd.node("input", "u"), "input.u", f"the physical input must depend on the transformed input '{U_name}'")
        value = None
    draft.u_expr = value


def _mechanics_expression(rd: Reading, draft: Draft, loc: tuple[str, ...], names: dict[str, sympy.Expr],
                          banned: Sequence[str | None]) -> sympy.Expr | None:
    """One expression of `mechanics`, in `names`; the inputs named in `banned` refused."""
    where = ".".join(loc)
    value = rd.expression(rd.node(*loc), where, names)
    for name in banned:
        if value is not None and name is not None and draft.symbols[name] in value.free_symbols:
            rd.add(rd.node(*loc), where, f"the input '{name}' must not appear here "
                   + ("(its generalized force goes in mechanics.input)" if loc[1] != "input"
                      else f"(the physical input '{draft.inputs['physical']}' does)"))
            return None
    return value


def _read_mechanics(rd: Reading, draft: Draft) -> None:
    """The `mechanics` section: T, V, R, the forces and the input's forces parsed, M11..M22 and
    input.u derived by the Euler-Lagrange equations (`ibismc_sym.model.mechanics`)."""
    section = rd.doc.mechanics
    if "mechanics" not in rd.doc.model_fields_set or "dynamics" in rd.doc.model_fields_set or not valid(section):
        return
    names = _inputs_as_names(draft)
    U_name, u_name = draft.inputs["transformed"], draft.inputs["physical"]
    ok = True
    parsed: dict[str, sympy.Expr] = {}
    for key in ("kinetic", "potential", "dissipation"):
        if key != "kinetic" and key not in section.model_fields_set:
            parsed[key] = sympy.Integer(0)
            continue
        value = _mechanics_expression(rd, draft, ("mechanics", key), names, (U_name, u_name)) \
            if valid(getattr(section, key)) else None
        ok &= value is not None
        parsed[key] = value
    coordinates = draft.coordinate_names
    per_coordinate: dict[str, dict[str, sympy.Expr]] = {}
    for key, banned in (("forces", (U_name, u_name)), ("input", (U_name,))):
        per_coordinate[key] = {}
        ok &= valid(getattr(section, key))  # a section's own problem is reported already
        entries = rd.named_entries(getattr(section, key), ("mechanics", key), coordinates, "coordinate")
        for name, text in entries.items():
            value = _mechanics_expression(rd, draft, ("mechanics", key, name), names, banned) if valid(text) else None
            ok &= value is not None
            per_coordinate[key][name] = value
    if not ok or len(coordinates) != 2 or None in (U_name, u_name) or None in draft.parameters.values() \
            or None in draft.state_names or len(draft.state_names) != 4:
        return
    (p1, v1), (p2, v2) = draft.coordinates["unactuated"], draft.coordinates["actuated"]
    assert p1 and v1 and p2 and v2 and U_name and u_name  # every name is valid: checked above
    lagrangian = Lagrangian(parsed["kinetic"], parsed["potential"], parsed["dissipation"],
                            per_coordinate["forces"], per_coordinate["input"])
    sym = draft.symbols
    values = {sym[n]: v for n, v in draft.parameters.items() if n in sym and v is not None}
    try:
        derived = derive((sym[p1], sym[p2]), (sym[v1], sym[v2]), lagrangian, sym[u_name], sym[U_name], values)
    except MechanicsProblem as problem:
        node = rd.node("mechanics", problem.key)
        if problem.method:
            draft.method_problems.append((node, f"mechanics.{problem.key}", problem.message))
        else:
            rd.add(node, f"mechanics.{problem.key}", problem.message)
        return
    draft.mechanics = derived
    draft.dynamics = dict(zip(DYNAMICS_KEYS, derived.M))
    draft.u_expr = derived.physical_input


# In the order they must run.
STEPS: tuple[Callable[[Reading, Draft], None], ...] = (
    _read_name, _read_coordinates, _read_parameters, _declare_definitions, _declare_inputs, _check_unique_names,
    _check_generated_names, _make_symbols, _read_definitions, _read_dynamics, _read_input, _read_mechanics,
)
