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

With ``objective="roa"`` (``ibismc-synth tune --objective roa``) the candidates are ranked by the
share of a grid of starts over the scenario box they hold instead, and with ``"mixed"`` by that
share first, then as above (ibismc_sym.analysis.tuning.region).

The order is enforced by weights that separate the terms by orders of magnitude
(`Objective`).  The search is seeded: random candidates, half log-uniform within `BOUNDS`
and half log-normal around the best so far, then scipy's differential evolution from the
best of them, stopped by its callback before a generation that would pass the time budget (or
the number of evaluations).

One job per module, each importing only those before it:

| module | job |
|---|---|
| `noise` | the law's noise gain at rest and the LQR baseline's (`noise_gains`, `lqr_noise_gain`), `TuningError` |
| `integral` | the slowest integral time constant at rest (`integral_time_constants`) |
| `objective` | what settles, the measures per candidate and their ranking (`Evaluation`, `Objective`) |
| `region` | the region of attraction as the objective: the grid, the starts held, growing the box (`RegionGrid`) |
| `evaluator` | every candidate on every scenario, locally or on dask (`Evaluator`) |
| `search` | the random phase and the differential evolution (`tune`, `TuneResult`) |
"""

from ibismc_sym.analysis.tuning.evaluator import Evaluator
from ibismc_sym.analysis.tuning.integral import integral_time_constants
from ibismc_sym.analysis.tuning.noise import TuningError, lqr_noise_gain, noise_gains, velocity_gains
from ibismc_sym.analysis.tuning.objective import (
    E1_BAND_FRACTION,
    MARGIN_AIM,
    NOISE_RMS_FRACTION,
    Evaluation,
    Objective,
    noise_limits,
    scenario_settled,
    summarize,
)
from ibismc_sym.analysis.tuning.region import GRID, OBJECTIVES, RegionGrid, held_starts, region_grid
from ibismc_sym.analysis.tuning.search import BOUNDS, LOCAL_SPREAD, WRITTEN_DIGITS, TuneResult, objective_name, tune

__all__ = ["BOUNDS", "MARGIN_AIM", "TuningError", "velocity_gains", "noise_gains", "lqr_noise_gain",
           "NOISE_RMS_FRACTION", "E1_BAND_FRACTION", "LOCAL_SPREAD", "WRITTEN_DIGITS", "integral_time_constants",
           "noise_limits",
           "scenario_settled", "Objective", "Evaluation", "TuneResult", "Evaluator", "tune", "summarize",
           "GRID", "OBJECTIVES", "RegionGrid", "held_starts", "region_grid", "objective_name"]
