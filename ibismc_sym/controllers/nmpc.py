"""The nonlinear MPC baseline as a controller: the model's exact equations, IPOPT or one SQP step a sample.

    problem = NmpcProblem(synthesis, NmpcOptions(horizon=40, period=0.02))
    ctrl = NmpcController(problem)                   # simulate's contract: reset(q, ref), step(q, ref, dt)
    law = NmpcArrayLaw(problem, param_names)         # the batch engine's contract (ibismc_sym.simulation.nmpc_engine)

The optimal control problem, its multiple shooting and its two solvers ("nmpc": IPOPT to
convergence; "nmpc-rti": one SQP step a sample) are ibismc_sym.controllers.nmpc_problem's;
one run's plan, warm starts, fallbacks on a failed solve and the record of its solves are
ibismc_sym.controllers.nmpc_run's.  This module gives them the two controller contracts: one
run at a time (`NmpcController`), or many runs over arrays (`NmpcArrayLaw`), each run with
its own `RunSolver`.
"""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from ibismc_sym.controllers.kind import ControllerKind, Make
from ibismc_sym.controllers.nmpc_problem import NMPC_VARIANTS, NX, NmpcOptions, NmpcProblem
from ibismc_sym.controllers.nmpc_run import RunSolver
from ibismc_sym.core import interface

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

# With the controllers, the names of the NLP (ibismc_sym.controllers.nmpc_problem) and of one run's
# solver (ibismc_sym.controllers.nmpc_run) that were defined here before they had modules of their own.
__all__ = ["NMPC_VARIANTS", "NmpcOptions", "NmpcProblem", "RunSolver", "NmpcController", "NmpcArrayLaw", "KINDS"]

_NONFINITE = int(interface.Status.NONFINITE_INPUT)


def _x_ref(ref: Sequence[float] | np.ndarray) -> np.ndarray:
    """x_r = (r0, r1, 0, 0): the LQR's reference state."""
    return np.array([float(ref[0]), float(ref[1]), 0.0, 0.0])


class NmpcController:
    """The NMPC with `simulate`'s controller contract (reset, step; u, U, sigma, e, x, b, status).

    Parameters
    ----------
    problem : NmpcProblem
    params : mapping, optional
        Model parameter values replacing the nominal ones the controller is given, and
        ``u_limit``.
    """

    def __init__(self, problem: NmpcProblem, params: Mapping[str, float] | None = None):
        self.name = "NMPC" if problem.options.variant == "nmpc" else "NMPC (RTI)"
        self.problem = problem
        values = dict(zip(problem.param_names, problem.nominal))
        values.update({k: float(v) for k, v in (params or {}).items() if k in values})
        self._params = np.array([values[n] for n in problem.param_names])
        self._u_limit = float((params or {}).get("u_limit", problem.u_limit))
        self.run: RunSolver | None = None
        self.u = self.U = self.sigma = 0.0
        self.b = math.inf
        self.e: Sequence[float] = [0.0] * NX
        self.x: Sequence[float] = [0.0] * NX
        self.status = 0

    @property
    def period(self) -> float:
        """Its own sample period, s (the NLP's shooting interval)."""
        return float(self.problem.options.period)

    def reset(self, q: Sequence[float], ref: Sequence[float] | None = None) -> int:
        """A new run: no plan yet; returns the status."""
        self.run = RunSolver(self.problem, self._params, self._u_limit)
        finite = all(math.isfinite(float(v)) for v in q)
        self.status = 0 if finite else _NONFINITE
        return self.status

    def step(self, q: Sequence[float], ref: Sequence[float] | None = None, dt: float = 0.0) -> float:
        """Solve at q (dt is the engine's; the NMPC's period is its own); returns u."""
        assert self.run is not None, "reset() first"
        r = ref if ref is not None else (0.0,) * 5
        qa = np.array([float(v) for v in q])
        xr = _x_ref(r)
        self.u, self.status = self.run.step(qa, xr)
        self.e = [float(v) for v in qa - xr]
        self.U, self.x = self.problem.outputs(qa, self.u, self._params)
        return self.u


class NmpcArrayLaw:
    """The NMPC with the batch engine's `ArrayController` contract, one `RunSolver` per run.

    The engine's controller state is a one-tuple of run ids (the result rows), which the
    engine's selection of the active runs carries along; the solvers are looked up by id.

    Parameters
    ----------
    problem : NmpcProblem
    param_names : sequence of str
        The engine's controller parameter vector's names (the LQR's: the model parameters,
        k1..k4, u_limit); the NMPC reads the model parameters and u_limit from it.
    """

    def __init__(self, problem: NmpcProblem, param_names: Sequence[str]):
        self.problem = problem
        names = list(param_names)
        self._cols = [names.index(n) for n in problem.param_names]
        self._ulim = names.index("u_limit")
        self.runs: dict[int, RunSolver] = {}
        self._rows = np.zeros(0, dtype=int)

    def begin(self, rows: np.ndarray) -> None:
        """The result rows of the group about to run (its runs' ids).

        Parameters
        ----------
        rows : numpy.ndarray
        """
        self._rows = np.asarray(rows, dtype=int)

    def reset(self, P, q: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, ...]:
        """A fresh solver per run of the group; the state is the runs' ids."""
        K = np.shape(q)[1]
        for i in range(K):
            params = np.array([float(np.broadcast_to(P[j], (K,))[i]) for j in self._cols])
            u_limit = float(np.broadcast_to(P[self._ulim], (K,))[i])
            self.runs[int(self._rows[i])] = RunSolver(self.problem, params, u_limit)
        return (self._rows.astype(float),)

    def step(self, P, q: np.ndarray, ref: np.ndarray, state: tuple[np.ndarray, ...], dt: float):
        """Each active run's solve; the outputs (u, U, sigma, b, e, x, status) and the state unchanged."""
        ids = state[0]
        K = ids.size
        u, status = np.zeros(K), np.zeros(K, dtype=int)
        e = np.zeros((NX, K))
        for i in range(K):
            xr = _x_ref(ref[:, i])
            x0 = np.asarray(q[:, i], dtype=float)
            u[i], status[i] = self.runs[int(ids[i])].step(x0, xr)
            e[:, i] = x0 - xr
        nan = np.full(K, np.nan)
        return {"u": u, "U": nan, "sigma": np.zeros(K), "b": np.full(K, np.inf), "e": e,
                "x": np.full((NX, K), np.nan), "status": status}, state


def _make(variant: str) -> Make:
    def make(synthesis: Synthesis, backend: str = "python", workdir: str | os.PathLike | None = None,
             params: Mapping[str, float] | None = None, single: bool = False) -> NmpcController:
        del backend, workdir, single  # CasADi and IPOPT solve it in this process, in double precision
        return NmpcController(NmpcProblem(synthesis, NmpcOptions(variant=variant)), params)
    return make


def _details(synthesis: Synthesis, controller: Any, t: np.ndarray, q: np.ndarray) -> dict:
    """The record of the run's solves: how many, failed, late (beyond the period), their times."""
    opts = controller.problem.options
    times = np.asarray(controller.run.times) if controller.run is not None else np.zeros(0)
    failed = controller.run.failed if controller.run is not None else 0
    return {"options": opts.describe(), "solves": int(times.size), "failed": int(failed),
            "late": int(np.sum(times > opts.period)), "median_s": float(np.median(times)) if times.size else None,
            "max_s": float(times.max()) if times.size else None}


KINDS = (
    ControllerKind(name="nmpc", rank=30, title="NMPC", label="NMPC (IPOPT)",
                   style={"color": "#6a3d9a", "lw": 1.4, "ls": (0, (5, 1, 1, 1))}, make=_make("nmpc"),
                   details=_details, own_period=True),
    ControllerKind(name="nmpc-rti", rank=31, title="NMPC (RTI)", label="NMPC (RTI)",
                   style={"color": "#b15928", "lw": 1.2, "ls": (0, (1, 1))}, make=_make("nmpc-rti"),
                   details=_details, own_period=True),
)
