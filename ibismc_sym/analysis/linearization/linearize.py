"""The closed loops linearized at their equilibria: the IBISMC's (its generated law differentiated
by CasADi) and the LQR's, each optionally checked against an independent Jacobian."""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from ibismc_sym.analysis.linearization.equilibria import _equilibrium
from ibismc_sym.analysis.linearization.loop import _evaluate, _ibismc_loop, _lqr, _param_vector, _reference
from ibismc_sym.analysis.linearization.modes import Linearization, _eig_sorted
from ibismc_sym.analysis.linearization.sympy_check import sympy_jacobian
from ibismc_sym.synthesis.lqr import LQRWeights, plant_linearization
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["closed_loop_linearization", "lqr_linearization"]


def _switching_notes(synthesis: Synthesis, sigma: float, P: np.ndarray, names: Sequence[str]) -> tuple[str, ...]:
    m = synthesis.model
    if m.switching == "sign":
        where = "the equilibrium has sigma = 0, where" if sigma == 0.0 else \
            f"the equilibrium has sigma = {sigma:.3g}; near sigma = 0"
        return (f"switching sign(sigma): its derivative is 0 away from sigma = 0; {where} the discontinuous "
                "term kappa4 kappa5 sign(sigma)/b is excluded from A (the sampled loop chatters in a band "
                "that kappa5 sets)",)
    phi = float(m.boundary_layer)  # type: ignore[arg-type]  # sat and tanh have one (the loader checks)
    k5 = P[list(names).index("kappa5")]
    if m.switching == "sat" and abs(sigma) >= phi:
        return (f"switching sat(sigma/phi) is saturated at the equilibrium (|sigma| >= phi = {phi:g}): "
                "the switching term is constant, its slope 0",)
    return (f"switching {m.switching}(sigma/phi), phi = {phi:g}: the boundary layer's slope is included "
            f"(kappa4 (1 + kappa5/phi) = kappa4 (1 + {k5 / phi:.3g}) on sigma at sigma = 0)",)


def _relative_difference(A: np.ndarray, B: np.ndarray) -> float:
    return float(np.max(np.abs(A - B)) / max(np.max(np.abs(A)), np.finfo(float).tiny))


def closed_loop_linearization(synthesis: Synthesis, params: Mapping[str, float] | None = None,
                              check: bool = False) -> Linearization:
    """The IBISMC closed loop (q, chi, z) linearized at its equilibrium.

    Parameters
    ----------
    synthesis : Synthesis
        The synthesized controller; its generated CasADi `law` is differentiated.
    params : mapping of str to float, optional
        Overrides of the generated code's flat parameters (model parameters, kappa1..5,
        eta1..4, u_limit, b_min, state_limit); the plant uses the same model parameters.
    check : bool, optional
        Also compute A independently, from sympy's derivatives of the design (`sympy_jacobian`),
        and record the difference (seconds of sympy: the test suite does it).

    Returns
    -------
    Linearization
        A of size 8 in the state (p1, p1', p2, p2', chi1, chi2, chi3, z), its eigenvalues and,
        with `check`, the sympy check.  The equilibrium is solved for (nonzero integrators if the design needs
        them); the switching term enters as the package's docstring describes (ibismc_sym.analysis.linearization).

    Raises
    ------
    LinearizationError
        When no equilibrium is found or a parameter name is unknown.
    """
    loop = _ibismc_loop(synthesis)
    P = _param_vector(loop, params)
    ref, notes = _reference(synthesis)
    w, _, _, u = _equilibrium(synthesis, loop, 8, P, ref, np.zeros(3))
    _, A, _ = _evaluate(loop, w, P, ref, np.zeros(3))
    sigma = float(loop.outputs(w, P, ref)[2])
    limit = P[loop.names.index("u_limit")]
    if limit > 0 and abs(u) >= limit:
        notes += (f"u = {u:.4g} is at the input limit at the equilibrium: the input does not move in A",)
    m = synthesis.model
    states = tuple(str(s) for s in m.state_symbols) + ("chi1", "chi2", "chi3", "z")
    method, error = "", math.nan
    if check:
        method = ("sympy derivatives of the design's e1..e4 and U, x(q), the input map and the plant, "
                  "by the chain rule")
        error = _relative_difference(A, sympy_jacobian(synthesis, w, params))
    return Linearization("IBISMC", states, w, u, A, _eig_sorted(A), method, error,
                         notes + _switching_notes(synthesis, sigma, P, loop.names))


def lqr_linearization(synthesis: Synthesis, weights: LQRWeights | None = None,
                      params: Mapping[str, float] | None = None, check: bool = False) -> Linearization:
    """The LQR baseline's closed loop linearized at its equilibrium.

    Parameters
    ----------
    synthesis : Synthesis
        The model the baseline is built for.
    weights : ibismc_sym.synthesis.lqr.LQRWeights, optional
        The LQR weights (the baseline's defaults when None).
    params : mapping of str to float, optional
        Overrides of the model parameters (and u_limit) for the design and the plant.
    check : bool, optional
        Also check A against A_plant - B K with (A_plant, B) of ibismc_sym.synthesis.lqr.plant_linearization
        (sympy), and record the difference.

    Returns
    -------
    Linearization
        A of size 4 in the physical state.
    """
    design, limit, loop, P = _lqr(synthesis, weights, params)
    ref, notes = _reference(synthesis)
    w, _, _, u = _equilibrium(synthesis, loop, 4, P, ref, np.zeros(3))
    _, A, _ = _evaluate(loop, w, P, ref, np.zeros(3))
    method, error = "", math.nan
    if check:
        A_p, B_p = plant_linearization(synthesis, params, tuple(w))
        A_check = A_p - B_p @ np.array(design.K)[None, :] if abs(u) < limit else A_p
        method, error = "A_plant - B K, (A_plant, B) from sympy (ibismc_sym.synthesis.lqr.plant_linearization)", \
            _relative_difference(A, A_check)
    states = tuple(str(s) for s in synthesis.model.state_symbols)
    return Linearization("LQR", states, w, u, A, _eig_sorted(A), method, error, notes)
