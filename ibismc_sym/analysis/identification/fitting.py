"""`identify`: from a model file and logged runs to fitted parameters, their intervals and a new model file.

The steps, each in its own module:

1. the runs are read and checked (`logs`); runs given for validation are held out, and without
   any, the last run (or, with one run, its last `holdout` share) is;
2. the model's dynamics with the free parameters as unknowns (`plant`);
3. the multiple-shooting fit (`shooting`), solved again with every signal weighted by the
   noise level its residuals show (a maximum-likelihood fit when each signal's noise is white
   with its own level), then, for an encoder whose step the sensors section gives, by the exact
   likelihood of its quantized readings (`quantized`), its noise under the quantizer estimated
   with it;
4. the statistics at the optimum (`statistics`): where the data do not determine a direction of
   the parameters, the fit is solved again with the datasheet kept along it, rather than
   returning arbitrary values there; the combinations the parameters act through are named;
5. the held-out runs simulated from their own estimated initial state (`validation`);
6. the scenarios' uncertainty: each identified parameter's 95 % interval as a relative half
   width, never below the model-error floor, the worst held-out misfit (100 - fit)/100 and at
   least `MIN_FLOOR`: a parameter the data pin to 0.1 % is still only as good as the model's
   structure; a parameter the data do not determine, or that ended at a bound, keeps the file's
   uncertainty (not below the floor either);
7. the new model file's text (`model_text`).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

from ibismc_sym.analysis.identification.logs import Run, coordinate_kinds, read_run
from ibismc_sym.analysis.identification.model_text import identified_text, interval_text, rounded_up
from ibismc_sym.analysis.identification.plant import Plant, make_plant
from ibismc_sym.analysis.identification.quantized import MIN_HALF_WIDTH, noise_level, on_grid
from ibismc_sym.analysis.identification.shooting import Scaling, Segment, Solution, solve
from ibismc_sym.analysis.identification.statistics import (
    Combination,
    Statistics,
    combination_interval,
    fit_statistics,
    name_combinations,
)
from ibismc_sym.analysis.identification.validation import SegmentFit, segment_fit, simulate_segment
from ibismc_sym.core.errors import UsageError
from ibismc_sym.model.loading import load_model
from ibismc_sym.model.tree import read_model_file
from ibismc_sym.model.types import Model

__all__ = ["MIN_FLOOR", "DEFAULT_BOUND_FACTOR", "NODE_SPACING_S", "ParameterFit", "CombinationFit",
           "Identification", "identify", "segments_of"]

MIN_FLOOR = 0.01  # the smallest model-error floor of the scenarios' uncertainty
DEFAULT_BOUND_FACTOR = 100.0  # a log-scaled parameter's default bounds: datasheet / 100 to datasheet * 100
NODE_SPACING_S = 0.01  # the default shooting interval, s
SUBSTEP_S = 0.002  # the longest RK4 step the default substeps allow, s
# the smallest noise level a signal is given, relative to its range: the precision of a log written
# with 5 significant digits, and what keeps a noise-free (simulated) log a well-posed problem
SIGMA_FLOOR = 1e-5
REWEIGHT_RATIO = 1.25  # solve again when the signals' noise estimates moved apart by more than this factor
POOR_FIT = 80.0  # a fit below this, %, gets a note
CORRELATION_S = 0.05  # the longest time over which residuals are taken as correlated (the covariance's lags)


@dataclass(frozen=True)
class ParameterFit:
    """One free parameter's result.

    Parameters
    ----------
    name : str
    datasheet : float
        The model file's value, the fit's start.
    value : float
    low, high : float or None
        The 95 % interval (None where the data do not determine the parameter alone).
    identifiable : bool
    log_scale : bool
    at_bound : bool
        The value is at one of its bounds (the interval means little then).
    relative_sd : float or None
        The standard deviation of log p (about the relative standard deviation).
    """

    name: str
    datasheet: float
    value: float
    low: float | None
    high: float | None
    identifiable: bool
    log_scale: bool
    at_bound: bool
    relative_sd: float | None


@dataclass(frozen=True)
class CombinationFit:
    """A combination the data determine, with its value and 95 % interval.

    Parameters
    ----------
    combination : Combination
    value, low, high : float
    datasheet : float
        Its value with the model file's parameters.
    """

    combination: Combination
    value: float
    low: float
    high: float
    datasheet: float


@dataclass(frozen=True)
class Identification:
    """Everything `identify` found, for the reports and the new model file.

    Parameters
    ----------
    model : Model
    free : tuple of str
    parameters : tuple of ParameterFit
    combinations : tuple of CombinationFit
    statistics : Statistics
    estimation, validation : tuple of SegmentFit
        The runs the fit used and those held out.
    sigma : mapping of str to float
        Each signal's noise level, from the residuals (for a signal in ``solver["quantized"]``, the
        noise under its quantizer).
    floor : float
        The model-error floor of the scenarios' uncertainty.
    uncertainty : mapping of str to float
        What `scenarios.uncertainty` gets for the free parameters.
    model_text : str
        The new model file.
    solver : mapping
        How the fit went: status, iterations, wall time, stride, substeps, solves.
    wall_s : float
    notes : tuple of str
    scaling : Scaling, optional
        How the free parameters were moved (their datasheet values, log or linear, bounds).
    z : numpy.ndarray, optional
        The scaled parameters at the optimum (``statistics.intervals(scaling, z, level)`` gives
        intervals at another level).
    """

    model: Model
    free: tuple[str, ...]
    parameters: tuple[ParameterFit, ...]
    combinations: tuple[CombinationFit, ...]
    statistics: Statistics
    estimation: tuple[SegmentFit, ...]
    validation: tuple[SegmentFit, ...]
    sigma: Mapping[str, float]
    floor: float
    uncertainty: Mapping[str, float]
    model_text: str
    solver: Mapping[str, object]
    wall_s: float
    notes: tuple[str, ...] = field(default_factory=tuple)
    scaling: Scaling | None = None
    z: np.ndarray | None = None

    @property
    def values(self) -> dict[str, float]:
        """The fitted values of the free parameters."""
        return {p.name: p.value for p in self.parameters}


def segments_of(run: Run, model: Model, name: str | None = None) -> Segment:
    """A run as the shooting problem reads it.

    Parameters
    ----------
    run : Run
    model : Model
    name : str, optional
        Its name in the reports (default: the file).

    Returns
    -------
    Segment
    """
    order = list(model.state_names)
    names = tuple(n for n in order if n in run.signals)
    return Segment(name=name or run.path, t=np.asarray(run.t, dtype=float), u=np.asarray(run.u, dtype=float),
                   y=np.column_stack([run.signals[n] for n in names]), channels=tuple(order.index(n) for n in names),
                   names=names)


def _split(segment: Segment, share: float) -> tuple[Segment, Segment]:
    """The segment's first 1 - share for the fit and the rest held out."""
    n = segment.samples
    k = min(n - 3, max(3, int(round((1.0 - share) * n))))

    def part(a: int, b: int) -> Segment:
        label = f"{segment.name} [{segment.t[a]:g}, {segment.t[b - 1]:g}] s"
        return Segment(label, segment.t[a:b], segment.u[a:b], segment.y[a:b], segment.channels, segment.names)

    return part(0, k), part(k, n)


def _initial_sigma(model: Model, segments: Sequence[Segment]) -> dict[str, float]:
    """A first noise level per signal: the sensors section's, else the spread of its second difference."""
    stated = {s.name: math.hypot(s.noise, s.resolution / math.sqrt(12.0))
              for s in (model.sensors.signals if model.sensors is not None else ())}
    out = {}
    for name in {n for s in segments for n in s.names}:
        cols = [s.y[:, s.names.index(name)] for s in segments if name in s.names]
        y = np.concatenate(cols)
        floor = SIGMA_FLOOR * max(float(np.ptp(y)), 1e-9)
        rough = float(np.median([np.std(np.diff(c, 2)) / math.sqrt(6.0) for c in cols if len(c) > 3] or [floor]))
        out[name] = max(stated.get(name) or rough, floor)
    return out


def _residual_sigma(segments: Sequence[Segment], solution: Solution, n_free: int,
                    floor: Mapping[str, float]) -> dict[str, float]:
    """Each signal's noise level from its residuals, the unknowns' share of the degrees of freedom taken out."""
    counts: dict[str, int] = {}
    sums: dict[str, float] = {}
    for seg, r in zip(segments, solution.residuals):
        for j, name in enumerate(seg.names):
            counts[name] = counts.get(name, 0) + len(r)
            sums[name] = sums.get(name, 0.0) + float(np.sum(r[:, j] ** 2))
    total = sum(counts.values())
    unknowns = n_free + 4 * len(segments)
    return {n: max(math.sqrt(sums[n] / max(counts[n] - unknowns * counts[n] / total, 1.0)), floor[n])
            for n in counts}


def _quantizable(model: Model, segments: Sequence[Segment]) -> dict[str, float]:
    """The signals with a quantization step in the sensors section whose readings lie on its grid."""
    stated = {s.name: s.resolution for s in (model.sensors.signals if model.sensors is not None else ())}
    out = {}
    for name in sorted({n for s in segments for n in s.names}):
        q = stated.get(name, 0.0)
        if q > 0 and on_grid([s.y[:, s.names.index(name)] for s in segments if name in s.names], q):
            out[name] = q
    return out


def _columns(segments: Sequence[Segment], solution: Solution, name: str) -> list[np.ndarray]:
    """One signal's residuals, run by run."""
    return [r[:, s.names.index(name)] for s, r in zip(segments, solution.residuals) if name in s.names]


def _union(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """An orthonormal basis (rows) of the span of the rows of a and b, near-parallel rows merged."""
    stacked = np.vstack([a, b]) if len(a) else b
    _, s, vt = np.linalg.svd(stacked, full_matrices=False)
    return vt[s > 0.3]


def _bounds(plant: Plant, bounds: Mapping[str, tuple[float | None, float | None]] | None) -> Scaling:
    start = np.array(plant.values, dtype=float)
    log = start > 0
    lower = np.where(log, start / DEFAULT_BOUND_FACTOR, -np.inf)
    upper = np.where(log, start * DEFAULT_BOUND_FACTOR, np.inf)
    for name, (lo, hi) in (bounds or {}).items():
        if name not in plant.free:
            raise UsageError(f"--bounds: {name!r} is not a free parameter (--free {','.join(plant.free)})")
        i = plant.free.index(name)
        lower[i] = lower[i] if lo is None else lo
        upper[i] = upper[i] if hi is None else hi
        if not lower[i] < upper[i] or not lower[i] <= start[i] <= upper[i]:
            raise UsageError(f"--bounds: {name}'s bounds [{lower[i]:g}, {upper[i]:g}] must hold its datasheet value "
                             f"{start[i]:g}, low below high")
        if log[i] and lower[i] <= 0:
            lower[i] = start[i] / DEFAULT_BOUND_FACTOR ** 2  # a positive parameter stays positive on the log scale
    return Scaling(start=start, log=log, lower=lower, upper=upper)


def _read(model: Model, item: str | os.PathLike | Run, kinds: Mapping[str, str | None]) -> Run:
    return item if isinstance(item, Run) else read_run(item, model, kinds)


def identify(model: str | os.PathLike | Model, runs: Sequence[str | os.PathLike | Run], free: Sequence[str], *,
             validate: Sequence[str | os.PathLike | Run] = (), bounds: Mapping[str, tuple[float | None, float | None]]
             | None = None, stride: int | None = None, substeps: int | None = None, holdout: float = 0.3,
             max_iter: int = 200, progress: Callable[[str], None] | None = None,
             quantized: bool = True) -> Identification:
    """Fit the free parameters of a model file to logged runs (the module's steps).

    Parameters
    ----------
    model : str, os.PathLike or Model
        The model file (or the Model loaded from it: its ``path`` is read for the new file's text).
    runs : sequence of str, os.PathLike or Run
        The logged runs (CSV, `logs`) the parameters are fitted to, jointly.
    free : sequence of str
        The parameters to fit; every other keeps its value.
    validate : sequence, optional
        Runs held out for validation (default: the last of `runs` if there are several, else the
        last `holdout` share of the one).
    bounds : mapping of str to (low, high), optional
        Bounds on free parameters (None: the default, the datasheet / 100 to * 100 for a positive one).
    stride : int, optional
        Samples per shooting interval (default: `NODE_SPACING_S` worth).
    substeps : int, optional
        RK4 steps per sample (default: steps of at most `SUBSTEP_S`).
    holdout : float, optional
        The share of a single run held out when nothing else is; 0 validates on the fit's own data.
    max_iter : int, optional
        IPOPT's iteration limit per solve.
    progress : callable, optional
        Called with a line per stage.
    quantized : bool, optional
        Fit a signal with a quantization step in the sensors section, whose readings lie on its
        grid, by the exact likelihood of its quantized readings (`quantized`); False: least
        squares for every signal, the quantization taken as white noise of variance q^2/12.

    Returns
    -------
    Identification

    Raises
    ------
    LogError
        A run that cannot be used (exit status 2).
    UsageError
        A free parameter or bound that cannot be used.
    ModelError
        An invalid model file.
    """
    tell = progress or (lambda _: None)
    tic = time.perf_counter()
    if not isinstance(model, Model):
        model = load_model(model)
    if not free:
        raise UsageError("--free: name at least one parameter to fit")
    if not runs:
        raise UsageError("give at least one logged run (CSV)")
    if not 0 <= holdout < 1:
        raise UsageError("--holdout must be at least 0 and below 1")
    plant = make_plant(model, free)
    kinds = coordinate_kinds(model, plant.accelerations)
    tell(f"reading {len(runs) + len(validate)} run(s)")
    read = [_read(model, r, kinds) for r in runs]
    held = [_read(model, r, kinds) for r in validate]
    notes = []
    estimation = [segments_of(r, model) for r in read]
    validation = [segments_of(r, model) for r in held]
    if not validation and holdout > 0:
        if len(estimation) > 1:
            validation = [estimation.pop()]
            notes.append(f"{validation[0].name} is held out for validation (the last run; --validate names others)")
        else:
            estimation[0], part = _split(estimation[0], holdout)
            validation = [part]
            notes.append(f"the last {100 * holdout:g} % of {read[0].path} is held out for validation (--holdout)")
    for r in (*read, *held):
        if r.ignored:
            notes.append(f"{r.path}: columns not used: {', '.join(r.ignored)}")
    dt = float(np.median(np.concatenate([np.diff(s.t) for s in estimation])))
    stride = stride or max(1, int(round(NODE_SPACING_S / dt)))
    substeps = substeps or max(1, math.ceil(dt / SUBSTEP_S - 1e-9))
    if stride < 1 or substeps < 1:
        raise UsageError("--stride and --substeps must be at least 1")
    scaling = _bounds(plant, bounds)
    lags = max(1, int(round(CORRELATION_S / dt)))
    sigma = _initial_sigma(model, estimation)
    floors = {n: SIGMA_FLOOR * max(float(np.ptp(np.concatenate([s.y[:, s.names.index(n)] for s in estimation
                                                             if n in s.names]))), 1e-9) for n in sigma}
    pinned = np.zeros((0, len(free)))
    solves, total_iter, total_wall = 0, 0, 0.0
    sol = None
    stats = None
    fresh = True  # the weights or the likelihood changed: IPOPT's multipliers do not carry over
    quantizable = _quantizable(model, estimation) if quantized else {}
    steps: dict[str, float] = {}  # the signals fitted by the likelihood of their quantized readings
    phase = 0  # the solves since the likelihood last changed
    for _ in range(9):
        tell(f"fitting {', '.join(free)} to {sum(s.samples for s in estimation)} samples "
             f"({len(estimation)} run(s), a node every {stride} samples)"
             + (f", {len(pinned)} direction(s) kept at the datasheet" if len(pinned) else "")
             + (f", {', '.join(steps)} by the likelihood of quantized readings" if steps else ""))
        sol = solve(plant, estimation, scaling, sigma, stride, substeps, pinned=pinned, warm=sol,
                    warm_duals=not fresh, max_iter=max_iter, steps=steps)
        solves += 1
        phase += 1
        total_iter += sol.iterations
        total_wall += sol.wall_s
        new_sigma = _residual_sigma(estimation, sol, len(free), floors)
        for name, q in list(steps.items()):
            new_sigma[name] = noise_level(_columns(estimation, sol, name), q, sigma[name])
        # a common factor on every weight moves nothing: only the signals' ratios matter
        ratios = [new_sigma[n] / sigma[n] for n in sigma]
        moved = max(ratios) / min(ratios)
        sigma = new_sigma
        stats = fit_statistics(plant, estimation, scaling, sol, sigma, stride, substeps, lags, steps)
        fresh = moved > REWEIGHT_RATIO and phase < 3
        if fresh:
            continue
        # a direction not pinned yet (each analysis finds the pinned ones again, a little turned: the
        # set of parameters that fit as well is curved in z)
        if len(stats.undetermined) > len(pinned):
            pinned = _union(pinned, stats.pinned)
            continue
        if quantizable and not steps:
            # least squares has brought the trajectory to within a count: now each quantized signal's
            # noise under its quantizer, and the fit again by the exact likelihood where that noise is
            # small against a count (elsewhere least squares is the same likelihood)
            for name, q in quantizable.items():
                s = noise_level(_columns(estimation, sol, name), q, sigma[name])
                if q / (2.0 * s) >= MIN_HALF_WIDTH:
                    steps[name], sigma[name] = q, s
            quantizable = {}
            if steps:
                fresh, phase = True, 0
                continue
        break
    assert sol is not None and stats is not None
    if not sol.success:
        notes.append(f"IPOPT ended with {sol.status}: the values are where it stopped")
    zlo, zhi = scaling.z_bounds()
    intervals = stats.intervals(scaling, sol.z)
    params = []
    for i, name in enumerate(free):
        at_bound = bool(abs(sol.z[i] - zlo[i]) < 1e-6 or abs(sol.z[i] - zhi[i]) < 1e-6)
        ok = bool(stats.identifiable[i])
        params.append(ParameterFit(
            name=name, datasheet=float(scaling.start[i]), value=float(sol.p[i]),
            low=float(intervals[i, 0]) if ok else None, high=float(intervals[i, 1]) if ok else None,
            identifiable=ok, log_scale=bool(scaling.log[i]), at_bound=at_bound,
            relative_sd=float(stats.std[i] * (1.0 if scaling.log[i] else scaling.scale[i] / abs(sol.p[i] or 1.0)))
            if ok else None))
        if at_bound:
            notes.append(f"{name} ended at a bound ({sol.p[i]:.6g}): widen --bounds, or the model lacks something")
    values = dict(model.parameters)
    values.update(dict(zip(free, map(float, sol.p))))
    symbols = {n: model.symbol(n) for n in model.parameters}
    coords = (model.unactuated.name, model.actuated.name)
    combos = []
    if stats.undetermined:
        tell("naming what the data cannot separate")
        for c in name_combinations(plant.accelerations, coords, symbols, values, free, scaling, sol.z,
                                   stats.undetermined):
            v, lo, hi = combination_interval(c, symbols, values, free, scaling, sol.z, stats.covariance)
            sheet = float(c.expr.xreplace({symbols[n]: x for n, x in model.parameters.items()}))
            combos.append(CombinationFit(combination=c, value=v, low=lo, high=hi, datasheet=sheet))
    tell(f"simulating {len(validation)} held-out run(s)")
    fits_est = tuple(segment_fit(s, x, held_out=False) for s, x in zip(estimation, sol.states))
    # the held-out runs' initial states by least squares: each signal's whole error, quantization included
    total = {n: math.hypot(v, steps.get(n, 0.0) / math.sqrt(12.0)) for n, v in sigma.items()}
    fits_val = tuple(simulate_segment(plant, s, sol.p, total, stride, substeps) for s in validation)
    judged = fits_val or fits_est
    worst = min(f.worst for f in judged)
    for f in judged:
        if f.worst < POOR_FIT:
            notes.append(f"{f.segment.name}: the model reproduces it poorly ({f.worst:.0f} %): look in the run for "
                         "what the model lacks (an end stop, a saturated input, Coulomb friction, backlash, a delay)")
    floor = max(MIN_FLOOR, (100.0 - worst) / 100.0) if math.isfinite(worst) else 1.0
    if not fits_val:
        notes.append("no run is held out: the model-error floor comes from the fit's own runs")
    scen = model.scenarios
    uncertainty = {}
    for p in params:
        if p.identifiable and p.low is not None and p.high is not None and p.value != 0 and not p.at_bound:
            half = max(abs(p.high / p.value - 1.0), abs(1.0 - p.low / p.value))
            uncertainty[p.name] = rounded_up(max(floor, half))
        else:
            before = (scen.uncertainty.get(p.name, scen.default_uncertainty) if scen is not None else 0.1)
            uncertainty[p.name] = rounded_up(max(floor, before))
    source, _ = read_model_file(model.path)
    text = identified_text(source, model.path, values={p.name: p.value for p in params},
                           comments=_comment_lines(params, combos, [r.path for r in read], judged, floor),
                           uncertainty=uncertainty)
    solver = {"status": sol.status, "success": sol.success, "iterations": total_iter, "solves": solves,
              "solve_wall_s": total_wall, "stride": stride, "substeps": substeps, "continuity": sol.continuity,
              "samples": int(sum(s.samples for s in estimation)), "quantized": dict(steps)}
    return Identification(model=model, free=tuple(free), parameters=tuple(params), combinations=tuple(combos),
                          statistics=stats, estimation=fits_est, validation=fits_val, sigma=sigma, floor=floor,
                          uncertainty=uncertainty, model_text=text, solver=solver,
                          wall_s=time.perf_counter() - tic, notes=tuple(notes), scaling=scaling, z=sol.z)


def _comment_lines(params: Sequence[ParameterFit], combos: Sequence[CombinationFit], runs: Sequence[str],
                   judged: Sequence[SegmentFit], floor: float) -> list[str]:
    """The comment block the new model file gets above `parameters`."""
    held = [f for f in judged if f.held_out]
    fit = ", ".join(f"{n} {v:.1f} %" for f in judged for n, v in f.fit.items())
    lines = [f"Identified by `ibismc-synth identify` from {', '.join(os.path.basename(r) for r in runs)}"
             f" ({'held-out' if held else 'in-sample'} fit: {fit}):"]
    for p in params:
        if p.identifiable and p.low is not None and p.high is not None:
            lines.append(f"  {p.name} = {p.value:.6g}, 95 % interval {interval_text(p.low, p.high)} "
                         f"(was {p.datasheet:.6g})")
        else:
            lines.append(f"  {p.name} = {p.value:.6g}: not determined alone by these runs; the least change from the "
                         f"datasheet {p.datasheet:.6g} that fits")
    for c in combos:
        lines.append(f"  {c.combination.text} = {c.value:.6g}, 95 % interval {interval_text(c.low, c.high)} "
                     f"(acts on {c.combination.where})")
    lines.append(f"  scenarios.uncertainty of these: the intervals, at least the model-error floor {100 * floor:.2g} %")
    return lines
