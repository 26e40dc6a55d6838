"""The certificate's V checked on the sampled nonlinear loop, over a grid of the domain near rest.

V = 1/2 (e1^2 + e2^2 + e3^2) + 1/2 (eta1 chi1^2 + eta2 chi2^2 + eta3 chi3^2) + 1/2 sigma^2
(docs/method.md, section 3.2), e and sigma as the generated law computes them.  At each grid
point w = (q, chi = 0, z = -e4), the start `<name>_init` gives (sigma = 0), two numbers are
compared:

* the continuous-time rate V' = dV/dw . f(w) along the closed loop (what the certificate's
  identities speak of), and
* the sampled step's change V(w_{k+1}) - V(w_k) over one period T: u held (zero-order hold),
  the nominal plant integrated by CasADi's fixed-step RK4 (RK4_STEPS a period), the
  integrators advanced by forward Euler as the generated step advances them.

Where V' < 0 the continuous-time claim holds at that point; the sampled loop keeps it there
where its step decreases V too.  Where V' >= 0 (the cross terms e2 delta2 and H12' e3 e4 not
dominated) the certificate claims nothing, sampled or not.
"""

from __future__ import annotations

import itertools
from typing import Any

import casadi as ca
import numpy as np

from ibismc_sym.analysis.linearization.equilibria import _equilibrium
from ibismc_sym.analysis.linearization.loop import _ibismc_loop, _param_vector, _reference
from ibismc_sym.core.cache import per_synthesis
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["NEAR_REST_FRACTION", "GRID_POINTS", "sampled_decrease"]

NEAR_REST_FRACTION = 0.1  # the grid spans this share of each state's half-range in the domain, about rest
GRID_POINTS = 5  # per physical state: 5^4 starts
UNBOUNDED_HALF_RANGE = 1.0  # the checks' box for a state the domain does not bound
RK4_STEPS = 20  # CasADi's fixed-step RK4 over the period: a 1e-4 relative step error at 100 Hz is 1e-16


@per_synthesis
def _functions(synthesis: Synthesis):
    """V(w, P, ref), V'(w, P, ref) and the held-input plant's ODE, as CasADi Functions."""
    loop = _ibismc_loop(synthesis)
    names = loop.names
    w, P, ref = ca.SX.sym("w", 8), ca.SX.sym("P", len(names)), ca.SX.sym("ref", 5)
    u, _, sigma, e, _ = loop.outputs(w, P, ref)
    etas = [P[names.index(f"eta{i}")] for i in (1, 2, 3)]
    V = 0.5 * (e[0] ** 2 + e[1] ** 2 + e[2] ** 2 + sigma ** 2) \
        + 0.5 * sum(eta * w[4 + i] ** 2 for i, eta in enumerate(etas))
    f = loop.F(w, P, ref, ca.DM.zeros(3))[0]
    Vf = ca.Function("V", [w, P, ref], [V, ca.dot(ca.gradient(V, w), f), u, ca.vertcat(*f[4:8].nz)])
    q, uh = ca.SX.sym("q", 4), ca.SX.sym("u")
    a = loop.acc(q, uh, P, ca.DM.zeros(3))
    ode = {"x": q, "p": ca.vertcat(uh, P), "ode": ca.vertcat(q[1], a[0], q[3], a[1])}
    return Vf, ode


def _grid(synthesis: Synthesis, rest: np.ndarray) -> np.ndarray:
    """(N, 4) physical states about rest: GRID_POINTS per state over the near-rest share of the domain."""
    m = synthesis.model
    axes = []
    for i, name in enumerate(m.state_names):
        lo, hi = m.domain.get(name, (-UNBOUNDED_HALF_RANGE, UNBOUNDED_HALF_RANGE))
        half = NEAR_REST_FRACTION * 0.5 * (float(hi) - float(lo))
        axes.append(rest[i] + np.linspace(-half, half, GRID_POINTS))
    pts = np.array(list(itertools.product(*axes)))
    return pts[np.any(np.abs(pts - rest[:4]) > 0, axis=1)]


def sampled_decrease(synthesis: Synthesis, period: float, params: dict[str, float] | None = None) -> dict[str, Any]:
    """V's decrease on the sampled loop over one period, beside V' of the continuous loop, on the grid.

    Parameters
    ----------
    synthesis : Synthesis
    period : float
        The controller period T, s.
    params : dict, optional
        Overrides of the generated code's flat parameters.

    Returns
    -------
    dict
        ``points`` (grid starts), ``continuous_decrease`` (starts with V' < 0),
        ``sampled_decrease`` (of those, the starts whose sampled step decreases V),
        ``sampled_share`` (their ratio), ``worst_ratio`` (the smallest (V_{k+1} - V_k) / (T V') over
        those: 1 where the sampled step matches the continuous rate, <= 0 where it fails),
        ``period_s`` and ``grid`` (its description).
    """
    loop = _ibismc_loop(synthesis)
    P = _param_vector(loop, params)
    ref, _ = _reference(synthesis)
    rest = _equilibrium(synthesis, loop, 8, P, ref, np.zeros(3))[0]
    Vf, ode = _functions(synthesis)
    qs = _grid(synthesis, rest)
    n = len(qs)
    W = np.zeros((8, n))
    W[:4] = qs.T
    W[4:7] = rest[4:7, None]
    e4 = np.asarray(loop.outputs.map(n)(W, P, ref)[3], dtype=float)[3]
    W[7] = -e4  # z = -e4: sigma = 0, as <name>_init starts
    Vm = Vf.map(n)
    V0, Vdot, u, rates = (np.asarray(v, dtype=float) for v in Vm(W, P, ref))
    step = ca.integrator("held", "rk", ode, 0.0, float(period), {"number_of_finite_elements": RK4_STEPS})
    pw = np.vstack([u.reshape(1, n), np.tile(P.reshape(-1, 1), (1, n))])
    q1 = np.asarray(step.map(n)(x0=W[:4], p=pw)["xf"], dtype=float)
    W1 = np.vstack([q1, W[4:] + period * rates.reshape(4, n)])
    V1 = np.asarray(Vm(W1, P, ref)[0], dtype=float).ravel()
    V0, Vdot = V0.ravel(), Vdot.ravel()
    claim = Vdot < 0
    kept = claim & (V1 < V0)
    ratio = (V1 - V0)[claim] / (period * Vdot[claim])
    half = [f"{name} +-{NEAR_REST_FRACTION * 0.5 * (hi - lo):.3g}"
            for name, (lo, hi) in ((nm, synthesis.model.domain.get(nm, (-UNBOUNDED_HALF_RANGE, UNBOUNDED_HALF_RANGE)))
                                   for nm in synthesis.model.state_names)]
    return {"period_s": float(period), "points": int(n), "continuous_decrease": int(claim.sum()),
            "sampled_decrease": int(kept.sum()),
            "sampled_share": float(kept.sum() / claim.sum()) if claim.any() else None,
            "worst_ratio": float(ratio.min()) if ratio.size else None,
            "grid": f"{GRID_POINTS} points per state over {', '.join(half)} about rest; chi = 0, z = -e4"}
