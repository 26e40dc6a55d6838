"""Scoring gain sets on a scenario set: every candidate on every scenario through the batch engine
(locally or on a dask cluster), summarized by the objective."""

from __future__ import annotations

import math

import numpy as np

from ibismc_sym.analysis.robustness import position_noise
from ibismc_sym.analysis.tuning.integral import integral_time_constants
from ibismc_sym.analysis.tuning.noise import lqr_noise_gain, noise_gains
from ibismc_sym.analysis.tuning.objective import Evaluation, Objective, noise_limits, summarize
from ibismc_sym.codegen.casadi_export import functions
from ibismc_sym.codegen.law import law_expressions
from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.model.scenarios import Scenarios
from ibismc_sym.simulation.batch import BatchEngine
from ibismc_sym.simulation.scenario_runs import ScenarioSet, scenario_runs, settle_bands
from ibismc_sym.simulation.sweep_cache import run_sweep
from ibismc_sym.synthesis.lqr import DEFAULT_INPUT_SCALE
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
    low_noise : bool, optional
        Rank first that the law's `noise_gains` is at most the LQR baseline's (for the robustness
        report's sensor noise: the model's own, or 1 mm and 0.1 deg).

    Raises
    ------
    TuningError
        ``low_noise`` for a model without an LQR baseline.
    """

    def __init__(self, synthesis: Synthesis, scenarios: Scenarios, backend: str = "auto", scheduler: str | None = None,
                 objective: Objective | None = None, low_noise: bool = False):
        self.synthesis = synthesis
        self.engine = BatchEngine(synthesis, backend)
        self.set: ScenarioSet = scenario_runs(self.engine, synthesis, scenarios)
        self.bands = settle_bands(synthesis, scenarios)
        m = synthesis.model
        self.duration = float(m.simulation.duration if scenarios.duration is None else scenarios.duration)
        self.objective = objective or Objective()
        self.u_scale = float(m.input_limit) if m.input_limit else DEFAULT_INPUT_SCALE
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
        # inside a sweep_cache context the evaluations are stored and reused (a resumed tune)
        result = run_sweep(self.engine, runs, self.bands, self.scheduler)
        self.evaluations += gains.shape[0]
        return summarize(result, gains.shape[0], len(self.set.runs), self.bands, self.duration, self.objective,
                         self.u_scale, noisy=self.set.kind == "noise",
                         tau_slow=integral_time_constants(self.synthesis, gains),
                         disturbed=self.set.kind == "disturbance", noise_limit=self.noise_limit,
                         noise_ratio=None if self.noise_std is None
                         else noise_gains(self.synthesis, gains, self.noise_std, self._du_dq) / self.lqr_noise_gain)
