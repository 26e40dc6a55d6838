"""C99 emitter: <name>.h, <name>.c, example_main.c, Makefile, CMakeLists.txt."""

from __future__ import annotations

import math

from ibismc_sym.codegen.finite_guard import finite_guard
from ibismc_sym.codegen.law import LawExpressions
from ibismc_sym.codegen.law_symbols import B_MIN, LAW_OUTPUTS
from ibismc_sym.codegen.preamble import preamble
from ibismc_sym.codegen.printers import CPrinter, float_literal, series_context
from ibismc_sym.core import interface
from ibismc_sym.core.symbols import CHI, ETA, KAPPA, R, X, Z
from ibismc_sym.core.templating import render
from ibismc_sym.synthesis.estimators import EstimatorDesign

__all__ = ["body_lines", "guard_terms", "param_members", "context", "estimator_build_context", "render_c"]

def body_lines(le: LawExpressions, printer: CPrinter) -> tuple[list[str], list[str], list[dict]]:
    """The C statements of the law, shared by <name>_law and the fast path of <name>_step.

    Parameters
    ----------
    le : LawExpressions
        The controller's CSE'd stages.
    printer : CPrinter
        Maps the input symbols to their C names (`q[i]`, `chi[i]`, `ref[i]`, `p->...`) and
        records the libm functions used.

    Returns
    -------
    x_lines : list of str
        ``const <name>_real`` declarations of the x stage's temporaries and of the x_i that are
        not a copy of q (x1, x2 are then temporaries of the law stage).
    temp_lines : list of str
        ``const <name>_real`` declarations of the law stage's temporaries.
    outputs : list of dict
        One per law output, in `interface.LAW_OUTPUTS` order: ``macro`` (of `<NAME>_Y_<macro>`),
        ``local`` (the step's name for the value, ``y_<macro in lower case>``), ``text`` (its C
        expression) and ``comment`` (its name, for the outputs of the law stage; empty for x1..x4).
    """
    real = f"{le.name}_real"
    used = _used_temporaries(le)
    x_lines = [f"const {real} {printer.doprint(sym)} = {printer.doprint(e)};" for sym, e in le.x_stage.temps
               if sym in used]
    x_lines += [f"const {real} x{i + 1} = {printer.doprint(e)};" for i, e in enumerate(le.x_stage.reduced)
                if e != X[i]]  # the others are temporaries of the law stage
    temp_lines = [f"const {real} {printer.doprint(sym)} = {printer.doprint(e)};" for sym, e in le.law_stage.temps
                  if sym in used]
    texts = [f"x{i + 1}" for i in range(4)] + [printer.doprint(e) for e in le.law_stage.reduced]
    comments = [""] * 4 + list(LAW_OUTPUTS)
    outputs = [{"macro": o.macro, "local": _step_local(o), "text": text, "comment": comment}
               for o, text, comment in zip(interface.LAW_OUTPUTS, texts, comments)]
    return x_lines, temp_lines, outputs


def _used_temporaries(le: LawExpressions) -> set:
    """The temporaries of both stages that an output reads, directly or through another temporary:
    the C declares no other (an unread variable is dead code, MISRA C:2012 rule 2.2)."""
    temps = [*le.x_stage.temps, *le.law_stage.temps]
    needed = set().union(*(e.free_symbols for e in (*le.x_stage.reduced, *le.law_stage.reduced)))
    for sym, e in reversed(temps):
        if sym in needed:
            needed |= e.free_symbols
    return {sym for sym, _ in temps if sym in needed}


def guard_terms(le: LawExpressions, printer: CPrinter) -> list[str]:
    """The C terms of the step's one isfinite() (`finite_guard`): the law's sink values, the inputs
    and gains they do not cover, the parameters the law does not read, and dt.

    Parameters
    ----------
    le : LawExpressions
        The controller's CSE'd stages.
    printer : CPrinter
        The law's printer (the step names its inputs as the law does).

    Returns
    -------
    list of str
    """
    guard = finite_guard(le)
    terms = [_step_local(o) for o in interface.LAW_OUTPUTS if o.name in guard.outputs]
    inputs = [*le.q_symbols, *CHI, Z, *R[:5], *le.param_symbols]
    terms += [printer.doprint(s) for s in inputs if s not in guard.covered]
    law_symbols = {"kappa": KAPPA, "eta": ETA, "b_min": (B_MIN,)}
    for f in interface.TUNING_FIELDS:
        if f.name in law_symbols:
            terms += [printer.doprint(s) for s in law_symbols[f.name][:f.length] if s not in guard.covered]
        else:
            terms += _field_members(f)
    return terms + ["dt"]


def _step_local(o: interface.LawOutput) -> str:
    """The name of a law output's value inside <name>_step (the template names them alike)."""
    return f"y_{o.macro.lower()}"


def _field_members(field: interface.Field) -> list[str]:
    """The C expressions of a parameter struct field's entries: p->name or p->name[i]."""
    if field.length == 1:
        return [f"p->{field.name}"]
    return [f"p->{field.name}[{i}]" for i in range(field.length)]


def param_members(le: LawExpressions) -> list[str]:
    """Every entry of <name>_params as a C expression, in struct order.

    Parameters
    ----------
    le : LawExpressions

    Returns
    -------
    list of str
        p->m, ..., p->kappa[0], ..., p->lqr_k[3].
    """
    return [f"p->{n}" for n in le.param_names] + [m for f in interface.TUNING_FIELDS for m in _field_members(f)]


def context(le: LawExpressions) -> dict:
    """The variables of the C templates (controller.h/.c, example_main.c, Makefile, CMakeLists.txt).

    Every number is printed by `float_literal` (shortest round-trip decimal).

    Parameters
    ----------
    le : LawExpressions
        The controller's expressions, names, parameter defaults and limits.

    Returns
    -------
    dict
        name and NAME, the preambles, the parameter struct (params, tuning_defaults), the
        limits, the domain checks, the output indices and status bits of the interface, the
        bodies x_lines, temp_lines and law_outputs (`body_lines`), the terms of the step's
        finiteness test (`guard_terms`), every parameter entry (`param_members`), the libm
        functions used (fabs always) and the operation counts after and before CSE.
    """
    printer = CPrinter(le.name, le.symbol_names(q="q[{i}]", chi="chi[{i}]", ref="ref[{i}]", param="p->{n}",
                                                kappa="p->kappa[{i}]", eta="p->eta[{i}]"), own_atanh=True,
                       sign_function=True)
    x_lines, temp_lines, outputs = body_lines(le, printer)
    width = max(len(n) for n in le.param_names) if le.param_names else 0
    functions = sorted(printer.used_functions | {"fabs"})
    own_atanh_only = sorted(printer.own_atanh_functions - set(functions))
    defaults = dict(zip(le.flat_param_names, le.flat_param_defaults))
    return {
        "name": le.name, "NAME": le.upper,
        "preamble_c": preamble(le, "c"), "preamble_sh": preamble(le, "#"),
        "params": [{"name": n, "value_text": float_literal(v), "pad": max(1, 16 - len(n))}
                   for n, v in zip(le.param_names, le.param_values)],
        "tuning_defaults": {f.name: [float_literal(defaults[n]) for n in f.flat_names()]
                            for f in interface.TUNING_FIELDS},
        "u_limit_text": float_literal(le.u_limit), "b_min_text": float_literal(le.b_min),
        "state_limit_text": float_literal(le.state_limit),
        "q_names": list(le.q_names),
        "example_q": [f"({le.name}_real){float_literal(v)}" for v in le.example_q],
        "domain": [{"index": d.index, "name": d.name, "low_text": float_literal(d.low),
                    "high_text": float_literal(d.high)} for d in le.domain],
        "y_names": [{"index": i, "macro": o.macro, "doc": o.doc, "pad": max(1, 18 - len(o.macro) - len(str(i)))}
                    for i, o in enumerate(interface.LAW_OUTPUTS)],
        "status_bits": [{"name": s.name, "value": int(s), "doc": interface.STATUS_DOC.get(s, "")}
                        for s in interface.STATUS_MEMBERS],
        "tuning_fields": interface.TUNING_FIELDS, "state_fields": interface.STATE_FIELDS,
        "output_fields": interface.OUTPUT_FIELDS,
        "x_lines": x_lines, "temp_lines": temp_lines, "law_outputs": outputs,
        "guard_terms": guard_terms(le, printer), "param_values": param_members(le), "functions": functions,
        "x_ops": le.x_stage.ops_after, "law_ops": le.law_stage.ops_after,
        "law_ops_before": le.law_stage.ops_before, "param_width": width, "singular": le.singular,
        "uses_sign": printer.uses_sign, "own_atanh_only": own_atanh_only,
        "g_series": series_context(le.g_series),
    }



def estimator_build_context(design: EstimatorDesign | None, le: LawExpressions) -> dict | None:
    """What the example and the build files need of a declared estimator (None: no estimator).

    Parameters
    ----------
    design : EstimatorDesign or None
    le : LawExpressions

    Returns
    -------
    dict or None
        kind, n_y, the measured signals' names and, per measured signal, the example's reading
        of q0 (``text``, a C expression: an encoder's count times its step where the signal has a
        resolution, and ``comment``).
    """
    if design is None:
        return None
    real = f"{le.name}_real"
    reads = []
    for i, res in zip(design.measured, design.resolution):
        if res > 0:  # an encoder's count at q0 times its step
            count = math.floor(float(le.example_q[i]) / res + 0.5)
            reads.append({"text": f"({real}){count}*({real}){float_literal(res)}",
                          "comment": f"{le.q_names[i]}: {count} counts of {float_literal(res)}"})
        else:
            reads.append({"text": f"({real}){float_literal(float(le.example_q[i]))}",
                          "comment": f"{le.q_names[i]}"})
    return {"kind": design.kind, "n_y": design.n_y, "y_names": [le.q_names[i] for i in design.measured],
            "reads": reads}


def render_c(le: LawExpressions, estimator: EstimatorDesign | None = None) -> dict[str, str]:
    """File name -> text of the C sources and build files.

    Parameters
    ----------
    le : LawExpressions
        The controller's expressions.
    estimator : EstimatorDesign, optional
        The model's declared estimator: the example calls `<name>_init_measured` and
        `<name>_step_measured`, and the Makefile and CMakeLists.txt build `<name>_estimator.c`
        into the library (the estimator's own files come from ibismc_sym.codegen.estimator).

    Returns
    -------
    dict of str to str
        <name>.h, <name>.c, example_main.c, Makefile and CMakeLists.txt.
    """
    ctx = {**context(le), "estimator": estimator_build_context(estimator, le)}
    return {
        f"{le.name}.h": render("controller.h.j2", **ctx),
        f"{le.name}.c": render("controller.c.j2", **ctx),
        "example_main.c": render("example_main.c.j2", **ctx),
        "Makefile": render("Makefile.j2", **ctx),
        "CMakeLists.txt": render("CMakeLists.txt.j2", **ctx),
    }
