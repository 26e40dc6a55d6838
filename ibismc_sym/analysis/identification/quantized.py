"""The measurement model of a quantized sensor: the exact likelihood of an encoder's reading.

An encoder reads y = q round((h + n) / q), h the true position, n white Gaussian noise of
standard deviation s, q the step of one count (the model file's `sensors` section).  Given h, the
reading is y exactly when h + n falls in the count's cell [y - q/2, y + q/2), so

    P(y | h) = Phi((y + q/2 - h) / s) - Phi((y - q/2 - h) / s) = Phi(e + w) - Phi(e - w),

with e = (y - h)/s the standardized residual and w = q/(2 s) the cell's standardized half
width.  Its negative logarithm (`loss`) is the fit's per-sample objective for such a signal.
Where the noise is small against a count (w of 1 or more: an encoder dithered by a fraction of a
count), the quantization error q round(.) - (.) follows the trajectory instead of averaging out,
and least squares on y - h, which takes it for white noise of variance q^2/12, is biased; the
exact likelihood is not.  Where the noise spans many counts (w below `MIN_HALF_WIDTH`) the error
is white and uniform, and the Gaussian with variance s^2 + q^2/12 (Sheppard's correction) is
the same likelihood to within its rounding: the fit keeps least squares there.

-log P is convex in h (P is a Gaussian integrated over an interval, which is log-concave), so
its second derivative ``loss''(e)`` is never negative: the fit's Hessian block J' diag(loss'') J
replaces the Gauss-Newton J'J (for w = 0, loss = e^2/2 and loss'' = 1: the same), and at the
optimum the covariance is its inverse, the scores loss'(e) J for the correlation correction.

The tails are computed without cancellation: log Q(a), Q the standard normal's upper tail, from
erf where Q is not small and from Laplace's continued fraction of Mills' ratio beyond
`TAIL_SWITCH`, and log P = log Q(|e| - w) + log(1 - Q(|e| + w)/Q(|e| - w)).
"""

from __future__ import annotations

import math
from typing import Sequence

import casadi as ca
import numpy as np

__all__ = ["MIN_HALF_WIDTH", "MIN_NOISE_STEPS", "TAIL_SWITCH", "loss", "loss_function", "loss_terms",
           "on_grid", "noise_level"]

MIN_HALF_WIDTH = 0.1  # w = q/(2 s) below it (noise above 5 counts): least squares with s^2 + q^2/12
MIN_NOISE_STEPS = 0.05  # the smallest noise level a quantized signal is given, in counts: a log with no
# noise at all would make the likelihood an indicator of the cells, which no solver can follow
TAIL_SWITCH = 5.0  # log Q(a) by erf below it, by the continued fraction above
_FRACTION_TERMS = 12  # the continued fraction's depth: at a = 5 it holds log Q to 2e-12 (relative)
_SMOOTH = 1e-6  # |e| as sqrt(e^2 + _SMOOTH^2): smooth at e = 0, where the loss is flat anyway
_GRID_TOLERANCE = 1e-3  # a reading off its count by more than this share of q is not on the grid


def _log_tail(a: ca.SX) -> ca.SX:
    """log Q(a), Q(a) = P(N(0, 1) > a), accurate over the whole line."""
    near = ca.fmin(a, TAIL_SWITCH)
    by_erf = ca.log(0.5 * (1.0 - ca.erf(near / math.sqrt(2.0))))
    far = ca.fmax(a, TAIL_SWITCH)
    fraction = far
    for k in range(_FRACTION_TERMS, 0, -1):  # Q(a) = phi(a) / (a + 1/(a + 2/(a + 3/(a + ...))))
        fraction = far + k / fraction
    by_fraction = -0.5 * far ** 2 - 0.5 * math.log(2.0 * math.pi) - ca.log(fraction)
    return ca.if_else(a < TAIL_SWITCH, by_erf, by_fraction)


def loss(e: ca.SX, w: ca.SX | float) -> ca.SX:
    """-log P(y | h) of a quantized reading, in its standardized residual (without the constant log of
    nothing: the loss of a reading at its cell's centre is -log(2 Phi(w) - 1)).

    Parameters
    ----------
    e : casadi.SX
        (y - h) / s.
    w : casadi.SX or float
        q / (2 s), positive.

    Returns
    -------
    casadi.SX
    """
    v = ca.sqrt(e ** 2 + _SMOOTH ** 2)
    inner, outer = _log_tail(v - w), _log_tail(v + w)
    return -(inner + ca.log1p(-ca.exp(outer - inner)))


def loss_function() -> ca.Function:
    """``(e, w) -> (loss, loss', loss'')`` of one reading, the derivatives in e; w = 0 is the Gaussian
    e^2/2 (a signal fitted by least squares).

    Returns
    -------
    casadi.Function
    """
    e, w = ca.SX.sym("e"), ca.SX.sym("w")
    value = ca.if_else(w > 0, loss(e, ca.fmax(w, 1e-3)), 0.5 * e ** 2)
    first = ca.gradient(value, e)
    second = ca.fmax(ca.gradient(first, e), 0.0)  # convex: a negative value is round-off
    return ca.Function("quantized_loss", [e, w], [value, first, second])


def loss_terms(e: np.ndarray, w: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`loss_function` evaluated on arrays.

    Parameters
    ----------
    e : numpy.ndarray
        Standardized residuals.
    w : numpy.ndarray or float
        Half widths (0: Gaussian), broadcast to e.

    Returns
    -------
    tuple of numpy.ndarray
        loss, loss', loss'' in e's shape.
    """
    e = np.asarray(e, dtype=float)
    w = np.broadcast_to(np.asarray(w, dtype=float), e.shape)
    flat = loss_function().map(max(1, e.size))
    out = flat(e.reshape(1, -1), w.reshape(1, -1)) if e.size else (np.zeros(0),) * 3
    return tuple(np.asarray(o).reshape(e.shape) for o in out)  # type: ignore[return-value]


def on_grid(columns: Sequence[np.ndarray], step: float) -> bool:
    """Whether the readings lie on one grid of the step (a quantized signal, as logged).

    Parameters
    ----------
    columns : sequence of numpy.ndarray
        The signal's readings, one array per run.
    step : float
        q.

    Returns
    -------
    bool
    """
    if not step > 0:
        return False
    for y in columns:
        k = (np.asarray(y, dtype=float) - float(y[0])) / step
        if np.max(np.abs(k - np.round(k)), initial=0.0) > _GRID_TOLERANCE:
            return False
    return True


def noise_level(residuals: Sequence[np.ndarray], step: float, start: float) -> float:
    """The maximum-likelihood noise level s of a quantized signal, given its residuals y - h.

    Parameters
    ----------
    residuals : sequence of numpy.ndarray
        y - h per run at the fit's trajectory.
    step : float
        q.
    start : float
        A first guess (the sensors section's noise, or the last estimate).

    Returns
    -------
    float
        s, at least `MIN_NOISE_STEPS` counts.
    """
    # scipy.special and scipy.optimize cost about a second together: only a fit of a quantized signal pays it
    from scipy.optimize import minimize_scalar
    from scipy.special import log_ndtr

    r = np.abs(np.concatenate([np.ravel(x) for x in residuals]))
    half = step / 2.0

    def negative(log_s: float) -> float:
        s = math.exp(log_s)
        inner, outer = log_ndtr((half - r) / s), log_ndtr((-half - r) / s)
        return -float(np.sum(inner + np.log1p(-np.exp(outer - inner))))

    low = math.log(MIN_NOISE_STEPS * step)
    high = math.log(max(10.0 * step, 3.0 * float(np.std(r)) if len(r) else step, start))
    found = minimize_scalar(negative, bounds=(low, high), method="bounded", options={"xatol": 1e-4})
    return float(math.exp(found.x))
