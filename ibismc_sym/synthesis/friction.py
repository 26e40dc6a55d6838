"""What friction does to the design, in sentences a control engineer reads.

Viscous friction shows up in M11 and M21 as terms linear in a velocity.  In
the regular form H1 = r'' = M11 - G' M21 - G'' p2'^2 (at U = 0): a friction
term that enters the two equations in the ratio M12/M22 of the input channel
cancels from H1 (it is *matched*: the law cancels it through U, like the
input); any other part stays in H1 (*unmatched*).  Of an unmatched part, what
is proportional to x4 = p2' goes into delta2 = H1 - H1d, the one term the
design does not compensate (the certificate's V' keeps e2 delta2); what is
not goes into H1d, which the design uses.  Velocity terms of the input map
(input.u, e.g. a motor's back-EMF) are computed by the law from the measured
velocity and never enter the design.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy

from ibismc_sym.core.symbols import X
from ibismc_sym.model.loading import Model
from ibismc_sym.synthesis.regular_form import RegularForm
from ibismc_sym.synthesis.simplify import SIMPLIFY_MAX_OPS, bounded_simplify, is_zero

__all__ = ["ViscousTerm", "viscous_terms", "friction_effects"]


@dataclass(frozen=True)
class ViscousTerm:
    """The terms of the dynamics linear in one velocity, and what is left of them in H1.

    Parameters
    ----------
    velocity : str
        The velocity's name, e.g. "dx".
    coordinate : str
        The coordinate it is the velocity of.
    role : str
        "unactuated" or "actuated".
    in_p1 : sympy.Expr
        The term of M11 (p1'') linear in the velocity.
    in_p2 : sympy.Expr
        The term of M21 (p2'').
    residual : sympy.Expr
        Its contribution to H1, in x1..x4 (0: matched).
    to_H1d : sympy.Expr
        The part of the residual without x4.
    to_delta2 : sympy.Expr
        The part proportional to x4.
    """

    velocity: str  # the velocity's name, e.g. "dx"
    coordinate: str  # the coordinate it is the velocity of
    role: str  # "unactuated" or "actuated"
    in_p1: sympy.Expr  # the term of M11 (p1'') linear in the velocity
    in_p2: sympy.Expr  # the term of M21 (p2'')
    residual: sympy.Expr  # its contribution to H1, in x1..x4 (0: matched)
    to_H1d: sympy.Expr  # the part of the residual without x4
    to_delta2: sympy.Expr  # the part proportional to x4

    @property
    def matched(self) -> bool:
        return self.residual == 0


def _linear_part(expr: sympy.Expr, v: sympy.Symbol, velocities: tuple[sympy.Symbol, ...]) -> sympy.Expr:
    """v * d expr/dv at zero velocities: the term linear in v (quadratic terms drop out)."""
    linear = sympy.cancel(sympy.together(v * sympy.diff(expr, v).subs({w: 0 for w in velocities})))
    return sympy.factor(linear) if sympy.count_ops(linear) <= SIMPLIFY_MAX_OPS else linear


def viscous_terms(model: Model, rf: RegularForm) -> list[ViscousTerm]:
    """The velocity-linear terms of M11, M21, one entry per velocity that has any.

    Parameters
    ----------
    model : the model.
    rf : its regular form (G' and the change of coordinates).

    Returns
    -------
    list of ViscousTerm
        For p1' then p2', where M11 or M21 has a term linear in it.
    """
    p1, dp1, p2, dp2 = model.state_symbols
    velocities = (dp1, dp2)
    to_x = dict(zip((p1, dp1, p2, dp2), rf.x_to_q))
    found = []
    for v, coordinate, role in ((dp1, model.unactuated.name, "unactuated"),
                                (dp2, model.actuated.name, "actuated")):
        f1 = _linear_part(model.M11, v, velocities)
        f2 = _linear_part(model.M21, v, velocities)
        if f1 == 0 and f2 == 0:
            continue
        residual = bounded_simplify(sympy.cancel(sympy.together((f1 - rf.G_prime * f2).xreplace(to_x))))
        if is_zero(residual):
            residual = sympy.Integer(0)
        to_delta2 = bounded_simplify(X[3] * sympy.diff(residual, X[3]))
        to_H1d = bounded_simplify(residual - to_delta2)
        found.append(ViscousTerm(str(v), coordinate, role, f1, f2, residual, to_H1d, to_delta2))
    return found


def _input_velocity_terms(model: Model) -> list[str]:
    p1, dp1, p2, dp2 = model.state_symbols
    U = model.symbol(model.transformed_input)
    u = model.physical_input_expr
    at_rest = {dp1: 0, dp2: 0, U: 0}
    return [str(v) for v in (dp1, dp2) if not is_zero(sympy.diff(u, v).subs(at_rest))]


def friction_effects(model: Model, rf: RegularForm) -> list[str]:
    """Plain sentences: which friction terms are matched, which unmatched, and delta2's terms.

    Parameters
    ----------
    model : the model.
    rf : its regular form.

    Returns
    -------
    list of str
        One sentence per velocity with viscous terms, one for velocity terms of the input
        map, and one that lists delta2's terms; a single sentence where there is no friction.
    """
    terms = viscous_terms(model, rf)
    sentences = []
    for t in terms:
        what = (f"The viscous terms in {t.velocity} (velocity of {t.coordinate}, the {t.role} "
                f"coordinate: {t.in_p1} in {model.unactuated.name}'' and {t.in_p2} in {model.actuated.name}'')")
        if t.matched:
            sentences.append(
                f"{what} are matched: they enter the two equations in the ratio M12/M22 of the input "
                "channel and cancel from H1, so the law compensates them through U and they do not "
                "appear in delta2.")
            continue
        parts = []
        if t.to_H1d != 0:
            parts.append(f"{t.to_H1d} goes into H1d, which the design uses (the law compensates it)")
        if t.to_delta2 != 0:
            parts.append(f"{t.to_delta2} goes into delta2, which the design does not compensate "
                         "(the certificate's V' keeps e2*delta2; it acts like a disturbance on x2')")
        sentences.append(f"{what} are unmatched: they do not cancel from H1 and add {t.residual} to it; "
                         + "; ".join(parts) + ".")
    for v in _input_velocity_terms(model):
        sentences.append(
            f"input.u depends on {v} at rest (e.g. a motor's back-EMF): the law computes it from the "
            "measured velocity, so it is compensated exactly and does not enter the design.")
    sentences.append(_delta2_sentence(rf, terms))
    if not terms:
        sentences.insert(0, "The dynamics have no term linear in a velocity: no viscous friction.")
    return sentences


def _delta2_sentence(rf: RegularForm, terms: list[ViscousTerm]) -> str:
    if rf.delta2 == 0:
        return "delta2 = 0: H1 does not depend on x4 and the design compensates all of H1."
    friction = sympy.Add(*[t.to_delta2 for t in terms])
    rest = bounded_simplify(rf.delta2 - friction)
    listed = []
    if friction != 0:
        listed.append(f"{friction} from friction (linear in x4)")
    if rest != 0:
        listed.append(f"{rest} from the velocity-quadratic (centripetal and Coriolis) terms")
    return f"delta2 = {rf.delta2}, the sum of " + " and ".join(listed) + "." if len(listed) > 1 \
        else f"delta2 = {rf.delta2}: " + listed[0] + "."
