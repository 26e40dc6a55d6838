"""The plant's accelerations ready to print as C: in canonical names, with their common subexpressions.

Both C plants print these: the host's double kernel of the simulations (templates/plant.c.j2)
and the firmware's float one (templates/firmware/plant.c.j2).  The state is q0..q3 for
(p1, p1', p2, p2'), the held input u, time t and the parameters p0.., so no model name can
clash with the generated code.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import sympy

from ibismc_sym.core.symbols import T
from ibismc_sym.synthesis.dynamics import extra_symbols, plant_accelerations

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["PlantExpressions", "plant_expressions"]


@dataclass(frozen=True)
class PlantExpressions:
    """p1'' and p2'' after CSE, in canonical symbols.

    Parameters
    ----------
    q : tuple of sympy.Symbol
        q0..q3.
    u, t : sympy.Symbol
    p : tuple of sympy.Symbol
        p0.. in the order of the model's parameters, then the extra accelerations where asked.
    temps : tuple of (sympy.Symbol, sympy.Expr)
        The common subexpressions w0, w1, ..., in order.
    accelerations : tuple of sympy.Expr
        (p1'', p2'') in the temporaries.
    """

    q: tuple[sympy.Symbol, ...]
    u: sympy.Symbol
    t: sympy.Symbol
    p: tuple[sympy.Symbol, ...]
    temps: tuple[tuple[sympy.Symbol, sympy.Expr], ...]
    accelerations: tuple[sympy.Expr, sympy.Expr]


def plant_expressions(synthesis: Synthesis, with_disturbance: bool = True, extra: bool = False) -> PlantExpressions:
    """The model's accelerations in canonical symbols, with their common subexpressions.

    Parameters
    ----------
    synthesis : Synthesis
    with_disturbance : bool, optional
        Add the model's disturbance terms.
    extra : bool, optional
        The extra accelerations as the last parameters (ibismc_sym.synthesis.dynamics.EXTRA_NAMES).

    Returns
    -------
    PlantExpressions
    """
    m = synthesis.model
    a1, a2 = plant_accelerations(synthesis, with_disturbance, extra)
    ps = [*m.parameter_symbols, *(extra_symbols() if extra else ())]
    Q = sympy.symbols("q0:4", real=True)
    P = sympy.symbols(f"p0:{max(len(ps), 1)}", real=True)
    u, t = sympy.Symbol("u", real=True), sympy.Symbol("t", real=True)
    rename = {**dict(zip(m.state_symbols, Q)), m.symbol(m.physical_input): u, T: t, **dict(zip(ps, P))}
    reps, reduced = sympy.cse([sympy.sympify(a).xreplace(rename) for a in (a1, a2)],
                              symbols=sympy.numbered_symbols("w"))
    return PlantExpressions(tuple(Q), u, t, tuple(P[:len(ps)] if ps else ()), tuple(reps),
                            (reduced[0], reduced[1]))
