"""A Synthesis shown in a notebook (Jupyter's rich display): the regular form, the assumptions'
verdicts, the certificate and the gains."""

from __future__ import annotations

from typing import Any

from ibismc_sym.core.escaping import markdown_text
from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.model.display import latex

Synthesis = Any  # ibismc_sym.synthesis.stages.Synthesis, which shows itself through this module (no import back)

__all__ = ["synthesis_markdown"]


def synthesis_markdown(s: Synthesis) -> str:
    """The synthesis as Markdown with LaTeX: what Jupyter shows for a Synthesis.

    Parameters
    ----------
    s : Synthesis

    Returns
    -------
    str
    """
    m, rf = s.model, s.regular_form

    def tex(e: object) -> str:
        return latex(m, e)
    proved = sum(c.holds for c in s.certificate)
    lines = [f"**Synthesis of `{m.name}`**: case {m.case}, switching {m.switching}, the law singular where "
             f"$|b| < b_{{min}}$ handled by `{m.singular}`", "",
             f"Regular form: $x_1 = {tex(rf.q_to_x[0])}$, $x_2 = {tex(rf.q_to_x[1])}$, $x_3 = {tex(rf.p2)}$, "
             "$x_4 = \\dot x_3$", "",
             f"$$G = {tex(rf.G)},\\quad H_1 = {tex(rf.H1)},\\quad H_2 = {tex(rf.H2)},\\quad G_2 = {tex(rf.G2)}$$", "",
             "| assumption | verdict | why |", "|---|---|---|",
             *(f"| {r.id} | {r.status} | {markdown_text(r.detail)} |" for r in s.assumptions), "",
             f"Certificate: {proved} of {len(s.certificate)} Lyapunov identities hold.", "",
             "Gains: " + ", ".join(f"{g} = {m.gains.get(g, 0.0):.6g}" for g in GAIN_NAMES)]
    return "\n".join(lines) + "\n"
