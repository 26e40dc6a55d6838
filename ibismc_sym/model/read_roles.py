"""The loader's step that puts the coordinates in the regular form's roles (`ibismc_sym.model.roles`).

Where the file lists its coordinates by name, the order it lists them in is tried first: the
cheap check of `ibismc_sym.model.roles.order_problem` (the ratio of the input's gains a function of
p2 alone) and, where the file gives a reference, that case II regulates p1 and case I p2.  Only
where that order fails is the other one checked; where both fail, the file is outside the method's
class (exit status 3) and each order's reason is told at its place.  A caller that asks for an
order (the synthesis, trying the second one after the first's assumptions failed) gets that order
checked alone.  Where the file names the roles (the form before 0.3) they are kept, with a note.
"""

from __future__ import annotations

from typing import Callable

from ibismc_sym.model.draft import Draft, Reading, named_reference, valid
from ibismc_sym.model.read_plant import derive_mechanics, place_equations
from ibismc_sym.model.roles import OLD_FORM_NOTE, Roles, order_problem, order_reason, reference_problem
from ibismc_sym.model.tree import Node

__all__ = ["STEPS"]


def _reference(rd: Reading) -> tuple[str | None, str | None]:
    """The design's case and the coordinate the reference names (None where not given or invalid: a
    file without a case takes its case from the order found, `read_options`)."""
    design = rd.doc.design
    case = design.case if valid(design) and valid(design.case) and "case" in design.model_fields_set else None
    return case, named_reference(rd)


def _check(rd: Reading, draft: Draft, order: tuple[str, str]) -> tuple[tuple[Node, str, str] | None, str]:
    """Why an order (p1, p2) does not hold, at its place in the file (None where it holds), and why it
    holds where it does."""
    p1, p2 = order
    gain1, gain2 = draft.equations[p1][1], draft.equations[p2][1]
    assert gain1 is not None and gain2 is not None  # checked by the caller
    state = [draft.symbols[n] for n in draft.state_names]
    problem, ratio = order_problem(p1, p2, gain1, gain2, state, draft.symbols[p2])
    said = f"with {p1} in the p1 role and {p2} in the p2 role: "
    if problem is not None or ratio is None:
        node, where = ((rd.node("mechanics", "kinetic"), "mechanics.kinetic") if draft.lagrangian is not None
                       else (rd.node("dynamics", p2, "gain"), f"dynamics.{p2}.gain"))
        return (node, where, said + str(problem)), ""
    case, reference = _reference(rd)
    problem = reference_problem(p1, p2, case, reference)
    if problem is not None and reference is not None:
        return (rd.node("reference", reference, "[key]"), f"reference.{reference}", said + problem), ""
    return None, order_reason(p1, p2, ratio)


def _swap(rd: Reading, draft: Draft) -> None:
    draft.coordinates = {"unactuated": draft.coordinates["actuated"], "actuated": draft.coordinates["unactuated"]}
    if draft.lagrangian is not None:
        derive_mechanics(rd, draft)  # derived again in the new order, as a file naming these roles gets it
    else:
        place_equations(rd, draft)


def _choose_roles(rd: Reading, draft: Draft) -> None:
    """The roles: the file's where it names them; else the first order that holds, the file's first."""
    (p1, v1), (p2, v2) = draft.coordinates["unactuated"], draft.coordinates["actuated"]
    if p1 is None or p2 is None:
        return
    if draft.roles_by_file:
        draft.roles = Roles(p1, p2, by_file=True, note=OLD_FORM_NOTE.format(p1=p1, v1=v1, p2=p2, v2=v2))
        return
    if len(draft.equations) != 2 or any(None in pair for pair in draft.equations.values()):
        return  # a problem of the plant is reported already
    orders = [(p1, p2)] if draft.order is not None else [(p1, p2), (p2, p1)]
    rejected: list[tuple[Node, str, str]] = []
    for order in orders:
        problem, reason = _check(rd, draft, order)
        if problem is None:
            break
        rejected.append(problem)
    else:
        draft.method_problems.extend(rejected)
        return
    if order != (p1, p2):
        _swap(rd, draft)
    draft.roles = Roles(order[0], order[1], by_file=False, reason=reason,
                        rejected=tuple(message for _, _, message in rejected))


STEPS: tuple[Callable[[Reading, Draft], None], ...] = (_choose_roles,)
