"""Python emitter: <name>.py, a module that imports only the standard library and numpy."""

from __future__ import annotations

import sympy

from ..design import CHI, ETA, KAPPA, R, Z
from ..regular_form import X
from .expressions import LAW_OUTPUTS, LawExpressions
from .printers import PyPrinter, float_literal
from .render import preamble, render


def symbol_names(le: LawExpressions) -> dict[sympy.Symbol, str]:
    names: dict[sympy.Symbol, str] = {}
    names.update({s: f"q{i}" for i, s in enumerate(le.q_symbols)})
    names.update({s: f"x{i + 1}" for i, s in enumerate(X)})
    names.update({s: f"chi{i + 1}" for i, s in enumerate(CHI)})
    names[Z] = "z"
    names.update({s: f"r{i}" for i, s in enumerate(R[:5])})
    names.update({s: f"p_{n}" for s, n in zip(le.param_symbols, le.param_names)})
    names.update({s: f"kappa{i + 1}" for i, s in enumerate(KAPPA)})
    names.update({s: f"eta{i + 1}" for i, s in enumerate(ETA)})
    for stage in (le.x_stage, le.law_stage):
        for sym, _ in stage.temps:
            names[sym] = str(sym)
    return names


def body(le: LawExpressions, numpy: bool) -> list[str]:
    printer = PyPrinter(symbol_names(le), numpy=numpy)
    lines = [f"{sym} = {printer.doprint(e)}" for sym, e in le.x_stage.temps]
    lines += [f"x{i + 1} = {printer.doprint(e)}" for i, e in enumerate(le.x_stage.reduced) if e != X[i]]
    lines += [f"{sym} = {printer.doprint(e)}" for sym, e in le.law_stage.temps]
    outs = [f"x{i + 1}" for i in range(4)] + [printer.doprint(e) for e in le.law_stage.reduced]
    lines.append("return (" + ", ".join(outs) + ")")
    return lines


def context(le: LawExpressions) -> dict:
    unpack = [f"p_{n}" for n in le.param_names] + [f"kappa{i}" for i in range(1, 6)] \
        + [f"eta{i}" for i in range(1, 5)] + ["u_limit", "b_min", "state_limit"]
    return {
        "name": le.name, "NAME": le.upper, "preamble_py": preamble(le, "#"),
        "description": " ".join(le.description.split()).replace('"""', "'''"),
        "flat_names": list(le.flat_param_names),
        "flat_defaults": [float_literal(v) for v in le.flat_param_defaults],
        "model_params": list(le.param_names),
        "q_names": list(le.q_names),
        "domain": [(d.index, float_literal(d.low), float_literal(d.high), d.name) for d in le.domain],
        "unpack": unpack,
        "scalar_body": body(le, numpy=False),
        "array_body": body(le, numpy=True),
        "y_names": ["x1", "x2", "x3", "x4", *LAW_OUTPUTS],
        "case": le.case, "switching": le.switching,
    }


def render_python(le: LawExpressions) -> dict[str, str]:
    return {f"{le.name}.py": render("controller.py.j2", **context(le))}
