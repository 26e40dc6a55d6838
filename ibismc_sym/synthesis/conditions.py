"""The conditions of a run, as numbers: where it starts, what it tracks, where it must stay.

The model's `simulation.initial` as q(0), the reference chain r0..r4 as a function of t with the
parameters' values, and the working domain as a check of q.  Every loop reads them from here
(the tool's simulators, the batch engine, the firmware's plant, the FMU's start values, the
NMPC's constraints), so that each runs the same experiment.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable, Mapping, Sequence

import sympy

from ibismc_sym.core.symbols import T

if TYPE_CHECKING:
    from ibismc_sym.model.scenarios import Scenarios
    from ibismc_sym.model.types import Model
    from ibismc_sym.synthesis.derived import Derived

__all__ = ["Reference", "reference_chain", "reference_from_chain", "reference_function", "initial_state",
           "model_initial_state", "settle_bands", "domain_checker"]

Reference = Callable[[float], tuple[float, ...]]


def reference_chain(synthesis: Derived) -> tuple[sympy.Expr, ...]:
    """(r0..r4) as expressions of t with the model's parameter values (they pickle).

    Parameters
    ----------
    synthesis : Synthesis (or any Derived)

    Returns
    -------
    tuple of sympy.Expr
    """
    values = synthesis.model.parameter_values()
    return tuple(sympy.sympify(r).subs(values) for r in synthesis.design.reference_chain)


def reference_from_chain(chain: Sequence[sympy.Expr]) -> Reference:
    """t -> (r0..r4) from `reference_chain`.

    Parameters
    ----------
    chain : sequence of sympy.Expr

    Returns
    -------
    callable
        With the attribute ``constant`` (bool): whether the reference is constant.
    """
    if all(not sympy.sympify(r).free_symbols for r in chain):
        const = tuple(float(r) for r in chain)

        def constant(t: float) -> tuple[float, ...]:
            return const
        constant.constant = True  # type: ignore[attr-defined]
        return constant
    f = sympy.lambdify(T, list(chain), modules="math")

    def varying(t: float) -> tuple[float, ...]:
        return tuple(float(v) for v in f(t))
    varying.constant = False  # type: ignore[attr-defined]
    return varying


def reference_function(synthesis: Derived) -> Reference:
    """t -> (r0..r4) with the model's parameter values.

    Parameters
    ----------
    synthesis : Synthesis (or any Derived)

    Returns
    -------
    callable
        With the attribute ``constant`` (bool): whether the reference is constant.
    """
    return reference_from_chain(reference_chain(synthesis))


def initial_state(synthesis: Derived,
                  initial: Mapping[str, float] | None = None) -> tuple[float, float, float, float]:
    """q at t = 0: the model's `simulation.initial`, with the entries of `initial` replaced.

    Parameters
    ----------
    synthesis : Synthesis (or any Derived)
    initial : mapping, optional
        Values by coordinate or velocity name.

    Returns
    -------
    tuple of 4 floats
    """
    return model_initial_state(synthesis.model, initial)


def model_initial_state(model: Model,
                        initial: Mapping[str, float] | None = None) -> tuple[float, float, float, float]:
    """`initial_state` from the model alone (before the synthesis is whole).

    Parameters
    ----------
    model : Model
    initial : mapping, optional
        Values by coordinate or velocity name.

    Returns
    -------
    tuple of 4 floats
    """
    values = dict(model.simulation.initial)
    values.update(initial or {})
    return tuple(float(values.get(n, 0.0)) for n in model.state_names)  # type: ignore[return-value]


def settle_bands(model: Model, scenarios: Scenarios | None = None) -> tuple[float, float, float, float]:
    """The absolute settling band per coordinate (p1, p1', p2, p2'): the scenarios' `bands`, else
    5 % of the larger of the start's |p| and 0.1 for a position and five times that (per second)
    for its velocity.

    Parameters
    ----------
    model : Model
    scenarios : Scenarios, optional
        Default the model's own.

    Returns
    -------
    tuple of 4 floats
    """
    scenarios = model.scenarios if scenarios is None else scenarios
    q0 = [abs(v) for v in model_initial_state(model)]
    out = [0.0] * 4
    for i in (0, 2):
        out[i] = 0.05 * max(q0[i], 0.1)
        out[i + 1] = 5.0 * out[i]
    for i, n in enumerate(model.state_names):
        if n in scenarios.bands:
            out[i] = float(scenarios.bands[n])
    return tuple(out)  # type: ignore[return-value]


def domain_checker(
        synthesis: Derived) -> tuple[Callable[[Sequence[float]], str | None], dict[str, tuple[float, float]]]:
    """A function q -> None inside the validity domain, else the name of the first limit left.

    Parameters
    ----------
    synthesis : Synthesis (or any Derived)

    Returns
    -------
    tuple
        The function, and the limits by name.
    """
    names = synthesis.model.state_names
    checks = [(i, n, float(lo), float(hi)) for i, n in enumerate(names)  # type: ignore[arg-type]  # lo, hi: None together
              for lo, hi in [synthesis.domain.limits.get(n, (None, None))] if lo is not None]

    def outside(q: Sequence[float]) -> str | None:
        for i, n, lo, hi in checks:
            if not lo <= q[i] <= hi:
                return n
        return None
    return outside, {n: (lo, hi) for _, n, lo, hi in checks}
