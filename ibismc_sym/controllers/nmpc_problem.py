"""The nonlinear MPC's optimal control problem: multiple shooting of the model's exact equations.

The optimal control problem at each sample, from the state x0 read at the sample:

    min  sum_{k<N} h ((x_k - x_r)' Q (x_k - x_r) + R u_k^2) + (x_N - x_r)' P (x_N - x_r)
    s.t. x_0 = x0,  x_{k+1} = F(x_k, u_k)  (k < N),  |u_k| <= u_limit,  x_k in the domain (k >= 1)

with h the NMPC's sample period, Q and R the LQR baseline's weights (the same quadratic cost
the LQR minimizes, sampled), P the LQR's Riccati matrix (its cost to go at rest; the terminal
cost) and x_r = (r0, r1, 0, 0) the reference read at the sample, held over the horizon.  F is
RK4 over one period, `rk4_steps` steps, of the model's nominal accelerations in the physical
input u held (ibismc_sym.synthesis.dynamics, without the model's disturbance: the controller
does not know it, as neither the IBISMC nor the LQR does); the model parameters enter as
NLP parameters, so one solver serves every parameter set, and the controller is given the
nominal values while the plant may run drawn ones.  The decision vector is
(x_0, u_0, x_1, u_1, ..., x_N) (multiple shooting).

Two variants: "nmpc" solves every sample's NLP with IPOPT (CasADi's bundled build, MUMPS) to
its tolerance; "nmpc-rti" takes one SQP step per sample (CasADi's `sqpmethod`, its QP by
`qrqp`, exact Hessian of the Lagrangian, convexified), the real-time iteration.  `NmpcProblem`
builds the NLP and both solvers once per model; how a run warm-starts them, sample after
sample, is ibismc_sym.controllers.nmpc_run's.  The NLP's functions are evaluated by CasADi's
virtual machine: compiled to C (CasADi's jit, gcc -O1) they ran about 2.5 times faster on the
cart-pendulum, at six minutes of compiling per model, so the comparisons use the uncompiled
solver and say so.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import casadi as ca
import numpy as np
import sympy

from ibismc_sym.codegen.casadi_export import SympyToCasadi
from ibismc_sym.synthesis.conditions import domain_checker
from ibismc_sym.synthesis.dynamics import input_maps, plant_accelerations
from ibismc_sym.synthesis.lqr import LQRWeights, lqr_weights, riccati_cost

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["NMPC_VARIANTS", "NX", "BLOCK", "NmpcOptions", "NmpcProblem"]

NMPC_VARIANTS = ("nmpc", "nmpc-rti")
NX = 4  # q = (p1, p1', p2, p2')
BLOCK = NX + 1  # (x_k, u_k) in the decision vector


@dataclass(frozen=True)
class NmpcOptions:
    """The NMPC's settings; each default is what the comparisons state.

    Parameters
    ----------
    horizon : int, optional
        N, samples in the horizon.
    period : float, optional
        h, the NMPC's sample period, s; the horizon is N h.
    rk4_steps : int, optional
        RK4 steps per period in the prediction (the plant's own, ibismc_sym.simulation.plant.DEFAULT_SUBSTEPS).
    variant : {"nmpc", "nmpc-rti"}, optional
        IPOPT to convergence, or one SQP step per sample.
    max_iter : int, optional
        IPOPT's iteration limit (a solve that reaches it has failed).
    tol : float, optional
        IPOPT's tolerance.
    max_wall_s : float, optional
        IPOPT's wall-time limit per solve (None: none; a solve that reaches it has failed).
    weights : LQRWeights, optional
        Q and R; default (None) the LQR baseline's, the model's design.lqr (set by `NmpcProblem`).
    """

    horizon: int = 40
    period: float = 0.02
    rk4_steps: int = 4
    variant: str = "nmpc"
    max_iter: int = 100
    tol: float = 1e-8
    max_wall_s: float | None = None
    weights: LQRWeights | None = None

    def describe(self) -> str:
        """One line for a report's header.

        Returns
        -------
        str
        """
        how = ("IPOPT to tol %g (at most %d iterations%s), warm-started from the shifted previous solution"
               % (self.tol, self.max_iter, "" if self.max_wall_s is None else f", {self.max_wall_s:g} s")
               if self.variant == "nmpc" else
               "one SQP step per sample (sqpmethod, qrqp), from the shifted previous solution and multipliers")
        cost = ("Q and R the LQR baseline's" if self.weights is None else
                f"Q = diag{tuple(self.weights.Q)}, R = {self.weights.R:g}")
        return (f"{self.variant}: horizon {self.horizon} x {1e3 * self.period:g} ms = {self.horizon * self.period:g} s"
                f" at {1.0 / self.period:g} Hz, multiple shooting, RK4 ({self.rk4_steps} steps a period) of the "
                f"nominal model; {cost}, terminal cost the LQR's Riccati P; {how}")


class NmpcProblem:
    """The NLP of one model, built once (solvers and index arrays); see the module docstring.

    Parameters
    ----------
    synthesis : Synthesis
    options : NmpcOptions, optional

    Attributes
    ----------
    param_names : tuple of str
        The model parameters, the order of the NLP's parameter vector after x0 and x_r.
    terminal : numpy.ndarray
        (4, 4) P, the terminal cost's matrix.
    Q : numpy.ndarray
        (4, 4) the stage cost's matrix (diagonal).
    limits : tuple of (int, float, float)
        The domain's state bounds: (index in q, low, high).
    """

    def __init__(self, synthesis: Synthesis, options: NmpcOptions | None = None):
        opt = options or NmpcOptions()
        if opt.variant not in NMPC_VARIANTS:
            raise ValueError(f"unknown NMPC variant {opt.variant!r}; choose one of {', '.join(NMPC_VARIANTS)}")
        if opt.horizon < 1 or not (opt.period > 0) or opt.rk4_steps < 1:
            raise ValueError("the NMPC needs horizon >= 1, period > 0 and rk4_steps >= 1")
        if opt.weights is None:  # the one source of LQR weights: the model's design.lqr (Bryson's rule)
            opt = dataclasses.replace(opt, weights=lqr_weights(synthesis.model))
        self.options = opt
        m = synthesis.model
        self.param_names = tuple(str(p) for p in m.parameter_symbols)
        self.nominal = np.array([float(m.parameters[n]) for n in self.param_names])
        self.u_limit = float(m.input_limit or 0.0)
        assert opt.weights is not None  # set above
        self.Q = np.diag(np.asarray(opt.weights.Q, dtype=float))
        self.R = float(opt.weights.R)
        self.terminal = riccati_cost(synthesis, opt.weights)
        _, lims = domain_checker(synthesis)
        names = m.state_names
        self.limits = tuple((names.index(n), float(lo), float(hi)) for n, (lo, hi) in lims.items())
        self.dynamics = self._dynamics(synthesis)
        self._build_nlp()
        self._ipopt = self._solver("nmpc")
        self._rti = self._solver("nmpc-rti") if opt.variant == "nmpc-rti" else None
        self._U_of_u, self._x_of_q = self._outputs(synthesis)
        self._op_counts: dict[int, dict[str, int]] = {}

    # --- building ---------------------------------------------------------------------------
    def _dynamics(self, synthesis: Synthesis) -> ca.Function:
        """f(q, u, params) -> q', the model's nominal equations in the physical input, as CasADi."""
        m = synthesis.model
        a1, a2 = plant_accelerations(synthesis, with_disturbance=False)
        q = ca.SX.sym("q", NX)
        u = ca.SX.sym("u")
        p = ca.SX.sym("p", len(self.param_names))
        env = {**{s: q[i] for i, s in enumerate(m.state_symbols)}, m.symbol(m.physical_input): u,
               **{s: p[i] for i, s in enumerate(m.parameter_symbols)}}
        to_ca = SympyToCasadi(env)
        return ca.Function("f", [q, u, p], [ca.vertcat(q[1], to_ca(a1), q[3], to_ca(a2))])

    def _outputs(self, synthesis: Synthesis):
        """U(q, u, params) and the regular form's x(q, params), for the reports' records."""
        m = synthesis.model
        _, U_of_u, _, usym = input_maps(synthesis)
        args = [*m.state_symbols, usym, *m.parameter_symbols]
        U = sympy.lambdify(args, sympy.sympify(U_of_u), modules="math")
        x = sympy.lambdify([*m.state_symbols, *m.parameter_symbols], list(synthesis.regular_form.q_to_x),
                           modules="math")
        return U, x

    def _build_nlp(self) -> None:
        opt = self.options
        N, h, M = opt.horizon, opt.period, opt.rk4_steps
        q, u = ca.SX.sym("q", NX), ca.SX.sym("u")
        p = ca.SX.sym("p", len(self.param_names))
        x, dt = q, h / M
        for _ in range(M):  # RK4 with u held: the plant's own integrator
            k1 = self.dynamics(x, u, p)
            k2 = self.dynamics(x + dt / 2 * k1, u, p)
            k3 = self.dynamics(x + dt / 2 * k2, u, p)
            k4 = self.dynamics(x + dt * k3, u, p)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.step_function = ca.Function("F", [q, u, p], [x])
        w = ca.SX.sym("w", BLOCK * N + NX)
        par = ca.SX.sym("par", 2 * NX + len(self.param_names))
        x0, xr, mp = par[:NX], par[NX:2 * NX], par[2 * NX:]
        Q, P = ca.DM(self.Q), ca.DM(self.terminal)
        xs = [w[BLOCK * k:BLOCK * k + NX] for k in range(N + 1)]
        us = [w[BLOCK * k + NX] for k in range(N)]
        J: Any = 0
        g = [xs[0] - x0]
        for k in range(N):
            e = xs[k] - xr
            J = J + h * (ca.dot(e, ca.mtimes(Q, e)) + self.R * us[k] ** 2)
            g.append(xs[k + 1] - self.step_function(xs[k], us[k], mp))
        eN = xs[N] - xr
        J = J + ca.dot(eN, ca.mtimes(P, eN))
        self.nlp = {"x": w, "p": par, "f": J, "g": ca.vertcat(*g)}
        self.n_w, self.n_g = int(w.numel()), NX * (N + 1)
        self.u_index = np.array([BLOCK * k + NX for k in range(N)])

    def _solver(self, variant: str) -> ca.Function:
        opt = self.options
        if variant == "nmpc":
            ipopt: dict[str, Any] = {"print_level": 0, "sb": "yes", "max_iter": int(opt.max_iter),
                                     "tol": float(opt.tol)}
            if opt.max_wall_s is not None:
                ipopt["max_wall_time"] = float(opt.max_wall_s)
            return ca.nlpsol("nmpc", "ipopt", self.nlp, {"ipopt": ipopt, "print_time": False, "error_on_fail": False,
                                                        "record_time": True})
        return ca.nlpsol("nmpc_rti", "sqpmethod", self.nlp, {
            "qpsol": "qrqp", "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False,
                                               "error_on_fail": False},
            "max_iter": 1, "print_header": False, "print_iteration": False, "print_status": False,
            "print_time": False, "error_on_fail": False, "record_time": True, "convexify_strategy": "eigen-clip"})

    # --- solving ----------------------------------------------------------------------------
    def bounds(self, u_limit: float) -> tuple[np.ndarray, np.ndarray]:
        """lbx, ubx: |u_k| <= u_limit (none where u_limit <= 0), the domain's bounds on x_1..x_N.

        Parameters
        ----------
        u_limit : float

        Returns
        -------
        tuple of numpy.ndarray
        """
        N = self.options.horizon
        lb, ub = np.full(self.n_w, -np.inf), np.full(self.n_w, np.inf)
        if u_limit > 0:
            lb[self.u_index], ub[self.u_index] = -u_limit, u_limit
        for j, lo, hi in self.limits:
            at = np.array([BLOCK * k + j for k in range(1, N + 1)])
            lb[at], ub[at] = lo, hi
        return lb, ub

    def guess(self, x0: np.ndarray) -> np.ndarray:
        """The first sample's initial guess: x0 held, u = 0.

        Parameters
        ----------
        x0 : numpy.ndarray

        Returns
        -------
        numpy.ndarray
        """
        w = np.zeros(self.n_w)
        for k in range(self.options.horizon + 1):
            w[BLOCK * k:BLOCK * k + NX] = x0
        return w

    @staticmethod
    def shift(v: np.ndarray, block: int) -> np.ndarray:
        """`v` one block on (the first dropped, the last repeated): the shifted warm start.

        Parameters
        ----------
        v : numpy.ndarray
        block : int
            The length of one sample's entries.

        Returns
        -------
        numpy.ndarray
        """
        out = np.empty_like(v)
        out[:-block] = v[block:]
        out[-block:] = v[-block:]
        return out

    def solve(self, solver: ca.Function, x0: np.ndarray, xr: np.ndarray, params: np.ndarray, u_limit: float,
              w0: np.ndarray, lam_x0: np.ndarray | None = None, lam_g0: np.ndarray | None = None) -> dict:
        """One solver call.

        Parameters
        ----------
        solver : casadi.Function
        x0, xr : numpy.ndarray
            The state read and the reference state.
        params : numpy.ndarray
            The model parameters, `param_names` order.
        u_limit : float
        w0, lam_x0, lam_g0 : numpy.ndarray
            The initial guess and multipliers.

        Returns
        -------
        dict
            w, lam_x, lam_g (numpy arrays), ok, wall_s, iterations, message.
        """
        lbx, ubx = self.bounds(u_limit)
        args: dict[str, Any] = {"x0": w0, "p": np.concatenate([x0, xr, params]), "lbx": lbx, "ubx": ubx,
                                "lbg": 0.0, "ubg": 0.0}
        if lam_x0 is not None:
            args["lam_x0"], args["lam_g0"] = lam_x0, lam_g0
        start = time.perf_counter()
        sol = solver(**args)
        wall = time.perf_counter() - start
        st = solver.stats()
        w = np.asarray(sol["x"]).ravel()
        finite = bool(np.all(np.isfinite(w)))
        if solver is self._ipopt:
            ok = bool(st.get("success", False)) and finite
        else:  # one SQP step "fails" to converge by design: what must succeed is its QP
            ok = finite and st.get("return_status") != "Search_Direction_Becomes_Too_Small" and _qp_ok(st)
        return {"w": w, "lam_x": np.asarray(sol["lam_x"]).ravel(), "lam_g": np.asarray(sol["lam_g"]).ravel(),
                "ok": ok, "wall_s": float(st.get("t_wall_total", wall)), "iterations": int(st.get("iter_count", 0)),
                "message": str(st.get("return_status", "")), "ops": self._ops(solver, st),
                "cpu_s": float(st.get("t_proc_total", math.nan))}

    def _ops(self, solver: ca.Function, stats: Mapping) -> int:
        """The elementary operations of the NLP functions the solve evaluated (CasADi's instruction
        counts times the calls): derivatives only, the solver's own linear algebra not counted."""
        counts = self._op_counts.setdefault(id(solver), {})
        total = 0
        for key, calls in stats.items():
            if not key.startswith("n_call_nlp") or not calls:
                continue
            name = key[len("n_call_"):]
            if name not in counts:
                try:
                    counts[name] = int(solver.get_function(name).n_instructions())
                except RuntimeError:
                    counts[name] = 0
            total += int(calls) * counts[name]
        return total

    def outputs(self, q: Sequence[float] | np.ndarray, u: float, params: np.ndarray) -> tuple[float, list[float]]:
        """U and the regular form's x at (q, u), for the records.

        Parameters
        ----------
        q : sequence of float
        u : float
        params : numpy.ndarray

        Returns
        -------
        tuple
        """
        try:
            return float(self._U_of_u(*q, u, *params)), [float(v) for v in self._x_of_q(*q, *params)]
        except (ArithmeticError, ValueError):
            return math.nan, [math.nan] * NX


def _qp_ok(stats: Mapping) -> bool:
    """Whether the SQP step's QP solved (CasADi records the QP's own status per iteration)."""
    it = stats.get("iterations") or {}
    ok = it.get("qp_success") if isinstance(it, Mapping) else None
    if ok is None:
        return True  # an older record without the QP's flag: the step's finiteness decides
    return bool(ok[-1]) if len(ok) else False
