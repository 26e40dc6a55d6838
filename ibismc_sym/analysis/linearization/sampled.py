"""The sampled closed loop at rest, and the largest controller period for which it is stable.

The generated step (C, Python, the batch engine) runs once a period T: it reads q_k, computes u_k
from (q_k, chi_k, z_k), holds u_k over [t_k, t_k + T] (a zero-order hold) and advances the
integrators by forward Euler, c_{k+1} = c_k + T g(q_k, c_k) with c = (chi1, chi2, chi3, z) and
g = (e1, e2, e3, eta4 e4).  Linearized at rest, with q' = A q + B u (the plant), u = Kq q + Kc c
(the law, its integrators included) and c' = Gq q + Gc c:

    q_{k+1} = Ad q_k + Bd u_k,        Ad = e^{A T},  Bd = Gamma B,  Gamma = int_0^T e^{A s} ds
    c_{k+1} = c_k + T (Gq q_k + Gc c_k)

Gamma comes from scipy.linalg.expm of the block matrix [[A, I], [0, 0]] T (its upper right block),
and Ad = I + A Gamma.  The loop's matrix is written in the delta form M = I + T D, with
D = [[(A Gamma + Gamma B Kq) / T, Gamma B Kc / T], [Gq, Gc]]: the integral modes of a model with
small etas sit at 1 - 1e-8 at T = 1 ms, which the eigenvalues of M itself would blur; those of D
carry them to full precision.  The sampled loop is stable where the spectral radius
max |1 + T mu| over D's eigenvalues mu is below 1, and as T -> 0, D tends to the continuous-time
Jacobian of `closed_loop_linearization`.  `largest_stable_period` is the first loss of stability
as T grows (a geometric scan, then bisection): the loop is stable at every period below it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np
from scipy.linalg import expm

from ibismc_sym.analysis.linearization.equilibria import _equilibrium
from ibismc_sym.analysis.linearization.loop import _evaluate, _ibismc_loop, _Loop, _lqr, _param_vector, _reference
from ibismc_sym.core.cache import per_synthesis
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["SampledLoop", "sampled_matrix", "spectral_radius", "largest_stable_period",
           "ibismc_sampled_loop", "lqr_sampled_loop"]

SCAN_START_S = 1e-5  # the shortest period tried: below it, a loop unstable in continuous time stays so
SCAN_STOP_S = 10.0  # no controller period of interest is longer
SCAN_FACTOR = 2.0
RTOL = 1e-4  # the bisection's relative tolerance on the period


@dataclass(frozen=True)
class SampledLoop:
    """A plant q' = A q + B u under a sampled law u = Kq q + Kc c, c' = Gq q + Gc c (Euler).

    Parameters
    ----------
    A, B : numpy.ndarray
        The plant's linearization, (n, n) and (n, 1).
    Kq, Kc : numpy.ndarray
        The law's gains on q, (1, n), and on its integrator states c, (1, m).
    Gq, Gc : numpy.ndarray
        The integrators' rates in q, (m, n), and in c, (m, m); m = 0 for a static law.
    states : tuple of str
        The names of q then c.
    u : float
        The input at the point of linearization.
    """

    A: np.ndarray
    B: np.ndarray
    Kq: np.ndarray
    Kc: np.ndarray
    Gq: np.ndarray
    Gc: np.ndarray
    states: tuple[str, ...] = ()
    u: float = 0.0

    def continuous(self) -> np.ndarray:
        """The continuous-time closed loop's Jacobian, the limit of the delta form as T -> 0.

        Returns
        -------
        numpy.ndarray
            [[A + B Kq, B Kc], [Gq, Gc]].
        """
        return np.block([[self.A + self.B @ self.Kq, self.B @ self.Kc], [self.Gq, self.Gc]])


def _gamma(A: np.ndarray, T: float) -> np.ndarray:
    """int_0^T e^{A s} ds, the upper right block of expm([[A, I], [0, 0]] T)."""
    n = A.shape[0]
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n] = A * T
    big[:n, n:] = np.eye(n) * T
    return expm(big)[:n, n:]


def sampled_matrix(loop: SampledLoop, T: float, delta: bool = False) -> np.ndarray:
    """The sampled loop's matrix over one period T (zero-order hold on u, Euler on c).

    Parameters
    ----------
    loop : SampledLoop
    T : float
        The controller period, s (> 0).
    delta : bool, optional
        Return D with M = I + T D (the delta form, precise where M is near I) instead of M.

    Returns
    -------
    numpy.ndarray
        M (or D), square of size n + m, in the state (q, c).
    """
    G = _gamma(loop.A, T)
    GB = G @ loop.B
    D = np.block([[(loop.A @ G + GB @ loop.Kq) / T, GB @ loop.Kc / T], [loop.Gq, loop.Gc]])
    return D if delta else np.eye(D.shape[0]) + T * D


def spectral_radius(loop: SampledLoop, T: float) -> float:
    """The largest |eigenvalue| of the sampled loop's matrix at the period T.

    Parameters
    ----------
    loop : SampledLoop
    T : float
        The controller period, s (> 0).

    Returns
    -------
    float
        max |1 + T mu| over the eigenvalues mu of the delta form; below 1: stable.
    """
    mu = np.linalg.eigvals(sampled_matrix(loop, T, delta=True))
    return float(np.max(np.abs(1.0 + T * mu)))


def largest_stable_period(radius: Callable[[float], float], start: float = SCAN_START_S,
                          stop: float = SCAN_STOP_S, rtol: float = RTOL) -> float:
    """The first period at which the sampled loop loses stability, as the period grows.

    Parameters
    ----------
    radius : callable
        T -> the spectral radius of the sampled loop at T.
    start, stop : float, optional
        The scan's range, s.
    rtol : float, optional
        The relative width at which the bisection stops.

    Returns
    -------
    float
        T* (s): the loop is stable at every scanned period below it and not at T*; 0 where it is not
        stable at `start` (a continuous-time loop that is not stable), inf where it is stable up to `stop`.
    """
    lo = start
    if not radius(lo) < 1.0:
        return 0.0
    while True:
        hi = min(lo * SCAN_FACTOR, stop)
        if not radius(hi) < 1.0:
            break
        if hi >= stop:
            return math.inf
        lo = hi
    while hi - lo > rtol * lo:
        mid = 0.5 * (lo + hi)
        if radius(mid) < 1.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@per_synthesis
def _plant_jacobian(synthesis: Synthesis):
    """(q, u, P) -> (A, B) of the nominal plant q' = (p1', p1'', p2', p2''), by CasADi."""
    loop = _ibismc_loop(synthesis)
    return _plant_jacobian_of(loop)


def _plant_jacobian_of(loop: _Loop):
    q, u, P = ca.SX.sym("q", 4), ca.SX.sym("u"), ca.SX.sym("P", len(loop.names))
    a = loop.acc(q, u, P, ca.DM.zeros(3))
    f = ca.vertcat(q[1], a[0], q[3], a[1])
    return ca.Function("plant_jacobian", [q, u, P], [ca.jacobian(f, q), ca.jacobian(f, u)])


@per_synthesis
def _law_jacobian(synthesis: Synthesis):
    """(w, P, ref) -> du/dw of the generated law (clamped), w = (q, chi, z)."""
    loop = _ibismc_loop(synthesis)
    w, P, ref = ca.SX.sym("w", 8), ca.SX.sym("P", len(loop.names)), ca.SX.sym("ref", 5)
    u = loop.outputs(w, P, ref)[0]
    return ca.Function("law_jacobian", [w, P, ref], [ca.jacobian(u, w)])


def _dense(v) -> np.ndarray:
    return np.asarray(ca.DM(v), dtype=float)


def ibismc_sampled_loop(synthesis: Synthesis, params: dict[str, float] | None = None) -> SampledLoop:
    """The IBISMC's sampled loop at rest: the plant, the generated law and its Euler integrators.

    Parameters
    ----------
    synthesis : Synthesis
    params : dict, optional
        Overrides of the generated code's flat parameters (gains, model parameters, u_limit, ...).

    Returns
    -------
    SampledLoop
        n = 4 (the physical state), m = 4 (chi1..chi3, z), at the equilibrium of
        `closed_loop_linearization`.
    """
    loop = _ibismc_loop(synthesis)
    P = _param_vector(loop, params)
    ref, _ = _reference(synthesis)
    w, _, _, u = _equilibrium(synthesis, loop, 8, P, ref, np.zeros(3))
    _, J, _ = _evaluate(loop, w, P, ref, np.zeros(3))
    A, B = (_dense(v) for v in _plant_jacobian(synthesis)(w[:4], u, P))
    K = _dense(_law_jacobian(synthesis)(w, P, ref)).reshape(1, 8)
    states = tuple(str(s) for s in synthesis.model.state_symbols) + ("chi1", "chi2", "chi3", "z")
    return SampledLoop(A, B.reshape(4, 1), K[:, :4], K[:, 4:], J[4:, :4], J[4:, 4:], states, float(u))


def lqr_sampled_loop(synthesis: Synthesis, params: dict[str, float] | None = None) -> SampledLoop:
    """The LQR baseline's sampled loop at rest, with the weights the model file gives.

    Parameters
    ----------
    synthesis : Synthesis
    params : dict, optional
        Overrides of the model parameters (and u_limit) for the design and the plant.

    Returns
    -------
    SampledLoop
        n = 4, m = 0: u = -K q held over the period.
    """
    design, limit, loop, P = _lqr(synthesis, None, params)
    ref, _ = _reference(synthesis)
    w, _, _, u = _equilibrium(synthesis, loop, 4, P, ref, np.zeros(3))
    A, B = (_dense(v) for v in _plant_jacobian_of(loop)(w, u, P))
    K = -np.array(design.K, dtype=float).reshape(1, 4) if abs(u) < limit else np.zeros((1, 4))
    states = tuple(str(s) for s in synthesis.model.state_symbols)
    return SampledLoop(A, B.reshape(4, 1), K, np.zeros((1, 0)), np.zeros((0, 4)), np.zeros((0, 0)), states, float(u))
