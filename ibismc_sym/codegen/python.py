"""Python emitter: <name>.py, a module that imports only the standard library and numpy."""

from __future__ import annotations

from ibismc_sym.codegen.law import LawExpressions
from ibismc_sym.codegen.preamble import preamble
from ibismc_sym.codegen.printers import PyPrinter, float_literal, series_context
from ibismc_sym.core import interface
from ibismc_sym.core.escaping import python_text
from ibismc_sym.core.symbols import X
from ibismc_sym.core.templating import render

__all__ = ["body", "context", "render_python"]


def body(le: LawExpressions, numpy: bool) -> list[str]:
    """The Python statements of the raw law: the regular-form state, the law, the return.

    Parameters
    ----------
    le : LawExpressions
        The controller's CSE'd stages.
    numpy : bool
        Print for numpy arrays (``np.sin``, ``np.sign``, ...) instead of floats (``math.sin``,
        the module's ``_sign`` and ``_fmax``).

    Returns
    -------
    list of str
        Assignments of the temporaries and of the x_i that are not a copy of q, then
        ``return (x1, x2, x3, x4, <law outputs>)`` in the order of the interface's outputs.
        The names they read (``q0``.., ``chi1``.., ``z``, ``r0``.., ``p_<name>``, ``kappa1``..,
        ``eta1``..) are bound by the template.
    """
    printer = PyPrinter(le.symbol_names(q="q{i}", chi="chi{j}", ref="r{i}", param="p_{n}",
                                        kappa="kappa{j}", eta="eta{j}"), numpy=numpy)
    lines = [f"{printer.doprint(sym)} = {printer.doprint(e)}" for sym, e in le.x_stage.temps]
    lines += [f"x{i + 1} = {printer.doprint(e)}" for i, e in enumerate(le.x_stage.reduced) if e != X[i]]
    lines += [f"{printer.doprint(sym)} = {printer.doprint(e)}" for sym, e in le.law_stage.temps]
    outs = [f"x{i + 1}" for i in range(4)] + [printer.doprint(e) for e in le.law_stage.reduced]
    lines.append("return (" + ", ".join(outs) + ")")
    return lines


def context(le: LawExpressions) -> dict:
    """The variables of the template controller.py.j2.

    Parameters
    ----------
    le : LawExpressions
        The controller's expressions, names, parameter defaults and limits.

    Returns
    -------
    dict
        name and NAME, the preamble and description, the flat parameter vector's names and
        defaults, the unpacking order of that vector, the domain checks, the scalar and array
        bodies (`body`), the interface's outputs and status bits, the case and the switching.
    """
    # the flat names bind the gains; b_min as p_b_min, the name the law's expressions print for it
    tuning = [n for f in interface.TUNING_FIELDS for n in f.flat_names()]
    unpack = [f"p_{n}" for n in le.param_names] + [f"p_{n}" if n == "b_min" else n for n in tuning]
    return {
        "name": le.name, "NAME": le.upper, "preamble_py": preamble(le, "#"),
        "description": python_text(le.description),
        "flat_names": list(le.flat_param_names),
        "flat_defaults": [float_literal(v) for v in le.flat_param_defaults],
        "model_params": list(le.param_names),
        "q_names": list(le.q_names),
        "domain": [(d.index, float_literal(d.low), float_literal(d.high), d.name) for d in le.domain],
        "unpack": unpack,
        "scalar_body": body(le, numpy=False),
        "array_body": body(le, numpy=True),
        "outputs": interface.LAW_OUTPUTS,
        "status_bits": [{"name": s.name, "value": int(s)} for s in interface.STATUS_MEMBERS],
        "informational_status": int(interface.INFORMATIONAL_STATUS),
        "case": le.case, "switching": le.switching, "singular": le.singular,
        "g_series": series_context(le.g_series),
    }


def render_python(le: LawExpressions) -> dict[str, str]:
    """File name -> text of the Python controller module.

    Parameters
    ----------
    le : LawExpressions
        The controller's expressions.

    Returns
    -------
    dict of str to str
        The one entry <name>.py.
    """
    return {f"{le.name}.py": render("controller.py.j2", **context(le))}
