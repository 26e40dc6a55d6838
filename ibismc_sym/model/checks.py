"""The checks of what a model file means beyond its schema, each at its place in the file: expressions real
on the domain, a smooth and finite reference, a simulation of bounded size.

They run on a `ibismc_sym.model.draft.Draft` whose sections are read already, and report
through its `ibismc_sym.model.draft.Reading`.
"""

from __future__ import annotations

import math
from typing import Sequence

import sympy
from sympy.calculus.util import continuous_domain

from ibismc_sym.core.plain import plain, plain_points
from ibismc_sym.model.draft import Draft, Reading, valid
from ibismc_sym.model.expressions import ExpressionError
from ibismc_sym.model.realness import ACTUATED_SEARCH_BOUND, Range, not_real_message

__all__ = ["MAX_SIMULATION_SAMPLES", "REFERENCE_SAMPLES", "check_real", "check_reference", "check_simulation_size"]

# A run is at most this many samples times state values (the simulation's memory and time).
MAX_SIMULATION_SAMPLES = 2_000_000
REFERENCE_SAMPLES = 401  # points of [0, duration] at which the reference and its derivatives are checked


def check_simulation_size(rd: Reading, draft: Draft) -> None:
    """Refuse a simulation too long for its controller period (memory and time are bounded).

    Parameters
    ----------
    rd : Reading
        Collects the problems.
    draft : Draft
        Its ``duration`` and ``period`` are read already.
    """
    simulation = rd.doc.simulation
    if draft.duration is None or draft.period is None or not valid(simulation):
        return
    samples = draft.duration / draft.period
    if samples > MAX_SIMULATION_SAMPLES:
        given = [key for key in ("controller_period", "duration") if key in simulation.model_fields_set]
        rd.add(rd.node("simulation", *given[:1]), "simulation",
               f"duration / controller_period = {samples:.3g} samples is more than the "
               f"{MAX_SIMULATION_SAMPLES:,} a run may have (too large): shorten the run or lengthen the period")


def _continuous_domain(expr: sympy.Expr, t: sympy.Symbol, run: sympy.Interval) -> sympy.Set | None:
    """Where on the run the reference is continuous: a pole between the samples (tan(t) at pi/2) is
    found by sympy, not by sampling; None where sympy cannot tell."""
    try:
        return continuous_domain(expr, t, run)
    except (NotImplementedError, ValueError, TypeError):
        return None


def check_reference(rd: Reading, draft: Draft) -> None:
    """Refuse a reference that is not smooth, or not finite with its derivatives, on [0, duration].

    The design uses r and its first four derivatives (docs/method.md, section 3); each is
    evaluated at `REFERENCE_SAMPLES` points of the run.

    Parameters
    ----------
    rd : Reading
        Collects the problems.
    draft : Draft
        Its ``reference``, ``parameters`` and ``duration`` are read already.
    """
    r, node = draft.reference, draft.reference_node
    if node is None or r is None or draft.duration is None or any(v is None for v in draft.parameters.values()):
        return
    if draft.reference_where in draft.not_real:  # said already, with the call and where
        return
    t = draft.symbols.get("t") or sympy.Symbol("t", real=True)
    values = {draft.symbols[n]: v for n, v in draft.parameters.items() if n in draft.symbols}
    chain = [sympy.sympify(r).xreplace(values)]
    for _ in range(4):
        chain.append(sympy.diff(chain[-1], t))
    rough = (sympy.Abs, sympy.sign, sympy.Heaviside, sympy.DiracDelta, sympy.Piecewise, sympy.Max, sympy.Min,
             sympy.floor, sympy.ceiling)
    for k, expr in enumerate(chain):
        if expr.has(*rough) or expr.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
            rd.add(node, draft.reference_where, f"the reference is not smooth: its derivative of order {k} "
                   f"is {plain(expr)}; the design needs r and its first four derivatives")
            return
    run = sympy.Interval(0, draft.duration)
    domain = run if not chain[0].has(t) else _continuous_domain(chain[0], t, run)
    if domain is not None and domain != run:
        gap = run - domain
        rd.add(node, draft.reference_where, f"the reference is not defined or not continuous on all of the run "
               f"[0, {draft.duration:g}]: it is not at {plain_points(gap, str(t))}")
        return
    f = sympy.lambdify(t, chain, modules="math")
    for i in range(REFERENCE_SAMPLES):
        at = draft.duration * i / (REFERENCE_SAMPLES - 1)
        try:
            vals = [float(v) for v in f(at)]
        except (ValueError, ZeroDivisionError, OverflowError, TypeError):
            vals = [math.nan]
        if not all(math.isfinite(v) for v in vals):
            rd.add(node, draft.reference_where, f"the reference or one of its first four derivatives is not "
                   f"finite at t = {at:g} s, inside the run [0, {draft.duration:g}]")
            return


def _state_ranges(draft: Draft) -> dict[str, Range]:
    """Where each coordinate and velocity ranges for the realness check.

    The domain's interval where it gives one.  An actuated coordinate it does not bound gets
    its interval found within +-ACTUATED_SEARCH_BOUND, so that is where it ranges; anything
    else it does not bound is a physical state that can take any value.
    """
    p2 = draft.coordinates["actuated"][0]  # the role is chosen already (ibismc_sym.model.read_roles)
    ranges = {}
    for name in draft.state_names:
        if name in draft.domain:
            ranges[name] = Range(*draft.domain[name], "the domain")
        elif name == p2:
            ranges[name] = Range(-ACTUATED_SEARCH_BOUND, ACTUATED_SEARCH_BOUND,
                                 "inside {}, where the interval of the actuated coordinate is searched "
                                 "(the domain does not bound it)")
        else:
            ranges[name] = Range(-math.inf, math.inf, "")
    return ranges


def _used_definitions(rd: Reading, wheres: Sequence[str]) -> set[str]:
    """The definitions (``definitions.<name>``) the parsed expressions at `wheres` use, directly or
    through other definitions."""
    used: set[str] = set()
    todo = [w for w in wheres if w in rd.parsed]
    while todo:
        for name in rd.parsed[todo.pop()][1].names:
            key = f"definitions.{name}"
            if key in rd.parsed and key not in used:
                used.add(key)
                todo.append(key)
    return used


def check_real(rd: Reading, draft: Draft) -> None:
    """Refuse an expression that is not real somewhere it is evaluated, at the call, in seconds.

    sqrt, log, asin, acos, acosh, atanh and powers with an exponent that is not an integer are
    checked in every expression that reaches the plant (the dynamics or the mechanics, input.u, the
    definitions they use, the disturbance) on the domain, and in the reference on the run [0, duration]:
    a call is refused where `ibismc_sym.model.realness.not_real_message` finds a point at which its
    argument is out of range.  sympy would otherwise spend the symbolic stages' whole budget
    on the sign of such an argument before anything fails.

    Parameters
    ----------
    rd : Reading
        Its ``parsed`` expressions are checked; problems go to it.
    draft : Draft
        The parameters, domain, duration and the accepted expressions; receives ``not_real``.
    """
    values = {draft.symbols[n]: sympy.Rational(repr(v)) for n, v in draft.parameters.items()
              if v is not None and n in draft.symbols}
    by_name = _state_ranges(draft)
    state = {draft.symbols[n]: r for n, r in by_name.items()}
    U_name = draft.inputs["transformed"]
    if U_name is not None and U_name in draft.symbols:
        state[draft.symbols[U_name]] = Range(-math.inf, math.inf, "")
    run = {draft.symbols["t"]: Range(0.0, draft.duration, "the run")} if draft.duration is not None else {}
    p1, v1 = draft.coordinates["unactuated"]
    p2, v2 = draft.coordinates["actuated"]
    # x1..x4 are p1 - G(p2), p1' - G'(p2) p2', p2, p2'.  G is derived later; x1, x2 take the ranges
    # of p1, p1', which they equal where p2 = p2' = 0 (G(0) = 0)
    regular = {sympy.Symbol(f"x{i}", real=True): by_name.get(n, Range(-math.inf, math.inf, ""))
               for i, n in enumerate((p1, v1, p2, v2), start=1) if n is not None}
    # M11..M22 as written, or each coordinate's drift and gain, or what the mechanics derives them from
    plant = [where for where in rd.parsed if where.startswith(("dynamics.", "mechanics."))]
    plant += ["input.u"] if draft.u_expr is not None else []
    used = _used_definitions(rd, plant)
    checked: dict[str, dict[sympy.Symbol, Range]] = {where: state for where in plant + sorted(used)}
    if draft.reference is not None and draft.reference_node is not None:
        checked[draft.reference_where] = run
    for key in draft.disturbance:
        checked[f"simulation.disturbance.{key}"] = {**state, **regular, **run}
    for where, ranges in checked.items():
        if where not in rd.parsed:
            continue
        node, parsed = rd.parsed[where]
        for call in parsed.calls:
            message = not_real_message(call, values, ranges)
            if message:
                rd.add(rd.located(node, ExpressionError(message, call.offset)), where, message)
                draft.not_real.add(where)
    for where in checked:  # what sympy itself made complex, unless a call above explains it
        if where not in rd.parsed or where in draft.not_real or _used_definitions(rd, [where]) & draft.not_real:
            continue
        node, parsed = rd.parsed[where]
        if parsed.expr.has(sympy.I):
            shown = plain(parsed.expr)
            shown = shown if len(shown) <= 120 else shown[:117] + "..."
            rd.add(node, where, f"the expression is not real: it evaluates to {shown}")
            draft.not_real.add(where)
