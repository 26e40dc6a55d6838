"""What the synthesis writes: synthesis.json, derivation.md and timings.json.

synthesis.json and derivation.md depend only on the model file and the tool's version:
two runs give byte-identical files (no timings, no absolute paths), so the committed
example output stays as it is when the example is run again. The stage timings, which
differ from run to run, go to timings.json beside them.
"""

from __future__ import annotations

__all__ = ["DERIVATION_TEMPLATE", "DERIVATION_MAX_OPS", "SIDE_FILE", "derivation_markdown",
           "derivation_side_text", "roles_sentences", "shown_path", "synthesis_dict", "residual_bound",
           "timings_dict", "write_synthesis"]

import math
import os
from pathlib import Path
from typing import Any

import sympy

from ibismc_sym.analysis.linearization.summary import linearization_dict, sampled_dict
from ibismc_sym.core import paper
from ibismc_sym.core.cache import per_synthesis
from ibismc_sym.core.escaping import markdown_text
from ibismc_sym.core.outputs import write_atomic, write_json
from ibismc_sym.core.symbols import X
from ibismc_sym.core.templating import environment
from ibismc_sym.core.version import __version__
from ibismc_sym.model.display import latex
from ibismc_sym.model.roles import statement
from ibismc_sym.model.types import Model
from ibismc_sym.reports.gains_report import gains_dict
from ibismc_sym.synthesis.friction import friction_effects
from ibismc_sym.synthesis.stages import Synthesis

DERIVATION_TEMPLATE = "reports/derivation.md.j2"


def _s(expr: sympy.Expr) -> str:
    """sympy-parsable text (str of a sympy expression is valid sympify input)."""
    return str(expr)


# An expression of derivation.md with more operations than this is shown by its size, and given in
# full (sympy's text, not LaTeX, which costs seconds at that size) in derivation-full.txt.  The bundled
# examples' largest shown is 152 (x4* of ball_and_beam_friction): they are shown whole.
DERIVATION_MAX_OPS = 300
SIDE_FILE = "derivation-full.txt"


class _BoundedTex:
    """LaTeX of the small expressions; for a large one a summary, its text kept for the side file."""

    def __init__(self, model: Model) -> None:
        self.model = model
        self.side: list[str] = []

    def __call__(self, expr: sympy.Expr) -> str:
        if not isinstance(expr, sympy.Basic):  # a name or a number: as sympy.latex prints it
            return latex(self.model, expr)
        size = sympy.count_ops(expr)
        if size <= DERIVATION_MAX_OPS:
            return latex(self.model, expr)
        self.side.append(f"[{len(self.side) + 1}] ({size} operations)\n{expr}\n")
        return rf"\text{{[{len(self.side)}]: {size} operations, in full in {SIDE_FILE}}}"


def _mechanics_tex(model: Model) -> dict[str, Any] | None:
    """LaTeX of the `mechanics` section's derivation (ibismc_sym.model.mechanics) for derivation.md;
    None where the file gives `dynamics`."""
    d = model.mechanics
    if d is None:
        return None
    q = (model.unactuated.name, model.actuated.name)
    dots = {a: sympy.Symbol(rf"\ddot{{{sympy.latex(sympy.Symbol(n))}}}") for a, n in zip(d.accelerations, q)}
    lag = d.lagrangian
    def tex(e: sympy.Expr) -> str:
        return latex(model, e)
    return {
        "T": tex(lag.kinetic), "V": tex(lag.potential),
        "R": None if lag.dissipation == 0 else tex(lag.dissipation),
        "forces": [(latex(model, n), tex(f)) for n, f in lag.forces.items()],
        "inputs": [(latex(model, n), tex(f)) for n, f in lag.input_force.items()],
        "equations": [(tex(lhs.xreplace(dots)), tex(rhs)) for lhs, rhs in d.equations],
        "driven": latex(model, d.driven),
        "U": tex(d.transformed_input),
        "absorbed": None if d.absorbed == 0 else tex(d.absorbed),
    }


def roles_sentences(model: Model, derivation: bool = True) -> list[str]:
    """What derivation.md and report.md say of the roles: which coordinate takes which, why, what the
    other order gave, and the old form's note, in the file's names.

    Parameters
    ----------
    model : Model
    derivation : bool, optional
        Also say which of M11..M22 (derivation.md's section 1) is which coordinate's drift and gain.

    Returns
    -------
    list of str
        Sentences; none for a Model built without its roles.
    """
    roles = model.roles
    if roles is None:
        return []
    said = [statement(roles) + "."]
    if not roles.by_file:
        p1, p2 = roles.p1, roles.p2
        if derivation:
            said.append(f"So M11 and M12 below are {p1}'s drift and input gain, M21 and M22 {p2}'s "
                        f"(each acceleration is drift + gain (U + d)).")
        said += [f"The other order was tried first and does not hold: {r}." for r in roles.rejected]
    if roles.note:
        said.append(f"Note: {roles.note}.")
    return said


def shown_path(path: str) -> str:
    """The model file's path as the outputs show it: never absolute.

    A relative path is kept as given; an absolute one is shown relative to the current
    folder when the file is inside it, else by its file name alone. The outputs then do
    not depend on where the checkout lives, and do not reveal it.

    Parameters
    ----------
    path : str
        The path the model was loaded from (``Model.path``).

    Returns
    -------
    str
        The path to show, with "/" separators.
    """
    pure = Path(path)
    if not pure.is_absolute():
        return path
    try:
        return pure.relative_to(Path.cwd()).as_posix()
    except ValueError:
        return pure.name


def residual_bound(residual: float) -> float:
    """A numeric check's largest residual as the power of ten above it (0 stays 0, inf stays inf).

    The residual's own digits are round-off and differ with the machine's libm; its order of
    magnitude does not.

    Parameters
    ----------
    residual : float

    Returns
    -------
    float
    """
    if residual <= 0 or not math.isfinite(residual):
        return residual
    return float(10.0 ** math.ceil(math.log10(residual)))


def synthesis_dict(s: Synthesis) -> dict[str, Any]:
    """Everything the synthesis derived, as JSON-ready data (the content of synthesis.json).

    Expressions are sympy-parsable strings in the regular-form state x1..x4, the
    parameters and the design symbols.

    Parameters
    ----------
    s : Synthesis
        A completed synthesis.

    Returns
    -------
    dict
        Sections tool, model, regular_form, domain, assumptions, design, certificate and
        operation_counts; deterministic (no timings: see `timings_dict`).
    """
    m, rf, d = s.model, s.regular_form, s.design
    G_in_x = rf.G.subs(rf.p2, X[2])
    return {
        "tool": {"name": "ibismc-sym", "version": __version__},
        "model": {
            "name": m.name, "description": m.description, "path": shown_path(m.path),
            "coordinates": {"unactuated": {"name": m.unactuated.name, "velocity": m.unactuated.velocity},
                            "actuated": {"name": m.actuated.name, "velocity": m.actuated.velocity}},
            "parameters": dict(m.parameters),
            "dynamics": {k: _s(getattr(m, k)) for k in ("M11", "M12", "M21", "M22")},
            "input": {"transformed": m.transformed_input, "physical": m.physical_input,
                      "u": _s(m.physical_input_expr), "limit": m.input_limit},
            "case": m.case, "gains": dict(m.gains), "gains_source": m.gains_source, "switching": m.switching,
            "boundary_layer": m.boundary_layer,
            "reference": {m.reference_coordinate: _s(m.reference)},
        },
        "regular_form": {
            "G": _s(G_in_x), "G_prime": _s(rf.G_prime.subs(rf.p2, X[2])),
            "H1": _s(rf.H1), "H2": _s(rf.H2), "G2": _s(rf.G2),
            "H1d": _s(rf.H1d), "delta2": _s(rf.delta2),
            "x_of_q": [_s(e) for e in rf.q_to_x],
            "G_check": rf.G_check, "notes": list(rf.notes),
            **({"G_series": rf.G_series.as_dict()} if rf.G_series is not None else {}),
        },
        "domain": {"limits": {k: list(v) for k, v in s.domain.limits.items()},
                   "sampling_box": {k: list(v) for k, v in s.domain.box.items()}, "note": s.domain.note},
        "assumptions": [{"id": r.id, "status": r.status, "detail": r.detail} for r in s.assumptions],
        "design": {
            "case": d.case, "path": d.path,
            "x2_star": _s(d.x2_star), "x3_star": _s(d.x3_star), "zeta_star": _s(d.zeta_star),
            "x4_star": _s(d.x4_star),
            "e": [_s(e) for e in d.e], "sigma": _s(d.sigma), "b": _s(d.b), "U": _s(d.U),
            "z0": _s(-d.e[3]),
            "reference_chain": [_s(r) for r in d.reference_chain],
        },
        "certificate": [{"identity": c.identity, "holds": c.holds, "method": c.method,
                         "max_residual": residual_bound(c.max_residual)} for c in s.certificate],
        "operation_counts": {"U": s.operation_count_U(), "U_without_cse": int(sympy.count_ops(d.U))},
        "linearization": linearization_dict(s),
        "sampled": sampled_dict(s),
        "gains": gains_dict(s),
        "friction": _friction(s),
    }


@per_synthesis
def _friction(s: Synthesis) -> list[str]:
    """The friction sentences, once per synthesis (synthesis.json and derivation.md both show them)."""
    return friction_effects(s.model, s.regular_form)


def timings_dict(s: Synthesis) -> dict[str, Any]:
    """How long each stage of the synthesis took (the content of timings.json).

    Parameters
    ----------
    s : Synthesis
        A completed synthesis.

    Returns
    -------
    dict
        ``{"model": name, "stages_s": {stage: seconds}}``, stages in the order they ran,
        seconds rounded to 0.1 ms.
    """
    return {"model": s.model.name, "stages_s": {k: round(v, 4) for k, v in s.timings_s.items()}}


def derivation_markdown(s: Synthesis) -> str:
    """The derivation of the law in LaTeX, with the paper's equation numbers (derivation.md).

    Expressions of more than `DERIVATION_MAX_OPS` operations are shown by their size and numbered;
    `derivation_side_text` gives them in full.

    Parameters
    ----------
    s : Synthesis
        A completed synthesis.

    Returns
    -------
    str
        The Markdown text, rendered from the template derivation.md.j2.
    """
    return _derivation(s)[0]


def derivation_side_text(s: Synthesis) -> str | None:
    """The expressions derivation.md only summarizes, in full (derivation-full.txt), or None.

    Parameters
    ----------
    s : Synthesis
        A completed synthesis.

    Returns
    -------
    str or None
        One numbered entry per summarized expression, with its size and sympy's text of it.
    """
    return _derivation(s)[1]


@per_synthesis
def _derivation(s: Synthesis) -> tuple[str, str | None]:
    # Not codegen.render.render: that strips trailing blanks, and the text must keep the
    # model's description exactly as written.
    template = environment().get_template(DERIVATION_TEMPLATE)
    tex = _BoundedTex(s.model)
    text = template.render(
        m=s.model, rf=s.regular_form, d=s.design, s=s, path=shown_path(s.model.path),
        version=__version__, authors=", ".join(paper.AUTHORS), operation_count=s.operation_count_U(),
        tex=tex, name_tex=lambda name: latex(s.model, name),
        description=markdown_text(s.model.description or ""),
        friction=_friction(s), mechanics=_mechanics_tex(s.model),
        roles=[markdown_text(sentence) for sentence in roles_sentences(s.model)], sampled=sampled_dict(s))
    side = None
    if tex.side:
        side = (f"{s.model.name}: the expressions derivation.md shows by their size (more than "
                f"{DERIVATION_MAX_OPS} operations), in sympy's notation\n\n" + "\n".join(tex.side))
    return text, side


def write_synthesis(s: Synthesis, outdir: str | os.PathLike) -> Path:
    """Write synthesis.json, derivation.md and timings.json into OUTDIR/<name>/.

    Parameters
    ----------
    s : Synthesis
        A completed synthesis.
    outdir : str or os.PathLike
        The output folder; the model's folder in it is created when missing.

    Returns
    -------
    Path
        The folder OUTDIR/<name>.
    """
    folder = Path(outdir) / s.model.name
    folder.mkdir(parents=True, exist_ok=True)
    write_json(folder / "synthesis.json", synthesis_dict(s), digits=None)
    write_atomic(folder / "derivation.md", derivation_markdown(s))
    side = derivation_side_text(s)
    if side is not None:
        write_atomic(folder / SIDE_FILE, side)
    write_json(folder / "timings.json", timings_dict(s))
    return folder
