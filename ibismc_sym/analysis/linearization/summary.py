"""The IBISMC's and the LQR's linearizations as the reports hold them (synthesis.json, metrics.json)."""

from __future__ import annotations

from typing import Any

from ibismc_sym.analysis.linearization.linearize import closed_loop_linearization, lqr_linearization
from ibismc_sym.analysis.linearization.loop import LinearizationError
from ibismc_sym.analysis.linearization.modes import slowest_mode_warning
from ibismc_sym.core.cache import per_synthesis
from ibismc_sym.core.outputs import json_ready
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["linearization_dict"]


@per_synthesis
def linearization_dict(s: Synthesis) -> dict[str, Any]:
    """The closed loop linearized at the equilibrium, IBISMC and LQR.

    Eigenvalues, slowest time constant, smallest damping ratio and a warning when the slowest
    mode is slower than the simulation; numbers rounded to 8 significant digits so the file
    does not depend on the last bits of the eigenvalue solver (the independent derivation of A
    is checked in the test suite, `ibismc_sym.analysis.linearization.sympy_jacobian`).  Computed once
    per synthesis.

    Parameters
    ----------
    s : Synthesis

    Returns
    -------
    dict
        ``{"ibismc": ..., "lqr": ...}``, each the linearization's JSON without A, or ``{"error": text}``.
    """
    out: dict[str, Any] = {}
    for name, make in (("ibismc", closed_loop_linearization), ("lqr", lqr_linearization)):
        try:
            lin = make(s)
        except (LinearizationError, ValueError, ArithmeticError) as err:
            out[name] = {"error": str(err)}
            continue
        entry = json_ready(lin.to_json(), digits=8)
        entry.pop("A", None)  # the eigenvalues say it; A is in the Python API
        entry["warning"] = slowest_mode_warning(lin, s.model.simulation.duration)
        out[name] = entry
    return out
