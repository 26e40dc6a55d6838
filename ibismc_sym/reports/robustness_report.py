"""The robustness report: robustness.md, robustness.json and the region-of-attraction map.

    result = robustness_tests(synthesis, quick=True)      # ibismc_sym.analysis.robustness_tests
    write_robustness_report(synthesis, result, folder)
    robustness_summary(result)                            # one line per test, as the CLI prints

Nothing here runs a controller: the tests (the IBISMC beside the LQR through the batch engine,
each estimator, the NMPC) are `ibismc_sym.analysis.robustness_tests`'.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

from ibismc_sym.analysis.robustness import OUTCOME_CLASSES, slowest_settling_rate
from ibismc_sym.analysis.robustness_tests import RobustnessResult
from ibismc_sym.core.outputs import write_atomic
from ibismc_sym.core.templating import render
from ibismc_sym.reports.plots import plot_outcome_maps

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["write_robustness_report", "robustness_markdown", "robustness_summary"]


def _num(v) -> str:
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.4g}"


def robustness_markdown(synthesis: Synthesis, result: RobustnessResult) -> str:
    """robustness.md, rendered from templates/reports/robustness.md.j2.

    Parameters
    ----------
    synthesis : Synthesis
    result : RobustnessResult

    Returns
    -------
    str
    """
    d = result.data
    return render("reports/robustness.md.j2", filters={"num": _num}, name=synthesis.model.name,
                  names=list(result.names), d=d, t=d["tests"], scale2=result.scale2, classes=OUTCOME_CLASSES)


def write_robustness_report(synthesis: Synthesis, result: RobustnessResult, folder: str | Path) -> list[Path]:
    """robustness_roa.png, robustness.json and robustness.md in `folder`.

    Parameters
    ----------
    synthesis : Synthesis
    result : RobustnessResult
        What `ibismc_sym.analysis.robustness_tests.robustness_tests` ran and found.
    folder : path
        OUTDIR/<name> (created when missing).

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    names = result.names
    g1, g2 = result.grid
    roa = plot_outcome_maps(g1, g2, result.classes, OUTCOME_CLASSES, (names[0], names[2]), result.scale2,
                            folder / "robustness_roa.png")
    write_atomic(folder / "robustness.json", json.dumps(result.data, indent=2) + "\n")
    write_atomic(folder / "robustness.md", robustness_markdown(synthesis, result))
    return [roa, folder / "robustness.json", folder / "robustness.md"]


def robustness_summary(result: RobustnessResult) -> list[str]:
    """One summary line per test: the shares that settle, the slowest rate that does, the noise's RMS u.

    Parameters
    ----------
    result : RobustnessResult

    Returns
    -------
    list of str
    """
    tests = result.data["tests"]
    roa = tests["region_of_attraction"]

    def slowest(c: str) -> str:
        rate = slowest_settling_rate(result.rates, tests["rates"][f"{c}_settled"])
        return "none" if rate is None else f"{rate:g} Hz"

    def quiet(c: str) -> str:
        n = tests["noise"][c]
        if n["u_rms"] is None or not math.isfinite(n["u_rms"]):
            return "does not complete"
        return f"{n['u_rms']:.3g}" + ("" if n["settled"] else " (not settled)")
    return [f"region of attraction: IBISMC {100 * roa['ibismc_settled_share']:.0f} % settle, "
            f"LQR {100 * roa['lqr_settled_share']:.0f} %",
            f"parameter error +-20 %: IBISMC {100 * tests['parameter_error']['ibismc_settled_share']:.0f} %, "
            f"LQR {100 * tests['parameter_error']['lqr_settled_share']:.0f} %",
            f"slowest rate that settles: IBISMC {slowest('ibismc')}, LQR {slowest('lqr')}",
            f"noise: RMS u IBISMC {quiet('ibismc')}, LQR {quiet('lqr')}"]
