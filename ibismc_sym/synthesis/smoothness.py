"""Refuse non-smooth plant expressions: sign() and abs() of the state.

Coulomb friction Fc*sign(v) is the usual way such terms get into a model.  The
design differentiates the dynamics twice (x4*, then sigma'), so a jump or a
kink in M11..M22 or in the input map makes the law undefined where the
argument vanishes.  The check runs on the loaded model (at the start of the
regular-form stage) and reports each offending call at its place in the
model file, with the smooth form to write instead (docs/friction.md).
"""

from __future__ import annotations

from typing import Iterator

import sympy

from ibismc_sym.core.errors import ModelError, Problem
from ibismc_sym.model.expressions import ExpressionError, nonsmooth_calls, nonsmooth_message, parse_expression
from ibismc_sym.model.tree import Node, read_model_file
from ibismc_sym.model.types import Model
from ibismc_sym.model.yaml_reader import scalar_nodes

__all__ = ["nonsmooth_problems", "check_smooth"]

NONSMOOTH = {"sign": sympy.sign, "abs": sympy.Abs}
DYNAMICS_KEYS = ("M11", "M12", "M21", "M22")


def _state_dependent(model: Model, expr: sympy.Expr) -> bool:
    return bool(sympy.sympify(expr).free_symbols & set(model.state_symbols))


def _offenders(model: Model, expr: sympy.Expr) -> list[sympy.Expr]:
    """sign(a) and Abs(a) in expr whose argument depends on the state."""
    atoms = sympy.sympify(expr).atoms(sympy.sign, sympy.Abs)
    return sorted((a for a in atoms if _state_dependent(model, a.args[0])), key=sympy.default_sort_key)


def _keyed_expressions(model: Model) -> Iterator[tuple[str, sympy.Expr]]:
    """(dotted key, expression) of every plant expression; a definition's calls are reported at
    the definition, not again at each dynamics entry that uses it."""
    from_definitions = set()
    for key, expr in model.definitions.items():
        from_definitions.update(_offenders(model, expr))
        yield f"definitions.{key}", expr
    if model.mechanics is not None:  # M11..M22 and input.u are derived: the calls are where T, V, R, Q are
        lagrangian = model.mechanics.lagrangian
        keyed = [("mechanics.kinetic", lagrangian.kinetic), ("mechanics.potential", lagrangian.potential),
                 ("mechanics.dissipation", lagrangian.dissipation),
                 *((f"mechanics.forces.{c}", f) for c, f in lagrangian.forces.items()),
                 *((f"mechanics.input.{c}", f) for c, f in lagrangian.input_force.items())]
        for where, expr in keyed:
            yield where, sympy.Add(*[a for a in _offenders(model, expr) if a not in from_definitions])
        return
    for key in DYNAMICS_KEYS:  # at the file's own key: M11, or the drift of the coordinate in the p1 role
        origin = model.origins.get(f"dynamics.{key}")
        yield origin.where if origin else f"dynamics.{key}", sympy.Add(
            *[a for a in _offenders(model, getattr(model, key)) if a not in from_definitions])
    yield "input.u", sympy.Add(*[a for a in _offenders(model, model.physical_input_expr)
                                 if a not in from_definitions])


def _scalar_nodes(path: str) -> dict[str, Node]:
    """dotted key -> scalar value node of the model file, where the file can be read again."""
    try:
        text, _ = read_model_file(path)
    except ModelError:
        return {}
    return scalar_nodes(text)


def _argument_is_state(model: Model, argument: str) -> bool:
    names = dict(model.symbols)
    names.update(model.definitions)
    try:
        return _state_dependent(model, parse_expression(argument, names))
    except ExpressionError:
        return True


def _input_map(where: str) -> bool:
    """Whether the key is the physical input's map (input.u, or the input's force it is derived from)."""
    return where == "input.u" or where.startswith("mechanics.input.")


def nonsmooth_problems(model: Model) -> list[Problem]:
    """One Problem per call of sign() or abs() of the state in the plant's expressions.

    Parameters
    ----------
    model : the loaded model; its file is read again for the line and column of each call.

    Returns
    -------
    list of Problem
        Located at the call where the file can be read and the call is written as such,
        else at the key's value (e.g. sqrt(dx**2), which sympy turns into Abs(dx)).
    """
    nodes = _scalar_nodes(model.path)
    problems = []
    for where, expr in _keyed_expressions(model):
        offenders = _offenders(model, expr)
        if not offenders:
            continue
        node = nodes.get(where)
        text = node.value if node is not None and isinstance(node.value, str) else None
        calls = [c for c in nonsmooth_calls(text) if _argument_is_state(model, c[2])] if text else []
        line, column = (node.line, node.column) if node else (1, 1)
        plain = node is not None and node.plain
        if calls:
            for name, offset, argument in calls:
                problems.append(Problem(model.path, line, column + (offset if plain else 0), where,
                                        nonsmooth_message(name, argument, _input_map(where))))
            continue
        for atom in offenders:
            name = "sign" if isinstance(atom, sympy.sign) else "abs"
            problems.append(Problem(model.path, line, column, where,
                                    f"the expression contains {name}({atom.args[0]}): "
                                    + nonsmooth_message(name, str(atom.args[0]), _input_map(where))))
    return problems


def check_smooth(model: Model) -> None:
    """Raise ModelError (every problem, located) where a plant expression is not smooth.

    Parameters
    ----------
    model : Model

    Raises
    ------
    ModelError
        sign() or abs() of the state in the dynamics, the definitions or input.u.
    """
    problems = nonsmooth_problems(model)
    if problems:
        raise ModelError(problems)
