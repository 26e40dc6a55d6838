"""The closed loop linearized at its equilibrium, and its steady state under constant disturbances.

IBISMC: the state is w = (q, chi, z) -- the physical state (p1, p1', p2, p2'), the
integrators chi1..chi3 and the integral-sliding state z -- and the continuous-time loop is

    q'   = (p1', p1''(q, u), p2', p2''(q, u))       the model's own equations (nominal)
    chi' = (e1, e2, e3),   z' = eta4 e4              the controller's integrators
    u    = law(q, chi, z, ref)                       the generated code (CasADi `law`), clamped

The Jacobian A = df/dw is taken by CasADi's algorithmic differentiation of that graph, and
checked against an independent one: sympy's derivatives of the design expressions
(synthesis.design e1..e4 and U, the regular form's x(q), the input map and the plant), composed
by the chain rule at the equilibrium.

The switching term kappa4 kappa5 switch(sigma) / b enters A by its derivative as used:

* sat(sigma/phi), tanh(sigma/phi): the boundary layer's slope 1/phi at sigma = 0 (sat: 0 outside
  the layer);
* sign(sigma): its derivative is 0 wherever sigma != 0; at sigma = 0 -- where the undisturbed
  equilibrium lies -- the discontinuous term is excluded.  A then describes the loop without it;
  the sampled loop chatters in a band that kappa5 sets.

LQR (ibismc_sym.synthesis.lqr): the state is q, u = -K (q - q_ref), clamped; the check is
A_plant - B K with (A_plant, B) from sympy (ibismc_sym.synthesis.lqr.plant_linearization).

Constant disturbances: d is added to the unactuated acceleration p1'', to the actuated one p2'',
or "matched", to U through the input channel (p1'' += M12 d, p2'' += M22 d).  The steady state is
the loop's equilibrium with d, found by Newton's method from the linearization's guess
w0 - A^-1 (df/dd) d.  With integral action (eta1 > 0) that equilibrium has e1 = x1 - r = 0
exactly, since chi1' = e1 must vanish; the design regulates x1 = p1 - G(p2), not p1, so the
unactuated coordinate keeps the structural offset G(p2*) - G(0) where p2* is the tilt that
holds the disturbance.  The LQR has no integral action and keeps an offset in both.

One job per module, each importing only those before it:

| module | job |
|---|---|
| `loop` | the closed loops as CasADi Functions (built once per synthesis), `LinearizationError` |
| `modes` | the `Linearization` result and its modal analysis, `slowest_mode_warning` |
| `equilibria` | the loop at rest by Newton's method, smooth or sliding |
| `sympy_check` | the independent Jacobian from sympy (`sympy_jacobian`, for the test suite) |
| `linearize` | `closed_loop_linearization`, `lqr_linearization` |
| `steady_state` | the steady states under a constant disturbance, `structural_floor` |
| `response` | the simulated response to a constant disturbance (`disturbance_response`) |
| `sampled` | the sampled loop at rest (zero-order hold, Euler integrators), `largest_stable_period` |
| `sampled_decrease` | the certificate's V on the sampled nonlinear loop over a grid near rest |
| `summary` | the reports' linearizations (`linearization_dict`), the sampled-data statement (`sampled_dict`) |
"""

from ibismc_sym.analysis.linearization.linearize import closed_loop_linearization, lqr_linearization
from ibismc_sym.analysis.linearization.loop import CONTROLLERS, LinearizationError
from ibismc_sym.analysis.linearization.modes import Linearization, slowest_mode_warning
from ibismc_sym.analysis.linearization.response import DisturbanceResponse, disturbance_response
from ibismc_sym.analysis.linearization.sampled import largest_stable_period
from ibismc_sym.analysis.linearization.steady_state import (
    SteadyState,
    disturbance_steady_state,
    disturbance_steady_states,
    structural_floor,
)
from ibismc_sym.analysis.linearization.summary import linearization_dict, sampled_dict
from ibismc_sym.analysis.linearization.sympy_check import sympy_jacobian
from ibismc_sym.model.scenarios import CHANNELS

__all__ = ["CHANNELS", "CONTROLLERS", "Linearization", "LinearizationError", "SteadyState", "DisturbanceResponse",
           "closed_loop_linearization", "lqr_linearization", "sympy_jacobian", "slowest_mode_warning",
           "disturbance_steady_state", "disturbance_steady_states", "structural_floor",
           "disturbance_response", "linearization_dict", "sampled_dict", "largest_stable_period"]
