"""sign() and abs() in a model file: where the parser accepts them, and why the plant may not use them.

The design differentiates the dynamics (x4*, then sigma'), so the plant's expressions must be
smooth in the state; sign() and abs() are accepted by the parser (a reference or a simulated
disturbance may use them) and refused in the dynamics, the definitions and input.u, with the
smooth form to write instead.
"""

from __future__ import annotations

import ast
import warnings

from ibismc_sym.model.expression_syntax import ExpressionError, _prepare

__all__ = ["NONSMOOTH_WIDTH", "nonsmooth_calls", "nonsmooth_message"]


# The design differentiates the dynamics (x4*, then sigma'), so the plant's expressions must be
# smooth in the state; these two are accepted by the parser (a reference or a simulated
# disturbance may use them) and refused in the dynamics, the definitions and input.u.
NONSMOOTH_WIDTH = "0.01"


def _wrapped(argument: str) -> str:
    return argument if argument.replace("_", "").isalnum() else f"({argument})"


def nonsmooth_message(name: str, argument: str, in_input: bool = False) -> str:
    """Why sign() or abs() of a state-dependent argument is refused, and the smooth form to write.

    Parameters
    ----------
    name : "sign" or "abs".
    argument : the argument's text.
    in_input : the call is in the physical input map (input.u) rather than the dynamics.

    Returns
    -------
    str
        One sentence: the reason and the smooth replacement, with its width.
    """
    a, w = _wrapped(argument), NONSMOOTH_WIDTH
    why = (f"the physical input would jump or kink where {argument} = 0 (chatter at rest with a "
           f"measured velocity; its derivative du/dq is undefined there)" if in_input else
           f"the design differentiates the dynamics (x4*, sigma'), so the law would be undefined "
           f"where {argument} = 0")
    if name == "sign":
        return (f"sign({argument}) is not smooth: Coulomb friction Fc*sign(v) jumps at v = 0, and "
                f"{why}; write the smooth form tanh({a}/{w}) (width {w} in the units of "
                f"{argument}: within 1% of sign({argument}) for |{argument}| > 2.65*{w}; choose the width "
                f"from the rig's stiction data), see docs/friction.md")
    return (f"abs({argument}) is not smooth at {argument} = 0, and {why}; write sqrt({a}**2 + {w}**2) "
            f"(within {w} of |{argument}|) or {a}*tanh({a}/{w}), see docs/friction.md")


def nonsmooth_calls(text: str) -> list[tuple[str, int, str]]:
    """Calls of sign() and abs() in an expression's text, as (name, 0-based column, argument text).

    The text is assumed to parse (it was accepted by parse_expression); otherwise the list is
    empty.

    Parameters
    ----------
    text : str
        The expression's text (an int or float gives no calls).

    Returns
    -------
    list of tuple of (str, int, str)
        One (name, column, argument text) per call of sign() or abs() with one argument,
        sorted by column; empty where the text does not parse.
    """
    try:
        source = _prepare(text)
    except ExpressionError:
        return []
    line = source.translate(str.maketrans("\t\n\r\f\v", "     "))
    stripped = line.lstrip(" ")
    base = len(line) - len(stripped)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tree = ast.parse(stripped, mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError, OverflowError):
        return []
    found = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id in ("sign", "abs") and len(node.args) == 1):
            argument = ast.get_source_segment(stripped, node.args[0]) or "..."
            found.append((node.func.id, base + node.col_offset, argument))
    return sorted(found, key=lambda f: f[1])
