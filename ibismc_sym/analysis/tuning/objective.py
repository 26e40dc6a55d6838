"""The search's objective: when a run of a candidate counts as settled, the measures of each
candidate over the scenarios (`Evaluation`), and the weights that rank them lexicographically
(`Objective`, in the order of the package's docstring)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ibismc_sym.simulation.batch import BatchEngine
from ibismc_sym.simulation.batch_runs import EngineResult, Runs
from ibismc_sym.synthesis.lqr import lqr_gain_or_none
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["MARGIN_AIM", "NOISE_RMS_FRACTION", "E1_BAND_FRACTION", "Evaluation", "Objective", "noise_limits",
           "scenario_settled", "summarize"]

MARGIN_AIM = 10.0  # min |b| / b_min below this costs
# A noisy scenario settles only with RMS u at most this share of the input scale, and no more
# than the LQR baseline's on the same run where LQR settles it (`noise_limits`).
NOISE_RMS_FRACTION = 0.1
E1_BAND_FRACTION = 0.05  # a disturbed scenario settles only with |e1| at the end within this share of p1's band


@dataclass
class Evaluation:
    """The measures of each candidate over the scenario set (row g: candidate g).

    Parameters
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
    region : numpy.ndarray, optional
        (G,) the share of the region grid's starts held (only with the ``roa`` and ``mixed``
        objectives, ibismc_sym.analysis.tuning.region).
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
    region: np.ndarray | None = None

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
                "noise_ratio", "region")
        return {k: float(getattr(self, k)[g]) for k in keys if getattr(self, k) is not None}


@dataclass(frozen=True)
class Objective:
    """Weights of the lexicographic objective (see the package's docstring, ibismc_sym.analysis.tuning).

    Parameters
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
                + self.worst * ev.worst_settle / duration + self.median * ev.median_settle / duration
                + self.itae * np.log1p(ev.itae)
                + self.margin * short
                + self.effort * (np.log1p(ev.tv / (u_scale * duration)) + ev.peak / u_scale))


def noise_limits(synthesis: Synthesis, runs: Runs, bands: np.ndarray, u_scale: float, noisy: np.ndarray) -> np.ndarray:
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


def scenario_settled(result: EngineResult, n_candidates: int, n_scenarios: int, bands: np.ndarray, u_scale: float,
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


def summarize(result: EngineResult, n_candidates: int, n_scenarios: int, bands: np.ndarray, duration: float,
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
