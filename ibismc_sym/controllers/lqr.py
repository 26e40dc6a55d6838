"""The LQR baseline: the Riccati gain of the plant linearized at rest, u = -K (q - q_ref), clamped.

Its law is `ibismc_sym.synthesis.baseline_laws.lqr_law` with the weights of
`ibismc_sym.synthesis.lqr`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ibismc_sym.controllers.baselines import baseline_kind
from ibismc_sym.synthesis.baseline_laws import lqr_law
from ibismc_sym.synthesis.lqr import lqr_design

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["KIND"]


def _details(synthesis: Synthesis, controller: Any, t: np.ndarray, q: np.ndarray) -> dict:
    design = lqr_design(synthesis)
    return {"K": list(design.K), "Q": list(design.weights.Q), "R": design.weights.R,
            "closed_loop_poles": [[float(p.real), float(p.imag)] for p in design.poles]}


KIND = baseline_kind("lqr", lqr_law, rank=20, title="LQR", label="LQR",
                     style={"color": "#2e8b57", "lw": 1.4, "ls": "-."}, details=_details, compared_by_default=True)
