"""A Model shown in a notebook (Jupyter's rich display), and the LaTeX of its names.

The velocities are typeset as the dots they are: a model's `velocity` names (`dtheta`, `dx`)
are known, so `dtheta` is $\\dot\\theta$, not the product d t h e t a.
"""

from __future__ import annotations

from typing import Any

import sympy

from ibismc_sym.core.escaping import markdown_text

Model = Any  # ibismc_sym.model.types.Model, which shows itself through this module (no import back)

__all__ = ["latex_names", "latex", "model_markdown"]


def latex_names(model: Model) -> dict[sympy.Symbol, str]:
    """The LaTeX of each velocity symbol as the dot of its coordinate.

    Parameters
    ----------
    model : Model

    Returns
    -------
    dict of sympy.Symbol to str
        ``dtheta`` -> ``\\dot{\\theta}``, ``dx`` -> ``\\dot{x}``: sympy.latex's `symbol_names`.
    """
    return {model.symbol(c.velocity): rf"\dot{{{sympy.latex(model.symbol(c.name))}}}"
            for c in (model.unactuated, model.actuated)}


def latex(model: Model, expr: object) -> str:
    """An expression (or a name) of the model in LaTeX, its velocities as dots.

    Parameters
    ----------
    model : Model
    expr : sympy.Expr or str
        An expression, or a declared name.

    Returns
    -------
    str
    """
    if isinstance(expr, str):
        expr = model.symbols.get(expr, sympy.Symbol(expr))
    return sympy.latex(expr, symbol_names=latex_names(model))


def model_markdown(model: Model) -> str:
    """The model as Markdown with LaTeX: what Jupyter shows for a Model.

    Parameters
    ----------
    model : Model

    Returns
    -------
    str
    """
    def tex(e: object) -> str:
        return latex(model, e)
    p1, p2 = model.unactuated, model.actuated
    lines = [f"**Model `{model.name}`**" + (f": {markdown_text(model.description)}" if model.description else ""),
             "",
             f"- coordinates: ${tex(p1.name)}$ (unactuated, p1) and ${tex(p2.name)}$ (actuated, p2), "
             f"velocities ${tex(p1.velocity)}$, ${tex(p2.velocity)}$",
             "- parameters: " + ", ".join(f"{n} = {v:g}" for n, v in model.parameters.items()),
             f"- input: ${tex(model.physical_input)} = {tex(model.physical_input_expr)}$"
             + (f", $|{tex(model.physical_input)}| \\le {model.input_limit:g}$" if model.input_limit else ""),
             "- domain: " + (", ".join(f"${tex(n)} \\in [{lo:g}, {hi:g}]$" for n, (lo, hi) in model.domain.items())
                             or "none given"),
             f"- design: case {model.case}, switching {model.switching}",
             "",
             f"$$\\ddot{{{tex(p1.name)}}} = M_{{11}} + M_{{12}} U,\\quad "
             f"\\ddot{{{tex(p2.name)}}} = M_{{21}} + M_{{22}} U$$",
             ""]
    for key in ("M11", "M12", "M21", "M22"):
        lines += [f"$$M_{{{key[1:]}}} = {tex(getattr(model, key))}$$", ""]
    return "\n".join(lines).rstrip() + "\n"
