"""The twisting SOSMC baseline (a stand-in for Riachy et al. 2008): its kind, and Levant's
conditions on its gains along a run.

Its law is `ibismc_sym.synthesis.baseline_laws.sosmc_law`: a sliding surface s = c1 e1 + c2 x2 +
c3 x3 + x4 with a triple pole, and the twisting algorithm v' = -r1 sign(s) - r2 sign(s').
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import sympy

from ibismc_sym.controllers.baselines import baseline_kind
from ibismc_sym.core.symbols import T, X
from ibismc_sym.synthesis.baseline_laws import TwistingGains, sosmc_law, surface, surface_slope

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["KIND", "gain_conditions", "twisting_disturbance_rate"]


def gain_conditions(synthesis: Synthesis, C: float, gains: TwistingGains | None = None) -> dict:
    """Levant's sufficient conditions for finite-time convergence of s = s' = 0 of the twisting SOSMC.

    Parameters
    ----------
    synthesis : Synthesis
    C : float
        A bound of |phi|, the time derivative of the disturbance as it enters s'
        (e.g. from `twisting_disturbance_rate`).
    gains : TwistingGains, optional
        Default `TwistingGains()`.

    Returns
    -------
    dict
        C, r1, r2, and the booleans "r1 > r2 + C" and "r2 > C".
    """
    g = gains or TwistingGains()
    del synthesis  # the conditions are on the gains alone
    return {"C": C, "r1": g.r1, "r2": g.r2, "r1 > r2 + C": bool(g.r1 > g.r2 + C), "r2 > C": bool(g.r2 > C)}


def twisting_disturbance_rate(synthesis: Synthesis, t: np.ndarray, q: np.ndarray,
                              gains: TwistingGains | None = None) -> float:
    """C estimated along a run: max |d/dt| of the disturbance as it enters s' (finite differences).

    A disturbance d on the unactuated coordinate's channel enters s' as c2 d; one on the
    actuated channel as (1 - c2 G'(x3)) d, since it reaches x2' through -G' d and x4' as d.
    The model's own parameter values are used.

    Parameters
    ----------
    synthesis : Synthesis
        Supplies the model's disturbance and the regular form (q -> x, G').
    t : numpy.ndarray
        (n,) the run's sample times.
    q : numpy.ndarray
        (n, 4) its state at them.
    gains : TwistingGains, optional
        The SOSMC's gains (its surface), default `TwistingGains()`.

    Returns
    -------
    float
        max |phi(t_k+1) - phi(t_k)| / (t_k+1 - t_k) over the run, ignoring NaN; 0 if the model
        has no disturbance or the run a single sample.
    """
    m = synthesis.model
    to_q = dict(zip(X, synthesis.regular_form.q_to_x))
    qs = list(m.state_symbols)
    subs = m.parameter_values()
    _, c2, _ = surface((gains or TwistingGains()).pole, surface_slope(synthesis))
    gp = synthesis.regular_form.G_prime
    expr = sympy.Integer(0)
    for name, d in m.simulation.disturbance.items():
        d = sympy.sympify(d).xreplace(to_q)
        expr += c2 * d if name == m.unactuated.name else (1 - c2 * gp) * d
    if expr == 0:
        return 0.0
    f = sympy.lambdify([*qs, T], expr.subs(subs).xreplace({m.symbol("t"): T}), modules="numpy")
    vals = np.asarray(f(q[:, 0], q[:, 1], q[:, 2], q[:, 3], t), dtype=float) * np.ones(len(t))
    rate = np.abs(np.diff(vals) / np.diff(t))
    return float(np.nanmax(rate)) if rate.size else 0.0


def _details(synthesis: Synthesis, controller: Any, t: np.ndarray, q: np.ndarray) -> dict:
    C = twisting_disturbance_rate(synthesis, t, q)
    p = controller.params
    return {"surface": {"c1": p["c1"], "c2": p["c2"], "c3": p["c3"], "pole": TwistingGains().pole},
            "gain_conditions": gain_conditions(synthesis, C)}


KIND = baseline_kind("sosmc", sosmc_law, rank=10, title="SOSMC*", label="SOSMC (twisting stand-in)",
                     style={"color": "#d1495b", "lw": 1.4, "ls": "--"}, details=_details, compared_by_default=True)
