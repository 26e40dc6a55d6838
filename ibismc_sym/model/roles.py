"""Which coordinate takes which role in the regular form, and why, in the file's own names.

The file lists the coordinates by physics and says where the input acts: each coordinate's
acceleration as a drift and an input gain (``dynamics``), or the input's generalized force
(``mechanics``, whose derivation gives the same two).  The regular form (docs/method.md, section 2)
needs one coordinate, p2, such that the ratio of the input's gains, gain(p1)/gain(p2), depends on
p2 alone (and the parameters): then r = p1 - G(p2) with G' = gain(p1)/gain(p2) is free of the
input.  `order_problem` is that check for one order, cheap (a cancellation, a simplification
only where the cancellation leaves a doubt); the loader tries the file's order first and the
other one only where the first fails it (`ibismc_sym.model.read_plant`), and the synthesis tries
the other order only where the first one's assumptions fail (`ibismc_sym.synthesis.stages`).

Files written before 0.3 name the roles themselves (``coordinates.unactuated`` is p1,
``coordinates.actuated`` p2): they are read as they are, with a note (`OLD_FORM_NOTE`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import sympy

__all__ = ["OLD_FORM_NOTE", "Roles", "order_problem", "order_reason", "reference_problem", "statement"]

OLD_FORM_NOTE = ("coordinates.unactuated and coordinates.actuated name the regular form's roles (p1, p2); "
                 "the file may list its coordinates instead, `coordinates: {{{p1}: {v1}, {p2}: {v2}}}`, with "
                 "each coordinate's `dynamics: {{<name>: {{drift: ..., gain: ...}}}}` (or `mechanics`), and the "
                 "tool finds the roles (docs/model-file.md)")


@dataclass(frozen=True)
class Roles:
    """The coordinates in the regular form's roles, and why.

    Parameters
    ----------
    p1, p2 : str
        The coordinates (as the file names them) in the roles p1 (r = p1 - G(p2)) and p2.
    by_file : bool
        True where the file names the roles (``coordinates.unactuated``, ``.actuated``).
    reason : str
        Why this order holds: the ratio of the input's gains, in the file's names.
    rejected : tuple of str
        Why the other order was not kept, where it was looked at (its check's or its synthesis's
        reasons); empty where this order held at once and the other was not tried.
    note : str
        The old form's note (empty for the coordinates listed by name).
    """

    p1: str
    p2: str
    by_file: bool
    reason: str = ""
    rejected: tuple[str, ...] = ()
    note: str = ""


def _ratio(gain1: sympy.Expr, gain2: sympy.Expr) -> sympy.Expr:
    """gain1/gain2 as one cancelled fraction."""
    return sympy.cancel(sympy.together(gain1 / gain2))


def order_problem(p1: str, p2: str, gain1: sympy.Expr, gain2: sympy.Expr, state: Iterable[sympy.Symbol],
                  p2_symbol: sympy.Symbol, what: str = "gain") -> tuple[str | None, sympy.Expr | None]:
    """Whether the order (p1, p2) gives a regular form: gain2 not identically 0, and gain1/gain2 a
    function of p2 alone.

    Parameters
    ----------
    p1, p2 : str
        The coordinates' names in the order checked.
    gain1, gain2 : sympy.Expr
        The input's gain in p1'' and in p2'' (p'' = drift + gain (U + d)).
    state : iterable of sympy.Symbol
        Every coordinate and velocity.
    p2_symbol : sympy.Symbol
        p2's symbol.
    what : str, optional
        How the gains are named in the message ("gain" for `dynamics`, the inertia's words for
        `mechanics`).

    Returns
    -------
    (str or None, sympy.Expr or None)
        The problem in the file's words (None where the order holds), and the ratio G'(p2)
        where it holds.
    """
    if sympy.cancel(sympy.together(gain2)) == 0:
        return (f"{p2}'s acceleration has no input {what} (it is 0): the input does not steer {p2}, so {p2} "
                f"cannot take the p2 role", None)
    others = set(state) - {p2_symbol}
    ratio = _ratio(gain1, gain2)
    if ratio.free_symbols & others:  # a trigonometric identity may still remove them
        ratio = sympy.simplify(ratio)
    outside = sorted(str(s) for s in ratio.free_symbols & others)
    if outside:
        return (f"the input reaches {p1}'' and {p2}'' in the ratio {what}({p1})/{what}({p2}) = {sympy.sstr(ratio)}, "
                f"which depends on {', '.join(outside)}; the regular form r = {p1} - G({p2}) needs it to depend "
                f"on {p2} alone", None)
    return None, ratio


def order_reason(p1: str, p2: str, ratio: sympy.Expr, what: str = "gain") -> str:
    """Why an order holds, in the file's names.

    Parameters
    ----------
    p1, p2 : str
        The order.
    ratio : sympy.Expr
        gain(p1)/gain(p2), a function of p2 alone.
    what : str, optional
        How the gains are named.

    Returns
    -------
    str
    """
    depends = any(str(s) == p2 for s in ratio.free_symbols)
    how = f"depends on {p2} alone" if depends else "does not depend on the state"
    return f"the ratio of the input's {what}s, {what}({p1})/{what}({p2}) = {sympy.sstr(ratio)}, {how}"


def reference_problem(p1: str, p2: str, case: str | None, reference: str | None) -> str | None:
    """Whether the file's reference fits the order: case II regulates p1, case I p2.

    Parameters
    ----------
    p1, p2 : str
        The order.
    case : str or None
        The design's case.
    reference : str or None
        The coordinate `reference` names (None: not given).

    Returns
    -------
    str or None
    """
    if case is None or reference is None or reference not in (p1, p2):
        return None
    wanted, role = (p1, "p1") if case == "II" else (p2, "p2")
    if reference == wanted:
        return None
    return (f"the reference names {reference}, but case {case} regulates the coordinate in the {role} role, "
            f"which would be {wanted}")


def statement(roles: Roles) -> str:
    """The order as the reports state it, in the file's names.

    Parameters
    ----------
    roles : Roles

    Returns
    -------
    str
        E.g. "x takes the regular form's p1 role (r = x - G(theta)), theta the p2 role: ...".
    """
    text = f"{roles.p1} takes the regular form's p1 role (r = {roles.p1} - G({roles.p2})), {roles.p2} the p2 role"
    if roles.by_file:
        return text + " (the file names them: coordinates.unactuated, coordinates.actuated)"
    return text + (f": {roles.reason}" if roles.reason else "")
