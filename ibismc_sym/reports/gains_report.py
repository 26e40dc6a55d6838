"""The gains and the LQR weights as the reports show them: where the gains came from and, where the
synthesis proposed them, the LQR poles, the targets beside the poles achieved (synthesis.json,
report.md, derivation.md)."""

from __future__ import annotations

from typing import Any

from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.synthesis.gain_proposal import PLACED_TOLERANCE, SIGMA_MULTIPLE, Z_MULTIPLE
from ibismc_sym.synthesis.lqr import lqr_weights
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["gains_dict", "pole_text"]


def pole_text(p: complex) -> str:
    """A pole as ``-1.577-0.4073j`` (4 significant digits).

    Parameters
    ----------
    p : complex

    Returns
    -------
    str
    """
    return f"{p.real:.4g}" + (f"{p.imag:+.4g}j" if p.imag else "")


def _pole(p: complex) -> dict[str, float]:
    return {"re": float(p.real), "im": float(p.imag)}


def gains_dict(s: Synthesis) -> dict[str, Any]:
    """The gains' section of synthesis.json: their source, the LQR weights and, for proposed gains,
    how they were found.

    Parameters
    ----------
    s : Synthesis

    Returns
    -------
    dict
        source ("file" or "proposed"), gains, lqr_weights (Q by name, R, where each came from) and,
        where proposed, proposal: the LQR's eight poles, the targets and the poles achieved
        (matched one to one), what each target is, the poles left out, the integral time, the
        largest relative miss and whether it is within the tolerance, how kappa5 was chosen, notes.
    """
    m = s.model
    w = lqr_weights(m)
    out: dict[str, Any] = {
        "source": "proposed" if m.gains_source == "proposed" else "file",
        "gains": {n: float(m.gains[n]) for n in GAIN_NAMES},
        "lqr_weights": {"Q": dict(zip(m.state_names, w.Q)), "R": w.R, "integral_time_s": w.integral_time,
                        "sources": list(w.sources)},
    }
    p = s.gain_proposal
    if p is not None:
        out["proposal"] = {
            "lqr_poles": [_pole(v) for v in p.lqr_poles],
            "targets": [{"role": r, "target": _pole(t), "achieved": _pole(a)}
                        for r, t, a in zip(p.roles, p.targets, p.achieved)],
            "left_out": [_pole(v) for v in p.left_out],
            "integral_time_s": p.integral_time,
            "sigma_multiple": SIGMA_MULTIPLE, "z_multiple": Z_MULTIPLE,
            "largest_relative_miss": p.residual, "tolerance": PLACED_TOLERANCE, "placed": p.placed,
            "switching_gain": p.switching, "notes": list(p.notes),
        }
    return out
