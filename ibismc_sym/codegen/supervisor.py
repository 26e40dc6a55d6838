"""The swing-up supervisor as generated code: ``<name>_supervisor.h``, ``.c`` and ``.py``.

    files = render_supervisor(synthesis, law, enter, leave)

Rendered from their own templates (templates/supervisor.h.j2, supervisor.c.j2) beside the law's
``<name>.c``, which stays as it is: ``<name>_step_supervised`` computes what
ibismc_sym.controllers.supervisor.Supervisor computes (the swing-up law, the mode rule with
hysteresis, the balance law ``<name>_init`` / ``<name>_step`` at and after the hand-over), in the
same order of operations, so that the two agree to rounding. E, b and the input map's c and s are
printed with the parameters' values of the model file substituted; one source builds in both precisions
(``-D<NAME>_SINGLE``), no allocation, no recursion, no state outside the caller's structs.  The
Python module (templates/supervisor.py.j2) is the same computation in the same order.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

from ibismc_sym.codegen.law import law_expressions
from ibismc_sym.codegen.preamble import preamble
from ibismc_sym.codegen.printers import CPrinter, PyPrinter, float_literal
from ibismc_sym.core import interface
from ibismc_sym.core.templating import render
from ibismc_sym.synthesis.swing_up import SwingUpLaw

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["render_supervisor", "SUPERVISOR_FLAGS", "sup_vector"]

# name, value, meaning: the supervisor's status bits, as ibismc_sym.core.interface defines them
SUPERVISOR_FLAGS = tuple((str(f.name), int(f), interface.SUPERVISOR_FLAG_DOC[f])
                         for f in interface.SupervisorFlag if f)


def sup_vector(law: SwingUpLaw, enter: Sequence[float], leave: Sequence[float]) -> list[float]:
    """The supervisor's flat parameter vector (interface.supervisor_flat_names order): the law's
    numbers and the region's boxes, what ``<name>_sup_default_params`` sets.

    Parameters
    ----------
    law : SwingUpLaw
    enter, leave : sequence of 4 floats
        The hand-over region's boxes.

    Returns
    -------
    list of float
    """
    values = {"gain": law.gain, "energy": law.target, "limit": law.limit, "centering": law.centering,
              "pump": law.pump, **{f"enter{i + 1}": v for i, v in enumerate(enter)},
              **{f"leave{i + 1}": v for i, v in enumerate(leave)}, "adapt": law.adapt, "band": law.band,
              "coast": law.coast}
    return [float(values[n]) for n in interface.supervisor_flat_names()]


def render_supervisor(synthesis: Synthesis, law: SwingUpLaw, enter: Sequence[float],
                      leave: Sequence[float]) -> dict[str, str]:
    """File name -> text of the supervisor's C.

    Parameters
    ----------
    synthesis : Synthesis
        The certified synthesis whose ``<name>.c`` is the balance law.
    law : SwingUpLaw
        The swing-up law (ibismc_sym.synthesis.swing_up.swing_up_law).
    enter, leave : sequence of 4 floats
        The hand-over region's boxes (ibismc_sym.analysis.handover.handover_region).

    Returns
    -------
    dict of str to str
        ``<name>_supervisor.h``, ``<name>_supervisor.c`` and ``<name>_supervisor.py`` (the same as
        plain Python, standard library only).
    """
    le = law_expressions(synthesis)
    m = synthesis.model
    names = {s: f"w[{i}]" for i, s in enumerate(m.state_symbols)}
    printer = CPrinter(f"{le.name}_sup", names)
    energy_c, rate_c = printer.doprint(law.energy), printer.doprint(law.rate_gain)
    offset_c, slope_c = printer.doprint(law.input_offset), printer.doprint(law.input_slope)
    functions = sorted(printer.used_functions | {"fabs", "fmod", "fmin", "fmax"})
    ctx = {
        "name": le.name, "NAME": le.name.upper(), "preamble_c": preamble(le, "c"),
        "pendulum": m.state_names.index(law.pendulum), "driven": m.state_names.index(law.driven),
        "flags": [{"name": n, "value": v, "doc": d} for n, v, d in SUPERVISOR_FLAGS],
        "sup_fields": interface.SUPERVISOR_PARAM_FIELDS, "SWING": interface.SUP_SWING,
        "BALANCE": interface.SUP_BALANCE,
        "informational": int(interface.INFORMATIONAL_STATUS), "functions": functions,
        "energy_c": energy_c, "rate_c": rate_c, "offset_c": offset_c, "slope_c": slope_c,
        "gain": float_literal(law.gain), "energy": float_literal(law.target), "limit": float_literal(law.limit),
        "centering": float_literal(law.centering), "pump": float_literal(law.pump),
        "enter": [float_literal(v) for v in enter], "leave": [float_literal(v) for v in leave],
        "outputs": [{"name": n, "real": r, "doc": d} for n, r, d in interface.SUPERVISOR_OUTPUTS],
        "adapt_state": [{"name": n, "real": r, "doc": d} for n, r, d in interface.SUPERVISOR_ADAPT_STATE],
    }
    flat = [float_literal(v) for v in sup_vector(law, enter, leave)]
    assignments = interface.param_assignments(interface.SUPERVISOR_PARAM_FIELDS)
    ctx["sup_defaults"] = [(member, flat[i]) for member, i in assignments]
    k = 0
    sup_py = []
    for f in interface.SUPERVISOR_PARAM_FIELDS:  # the Python module's PARAMS: a box as a tuple
        sup_py.append({"name": f.name, "value": flat[k] if f.length == 1 else f"({', '.join(flat[k:k + f.length])})"})
        k += f.length
    ctx["sup_py"] = sup_py
    py = PyPrinter(names, numpy=False)
    ctx.update(preamble_py=preamble(le, "#"), energy_py=py.doprint(law.energy), rate_py=py.doprint(law.rate_gain),
               offset_py=py.doprint(law.input_offset), slope_py=py.doprint(law.input_slope))
    return {f"{le.name}_supervisor.h": render("supervisor.h.j2", **ctx),
            f"{le.name}_supervisor.c": render("supervisor.c.j2", **ctx),
            f"{le.name}_supervisor.py": render("supervisor.py.j2", **ctx)}
