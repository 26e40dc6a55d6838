"""The LQR of the plant linearized at rest: the LQR baseline's gain and the default `lqr_k` of the law.

(A, B) is the Jacobian of q' = f(q, u) of the nominal plant (the model's equations in the
physical input u, no disturbance; ibismc_sym.synthesis.dynamics) at q = 0, u = 0, taken by sympy.
K minimizes the integral of (q - q_ref)' Q (q - q_ref) + R u^2: K = R^-1 B' P, with P the
stabilizing solution of the continuous algebraic Riccati equation (scipy's
`solve_continuous_are`).

The weights have one source, `lqr_weights`: the model file's `design.lqr`, and Bryson's rule for
what it leaves out -- Q_i = 1 / band_i^2 with the scenarios' settling bands (the error accepted
at rest), R = 1 / u_max^2 with the input limit (`DEFAULT_INPUT_SCALE` without one).  The LQR
baseline, the NMPC's cost, the Luenberger observer's default poles, the robustness report and
the proposed gains' targets (`integral_augmented_poles`) all read it.

K is rounded to `GAIN_DIGITS` significant digits.  The Riccati solver's last bits depend on
the machine's LAPACK and BLAS kernels (4e-15 relative was seen between two CPUs), and K is
written into the generated code and drives the LQR baseline's simulations: cut to digits
every machine agrees on, the committed code and reports are the same everywhere.  The
closed-loop poles are those of A - B K with the rounded K.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np
import scipy.linalg
import sympy

from ibismc_sym.core.cache import per_synthesis
from ibismc_sym.core.errors import ExitStatus, IbismcError
from ibismc_sym.core.outputs import SIGNIFICANT_DIGITS, significant
from ibismc_sym.synthesis.conditions import settle_bands
from ibismc_sym.synthesis.dynamics import model_accelerations

if TYPE_CHECKING:
    from ibismc_sym.model.types import Model
    from ibismc_sym.synthesis.derived import Derived
    from ibismc_sym.synthesis.regular_form import RegularForm

__all__ = ["GAIN_DIGITS", "DEFAULT_INPUT_SCALE", "LQRError", "LQRWeights", "LQRDesign", "lqr_weights",
           "plant_linearization", "linearize_plant", "lqr_design", "lqr_gain_or_none", "significant",
           "riccati_cost", "integral_augmented_poles"]

GAIN_DIGITS = SIGNIFICANT_DIGITS
# The input scale where the model states no limit: Bryson's u_max, and the tuner's effort scale.
DEFAULT_INPUT_SCALE = 100.0


class LQRError(IbismcError):
    """The linearization at rest has no stabilizing LQR (it is not stabilizable, or not finite)."""

    exit_status = ExitStatus.METHOD


@dataclass(frozen=True)
class LQRWeights:
    """Weights of the LQR cost integral (q - q_ref)' Q (q - q_ref) + R u^2 dt.

    Parameters
    ----------
    Q : tuple of float
        The diagonal of Q, in the order p1, p1', p2, p2'.
    R : float
        The weight of the physical input u.
    integral_time : float or None, optional
        T of the integral states' weights Q_p1 / T^(2k) (`integral_augmented_poles`); None: the
        time constant of the slowest pole of the LQR without them.
    sources : tuple of str, optional
        Where each weight came from, for the reports.
    """

    Q: tuple[float, float, float, float]  # p1, p1', p2, p2'
    R: float
    integral_time: float | None = None
    sources: tuple[str, ...] = ()


def lqr_weights(model: Model) -> LQRWeights:
    """The LQR weights of a model: its `design.lqr`, Bryson's rule for what that leaves out.

    Q_i = 1 / band_i^2 with the settling band of each coordinate and velocity
    (ibismc_sym.synthesis.conditions.settle_bands: the scenarios' `bands`, or their defaults),
    R = 1 / u_max^2 with u_max the input limit, or `DEFAULT_INPUT_SCALE` without one.

    Parameters
    ----------
    model : Model

    Returns
    -------
    LQRWeights
    """
    given = model.lqr
    bands = settle_bands(model)
    Q, sources = [], []
    for name, band in zip(model.state_names, bands):
        if name in given.Q:
            Q.append(float(given.Q[name]))
            sources.append(f"Q[{name}] = {Q[-1]:.6g} (design.lqr)")
        else:
            Q.append(1.0 / band ** 2)
            sources.append(f"Q[{name}] = {Q[-1]:.6g} (Bryson: 1/{band:.4g}^2, the settling band)")
    if given.R is not None:
        R = float(given.R)
        sources.append(f"R = {R:.6g} (design.lqr)")
    else:
        u_max = float(model.input_limit) if model.input_limit else DEFAULT_INPUT_SCALE
        R = 1.0 / u_max ** 2
        what = "the input limit" if model.input_limit else "no input limit: the tool's input scale"
        sources.append(f"R = {R:.6g} (Bryson: 1/{u_max:g}^2, {what})")
    return LQRWeights(tuple(Q), R, given.integral_time, tuple(sources))  # type: ignore[arg-type]  # four


@dataclass(frozen=True, eq=False)
class LQRDesign:
    """The LQR of the linearization at rest.

    Parameters
    ----------
    K : tuple of float
        u = -K (q - q_ref), in q order, rounded to `GAIN_DIGITS` significant digits.
    poles : numpy.ndarray
        Eigenvalues of A - B K (complex), sorted by real part, then imaginary part.
    A, B : numpy.ndarray
        (4, 4) and (4, 1): the plant's Jacobians at rest.
    weights : LQRWeights
    """

    K: tuple[float, float, float, float]
    poles: np.ndarray
    A: np.ndarray
    B: np.ndarray
    weights: LQRWeights


def plant_linearization(synthesis: Derived, params: Mapping[str, float] | None = None,
                        q_eq: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of q' = f(q, u) of the nominal plant at q_eq (default 0) and u = 0.

    Parameters
    ----------
    synthesis : Synthesis (or any Derived)
        Supplies the model's accelerations (without disturbance) in the physical input u.
    params : mapping, optional
        Model parameter values replacing the model's.
    q_eq : sequence of float, optional
        The point (p1, p1', p2, p2') of the linearization; default the origin.

    Returns
    -------
    A : numpy.ndarray
        (4, 4) Jacobian of f with respect to q = (p1, p1', p2, p2').
    B : numpy.ndarray
        (4, 1) Jacobian of f with respect to u.
    """
    return linearize_plant(synthesis.model, synthesis.regular_form, params, q_eq)


def linearize_plant(model: Model, rf: RegularForm, params: Mapping[str, float] | None = None,
                    q_eq: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """`plant_linearization` from the model and its regular form (before the synthesis is whole).

    Parameters
    ----------
    model : Model
    rf : RegularForm
    params : mapping, optional
    q_eq : sequence of float, optional

    Returns
    -------
    A, B : numpy.ndarray
    """
    m = model
    pv = dict(m.parameters)
    pv.update({k: float(v) for k, v in (params or {}).items() if k in pv})
    subs = {sym: pv[str(sym)] for sym in m.parameter_symbols}
    a1, a2 = model_accelerations(m, rf, with_disturbance=False)
    qs = list(m.state_symbols)
    usym = m.symbol(m.physical_input)
    f = sympy.Matrix([qs[1], a1, qs[3], a2])
    at = {**subs, **dict(zip(qs, q_eq or (0.0, 0.0, 0.0, 0.0))), usym: 0.0}
    A = np.array(f.jacobian(qs).xreplace(at).evalf(), dtype=float)
    B = np.array(f.jacobian([usym]).xreplace(at).evalf(), dtype=float)
    return A, B


def _solve(A: np.ndarray, B: np.ndarray, weights: LQRWeights) -> tuple[np.ndarray, np.ndarray]:
    """K (rounded) and the poles of A - B K; LQRError where no stabilizing solution exists."""
    Q, R = np.diag(weights.Q), np.array([[weights.R]])
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise LQRError("the linearization at rest is not finite")
    try:
        P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as err:
        raise LQRError(f"no stabilizing solution of the Riccati equation ({err}): the linearization "
                       "at rest is not stabilizable") from None
    K = np.array([significant(v) for v in np.linalg.solve(R, B.T @ P).ravel()])
    poles = np.linalg.eigvals(A - B @ K[None, :])
    if not (np.all(np.isfinite(K)) and np.all(poles.real < 0)):
        raise LQRError(f"the LQR gain {K.tolist()} does not stabilize the linearization at rest")
    return K, poles[np.lexsort((poles.imag, poles.real))]


def _design(synthesis: Derived, weights: LQRWeights | None = None,
            params: Mapping[str, float] | None = None) -> LQRDesign:
    weights = weights or lqr_weights(synthesis.model)
    A, B = plant_linearization(synthesis, params)
    K, poles = _solve(A, B, weights)
    return LQRDesign(tuple(float(k) for k in K), poles, A, B, weights)  # type: ignore[arg-type]


_default_design = per_synthesis(_design)


def lqr_design(synthesis: Derived, weights: LQRWeights | None = None,
               params: Mapping[str, float] | None = None) -> LQRDesign:
    """The LQR of the linearization at rest (computed once per synthesis for the defaults).

    Parameters
    ----------
    synthesis : Synthesis (or any Derived)
    weights : LQRWeights, optional
        Default the model's (`lqr_weights`).
    params : mapping, optional
        Model parameter values replacing the model's.

    Returns
    -------
    LQRDesign

    Raises
    ------
    LQRError
        The linearization has no stabilizing LQR.
    """
    if weights is None and not params:
        return _default_design(synthesis)
    return _design(synthesis, weights, params)


def lqr_gain_or_none(synthesis: Derived) -> tuple[float, ...] | None:
    """K of the default LQR, or None where the linearization has none.

    Parameters
    ----------
    synthesis : Synthesis (or any Derived)

    Returns
    -------
    tuple of float or None
    """
    try:
        K = lqr_design(synthesis).K
    except LQRError:
        return None
    return K if all(math.isfinite(k) for k in K) else None


def riccati_cost(synthesis: Derived, weights: LQRWeights | None = None,
                 params: Mapping[str, float] | None = None) -> np.ndarray:
    """P of the LQR: the cost to go (q - q_ref)' P (q - q_ref) of the linearization at rest.

    The stabilizing solution of A' P + P A - P B R^-1 B' P + Q = 0 for the same (A, B) and
    weights as `lqr_design` (not rounded: it is a cost, written into no generated code); the
    NMPC baseline's terminal cost.

    Parameters
    ----------
    synthesis : Synthesis (or any Derived)
    weights : LQRWeights, optional
        Default the model's (`lqr_weights`).
    params : mapping, optional
        Model parameter values replacing the model's.

    Returns
    -------
    numpy.ndarray
        (4, 4), symmetric.

    Raises
    ------
    LQRError
        The linearization has no stabilizing solution.
    """
    weights = weights or lqr_weights(synthesis.model)
    A, B = plant_linearization(synthesis, params)
    try:
        P = scipy.linalg.solve_continuous_are(A, B, np.diag(weights.Q), np.array([[weights.R]]))
    except (np.linalg.LinAlgError, ValueError) as err:
        raise LQRError(f"no stabilizing solution of the Riccati equation ({err})") from None
    return 0.5 * (P + P.T)


def integral_augmented_poles(A: np.ndarray, B: np.ndarray, c: Sequence[float],
                             weights: LQRWeights) -> tuple[np.ndarray, float]:
    """The poles of the LQR of the plant augmented with a chain of four integrators on c q.

    The state is (q, I1..I4) with I1' = c q and I(k+1)' = Ik: at the linear level the IBISMC's
    integrators chi1..chi3 and z span the same four integrals of x1 = c q (docs/method.md, "The
    proposed gains").  Ik is weighted Q_p1 / T^(2k), T the weights' `integral_time`, else the
    time constant of the slowest pole of the LQR without the integrators (the integral action as
    fast as the plant's own slowest mode).

    Parameters
    ----------
    A, B : numpy.ndarray
        (4, 4) and (4, 1), `plant_linearization`.
    c : sequence of float
        (4,) x1 = c q at the linear level.
    weights : LQRWeights

    Returns
    -------
    poles : numpy.ndarray
        (8,) complex, sorted by modulus, then imaginary part.
    T : float
        The integral time scale used, s.

    Raises
    ------
    LQRError
        Either LQR has no stabilizing solution.
    """
    _, plain = _solve(A, B, weights)
    T = float(weights.integral_time) if weights.integral_time else 1.0 / float(np.min(np.abs(plain)))
    Aa = np.zeros((8, 8))
    Aa[:4, :4] = A
    Aa[4, :4] = np.asarray(c, dtype=float)
    Aa[5, 4] = Aa[6, 5] = Aa[7, 6] = 1.0
    Ba = np.vstack([B, np.zeros((4, 1))])
    Q = np.diag([*weights.Q, *(weights.Q[0] / T ** (2 * k) for k in range(1, 5))])
    try:
        P = scipy.linalg.solve_continuous_are(Aa, Ba, Q, np.array([[weights.R]]))
    except (np.linalg.LinAlgError, ValueError) as err:
        raise LQRError(f"no stabilizing solution of the Riccati equation with the integral states ({err})") from None
    poles = np.linalg.eigvals(Aa - Ba @ (Ba.T @ P) / weights.R)
    if not np.all(poles.real < 0):
        raise LQRError("the LQR with the integral states does not stabilize the linearization at rest")
    return poles[np.lexsort((poles.imag, np.abs(poles)))], T
