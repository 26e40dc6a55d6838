"""One run of the NMPC: its plan from sample to sample, and the record of its solves.

Each sample's NLP (ibismc_sym.controllers.nmpc_problem) is warm-started from the previous
sample's solution shifted one step: "nmpc" solves it with IPOPT to its tolerance; "nmpc-rti"
takes one SQP step from the shifted previous solution and multipliers (the real-time
iteration), its first sample's plan solved to convergence by IPOPT, as real-time iteration
is started.

A solve that fails (IPOPT's status not success, or a QP that fails, or a non-finite result) is
recorded: the step applies the previous plan's next input (shifted) where there is one, else
the failed iterate's first input, clipped to the bound, sets the FALLBACK status bit
(informational: the run goes on) and counts the failure.  Every solve's wall time (CasADi's
own timer of the solver call) is recorded; a solve longer than the sample period counts as
late.  The simulation applies each solve's input at its sample, as for every controller: the
time a solve takes is measured and reported, not simulated as a delay.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ibismc_sym.controllers.nmpc_problem import BLOCK, NX, NmpcProblem
from ibismc_sym.core import interface

__all__ = ["RunSolver"]

_SATURATED = int(interface.Status.SATURATED)
_FALLBACK = int(interface.Status.FALLBACK)
_NONFINITE = int(interface.Status.NONFINITE_INPUT)


@dataclass
class RunSolver:
    """One run's NMPC: its plan (the warm start) and the record of its solves.

    Parameters
    ----------
    problem : NmpcProblem
    params : numpy.ndarray
        The model parameters the controller is given (the nominal ones, in a fair test).
    u_limit : float
    w, lam_x, lam_g : numpy.ndarray, optional
        The last plan (the decision vector) and its multipliers; None before the first solve.
    times : list of float
        Every solve's wall time, s.
    cpu_times : list of float
        Every solve's processor time, s (CasADi's; what other processes on the machine do not change).
    failed : int
        Failed solves.
    iterations : int
        Solver iterations in all.
    ops : int
        Operations of the NLP functions evaluated in all (`NmpcProblem` counts them).
    messages : dict of str to int
        The solver's return statuses, counted.
    """

    problem: NmpcProblem
    params: np.ndarray
    u_limit: float
    w: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    lam_g: np.ndarray | None = None
    times: list[float] = field(default_factory=list)
    cpu_times: list[float] = field(default_factory=list)
    failed: int = 0
    iterations: int = 0
    ops: int = 0
    messages: dict[str, int] = field(default_factory=dict)

    def step(self, x0: np.ndarray, xr: np.ndarray) -> tuple[float, int]:
        """Solve at the state read; the input applied and its status bits.

        Parameters
        ----------
        x0, xr : numpy.ndarray
            The state read, the reference state.

        Returns
        -------
        tuple of (float, int)
        """
        pb = self.problem
        if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(xr))):
            return 0.0, _NONFINITE
        first = self.w is None
        if first:
            w0, lx, lg = pb.guess(x0), None, None
        else:
            assert self.w is not None
            w0 = NmpcProblem.shift(self.w, BLOCK)
            w0[:NX] = x0
            lx = None if self.lam_x is None else NmpcProblem.shift(self.lam_x, BLOCK)
            lg = None if self.lam_g is None else NmpcProblem.shift(self.lam_g, NX)
        use_rti = pb._rti is not None and not first
        solver = pb._rti if use_rti else pb._ipopt
        assert solver is not None
        res = pb.solve(solver, x0, xr, self.params, self.u_limit, w0, *((lx, lg) if use_rti else (None, None)))
        self.times.append(res["wall_s"])
        self.cpu_times.append(res["cpu_s"])
        self.iterations += res["iterations"]
        self.ops += res["ops"]
        self.messages[res["message"]] = self.messages.get(res["message"], 0) + 1
        status = 0
        if res["ok"]:
            self.w, self.lam_x, self.lam_g = res["w"], res["lam_x"], res["lam_g"]
            u = float(self.w[NX])
        else:
            self.failed += 1
            status |= _FALLBACK
            if self.w is not None:  # the previous plan, shifted: what it meant to apply now
                self.w = w0
                u = float(w0[NX])
            else:
                u = float(res["w"][NX]) if math.isfinite(res["w"][NX]) else 0.0
        lim = self.u_limit
        if lim > 0:
            if abs(u) >= lim * (1.0 - 1e-9):
                status |= _SATURATED
            u = min(max(u, -lim), lim)
        return u, status
