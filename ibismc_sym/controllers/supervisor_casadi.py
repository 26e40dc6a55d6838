"""The swing-up supervisor with its step in CasADi (ibismc_sym.codegen.casadi_supervisor), as a controller.

    sup = CasadiSupervisor(synthesis, law, region)
    u = sup.step(q, ref, dt)      # sup.mode, sup.flags, sup.energy_value, sup.status

Each sample the `supervisor` Function gives the mode, the flags, E and u (the pumping law's, or
the IBISMC's from the integral state the balance controller holds, its init's at the hand-over);
the balance controller, the generated module's with the CasADi law (backend "casadi"), is reset
at the hand-over and stepped while balancing, which advances its integrators and gives its
status, the part of the C step that is not in a graph.  Where that status has a bit the graph
does not model (singular, the LQR fallback, a non-finite value) u is the step's; else it is the
graph's (the same to rounding: both evaluate the CasADi law).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from ibismc_sym.codegen.casadi_supervisor import sup_vector, supervisor_function
from ibismc_sym.codegen.law import law_expressions
from ibismc_sym.controllers.ibismc import make_controller
from ibismc_sym.controllers.supervisor import SWING, HandOverRegion, SwingLaw, wrap
from ibismc_sym.core import interface
from ibismc_sym.synthesis.swing_up import SwingUpLaw

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["CasadiSupervisor", "GRAPH_FREE_STATUS"]

# The balance step's bits whose u the graph does not give (its status logic): the step's u is used.
GRAPH_FREE_STATUS = (interface.Status.SINGULAR | interface.Status.FALLBACK | interface.Status.NONFINITE_INPUT
                     | interface.Status.BAD_PARAMS)


class CasadiSupervisor:
    """The supervisor of a synthesis's model, its step a CasADi Function.

    Parameters
    ----------
    synthesis : Synthesis
    law : SwingUpLaw
    region : HandOverRegion

    Attributes
    ----------
    mode, flags, status : int
        The mode that ran, the supervisor's flags (interface.SupervisorFlag) and the balance
        law's status at the last step (0 while swinging).
    energy_value : float
        E at the last step (0 where it was not finite).
    u : float
    pendulum_index : int
    law : SwingLaw
        The swing-up law's numbers (as `ibismc_sym.controllers.supervisor.Supervisor` holds them).
    adapt_state : numpy.ndarray
        The swing-up law's own state (interface.SUPERVISOR_ADAPT_STATE: shift, rate_sign, armed).
    """

    def __init__(self, synthesis: Synthesis, law: SwingUpLaw, region: HandOverRegion):
        m = synthesis.model
        self._f = supervisor_function(synthesis, law)
        self._sup = np.array(sup_vector(law, region.enter, region.leave))
        self._params = np.array([float(v) for v in law_expressions(synthesis).flat_param_defaults])
        self.balance = make_controller(synthesis, "casadi")
        self.pendulum_index = m.state_names.index(law.pendulum)
        # the law's numbers as the Python supervisor holds them (simulation.swing_up_run reads driven_index)
        self.law = SwingLaw.of(law, m.state_names)
        self.region = region
        self.mode, self.flags, self.status, self.energy_value, self.u = SWING, 0, 0, 0.0, 0.0
        self._balance_status = 0
        self.adapt_state = np.zeros(len(interface.SUPERVISOR_ADAPT_STATE))  # shift, rate_sign, armed

    def reset(self, q: Sequence[float], ref: Sequence[float] | None = None) -> int:
        """Start swinging.

        Parameters
        ----------
        q : sequence of floats
            Unused (the mode rule reads q at the first step).
        ref : sequence of floats, optional
            Unused.

        Returns
        -------
        int
            0.
        """
        self.mode, self.flags, self.status, self._balance_status = SWING, 0, 0, 0
        self.adapt_state = np.zeros(len(interface.SUPERVISOR_ADAPT_STATE))
        return 0

    def step(self, q: Sequence[float], ref: Sequence[float] | None, dt: float) -> float:
        """One sample.

        Parameters
        ----------
        q : sequence of 4 floats
        ref : sequence of floats or None
            r0..r4 (None: 0).
        dt : float

        Returns
        -------
        float
            u.
        """
        r = [0.0] * 5 if ref is None else [float(v) for v in list(ref)[:5]]
        fault = 1.0 if self.mode == interface.SUP_BALANCE and interface.is_fault(self._balance_status) else 0.0
        balance: Any = self.balance  # the generated module's Controller: its integral state chi, z
        chi = np.array([float(v) for v in balance.chi])
        mode, flags, u, energy, _, _, adapt = self._f(float(self.mode), fault, np.array([float(v) for v in q]), chi,
                                                      float(balance.z), np.array(r), float(dt), self._params,
                                                      self._sup, self.adapt_state)
        self.adapt_state = np.array(adapt, dtype=float).reshape(-1)
        self.mode, self.flags = int(float(mode)), int(float(flags))
        self.energy_value, self.u = float(energy), float(u)
        self.status = 0
        if self.flags & interface.SupervisorFlag.HANDED_OVER:
            self.balance.reset(self._wrapped(q), r)
        if self.mode == interface.SUP_BALANCE:
            u_step = float(self.balance.step(self._wrapped(q), r, float(dt)))
            self.status = self._balance_status = int(self.balance.status)
            if self.status & GRAPH_FREE_STATUS:
                self.u = u_step
        else:
            self._balance_status = 0
        return self.u if math.isfinite(self.u) else 0.0

    def _wrapped(self, q: Sequence[float]) -> list[float]:
        w = [float(v) for v in q]
        w[self.pendulum_index] = wrap(w[self.pendulum_index])
        return w
