"""Six poles placed with the backstepping's structure: kappa1..3, eta1..3 for a characteristic polynomial.

At the linear level the errors e1..e3 and their integrators chi1..chi3 obey (docs/method.md,
section 3, the certificate's identities)

    e1' = e2 - kappa1 e1 - eta1 chi1
    e2' = -e1 - kappa2 e2 - eta2 chi2 + H11 e3
    e3' = -H11 e2 - kappa3 e3 - eta3 chi3 (+ H12' e4, which does not move these poles)

whose characteristic polynomial is p1 p2 p3 + H11^2 s^2 p1 + s^2 p3 with p_i = s^2 + kappa_i s +
eta_i.  Its s^4 coefficient is at least H11^2 + 1 whatever the gains: the Lyapunov design's
cross terms couple e2 and e3 like an oscillator of frequency H11 (g for the cart-pendulum), which
the gains can damp but not remove, so six poles all much slower than H11 are out of reach.

`choose_six` picks which six of the LQR's eight poles the structure takes (the two left out go to
sigma and z): the two fastest it can spare, trying them fastest first, and refusing poles faster
than the loop's sampling allows; where none of these is reachable, it leaves the two fastest out
and moves the fastest pair of the six along a ray of damping `RAISED_DAMPING` to the least
modulus the structure reaches.  `exact_solutions` finds the gain sets that place six poles
(several may: the polynomial system has discrete solutions), by Levenberg-Marquardt from seeded
starts with the polynomial's exact Jacobian.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

__all__ = ["structured_polynomial", "exact_solutions", "least_squares", "choose_six", "SixPoles",
           "RAISED_DAMPING", "EXACT"]

RAISED_DAMPING = 0.9  # the damping ratio of a pair moved out to where the structure reaches it
EXACT = 1e-10  # the largest relative coefficient error of a solution that places its poles
_STARTS = 16  # seeded random starts per set of six poles
_RAISE_STEP = 1.05  # the moved pair's modulus grows by this factor per try
_RAISE_MAX = 1e3


def structured_polynomial(coupling: float, gains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The structure's characteristic polynomial and its Jacobian in the gains.

    Parameters
    ----------
    coupling : float
        H11 at rest.
    gains : numpy.ndarray
        (6,) kappa1, kappa2, kappa3, eta1, eta2, eta3.

    Returns
    -------
    P : numpy.ndarray
        (7,) coefficients, highest power first (P[0] = 1).
    J : numpy.ndarray
        (7, 6) dP/dgains.
    """
    k1, k2, k3, h1, h2, h3 = (float(g) for g in gains)
    p1, p2, p3 = np.array([1.0, k1, h1]), np.array([1.0, k2, h2]), np.array([1.0, k3, h3])
    p23, p13, p12 = np.convolve(p2, p3), np.convolve(p1, p3), np.convolve(p1, p2)
    c2 = coupling ** 2
    P = np.convolve(p1, p23)
    P[2:5] += c2 * p1 + p3  # s^2 (H11^2 p1 + p3)

    def col(poly: np.ndarray, times_s: bool, s3: float = 0.0, s2: float = 0.0) -> np.ndarray:
        c = np.zeros(7)
        c[7 - len(poly) - (1 if times_s else 0): 7 - (1 if times_s else 0)] = poly
        c[3] += s3
        c[4] += s2
        return c
    J = np.array([col(p23, True, s3=c2), col(p13, True), col(p12, True, s3=1.0),
                  col(p23, False, s2=c2), col(p13, False), col(p12, False, s2=1.0)]).T
    return P, J


def least_squares(model: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], wanted: np.ndarray,
                  x0: np.ndarray, iterations: int = 200) -> tuple[float, np.ndarray]:
    """Levenberg-Marquardt on the relative coefficient errors, in the logarithms of the gains.

    Parameters
    ----------
    model : callable
        gains -> (coefficients, their Jacobian in the gains).
    wanted : numpy.ndarray
        The target polynomial's coefficients (monic, highest power first).
    x0 : numpy.ndarray
        The start, log gains.
    iterations : int, optional

    Returns
    -------
    residual : float
        The largest relative coefficient error at the end.
    x : numpy.ndarray
        The log gains.
    """
    scale = np.maximum(np.abs(wanted[1:]), 1e-300)

    def at(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = np.exp(x)
        P, J = model(g)
        return (P - wanted)[1:] / scale, J[1:] * g[None, :] / scale[:, None]
    x = np.clip(np.asarray(x0, dtype=float), -40.0, 40.0)
    r, J = at(x)
    f, damping = float(r @ r), 1e-3
    for _ in range(iterations):
        if not math.isfinite(f) or f < 1e-30:
            break
        A = J.T @ J
        try:
            step = np.linalg.solve(A + damping * np.diag(np.diag(A) + 1e-12), -(J.T @ r))
        except np.linalg.LinAlgError:
            break
        trial = np.clip(x + step, -40.0, 40.0)
        r_t, J_t = at(trial)
        f_t = float(r_t @ r_t)
        if math.isfinite(f_t) and f_t < f:
            x, r, J, f, damping = trial, r_t, J_t, f_t, max(damping / 10.0, 1e-12)
        else:
            damping *= 10.0
            if damping > 1e12:
                break
    return float(np.max(np.abs(r))) if math.isfinite(f) else math.inf, x


def exact_solutions(coupling: float, six: np.ndarray,
                    starts: int = _STARTS) -> tuple[list[np.ndarray], float, np.ndarray]:
    """The distinct gain sets (kappa1..3, eta1..3) that place six poles exactly.

    Parameters
    ----------
    coupling : float
        H11 at rest.
    six : numpy.ndarray
        (6,) the poles, conjugates together.
    starts : int, optional

    Returns
    -------
    solutions : list of numpy.ndarray
        (6,) gains each; empty where none was found.
    best : float
        The smallest residual reached.
    closest : numpy.ndarray
        (6,) the gains that reached it.
    """
    wanted = np.real(np.poly(six))
    rng = np.random.default_rng(0)  # seeded: the same file gives the same gains
    center = math.log(float(np.exp(np.mean(np.log(np.abs(six))))))
    found: list[np.ndarray] = []
    best, closest = math.inf, np.full(6, center)
    for _ in range(starts):
        res, x = least_squares(lambda g: structured_polynomial(coupling, g), wanted, center + rng.normal(0.0, 1.5, 6))
        if res < best:
            best, closest = res, x
        if res < EXACT and not any(np.allclose(x, y, atol=1e-6) for y in found):
            found.append(x)
    return [np.exp(x) for x in found], best, np.exp(closest)


@dataclass(frozen=True)
class SixPoles:
    """The six poles the structure takes, and how they were chosen.

    Parameters
    ----------
    six : numpy.ndarray
        (6,) the targets of (e1..e3, chi1..chi3).
    left_out : tuple of int
        The indices of the two LQR poles sigma and z replace.
    solutions : list of numpy.ndarray
        The exact gain sets (kappa1..3, eta1..3); where none exists, the closest one found.
    exact : bool
        Whether `solutions` place the six.
    moved : str or None
        Where a pair was moved (None: the six are the LQR's own).
    """

    six: np.ndarray
    left_out: tuple[int, ...]
    solutions: list[np.ndarray]
    exact: bool = True
    moved: str | None = None


def _groups(poles: np.ndarray) -> list[tuple[int, ...]]:
    """Indices of the poles as conjugate pairs and single real poles."""
    groups: list[tuple[int, ...]] = []
    used: set[int] = set()
    for i, p in enumerate(poles):
        if i in used:
            continue
        used.add(i)
        if abs(p.imag) > 1e-9 * max(1.0, abs(p)):
            j = min((j for j in range(len(poles)) if j not in used), key=lambda j: abs(poles[j] - np.conj(p)))
            used.add(j)
            groups.append((i, j))
        else:
            groups.append((i,))
    return groups


def _left_out_candidates(poles: np.ndarray) -> list[tuple[int, ...]]:
    """Every way to leave two poles out (a pair, or two real ones), the fastest first."""
    groups = _groups(poles)
    out = [tuple(i for g in gs for i in g) for n in (1, 2) for gs in itertools.combinations(groups, n)
           if sum(len(g) for g in gs) == 2]
    return sorted(out, key=lambda idx: sorted(-abs(poles[i]) for i in idx))


def choose_six(lqr_poles: Sequence[complex] | np.ndarray, coupling: float, fastest_allowed: float) -> SixPoles:
    """Which six of the eight LQR poles the structure takes (see the module docstring).

    Parameters
    ----------
    lqr_poles : sequence of complex
        (8,) sorted by modulus.
    coupling : float
        H11 at rest.
    fastest_allowed : float
        The largest modulus a target may have (the loop's sampling), 1/s.

    Returns
    -------
    SixPoles
    """
    poles = np.asarray(lqr_poles, dtype=complex)
    candidates = _left_out_candidates(poles)
    for left in candidates:
        six = np.array([p for i, p in enumerate(poles) if i not in left])
        if np.max(np.abs(six)) > fastest_allowed:
            continue
        solutions, _, _ = exact_solutions(coupling, six)
        if solutions:
            return SixPoles(six, left, solutions)
    left = candidates[0]
    six = np.array([p if abs(p) <= fastest_allowed else p * fastest_allowed / abs(p)
                    for i, p in enumerate(poles) if i not in left])
    order = np.argsort(np.abs(six))
    keep, moved = six[order[:4]], six[order[4:]]
    base = float(np.max(np.abs(moved)))
    ray = np.array([complex(-RAISED_DAMPING, math.sqrt(1 - RAISED_DAMPING ** 2)),
                    complex(-RAISED_DAMPING, -math.sqrt(1 - RAISED_DAMPING ** 2))])
    floor = coupling ** 2 + 1.0  # the s^4 coefficient no gains go below
    beta, best = 1.0, None
    while beta <= _RAISE_MAX:
        trial = np.concatenate([keep, base * beta * ray])
        if np.real(np.poly(trial))[2] > floor:
            solutions, residual, closest = exact_solutions(coupling, trial)
            if solutions:
                return SixPoles(trial, left, solutions, True,
                                f"no six of the LQR's poles are within the structure's reach (the coupling "
                                f"H11 = {coupling:.4g} of e2 and e3); its fastest pair of the six went to damping "
                                f"{RAISED_DAMPING:g} at {base * beta:.4g} 1/s, the least modulus it reaches")
            if best is None or residual < best[0]:
                best = (residual, trial, closest)
        beta *= _RAISE_STEP
    if best is None:  # not reached: the s^4 floor is never passed below the largest modulus tried
        trial = np.concatenate([keep, base * _RAISE_MAX * ray])
        best = (math.inf, trial, exact_solutions(coupling, trial)[2])
    return SixPoles(best[1], left, [best[2]], False,
                    "no gains place six of the LQR's poles, nor with a pair moved out: the closest found is used")
