"""Scoring gain sets on a scenario set: every candidate on every scenario through the batch engine
(locally or on a dask cluster), summarized by the objective; with the ``roa`` or ``mixed``
objective, also on the region grid (ibismc_sym.analysis.tuning.region)."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ibismc_sym.analysis.robustness import position_noise
from ibismc_sym.analysis.tuning.integral import integral_time_constants
from ibismc_sym.analysis.tuning.noise import lqr_noise_gain, noise_gains
from ibismc_sym.analysis.tuning.objective import Evaluation, Objective, noise_limits, summarize
from ibismc_sym.analysis.tuning.region import (
    GRID,
    OBJECTIVES,
    Box,
    RegionGrid,
    held_starts,
    region_grid,
    region_objective,
)
from ibismc_sym.codegen.casadi_export import functions
from ibismc_sym.codegen.law import law_expressions
from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.model.scenarios import Scenarios
from ibismc_sym.simulation.batch import BatchEngine
from ibismc_sym.simulation.scenario_runs import ScenarioSet, scenario_runs, settle_bands
from ibismc_sym.simulation.sweep_cache import run_sweep
from ibismc_sym.synthesis.lqr import DEFAULT_INPUT_SCALE, lqr_gain_or_none
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["Evaluator"]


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
    low_noise : bool or float, optional
        Rank first that the law's `noise_gains` is at most the LQR baseline's (for the robustness
        report's sensor noise: the model's own, or 1 mm and 0.1 deg); a number: at most that
        many times the LQR baseline's (a margin below 1), and `Evaluation.noise_ratio` is then
        over that allowance.
    kind : str, optional
        What to rank by, one of `OBJECTIVES`: "scenarios" (the scenario set), "roa" (the region
        grid's share; the grid's runs are then the scenario set) or "mixed" (the share, then the
        scenario objective).
    grid : (int, int), optional
        The region grid's points in p1 and p2 (``roa`` and ``mixed``; default `GRID`).
    box : ((float, float), (float, float)), optional
        The region grid's (p1(0), p2(0)) box (default: the scenario box, `region_grid`).
    rates : sequence of float, optional
        The region grid's controller rates, Hz, every start must settle at (default the model's own).

    Raises
    ------
    TuningError
        ``low_noise`` for a model without an LQR baseline.
    """

    def __init__(self, synthesis: Synthesis, scenarios: Scenarios, backend: str = "auto", scheduler: str | None = None,
                 objective: Objective | None = None, low_noise: bool | float = False, kind: str = "scenarios",
                 grid: tuple[int, int] | None = None, box: Box | None = None, rates: Sequence[float] = ()):
        if kind not in OBJECTIVES:
            raise ValueError(f"unknown objective {kind!r}; known: {', '.join(OBJECTIVES)}")
        self.synthesis = synthesis
        self.kind = kind
        self.scenarios = scenarios
        self.engine = BatchEngine(synthesis, backend)
        m = synthesis.model
        self.duration = float(m.simulation.duration if scenarios.duration is None else scenarios.duration)
        self.region: RegionGrid | None = None
        if kind != "scenarios":
            self.region = region_grid(synthesis, scenarios, self.engine, grid or GRID, box, rates)
            self._region_runs = self.region.runs(self.engine, self.duration)
        if kind == "roa":  # the grid's runs are what is measured
            N, D = self.region.n_starts, self.region.draws  # type: ignore[union-attr]  # set just above
            names = ([f"grid start {i}" for i in range(N)]
                     + [f"grid start {i}, draw {j}" for i in range(N) for j in range(D)])
            kinds = ["start"] * N + ["parameters"] * (N * D)
            periods = self.region.periods  # type: ignore[union-attr]
            if periods:
                names = [f"{n} at {1.0 / h:g} Hz" for h in periods for n in names]
                kinds = kinds * len(periods)
            self.set: ScenarioSet = ScenarioSet(self._region_runs, names, np.array(kinds))
        else:
            self.set = scenario_runs(self.engine, synthesis, scenarios)
        self.bands = settle_bands(synthesis, scenarios)
        self.objective = objective or Objective()
        self.u_scale = float(m.input_limit) if m.input_limit else DEFAULT_INPUT_SCALE
        self.noise_limit = noise_limits(synthesis, self.set.runs, self.bands, self.u_scale, self.set.kind == "noise")
        self.gain_index = [self.engine.param_names.index(n) for n in GAIN_NAMES]
        self.base = np.array(self.engine.runs().ctrl_params[0], dtype=float)
        self.noise_std: np.ndarray | None = None
        self.noise_allowance = math.nan  # the noise gain allowed: LQR's times the ratio (True: 1)
        if low_noise:
            self.noise_std = position_noise(synthesis)
            self.noise_allowance = lqr_noise_gain(synthesis, self.noise_std) * float(low_noise)
            self._du_dq = functions(law_expressions(synthesis))["du_dq"]
        self.scheduler = scheduler
        self._client = None
        self._lqr: BatchEngine | None = None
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
        G = gains.shape[0]
        P = self.params(gains)
        # inside a sweep_cache context the evaluations are stored and reused (a resumed tune)
        result = run_sweep(self.engine, self.set.runs.cross(P), self.bands, self.scheduler)
        self.evaluations += G
        ev = summarize(result, G, len(self.set.runs), self.bands, self.duration, self.objective,
                       self.u_scale, noisy=self.set.kind == "noise",
                       tau_slow=integral_time_constants(self.synthesis, gains),
                       disturbed=self.set.kind == "disturbance", noise_limit=self.noise_limit,
                       noise_ratio=None if self.noise_std is None
                       else noise_gains(self.synthesis, gains, self.noise_std, self._du_dq) / self.noise_allowance)
        if self.region is None:
            return ev
        on_grid = result if self.kind == "roa" else run_sweep(self.engine, self._region_runs.cross(P), self.bands,
                                                              self.scheduler)
        ev.region = held_starts(on_grid, self.region, G).mean(axis=1)
        ev.J = region_objective(self.kind, ev, self.region.n_starts, self.duration)
        return ev

    def region_share(self, gains: np.ndarray, grid: RegionGrid) -> np.ndarray:
        """The share of `grid`'s starts each gain set holds (the objective's rule, another box).

        Parameters
        ----------
        gains : numpy.ndarray
            (G, 9) in GAIN_NAMES order.
        grid : RegionGrid

        Returns
        -------
        numpy.ndarray
            (G,)
        """
        gains = np.atleast_2d(np.asarray(gains, dtype=float))
        runs = grid.runs(self.engine, self.duration).cross(self.params(gains))
        return held_starts(run_sweep(self.engine, runs, self.bands, self.scheduler), grid, len(gains)).mean(axis=1)

    def lqr_share(self, grid: RegionGrid) -> float | None:
        """The share of `grid`'s starts the LQR baseline holds: the model file's design.lqr weights,
        the same input limit, engine and settling rule.

        Parameters
        ----------
        grid : RegionGrid

        Returns
        -------
        float or None
            None for a model without an LQR (its linearization not stabilizable).
        """
        if lqr_gain_or_none(self.synthesis) is None:
            return None
        if self._lqr is None:
            self._lqr = BatchEngine(self.synthesis, self.engine.backend, controller="lqr")
        result = run_sweep(self._lqr, grid.runs(self._lqr, self.duration), self.bands, self.scheduler)
        return float(held_starts(result, grid, 1).mean())
