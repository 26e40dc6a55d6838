"""What the data determine: the covariance of the fitted parameters, their intervals, and the
parameters or combinations of them that the data cannot separate.

The sensitivity matrix S holds the derivative of every weighted residual (divided by its signal's
noise level) with respect to the scaled parameters z (`shooting.Scaling`) and each run's initial
state.  The initial states are nuisance unknowns: their columns are projected out, run by run, and
what is left (`reduced_sensitivity`) is the information about z alone.  Its singular value
decomposition S_z = U diag(s) V' says everything:

- a direction v of z with s below `RANK_TOLERANCE` times the largest, or along which the standard
  deviation 1/s exceeds `SPREAD_LIMIT` (the 95 % interval wider than a factor of ten either way),
  is not determined by the data: the parameters with a component in it (`INVOLVED`) cannot be told
  apart, and the combination they enter the dynamics as is named from the model's own equations
  (`name_combinations`: the Furuta pendulum's damping Dr and back-EMF term kt km/Rm act on the arm
  only as Dr + kt km/Rm);
- the covariance of z is the Gauss-Newton one, V diag(1/s^2) V', over the determined directions:
  the inverse of J'J at the optimum, J the weighted residuals' Jacobian with the initial states
  eliminated;
- a parameter's 95 % interval is z +- 1.96 sd mapped back to p: exp of it for a log-scaled one,
  so the interval of a positive parameter stays positive and is wider above than below.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import sympy

from ibismc_sym.analysis.identification.plant import Plant
from ibismc_sym.analysis.identification.quantized import loss_terms
from ibismc_sym.analysis.identification.shooting import Scaling, Segment, Solution, sensitivities

__all__ = ["Z95", "RANK_TOLERANCE", "SPREAD_LIMIT", "INVOLVED", "Combination", "Direction", "Statistics",
           "reduced_sensitivity", "analyse", "with_correlated_residuals", "fit_statistics", "name_combinations",
           "combination_interval"]

Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile: two-sided 95 %
RANK_TOLERANCE = 1e-7  # s / s_max below it: the data do not see the direction at all
SPREAD_LIMIT = math.log(10.0) / Z95  # sd of z along a direction beyond which its 95 % interval spans 10x
INVOLVED = 0.05  # a parameter's share of an undetermined direction (unit vector) that involves it


@dataclass(frozen=True)
class Combination:
    """A combination of parameters the data determine, though its parts they do not.

    Parameters
    ----------
    text : str
        As sympy writes it: ``Dr + km*kt/Rm``.
    expr : sympy.Expr
        In the parameters' symbols.
    where : str
        Where it acts: ``the dtheta term of theta''``.
    parameters : tuple of str
        The free parameters in it that the data cannot separate.
    """

    text: str
    expr: sympy.Expr
    where: str
    parameters: tuple[str, ...]


@dataclass(frozen=True)
class Direction:
    """A direction of the scaled parameters the data do not determine.

    Parameters
    ----------
    vector : numpy.ndarray
        Unit vector in z.
    singular_value : float
        Its s: the residuals' change per unit of z along it.
    spread : float
        1/s: the standard deviation of z along it (inf where s = 0).
    involved : tuple of str
        The parameters with a component of at least `INVOLVED`.
    """

    vector: np.ndarray
    singular_value: float
    spread: float
    involved: tuple[str, ...]


@dataclass(frozen=True)
class Statistics:
    """The statistics of a fit.

    Parameters
    ----------
    names : tuple of str
        The free parameters.
    singular_values : numpy.ndarray
        Of the reduced sensitivity, largest first.
    vectors : numpy.ndarray
        Their right singular vectors (columns), in z.
    covariance : numpy.ndarray
        Of z, over the determined directions.
    undetermined : tuple of Direction
    identifiable : numpy.ndarray of bool
        Per parameter: in no undetermined direction.
    gauss_newton : numpy.ndarray, optional
        The Gauss-Newton covariance, where `covariance` is the one corrected for correlated
        residuals (`with_correlated_residuals`); the intervals use the wider of the two.
    """

    names: tuple[str, ...]
    singular_values: np.ndarray
    vectors: np.ndarray
    covariance: np.ndarray
    undetermined: tuple[Direction, ...]
    identifiable: np.ndarray
    gauss_newton: np.ndarray | None = None

    @property
    def std(self) -> np.ndarray:
        """The standard deviation of each z (the wider of the corrected and the Gauss-Newton one)."""
        var = np.diag(self.covariance)
        if self.gauss_newton is not None:
            var = np.maximum(var, np.diag(self.gauss_newton))
        return np.sqrt(np.maximum(var, 0.0))

    @property
    def correlation(self) -> np.ndarray:
        """The correlation of the z (0 where a standard deviation is 0)."""
        sd = self.std
        with np.errstate(divide="ignore", invalid="ignore"):
            c = self.covariance / np.outer(sd, sd)
        return np.where(np.isfinite(c), c, 0.0)

    @property
    def pinned(self) -> np.ndarray:
        """The undetermined directions as rows (a . z = 0 keeps the datasheet along them)."""
        if not self.undetermined:
            return np.zeros((0, len(self.names)))
        return np.array([d.vector for d in self.undetermined])

    def intervals(self, scaling: Scaling, z: np.ndarray, level: float = Z95) -> np.ndarray:
        """Each parameter's interval z +- level sd, in p (NaN where not identifiable).

        Parameters
        ----------
        scaling : Scaling
        z : numpy.ndarray
        level : float, optional
            The normal quantile (1.96: 95 %).

        Returns
        -------
        numpy.ndarray
            Shape (n, 2).
        """
        sd = self.std
        lo, hi = scaling.to_p(z - level * sd), scaling.to_p(z + level * sd)
        out = np.column_stack([np.minimum(lo, hi), np.maximum(lo, hi)])
        out[~self.identifiable] = np.nan
        return out


def reduced_sensitivity(blocks: Sequence[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """The sensitivity to z with each run's initial-state columns projected out, the runs stacked.

    Parameters
    ----------
    blocks : sequence of (numpy.ndarray, numpy.ndarray)
        Per run, the weighted residuals' sensitivity to z (rows x n) and to its initial state (rows x 4).

    Returns
    -------
    numpy.ndarray
        Shape (all rows, n).
    """
    parts = []
    for sz, sx in blocks:
        q, r = np.linalg.qr(sx)
        keep = np.abs(np.diag(r)) > 1e-12 * max(1.0, float(np.max(np.abs(np.diag(r)), initial=0.0)))
        q = q[:, keep]
        parts.append(sz - q @ (q.T @ sz))
    return np.vstack(parts)


def analyse(sz: np.ndarray, names: Sequence[str]) -> Statistics:
    """The SVD of the reduced sensitivity: covariance, and what the data do not determine.

    Parameters
    ----------
    sz : numpy.ndarray
        `reduced_sensitivity`.
    names : sequence of str
        The free parameters, in the order of z.

    Returns
    -------
    Statistics
    """
    n = len(names)
    _, s, vt = np.linalg.svd(sz, full_matrices=False)
    s = np.concatenate([s, np.zeros(n - len(s))]) if len(s) < n else s
    v = vt.T if vt.shape[0] == n else np.linalg.svd(np.vstack([sz, np.zeros((n, n))]))[2].T
    top = float(s[0]) if n else 0.0
    undetermined, cov = [], np.zeros((n, n))
    for i in range(n):
        vec = v[:, i] * (1.0 if v[np.argmax(np.abs(v[:, i])), i] >= 0 else -1.0)
        if s[i] <= RANK_TOLERANCE * top or s[i] == 0 or 1.0 / s[i] > SPREAD_LIMIT:
            involved = tuple(names[j] for j in range(n) if abs(vec[j]) >= INVOLVED)
            undetermined.append(Direction(vector=vec, singular_value=float(s[i]),
                                          spread=math.inf if s[i] == 0 else 1.0 / float(s[i]), involved=involved))
        else:
            cov += np.outer(vec, vec) / s[i] ** 2
    involved_any = {p for d in undetermined for p in d.involved}
    identifiable = np.array([nm not in involved_any for nm in names], dtype=bool)
    return Statistics(names=tuple(names), singular_values=s, vectors=v, covariance=cov,
                      undetermined=tuple(undetermined), identifiable=identifiable)


def with_correlated_residuals(stats: Statistics, series: Sequence[tuple[np.ndarray, np.ndarray]],
                              lags: int) -> Statistics:
    """The covariance corrected for residuals correlated in time (Newey and West's estimator).

    An encoder's quantization error follows the signal while it crosses a count, a model's small
    misfit follows the motion: the residuals of neighbouring samples are not independent, and the
    Gauss-Newton covariance, which takes them to be, is too narrow.  With g_t = J_t r_t the score
    of sample t (its row of the reduced weighted sensitivity times its weighted residual), the
    covariance is H+ M H+, H+ the Gauss-Newton covariance and M = sum over |k| <= lags of
    (1 - |k|/(lags + 1)) sum_t g_t g_(t+k)': Bartlett's weights keep it positive semidefinite.
    For white residuals M is about J'J and nothing changes.

    Parameters
    ----------
    stats : Statistics
        From `analyse`.
    series : sequence of (numpy.ndarray, numpy.ndarray)
        Per run and signal, its rows of the reduced sensitivity (N x n) and its weighted residuals (N,).
    lags : int
        The largest lag, samples.

    Returns
    -------
    Statistics
    """
    n = len(stats.names)
    M = np.zeros((n, n))
    for J, r in series:
        g = J * r[:, None]
        M += g.T @ g
        for k in range(1, min(lags, len(g) - 1) + 1):
            c = g[:-k].T @ g[k:]
            M += (1.0 - k / (lags + 1.0)) * (c + c.T)
    H = stats.covariance
    return Statistics(names=stats.names, singular_values=stats.singular_values, vectors=stats.vectors,
                      covariance=H @ M @ H, undetermined=stats.undetermined, identifiable=stats.identifiable,
                      gauss_newton=H)


def fit_statistics(plant: Plant, segments: Sequence[Segment], scaling: Scaling, solution: Solution,
                   sigma: Mapping[str, float], stride: int, substeps: int, lags: int,
                   steps: Mapping[str, float] | None = None) -> Statistics:
    """The statistics of a fit at its optimum: `analyse` of the runs' reduced sensitivity, corrected
    for correlated residuals (`with_correlated_residuals`).

    Each sample's row of the sensitivity is weighted by the square root of its loss's curvature in
    the signal (1/sigma for least squares; for a signal fitted by the likelihood of its quantized
    readings, sqrt(loss''(e))/s, `quantized`), so that J'J is the likelihood's Hessian, and its
    score is loss'(e) times its unweighted row over s.

    Parameters
    ----------
    plant : Plant
    segments : sequence of Segment
    scaling : Scaling
    solution : Solution
    sigma : mapping of str to float
        Each signal's noise level (under the quantizer for a signal in `steps`).
    stride, substeps : int
    lags : int
        The correlation correction's largest lag, samples.
    steps : mapping of str to float, optional
        The quantization step of each signal fitted by the quantized likelihood.

    Returns
    -------
    Statistics
    """
    steps = steps or {}
    n = len(plant.free)
    blocks, scores = [], []
    for seg, nodes, r in zip(segments, solution.nodes, solution.residuals):
        S = sensitivities(plant, seg, scaling, solution.z, nodes, stride, substeps)
        e = r / np.array([sigma[name] for name in seg.names])[None, :]
        half = np.array([steps.get(name, 0.0) / (2.0 * sigma[name]) for name in seg.names])
        _, slope, curvature = loss_terms(e, np.broadcast_to(half, e.shape))
        root = np.sqrt(curvature)
        w = root / np.array([sigma[name] for name in seg.names])[None, :]
        rows = (S[:, list(seg.channels), :] * w[:, :, None]).reshape(-1, S.shape[2])
        blocks.append((rows[:, :n], rows[:, n:]))
        # the score over the weighted row: loss'/sqrt(loss''), e itself for least squares
        with np.errstate(divide="ignore", invalid="ignore"):
            scores.append(np.where(root > 1e-12, slope / root, 0.0))
    reduced = reduced_sensitivity(blocks)
    stats = analyse(reduced, plant.free)
    series, start = [], 0
    for seg, score in zip(segments, scores):
        ny = len(seg.channels)
        part = reduced[start:start + seg.samples * ny]
        start += seg.samples * ny
        for j in range(ny):  # rows are sample-major, the channels within a sample
            series.append((part[j::ny], score[:, j]))
    return with_correlated_residuals(stats, series, lags)


def _terms(expr: sympy.Expr, parameters: set[sympy.Symbol]) -> list[tuple[sympy.Expr, sympy.Expr]]:
    """The expression as a sum of (parameters, signals) products: numerators expanded, every
    denominator kept whole (so a shared inertia determinant stays one signal factor)."""
    out = []
    for term in sympy.Add.make_args(expr):
        numerator: list[sympy.Expr] = []
        denominators: list[sympy.Expr] = []
        for f in sympy.Mul.make_args(term):
            (denominators if f.is_Pow and f.exp.is_negative else numerator).append(f)
        for mono in sympy.Add.make_args(sympy.expand(sympy.Mul(*numerator))):
            params: list[sympy.Expr] = []
            signal: list[sympy.Expr] = []
            for f in (*sympy.Mul.make_args(mono), *denominators):
                (params if f.free_symbols <= parameters else signal).append(f)
            out.append((sympy.Mul(*params), sympy.Mul(*signal)))
    return out


def _normalized(comb: sympy.Expr, order: Sequence[sympy.Symbol], involved: set[sympy.Symbol]) -> sympy.Expr:
    """A sum divided by the coefficient of its first parameter that enters it linearly, alone."""
    if not isinstance(comb, sympy.Add):
        return comb
    for p in order:
        d = sympy.diff(comb, p)
        if d != 0 and not (d.free_symbols & involved) and p not in d.free_symbols:
            return sympy.expand(comb / d)
    return comb


def name_combinations(accelerations: Sequence[sympy.Expr], coordinates: Sequence[str],
                      parameters: Mapping[str, sympy.Symbol], values: Mapping[str, float],
                      free: Sequence[str], scaling: Scaling, z: np.ndarray,
                      directions: Sequence[Direction]) -> tuple[Combination, ...]:
    """The combinations, in the model's equations, through which the undetermined parameters act.

    Every acceleration is expanded into terms, each split into its parameters and its signals (the
    state, the input, and whatever depends on them); the terms with the same signals are summed.  A
    sum that holds two or more of the undetermined parameters and does not change along any
    undetermined direction is a combination the data determine although its parts they do not.

    Parameters
    ----------
    accelerations : sequence of sympy.Expr
        (p1'', p2'') in the state, the input and every parameter.
    coordinates : sequence of str
        (p1, p2), to say which equation.
    parameters : mapping of str to sympy.Symbol
        Every parameter of the model.
    values : mapping of str to float
        Every parameter's value (the fitted ones for the free parameters).
    free : sequence of str
        The free parameters, in the order of z.
    scaling : Scaling
    z : numpy.ndarray
    directions : sequence of Direction
        The undetermined directions.

    Returns
    -------
    tuple of Combination
    """
    involved_names = [n for n in free if any(n in d.involved for d in directions)]
    involved = {parameters[n] for n in involved_names}
    if len(involved) < 2:
        return ()
    param_set = set(parameters.values())
    at = {parameters[n]: v for n, v in values.items()}
    dpdz = dict(zip(free, scaling.dp_dz(z)))
    found: dict[str, Combination] = {}
    for coordinate, accel in zip(coordinates, accelerations):
        groups: dict[sympy.Expr, list[sympy.Expr]] = {}
        for coef, signal in _terms(accel, param_set):
            groups.setdefault(signal, []).append(coef)
        for signal, coefs in groups.items():
            total = sympy.Add(*coefs)
            if len(total.free_symbols & involved) < 2:
                continue
            factors = [f for f in sympy.Mul.make_args(sympy.factor(total)) if f.free_symbols & involved]
            comb = _normalized(sympy.Mul(*factors), [parameters[n] for n in involved_names], involved)
            value = float(comb.xreplace(at))
            if value == 0 or not math.isfinite(value):
                continue
            grad = np.array([float(sympy.diff(comb, parameters[n]).xreplace(at)) * dpdz[n] / value for n in free])
            size = float(np.linalg.norm(grad))
            if not all(abs(float(grad @ d.vector)) <= 1e-3 * size for d in directions):
                continue
            text = sympy.sstr(comb)
            if text in found:
                continue
            numer = sympy.fraction(sympy.together(signal))[0]
            shown = sorted((s.name for s in numer.free_symbols - param_set), key=str)
            where = (f"the {'*'.join(shown)} term of {coordinate}''" if shown else f"{coordinate}''")
            found[text] = Combination(text=text, expr=comb, where=where,
                                      parameters=tuple(n for n in involved_names if parameters[n] in comb.free_symbols))
    return tuple(found.values())


def combination_interval(comb: Combination, parameters: Mapping[str, sympy.Symbol], values: Mapping[str, float],
                         free: Sequence[str], scaling: Scaling, z: np.ndarray,
                         covariance: np.ndarray) -> tuple[float, float, float]:
    """A combination's value and 95 % interval, by the delta method (on its log where it is positive).

    Parameters
    ----------
    comb : Combination
    parameters, values : mappings
        Every parameter's symbol and value.
    free : sequence of str
    scaling : Scaling
    z : numpy.ndarray
    covariance : numpy.ndarray
        Of z.

    Returns
    -------
    tuple of float
        (value, low, high).
    """
    at = {parameters[n]: v for n, v in values.items()}
    value = float(comb.expr.xreplace(at))
    dpdz = scaling.dp_dz(z)
    grad = np.array([float(sympy.diff(comb.expr, parameters[n]).xreplace(at)) * dpdz[i] for i, n in enumerate(free)])
    sd = math.sqrt(max(float(grad @ covariance @ grad), 0.0))
    if value > 0:
        return value, value * math.exp(-Z95 * sd / value), value * math.exp(Z95 * sd / value)
    return value, value - Z95 * sd, value + Z95 * sd
