"""The model's equations as a plant: the accelerations in the physical input, symbolically.

    p1'' = M11 + M12 U,   p2'' = M21 + M22 U   (paper eq. 2)

with U written in the physical input u by the regular form's inverse input map (U = u + m l
theta'^2 sin theta for the cart), the model's `simulation.disturbance` added to the named
coordinate, and optionally constant extra accelerations (on p1'', on p2'', and a matched one
added to U) switched on at a step time; these are trailing parameters `EXTRA_NAMES`, so one
compiled kernel serves every value.  The simulators (ibismc_sym.simulation.plant), the LQR design
(ibismc_sym.synthesis.lqr) and the linearization all start from these expressions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping

import sympy

from ibismc_sym.core.symbols import T, X

if TYPE_CHECKING:
    from ibismc_sym.model.types import Model
    from ibismc_sym.synthesis.derived import Derived
    from ibismc_sym.synthesis.regular_form import RegularForm

__all__ = ["EXTRA_NAMES", "extra_symbols", "parameter_values", "input_maps", "plant_accelerations",
           "model_accelerations"]

# The kernels' trailing parameters of a plant with extra accelerations, in this order.
EXTRA_NAMES = ("extra_p1", "extra_p2", "extra_matched", "extra_t_on")


def extra_symbols() -> tuple[sympy.Symbol, ...]:
    """The symbols of the extra accelerations, in `EXTRA_NAMES` order.

    Returns
    -------
    tuple of sympy.Symbol
        Named with a leading underscore, which no model name can take.
    """
    return tuple(sympy.Symbol(f"_{n}", real=True) for n in EXTRA_NAMES)


def parameter_values(synthesis: Derived, params: Mapping[str, float] | None = None) -> dict[str, float]:
    """The model parameters' values, with those named in `params` replaced.

    Parameters
    ----------
    synthesis : Synthesis (or any Derived)
        The synthesis whose model supplies the defaults.
    params : mapping, optional
        Replacement values; names that are not model parameters are ignored.

    Returns
    -------
    dict of str to float
    """
    values = dict(synthesis.model.parameters)
    values.update({k: float(v) for k, v in (params or {}).items() if k in values})
    return values


def input_maps(synthesis: Derived) -> tuple[sympy.Expr, sympy.Expr, sympy.Symbol, sympy.Symbol]:
    """The physical and transformed input in terms of each other.

    Parameters
    ----------
    synthesis : Synthesis (or any Derived)

    Returns
    -------
    tuple
        (u as a function of U and q, U as a function of u and q, the symbol U, the symbol u).
    """
    m = synthesis.model
    U = m.symbol(m.transformed_input)
    u = m.symbol(m.physical_input)
    u_of_U = sympy.sympify(m.physical_input_expr)
    # solved once, by the regular form (which refuses a map that is not uniquely invertible)
    return u_of_U, synthesis.regular_form.transformed_input, U, u


def plant_accelerations(synthesis: Derived, with_disturbance: bool = True,
                        extra: bool = False) -> tuple[sympy.Expr, sympy.Expr]:
    """(p1'', p2'') in the physical state, the held physical input u, t and the parameters.

    Parameters
    ----------
    synthesis : Synthesis (or any Derived)
    with_disturbance : bool, optional
        Add the model's `simulation.disturbance` terms.
    extra : bool, optional
        Add the extra accelerations of `ExtraAcceleration`, in the symbols ``_extra_*``
        (see `EXTRA_NAMES`).

    Returns
    -------
    tuple of sympy.Expr
    """
    return model_accelerations(synthesis.model, synthesis.regular_form, with_disturbance, extra)


def model_accelerations(model: Model, rf: RegularForm, with_disturbance: bool = True,
                        extra: bool = False) -> tuple[sympy.Expr, sympy.Expr]:
    """`plant_accelerations` from the model and its regular form, before the synthesis is whole
    (the gains' proposal needs the plant's linearization during the synthesis).

    Parameters
    ----------
    model : Model
    rf : RegularForm
        Supplies x(q) and U(u, q).
    with_disturbance : bool, optional
    extra : bool, optional

    Returns
    -------
    tuple of sympy.Expr
    """
    m = model
    U_of_u, Usym = rf.transformed_input, m.symbol(m.transformed_input)
    a1 = m.M11 + m.M12 * Usym
    a2 = m.M21 + m.M22 * Usym
    if extra:
        d1, d2, dm, t_on = extra_symbols()
        on = T >= t_on
        a1 = m.M11 + m.M12 * (Usym + sympy.Piecewise((dm, on), (0, True))) + sympy.Piecewise((d1, on), (0, True))
        a2 = m.M21 + m.M22 * (Usym + sympy.Piecewise((dm, on), (0, True))) + sympy.Piecewise((d2, on), (0, True))
    if with_disturbance:
        to_q = dict(zip(X, rf.q_to_x))
        sim_t = m.symbol("t")
        for name, expr in m.simulation.disturbance.items():
            d = sympy.sympify(expr).xreplace(to_q).xreplace({sim_t: T})
            if name == m.unactuated.name:
                a1 = a1 + d
            else:
                a2 = a2 + d
    return a1.xreplace({Usym: U_of_u}), a2.xreplace({Usym: U_of_u})
