"""The search itself: random candidates (half log-uniform within the bounds, half log-normal
around the best so far), then scipy's differential evolution from the best of them, within a
time budget and optionally a number of evaluations.

The start (the model's gains: the file's, or the synthesis's proposal) is scored first on the
same objective, and the search hands back a gain set only when it scores better than the start,
as written (rounded); else the start, saying so (`TuneResult.improved`, `TuneResult.message`).
One evaluation's cost, measured on the first full step, times `SEARCH_EVALUATIONS` is the budget
the search needs; a shorter one gets a warning with that budget (`TuneResult.warnings`).

With the ``roa`` or ``mixed`` objective (ibismc_sym.analysis.tuning.region) the result also holds
the region grid, the start's and the result's shares of it and the LQR baseline's on the same
grid, and, on request, the largest box (grown by steps of `GROW_STEP`) whose share holds a
threshold (`TuneResult.region`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

from ibismc_sym.analysis.tuning.evaluator import Evaluator
from ibismc_sym.analysis.tuning.objective import Evaluation
from ibismc_sym.analysis.tuning.region import Box, box_limits, grow_box, region_grid
from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.model.scenarios import Scenarios
from ibismc_sym.synthesis.lqr import significant
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["BOUNDS", "LOCAL_SPREAD", "WRITTEN_DIGITS", "SEARCH_STEPS", "TuneResult", "tune", "suggested_budget",
           "objective_name"]

# log-uniform search bounds per gain
BOUNDS: dict[str, tuple[float, float]] = {
    "kappa1": (1e-2, 3e1), "kappa2": (1e-2, 3e1), "kappa3": (1e-1, 1e2),
    "kappa4": (1e-1, 3e2), "kappa5": (1e-5, 1e0),
    "eta1": (1e-4, 3e2), "eta2": (1e-4, 3e2), "eta3": (1e-4, 3e2), "eta4": (1e-3, 3e2),
}
LOCAL_SPREAD = 0.3  # decades: the spread of the random phase's draws around the best so far
# tuned.yaml's significant digits per gain: the result is judged again as written, since a
# borderline scenario can turn on the sixth digit
WRITTEN_DIGITS = 5
# Steps of `population` gain sets a search needs before its best stops moving much (measured on
# the bundled examples: docs/cli.md, "tune"); the budget it suggests is that many steps' cost.
SEARCH_STEPS = 20


@dataclass
class TuneResult:
    """What a search found.

    Parameters
    ----------
    gains : dict
        The best gain set: the start where nothing better was found.
    before, after : dict
        The measures of the start (the model's gains) and of `gains`, on the same objective.
    history : list of dict
        Per step of the search: elapsed s, evaluations, best measures.
    evaluations : int
    wall_s : float
    n_scenarios : int
    improved : bool, optional
        Whether `gains` score better than the start (False: `gains` are the start).
    message : str, optional
        What the search hands back, in a sentence.
    warnings : list of str, optional
        A budget too short for the plant, with the budget it suggests.
    evaluation_s : float, optional
        The measured cost of one gain set on every scenario, s.
    suggested_budget_s : float, optional
        `suggested_budget` from that cost.
    region : dict, optional
        With the ``roa`` or ``mixed`` objective: ``objective``, ``grid`` (`RegionGrid.describe`),
        ``share_before``, ``share_after``, ``lqr_share`` (None without an LQR) and, with a grow
        threshold, ``grow`` (`grow_box`) with ``lqr_share`` on its largest box held.
    """

    gains: dict[str, float]
    before: dict[str, float]
    after: dict[str, float]
    history: list[dict] = field(default_factory=list)
    evaluations: int = 0
    wall_s: float = 0.0
    n_scenarios: int = 0
    improved: bool = False
    message: str = ""
    warnings: list[str] = field(default_factory=list)
    evaluation_s: float = math.nan
    suggested_budget_s: float = math.nan
    region: dict = field(default_factory=dict)


def suggested_budget(evaluation_s: float, setup_s: float, population: int) -> float:
    """The budget a search needs: its setup and `SEARCH_STEPS` steps of `population` gain sets.

    Parameters
    ----------
    evaluation_s : float
        One gain set on every scenario, s.
    setup_s : float
        What the search spends before its first step (the scenarios, the engine), s.
    population : int

    Returns
    -------
    float
        Seconds, rounded up to a multiple of 10.
    """
    return float(10 * math.ceil((setup_s + evaluation_s * population * SEARCH_STEPS) / 10))


def tune(synthesis: Synthesis, scenarios: Scenarios | None = None, *, budget_s: float = 240.0, seed: int = 0,
         population: int = 32, backend: str = "auto", scheduler: str | None = None,
         bounds: Mapping[str, tuple[float, float]] | None = None,
         progress: Callable[[dict], None] | None = None, init: Sequence[Mapping[str, float]] = (),
         max_evaluations: int | None = None, low_noise: bool | float = False, objective: str = "scenarios",
         grid: tuple[int, int] | None = None, grow: float | None = None, box: Box | None = None,
         rates: Sequence[float] = ()) -> TuneResult:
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
    low_noise : bool or float, optional
        Rank first a noise gain at most the LQR baseline's, or at most that many times it (`Evaluator`).
    objective : str, optional
        "scenarios" (the default ranking), "roa" or "mixed" (ibismc_sym.analysis.tuning.region).
    grid : (int, int), optional
        The region grid's points in p1 and p2 (``roa`` and ``mixed``).
    grow : float, optional
        After the search, grow the box while the tuned gains hold this share of it (``roa`` and
        ``mixed``; `grow_box`).
    box : ((float, float), (float, float)), optional
        The region grid's (p1(0), p2(0)) box (``roa`` and ``mixed``; default the scenario box,
        which keeps within 90 % of the domain: `region_grid`).
    rates : sequence of float, optional
        The region grid's controller rates, Hz (``roa`` and ``mixed``; default the model's own).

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
        scenarios = synthesis.model.scenarios
    # the default objective builds the Evaluator as it always has (a stand-in in the tests takes no more)
    ev = (Evaluator(synthesis, scenarios, backend, scheduler, low_noise=low_noise) if objective == "scenarios" else
          Evaluator(synthesis, scenarios, backend, scheduler, low_noise=low_noise, kind=objective, grid=grid,
                    box=box, rates=rates))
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
    setup_s = time.perf_counter() - start
    per_set: list[float] = []  # the cost of one gain set, measured on each full step

    def record(gains: np.ndarray, e: Evaluation) -> None:
        i = int(np.argmin(e.J))
        if e.J[i] < best["J"]:
            best.update(J=float(e.J[i]), gains=gains[i].copy(), ev=e.row(i))
        entry = {"elapsed_s": time.perf_counter() - start, "evaluations": ev.evaluations, **best["ev"]}
        history.append(entry)
        if progress is not None:
            progress(entry)

    t0 = time.perf_counter()
    e0 = ev(first)  # the start first: what the search must beat, on the same objective
    before = e0.row(0)
    record(first, e0)
    t_first = time.perf_counter() - t0
    step_s[0] = t_first * population / max(1, len(first))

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
        per_set.append(step_s[0] / population)
    X, J = np.vstack(pool_x), np.concatenate(pool_J)
    init_pop = X[np.argsort(J)[:max(5, population)]]
    if len(init_pop) >= 5 and fits():
        def f(xT: np.ndarray) -> np.ndarray:
            # scipy asks `stop` after every generation but not between the initial population and
            # the first generation: a first generation that does not fit is not evaluated (inf
            # rejects every trial) and `stop`, asked right after it, ends the search
            if not fits():
                return np.full(np.shape(xT)[1], np.inf)
            t0 = time.perf_counter()
            x = np.asarray(xT).T
            e = ev(10 ** x)
            record(10 ** x, e)
            step_s[0] = time.perf_counter() - t0
            per_set.append(step_s[0] / x.shape[0])
            return e.J

        # scipy.optimize's import costs 0.5-1 s: the basic command, which never tunes, does not pay it
        import scipy.optimize

        def stop(intermediate_result: scipy.optimize.OptimizeResult) -> bool:
            return not fits()  # True: scipy ends the search before a generation that would not fit

        scipy.optimize.differential_evolution(
            f, list(zip(lb, ub)), init=init_pop, maxiter=10 ** 6, seed=seed, vectorized=True,
            updating="deferred", polish=False, tol=0.0, atol=0.0, callback=stop)
    written = np.array([significant(v, WRITTEN_DIGITS) for v in best["gains"]])
    after = ev(written[None]).row(0)
    improved = bool(after["J"] < before["J"])
    if not improved:  # nothing better, or rounding lost what was found: the start, as it came
        written, after = shipped[0], before
    gains = dict(zip(GAIN_NAMES, (float(v) for v in written)))
    # one gain set's cost: a full step's, else the start's (which carries the batch's fixed cost)
    evaluation_s = float(np.median(per_set)) if per_set else (t_first / max(1, len(first)))
    suggested = suggested_budget(evaluation_s, setup_s, population)
    n = ev.evaluations
    message = (f"returned better gains than the start: objective {after['J']:.6g} against {before['J']:.6g}"
               if improved else
               f"returned the start: no gain set of the {n} scored beat its objective {before['J']:.6g} "
               "within the budget")
    warnings = []
    if budget_s < suggested and (max_evaluations is None or max_evaluations < population * SEARCH_STEPS):
        warnings.append(
            f"the budget of {budget_s:g} s is short for this plant: one gain set on the {len(ev.set.runs)} "
            f"scenarios takes {evaluation_s:.3g} s, and a search needs about {SEARCH_STEPS} steps of {population} "
            f"({SEARCH_STEPS * population} gain sets); give --budget {suggested:g} or more")
    if not after["settled"] > 0:  # "better" by the objective, but nothing a user can ship
        warnings.append(
            f"no scenario settles with the {'tuned' if improved else 'starting'} gains ({n} gain sets scored): the "
            "search ranks unsettled runs by how far they got, so 'better' here is not a working controller. Look "
            "at the gain proposal's notes, the coordinates' order and the domain before tuning longer")
    region = {} if objective == "scenarios" else _region(ev, synthesis, scenarios, written, before, after, grow)
    return TuneResult(gains, before, dict(after), history, n, time.perf_counter() - start, len(ev.set.runs),
                      improved, message, warnings, evaluation_s, suggested, region)


def _region(ev: Evaluator, synthesis: Synthesis, scenarios: Scenarios, gains: np.ndarray, before: dict, after: dict,
            grow: float | None) -> dict:
    """The region grid's shares for the report: the start's, the result's, LQR's, and the grown box."""
    grid = ev.region
    assert grid is not None
    names = synthesis.model.state_names
    out: dict = {"objective": objective_name(ev.kind), "grid": grid.describe(names),
                 "share_before": before["region"], "share_after": after["region"], "lqr_share": ev.lqr_share(grid)}
    if grow is not None:
        def grid_at(box):
            return region_grid(synthesis, scenarios, ev.engine, grid.shape, box, [1.0 / h for h in grid.periods])
        grown = grow_box(lambda g: float(ev.region_share(gains[None], g)[0]), grid_at, grid, after["region"], grow,
                         box_limits(synthesis))
        largest = grown["largest_held"]
        grown["lqr_share"] = None if largest is None else ev.lqr_share(
            grid_at(((largest["box"][0][0], largest["box"][0][1]), (largest["box"][1][0], largest["box"][1][1]))))
        out["grow"] = grown
    return out


def objective_name(kind: str) -> str:
    """What an objective ranks by, in words.

    Parameters
    ----------
    kind : str
        One of ibismc_sym.analysis.tuning.region.OBJECTIVES.

    Returns
    -------
    str
    """
    return {"scenarios": "the scenarios: settled share, settling, ITAE, margin, effort",
            "roa": "the region of attraction: the share of the grid's starts held",
            "mixed": "the region of attraction first, then the scenarios' settling, ITAE, margin and effort"}[kind]
