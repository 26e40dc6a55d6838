"""C99 emitter: <name>.h, <name>.c, example_main.c, Makefile, CMakeLists.txt."""

from __future__ import annotations


from ..regular_form import X
from .expressions import LAW_OUTPUTS, LawExpressions
from .printers import CPrinter, float_literal
from .render import preamble, render

# (macro, documentation) of the y[] entries of <name>_law, in order.
Y_ENTRIES = (
    ("X1", "x1"), ("X2", "x2"), ("X3", "x3"), ("X4", "x4"),
    ("E1", "e1"), ("E2", "e2"), ("E3", "e3"), ("E4", "e4"),
    ("SIGMA", "sigma = e4 + z"), ("B", "b, coefficient of U in sigma'"),
    ("U_TRANSFORMED", "U, the law (transformed input)"), ("U_PHYSICAL", "u, physical input (not saturated)"),
    ("CHI1_DOT", "chi1' = e1"), ("CHI2_DOT", "chi2' = e2"), ("CHI3_DOT", "chi3' = e3"), ("Z_DOT", "z' = eta4 e4"),
)


def body_lines(le: LawExpressions, printer: CPrinter) -> tuple[list[str], list[str]]:
    real = f"{le.name}_real"
    x_lines = [f"const {real} {sym} = {printer.doprint(e)};" for sym, e in le.x_stage.temps]
    x_lines += [f"const {real} x{i + 1} = {printer.doprint(e)};" for i, e in enumerate(le.x_stage.reduced)
                if e != X[i]]  # the others are temporaries of the law stage
    law_lines = [f"const {real} {sym} = {printer.doprint(e)};" for sym, e in le.law_stage.temps]
    law_lines += [f"y[{le.upper}_Y_{m}] = x{i + 1};" for i, (m, _) in enumerate(Y_ENTRIES[:4])]
    for (macro, _), name, e in zip(Y_ENTRIES[4:], LAW_OUTPUTS, le.law_stage.reduced):
        law_lines.append(f"y[{le.upper}_Y_{macro}] = {printer.doprint(e)};  /* {name} */")
    return x_lines, law_lines


def context(le: LawExpressions) -> dict:
    printer = CPrinter(le.name, le.symbol_names(q="q[{i}]", chi="chi[{i}]", ref="ref[{i}]", param="p->{n}",
                                                kappa="p->kappa[{i}]", eta="p->eta[{i}]"))
    x_lines, law_lines = body_lines(le, printer)
    width = max(len(n) for n in le.param_names) if le.param_names else 0
    functions = sorted(printer.used_functions | {"fabs"})
    return {
        "name": le.name, "NAME": le.upper,
        "preamble_c": preamble(le, "c"), "preamble_sh": preamble(le, "#"),
        "params": [{"name": n, "value_text": float_literal(v), "pad": max(1, 16 - len(n))}
                   for n, v in zip(le.param_names, le.param_values)],
        "kappa": [float_literal(le.gain_values[f"kappa{i}"]) for i in range(1, 6)],
        "eta": [float_literal(le.gain_values[f"eta{i}"]) for i in range(1, 5)],
        "u_limit_text": float_literal(le.u_limit), "b_min_text": float_literal(le.b_min),
        "state_limit_text": float_literal(le.state_limit),
        "q_names": list(le.q_names),
        "example_q": [f"({le.name}_real){float_literal(v)}" for v in le.example_q],
        "domain": [{"index": d.index, "name": d.name, "low_text": float_literal(d.low),
                    "high_text": float_literal(d.high)} for d in le.domain],
        "y_names": [{"index": i, "macro": m, "doc": doc, "pad": max(1, 18 - len(m) - len(str(i)))}
                    for i, (m, doc) in enumerate(Y_ENTRIES)],
        "x_lines": x_lines, "law_lines": law_lines, "functions": functions,
        "x_ops": le.x_stage.ops_after, "law_ops": le.law_stage.ops_after,
        "law_ops_before": le.law_stage.ops_before, "param_width": width,
    }


def render_c(le: LawExpressions) -> dict[str, str]:
    """File name -> text of the C sources and build files."""
    ctx = context(le)
    return {
        f"{le.name}.h": render("controller.h.j2", **ctx),
        f"{le.name}.c": render("controller.c.j2", **ctx),
        "example_main.c": render("example_main.c.j2", **ctx),
        "Makefile": render("Makefile.j2", **ctx),
        "CMakeLists.txt": render("CMakeLists.txt.j2", **ctx),
    }
