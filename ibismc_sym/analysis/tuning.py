"""Robust gain search over a scenario set, for any model.

Every candidate gain set is simulated on every scenario (ibismc_sym.model.scenarios) by the
batch engine (ibismc_sym.simulation.batch: the generated step, compiled C or numpy), and ranked
lexicographically, in this order of importance:

1. the share of scenarios that settle (every coordinate and velocity inside its
   absolute band over the dwell at the end of the run, ibismc_sym.simulation.metrics.settle_dwell:
   a spinning wheel, a creeping cart or a run that only just arrives is not
   settled; a noisy scenario also without chattering; a disturbed one, run from rest, when its
   velocities settle and e1 = x1 - r is back near 0, the positions resting where the
   disturbance holds them), then the slowest integral time constant beyond a quarter of the run,
2. the worst and then the median settling time, then the ITAE of p1 - r and p2,
3. the margin of |b| above b_min along the runs (keeps the law away from its
   singularity): min |b| / b_min below `MARGIN_AIM` costs,
4. the effort: total variation and peak of u.

With ``low_noise`` (``ibismc-synth tune --low-noise``) a constraint ranks above all of them:
the law's gain from sensor noise to u at the equilibrium (`noise_gains`: sensor noise reaches
u through the gains on the estimated velocities) at most the LQR baseline's.  The search then
finds the most robust gains among those as quiet as the linear controller.

The order is enforced by weights that separate the terms by orders of magnitude
(`Objective`).  The search is seeded: random candidates, half log-uniform within `BOUNDS`
and half log-normal around the best so far, then scipy's differential evolution from the
best of them, stopped when the time budget would be exceeded.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np
import scipy.optimize
import sympy

from ibismc_sym.analysis.robustness import position_noise
from ibismc_sym.codegen.casadi_export import functions
from ibismc_sym.codegen.law import law_expressions
from ibismc_sym.core.errors import ExitStatus, IbismcError
from ibismc_sym.core.interface import flat_param_names
from ibismc_sym.core.symbols import GAIN_NAMES, X
from ibismc_sym.model.scenarios import Scenarios
from ibismc_sym.simulation.batch import BatchEngine
from ibismc_sym.simulation.distributed import run_batch
from ibismc_sym.simulation.scenario_runs import ScenarioSet, scenario_runs, settle_bands
from ibismc_sym.synthesis.lqr import LQRError, lqr_design, lqr_gain_or_none

__all__ = ["BOUNDS", "MARGIN_AIM", "TuningError", "velocity_gains", "noise_gains", "lqr_noise_gain", "NOISE_RMS_FRACTION", "E1_BAND_FRACTION", "LOCAL_SPREAD", "integral_time_constants", "noise_limits", "scenario_settled", "Objective", "Evaluation", "TuneResult", "Evaluator", "tune",
           "summarize"]

# log-uniform search bounds per gain
BOUNDS: dict[str, tuple[float, float]] = {
    "kappa1": (1e-2, 3e1), "kappa2": (1e-2, 3e1), "kappa3": (1e-1, 1e2),
    "kappa4": (1e-1, 3e2), "kappa5": (1e-5, 1e0),
    "eta1": (1e-4, 3e2), "eta2": (1e-4, 3e2), "eta3": (1e-4, 3e2), "eta4": (1e-3, 3e2),
}
MARGIN_AIM = 10.0  # min |b| / b_min below this costs
# A noisy scenario settles only with RMS u at most this share of the input scale, and no more
# than the LQR baseline's on the same run where LQR settles it (`noise_limits`).
NOISE_RMS_FRACTION = 0.1
E1_BAND_FRACTION = 0.05  # a disturbed scenario settles only with |e1| at the end within this share of p1's band
LOCAL_SPREAD = 0.3  # decades: the spread of the random phase's draws around the best so far


class TuningError(IbismcError):
    """The search cannot run as asked (e.g. --low-noise without an LQR baseline)."""

    exit_status = ExitStatus.INTERNAL


def velocity_gains(synthesis, gains: np.ndarray, du_dq=None) -> np.ndarray:
    """The law's gains du/dp1' and du/dp2' at the equilibrium, per gain set.

    The CasADi Jacobian ``du_dq`` of the generated law at rest (q, chi, z and the reference 0),
    evaluated for all gain sets at once.

    Parameters
    ----------
    synthesis : Synthesis
    gains : numpy.ndarray
        (G, 9) in GAIN_NAMES order.
    du_dq : casadi.Function, optional
        The law's ``du_dq`` (`ibismc_sym.codegen.casadi_export.functions`), built if not given.

    Returns
    -------
    numpy.ndarray
        (G, 2)
    """
    le = law_expressions(synthesis)
    du_dq = functions(le)["du_dq"] if du_dq is None else du_dq
    names = flat_param_names(le.param_names)
    P = np.tile(np.array(le.flat_param_defaults, dtype=float), (gains.shape[0], 1))
    P[:, [names.index(n) for n in GAIN_NAMES]] = gains
    G = gains.shape[0]
    J = np.array(du_dq.map(G)(np.zeros((4, G)), np.zeros((3, G)), np.zeros((1, G)), np.zeros((5, G)),
                              P.T)).reshape(G, 4)
    return J[:, [1, 3]]


def noise_gains(synthesis, gains: np.ndarray, std: Sequence[float], du_dq=None) -> np.ndarray:
    """The law's gain from position noise to u through the estimated velocities, per gain set.

    At the equilibrium, sqrt((du/dp1' s1)^2 + (du/dp2' s2)^2) with s1, s2 the noise's standard
    deviations on p1 and p2: a filtered difference of noisy positions feeds each velocity
    noise proportional to its position's, and u takes it through the law's velocity gains
    (`velocity_gains`; the positions' own gains pass the noise unamplified and are left out).

    Parameters
    ----------
    synthesis : Synthesis
    gains : numpy.ndarray
        (G, 9) in GAIN_NAMES order.
    std : sequence of float
        (2,) noise standard deviations on (p1, p2).
    du_dq : casadi.Function, optional
        The law's ``du_dq``, built if not given.

    Returns
    -------
    numpy.ndarray
        (G,)
    """
    k = velocity_gains(synthesis, gains, du_dq)
    return np.hypot(k[:, 0] * std[0], k[:, 1] * std[1])


def lqr_noise_gain(synthesis, std: Sequence[float]) -> float:
    """`noise_gains` of the LQR baseline: the same measure of its gain K.

    Parameters
    ----------
    synthesis : Synthesis
    std : sequence of float
        (2,) noise standard deviations on (p1, p2).

    Returns
    -------
    float

    Raises
    ------
    TuningError
        The linearization has no LQR (ibismc_sym.synthesis.lqr).
    """
    try:
        K = lqr_design(synthesis).K
    except LQRError as exc:
        raise TuningError(f"--low-noise compares the law with the LQR baseline, and there is none for "
                          f"this linearization: {exc}") from None
    return float(np.hypot(K[1] * std[0], K[3] * std[1]))


def integral_time_constants(synthesis, gains: np.ndarray) -> np.ndarray | None:
    """The slowest time constant of the closed loop's integral modes, per gain set (Case II).

    At the equilibrium the design's error dynamics are linear and block triangular
    (docs/method.md, section 9): -kappa4, -eta4 and the eigenvalues of
    [[-K + S, -N], [I, 0]] with K = diag(kappa1..3), N = diag(eta1..3) and S the skew
    coupling of e1, e2, e3 through 1 and H11(0).  Checked against the linearization of the
    generated code (tests/test_tuning.py).

    Parameters
    ----------
    synthesis : Synthesis
    gains : numpy.ndarray
        (G, 9) in GAIN_NAMES order.

    Returns
    -------
    numpy.ndarray or None
        (G,) -1 / max Re lambda (inf where a mode is not stable); None in Case I.
    """

    d = synthesis.design
    if d.case != "II":
        return None
    h = float(sympy.sympify(d.H11).subs({**synthesis.model.parameter_values(), **{x: 0 for x in X}}))
    G = gains.shape[0]
    k1, k2, k3, k4, _, e1, e2, e3, e4 = gains.T
    A = np.zeros((G, 6, 6))
    A[:, 0, 0], A[:, 1, 1], A[:, 2, 2] = -k1, -k2, -k3
    A[:, 0, 1], A[:, 1, 0], A[:, 1, 2], A[:, 2, 1] = 1.0, -1.0, h, -h
    A[:, 0, 3], A[:, 1, 4], A[:, 2, 5] = -e1, -e2, -e3
    A[:, 3, 0] = A[:, 4, 1] = A[:, 5, 2] = 1.0
    lam = np.linalg.eigvals(A).real.max(axis=1)
    lam = np.maximum(lam, np.maximum(-k4, -e4))
    with np.errstate(divide="ignore"):
        return np.where(lam < 0, -1.0 / lam, np.inf)


@dataclass
class Evaluation:
    """The measures of each candidate over the scenario set (row g: candidate g).

    Attributes
    ----------
    settled : numpy.ndarray
        (G,) share of scenarios that settle.
    worst_settle, median_settle : numpy.ndarray
        (G,) over the scenarios, s; an unsettled scenario counts as twice the run length.
    itae : numpy.ndarray
        (G,) mean over the scenarios of the ITAE of p1 - r plus that of p2, each over its band.
    margin : numpy.ndarray
        (G,) the smallest min |b| / b_min over the scenarios.
    tv, peak : numpy.ndarray
        (G,) the median total variation and peak |u| over the scenarios.
    J : numpy.ndarray
        (G,) the objective (smaller is better).
    tau_slow : numpy.ndarray, optional
        (G,) the slowest time constant of the integral loops at the equilibrium, s.
    noise_ratio : numpy.ndarray, optional
        (G,) `noise_gains` over the LQR baseline's (only with ``low_noise``).
    """

    settled: np.ndarray
    worst_settle: np.ndarray
    median_settle: np.ndarray
    itae: np.ndarray
    margin: np.ndarray
    tv: np.ndarray
    peak: np.ndarray
    J: np.ndarray
    tau_slow: np.ndarray | None = None
    noise_ratio: np.ndarray | None = None

    def row(self, g: int) -> dict[str, float]:
        """Candidate g's measures as plain numbers.

        Parameters
        ----------
        g : int

        Returns
        -------
        dict
        """
        keys = ("settled", "worst_settle", "median_settle", "itae", "margin", "tv", "peak", "J", "tau_slow",
                "noise_ratio")
        return {k: float(getattr(self, k)[g]) for k in keys if getattr(self, k) is not None}


@dataclass(frozen=True)
class Objective:
    """Weights of the lexicographic objective (see the module docstring).

    Attributes
    ----------
    quiet, settled, integral, worst, median, itae, margin, effort : float
        Weights of the decades by which the noise gain exceeds the LQR baseline's (``low_noise``:
        a constraint: 1 % above outweighs every scenario), 1 - settled share, the decades by
        which the slowest integral mode is slower than `tau_cap_fraction` of the run (integral
        action that acts), worst and median settling time over the run length, normalized ITAE,
        the margin shortfall and the normalized effort.
    tau_cap_fraction : float
    """

    quiet: float = 1e7
    settled: float = 1e4
    integral: float = 1e3  # per decade of the slowest time constant above `tau_cap_fraction` of the run
    worst: float = 1e2
    median: float = 1e1
    itae: float = 1.0
    margin: float = 1.0
    effort: float = 1.0
    tau_cap_fraction: float = 0.25

    def __call__(self, ev: Evaluation, duration: float, u_scale: float) -> np.ndarray:
        """The objective of every candidate.

        Parameters
        ----------
        ev : Evaluation
        duration : float
            Run length, s (normalizes the settling times).
        u_scale : float
            A force or torque scale (the input limit, else the largest peak), normalizes the effort.

        Returns
        -------
        numpy.ndarray
        """
        short = np.maximum(0.0, np.log10(MARGIN_AIM) - np.log10(np.maximum(ev.margin, 1e-12)))
        slow = 0.0 if ev.tau_slow is None else np.maximum(
            0.0, np.log10(np.maximum(ev.tau_slow, 1e-12) / (self.tau_cap_fraction * duration)))
        loud = 0.0 if ev.noise_ratio is None else np.maximum(0.0, np.log10(np.maximum(ev.noise_ratio, 1e-12)))
        return (self.quiet * loud + self.settled * (1.0 - ev.settled) + self.integral * slow
                + self.worst * ev.worst_settle / duration + self.median * ev.median_settle / duration + self.itae * np.log1p(ev.itae)
                + self.margin * short
                + self.effort * (np.log1p(ev.tv / (u_scale * duration)) + ev.peak / u_scale))


def noise_limits(synthesis, runs, bands: np.ndarray, u_scale: float, noisy: np.ndarray) -> np.ndarray:
    """The RMS u a candidate may reach on each noisy scenario and still count it as settled.

    `NOISE_RMS_FRACTION` of `u_scale` (no chattering), and no more than the LQR baseline's
    RMS u on the same run (the same noise draw, the same velocity estimator) where LQR settles
    it: the nonlinear law must be as quiet as the linear one it replaces.

    Parameters
    ----------
    synthesis : Synthesis
    runs : Runs
        The scenario runs (S rows).
    bands : numpy.ndarray
        (4,) absolute settling bands.
    u_scale : float
    noisy : numpy.ndarray
        (S,) bool.

    Returns
    -------
    numpy.ndarray
        (S,) bounds of RMS u (inf for a scenario without noise).
    """
    limits = np.full(len(noisy), np.inf)
    if not noisy.any():
        return limits
    limits[noisy] = NOISE_RMS_FRACTION * u_scale
    if lqr_gain_or_none(synthesis) is None:  # no LQR for this linearization
        return limits
    idx = np.flatnonzero(noisy)
    engine = BatchEngine(synthesis, controller="lqr")
    lqr = engine.run(engine.own(runs.take(idx)), settle_band=bands)
    rms = np.asarray(lqr.u_rms, dtype=float)
    ok = lqr.settled & np.isfinite(rms)
    limits[idx[ok]] = np.minimum(limits[idx[ok]], rms[ok])
    return limits


def scenario_settled(result, n_candidates: int, n_scenarios: int, bands: np.ndarray, u_scale: float,
                     noisy: np.ndarray | None = None, disturbed: np.ndarray | None = None,
                     noise_limit: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Which runs of candidates x scenarios settle, and when, as the tuner judges them.

    Parameters
    ----------
    result : EngineResult
        Row g * S + i: candidate g on scenario i.
    n_candidates, n_scenarios : int
    bands : numpy.ndarray
        (4,) absolute settling bands.
    u_scale : float
        The input scale of the noise criterion where `noise_limit` is not given.
    noisy, disturbed : numpy.ndarray, optional
        (S,) bool, as for `summarize`.
    noise_limit : numpy.ndarray, optional
        (S,) RMS u bounds of the noisy scenarios (`noise_limits`); default `NOISE_RMS_FRACTION`
        of `u_scale`.

    Returns
    -------
    settled : numpy.ndarray
        (G, S) bool.
    latest : numpy.ndarray
        (G, S) the latest settling time over the coordinates that are judged, s.
    """
    G, S = n_candidates, n_scenarios
    settled = result.settled.reshape(G, S)
    latest = np.max(np.nan_to_num(result.settling_time, nan=0.0), axis=1).reshape(G, S)  # all 4 coordinates
    if noisy is not None and noisy.any():
        limit = NOISE_RMS_FRACTION * u_scale if noise_limit is None else np.asarray(noise_limit)[None, :]
        calm = np.nan_to_num(result.u_rms, nan=np.inf).reshape(G, S) <= limit
        settled = settled & (calm | ~noisy[None, :])
    if disturbed is not None and disturbed.any():
        # Under a constant disturbance the loop rests at a disturbed equilibrium: p2 tilted to hold
        # it and p1 off by the structural offset G(p2*) - G(0), so the positions are not judged
        # against the reference.  It settles when it completes, its velocities stay in their bands
        # over the dwell at the end, and the integral action brings e1 = x1 - r within a twentieth
        # of p1's band by the end.
        velocities = result.settling_time[:, [1, 3]]
        at_rest = result.settled_in((1, 3)).reshape(G, S)
        rejected = np.abs(np.nan_to_num(result.e1_final, nan=np.inf)).reshape(G, S) <= E1_BAND_FRACTION * bands[0]
        settled = np.where(disturbed[None, :], at_rest & rejected, settled)
        latest = np.where(disturbed[None, :], np.max(np.nan_to_num(velocities, nan=0.0), axis=1).reshape(G, S),
                          latest)
    return settled, latest


def summarize(result, n_candidates: int, n_scenarios: int, bands: np.ndarray, duration: float,
              objective: Objective, u_scale: float, noisy: np.ndarray | None = None,
              tau_slow: np.ndarray | None = None, disturbed: np.ndarray | None = None,
              noise_limit: np.ndarray | None = None, noise_ratio: np.ndarray | None = None) -> Evaluation:
    """Measures per candidate from the batch result of candidates x scenarios.

    Parameters
    ----------
    result : EngineResult
        Row g * S + i: candidate g on scenario i.
    n_candidates, n_scenarios : int
    bands : numpy.ndarray
        (4,) absolute settling bands.
    duration : float
    objective : Objective
    u_scale : float
    noisy : numpy.ndarray, optional
        (S,) bool: the scenarios with measurement noise; they count as settled only when the
        RMS of u over their second half is at most `noise_limit` (the chattering a noisy sensor
        causes is part of "settled").
    tau_slow : numpy.ndarray, optional
        (G,) the slowest integral time constant of each candidate.
    disturbed : numpy.ndarray, optional
        (S,) bool: the scenarios with a constant disturbance (run from rest); they count as
        settled when they complete, their velocities settle and e1 = x1 - r ends within
        `E1_BAND_FRACTION` of p1's band.  The positions rest at the disturbed equilibrium (p2
        tilted to hold the disturbance, p1 off by its structural offset), not at the reference.
    noise_limit : numpy.ndarray, optional
        (S,) RMS u bounds of the noisy scenarios (`noise_limits`); default `NOISE_RMS_FRACTION`
        of `u_scale`.
    noise_ratio : numpy.ndarray, optional
        (G,) each candidate's `noise_gains` over the LQR baseline's (the ``low_noise`` constraint).

    Returns
    -------
    Evaluation
    """
    G, S = n_candidates, n_scenarios
    settled, latest = scenario_settled(result, G, S, bands, u_scale, noisy, disturbed, noise_limit)
    ts = np.where(settled, latest, 2.0 * duration)
    itae = result.itae / np.maximum(np.array([bands[0], bands[2]]) * duration ** 2, 1e-12)
    itae = np.where(result.ok[:, None], itae, 1e3).sum(axis=1).reshape(G, S)
    margin = np.where(result.ok, result.b_margin, 0.0).reshape(G, S)
    tv = np.nan_to_num(result.u_tv, nan=np.inf).reshape(G, S)
    peak = np.nan_to_num(result.u_peak, nan=np.inf).reshape(G, S)
    ev = Evaluation(settled=settled.mean(axis=1), worst_settle=ts.max(axis=1), median_settle=np.median(ts, axis=1),
                    itae=itae.mean(axis=1), margin=np.nanmin(margin, axis=1), tv=np.median(tv, axis=1),
                    peak=np.median(peak, axis=1), J=np.zeros(G), tau_slow=tau_slow, noise_ratio=noise_ratio)
    ev.J = objective(ev, duration, u_scale)
    return ev


class Evaluator:
    """Scores gain sets on a scenario set: the batch engine locally, or on a dask cluster.

    Parameters
    ----------
    synthesis : Synthesis
    scenarios : Scenarios
    backend : str, optional
        The batch engine's backend.
    scheduler : str, optional
        A dask.distributed scheduler address: runs are sharded by candidate over its workers.
    objective : Objective, optional
    low_noise : bool, optional
        Rank first that the law's `noise_gains` is at most the LQR baseline's (for the robustness
        report's sensor noise: the model's own, or 1 mm and 0.1 deg).

    Raises
    ------
    TuningError
        ``low_noise`` for a model without an LQR baseline.
    """

    def __init__(self, synthesis, scenarios: Scenarios, backend: str = "auto", scheduler: str | None = None,
                 objective: Objective | None = None, low_noise: bool = False):
        self.synthesis = synthesis
        self.engine = BatchEngine(synthesis, backend)
        self.set: ScenarioSet = scenario_runs(self.engine, synthesis, scenarios)
        self.bands = settle_bands(synthesis, scenarios)
        m = synthesis.model
        self.duration = float(m.simulation.duration if scenarios.duration is None else scenarios.duration)
        self.objective = objective or Objective()
        self.u_scale = float(m.input_limit) if m.input_limit else 100.0
        self.noise_limit = noise_limits(synthesis, self.set.runs, self.bands, self.u_scale, self.set.kind == "noise")
        self.gain_index = [self.engine.param_names.index(n) for n in GAIN_NAMES]
        self.base = np.array(self.engine.runs().ctrl_params[0], dtype=float)
        self.noise_std: np.ndarray | None = None
        self.lqr_noise_gain = math.nan
        if low_noise:
            self.noise_std = position_noise(synthesis)
            self.lqr_noise_gain = lqr_noise_gain(synthesis, self.noise_std)
            self._du_dq = functions(law_expressions(synthesis))["du_dq"]
        self.scheduler = scheduler
        self._client = None
        self.evaluations = 0

    def params(self, gains: np.ndarray) -> np.ndarray:
        """Controller parameter vectors with the gains (G, 9 in GAIN_NAMES order) set.

        Parameters
        ----------
        gains : numpy.ndarray

        Returns
        -------
        numpy.ndarray
        """
        P = np.tile(self.base, (gains.shape[0], 1))
        P[:, self.gain_index] = gains
        return P

    def __call__(self, gains: np.ndarray) -> Evaluation:
        """Evaluate gain sets.

        Parameters
        ----------
        gains : numpy.ndarray
            (G, 9) in GAIN_NAMES order.

        Returns
        -------
        Evaluation
        """
        gains = np.atleast_2d(np.asarray(gains, dtype=float))
        runs = self.set.runs.cross(self.params(gains))
        result = run_batch(self.engine, runs, self.bands, self.scheduler)
        self.evaluations += gains.shape[0]
        return summarize(result, gains.shape[0], len(self.set.runs), self.bands, self.duration, self.objective,
                         self.u_scale, noisy=self.set.kind == "noise",
                         tau_slow=integral_time_constants(self.synthesis, gains),
                         disturbed=self.set.kind == "disturbance", noise_limit=self.noise_limit,
                         noise_ratio=None if self.noise_std is None
                         else noise_gains(self.synthesis, gains, self.noise_std, self._du_dq) / self.lqr_noise_gain)

@dataclass
class TuneResult:
    """What a search found.

    Attributes
    ----------
    gains : dict
        The best gain set.
    before, after : dict
        The measures of the model file's gains and of the best ones.
    history : list of dict
        Per step of the search: elapsed s, evaluations, best measures.
    evaluations : int
    wall_s : float
    n_scenarios : int
    """

    gains: dict[str, float]
    before: dict[str, float]
    after: dict[str, float]
    history: list[dict] = field(default_factory=list)
    evaluations: int = 0
    wall_s: float = 0.0
    n_scenarios: int = 0


def tune(synthesis, scenarios: Scenarios | None = None, *, budget_s: float = 240.0, seed: int = 0,
         population: int = 32, backend: str = "auto", scheduler: str | None = None,
         bounds: Mapping[str, tuple[float, float]] | None = None,
         progress: Callable[[dict], None] | None = None, init: Sequence[Mapping[str, float]] = (),
         max_evaluations: int | None = None, low_noise: bool = False) -> TuneResult:
    """Search the gains of the model's design on its scenarios within a time budget.

    Parameters
    ----------
    synthesis : Synthesis
    scenarios : Scenarios, optional
        Default: the model file's (or the defaults).
    budget_s : float, optional
        Wall-time budget, s; kept within 10 % (the search stops before a step that would pass it).
    seed : int, optional
        Makes the search reproducible (for a given budget and machine speed, the number of
        steps it fits may differ).
    population : int, optional
        Candidates per step.
    backend : str, optional
        The batch engine's backend.
    scheduler : str, optional
        A dask.distributed scheduler address.
    bounds : mapping, optional
        Log-uniform bounds per gain (default `BOUNDS`, widened to hold the model file's gains
        with `LOCAL_SPREAD` decades around them).
    progress : callable, optional
        Called after each step with the best so far (plain units).
    init : sequence of mapping, optional
        Gain sets added to the first step (the model file's are always added).
    max_evaluations : int, optional
        Stop after this many gain sets as well (a search that does not depend on the
        machine's speed: reproducible for a given seed).
    low_noise : bool, optional
        Rank first a noise gain at most the LQR baseline's (`Evaluator`).

    Returns
    -------
    TuneResult

    Raises
    ------
    TuningError
        ``low_noise`` for a model without an LQR baseline.
    """
    start = time.perf_counter()
    if scenarios is None:
        scenarios = getattr(synthesis.model, "scenarios", None) or Scenarios()
    ev = Evaluator(synthesis, scenarios, backend, scheduler, low_noise=low_noise)
    explicit = bounds is not None
    bounds = dict(BOUNDS if bounds is None else bounds)
    shipped = np.array([[synthesis.model.gains[n] for n in GAIN_NAMES]])
    # Unless bounds are given, the box holds the model file's gains with LOCAL_SPREAD decades
    # around them: gains beyond the default bounds (a stiff plant's large etas) are refined, not
    # clipped away.
    with np.errstate(divide="ignore"):
        g0 = np.log10(shipped[0])
    lb = np.log10([bounds[n][0] for n in GAIN_NAMES])
    ub = np.log10([bounds[n][1] for n in GAIN_NAMES])
    if not explicit:
        finite = np.isfinite(g0)
        lb = np.where(finite, np.minimum(lb, g0 - LOCAL_SPREAD), lb)
        ub = np.where(finite, np.maximum(ub, g0 + LOCAL_SPREAD), ub)
    rng = np.random.default_rng(seed)
    first = np.vstack([shipped, *[np.array([[g[n] for n in GAIN_NAMES]]) for g in init]])
    history: list[dict] = []
    best = {"J": math.inf, "gains": shipped[0], "ev": None}
    step_s = [0.0]

    def record(gains: np.ndarray, e: Evaluation) -> None:
        i = int(np.argmin(e.J))
        if e.J[i] < best["J"]:
            best.update(J=float(e.J[i]), gains=gains[i].copy(), ev=e.row(i))
        entry = {"elapsed_s": time.perf_counter() - start, "evaluations": ev.evaluations, **best["ev"]}
        history.append(entry)
        if progress is not None:
            progress(entry)

    t0 = time.perf_counter()
    e0 = ev(first)
    before = e0.row(0)
    record(first, e0)
    step_s[0] = (time.perf_counter() - t0) * population / max(1, len(first))

    def fits() -> bool:
        if max_evaluations is not None and ev.evaluations + population > max_evaluations:
            return False
        return time.perf_counter() - start + step_s[0] <= budget_s

    # random phase, a third of the budget: half the candidates log-uniform in the bounds, half
    # around the best so far (LOCAL_SPREAD decades), which refines a good start such as the
    # model file's gains instead of waiting for the global draws to land near it
    pool_x, pool_J = [np.log10(np.clip(first, 10 ** lb, 10 ** ub))], [e0.J]
    random_steps = 0
    while fits() and (time.perf_counter() - start < budget_s / 3 if max_evaluations is None
                      else random_steps < 2):
        random_steps += 1
        t0 = time.perf_counter()
        x = lb + (ub - lb) * rng.random((population, len(GAIN_NAMES)))
        near = population // 2
        x[:near] = np.clip(np.log10(best["gains"]) + rng.normal(0.0, LOCAL_SPREAD, (near, len(GAIN_NAMES))), lb, ub)
        e = ev(10 ** x)
        record(10 ** x, e)
        pool_x.append(x)
        pool_J.append(e.J)
        step_s[0] = time.perf_counter() - t0
    X, J = np.vstack(pool_x), np.concatenate(pool_J)
    init_pop = X[np.argsort(J)[:max(5, population)]]
    if len(init_pop) >= 5 and fits():
        class _Stop(Exception):
            pass

        def f(xT: np.ndarray) -> np.ndarray:
            if not fits():
                raise _Stop
            t0 = time.perf_counter()
            x = np.asarray(xT).T
            e = ev(10 ** x)
            record(10 ** x, e)
            step_s[0] = time.perf_counter() - t0
            return e.J
        try:
            scipy.optimize.differential_evolution(
                f, list(zip(lb, ub)), init=init_pop, maxiter=10 ** 6, seed=seed, vectorized=True,
                updating="deferred", polish=False, tol=0.0, atol=0.0)
        except _Stop:
            pass
    gains = dict(zip(GAIN_NAMES, (float(v) for v in best["gains"])))
    return TuneResult(gains, before, dict(best["ev"]), history, ev.evaluations, time.perf_counter() - start,
                      len(ev.set.runs))
