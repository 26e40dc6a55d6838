"""The region of attraction as the tuner's objective (``ibismc-synth tune --objective roa|mixed``).

The objective is the share of an n1 x n2 grid of starts at rest over the scenario box's
(p1(0), p2(0)) that the loop holds: a start is held when its run settles, by the one settling
rule (ibismc_sym.simulation.metrics.settle_dwell, the scenarios' bands) and under the input
limit, on the nominal plant and on each of the scenarios' `draws` parameter draws of that start,
and at each of the grid's controller periods (the model's own unless `tune --roa-rates` asks for
more: a start held at 1 kHz and at 100 Hz, the same starts and draws run at each).
The grid is the robustness map's (ibismc_sym.analysis.robustness.grid_starts) and a settled run
is what the map counts as one (`classify` = "settled"), so the tuner's share on the map's box and
grid is the map's share.

``roa`` ranks by that share alone (a tie, which the grid's starts make common, goes to the
shorter median settling time over the grid's runs, weighted so that it never outweighs one
start); ``mixed`` ranks by the share first, one start outweighing the whole of the scenario
objective (`Objective`), then by that objective: settling, ITAE, margin and effort on the
scenarios. With ``low_noise`` the noise constraint ranks above both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from ibismc_sym.analysis.robustness import classify, grid_starts, roa_limits
from ibismc_sym.analysis.tuning.objective import Evaluation
from ibismc_sym.model.scenarios import Scenarios
from ibismc_sym.simulation.batch import BatchEngine
from ibismc_sym.simulation.batch_runs import EngineResult, Runs
from ibismc_sym.simulation.scenario_runs import scenario_box
from ibismc_sym.synthesis.stages import Synthesis

Box = tuple[tuple[float, float], tuple[float, float]]  # (lo, hi) of p1(0) and of p2(0)

__all__ = ["Box", "OBJECTIVES", "GRID", "GROW_STEP", "GROW_STEPS", "MIXED_START_WEIGHT", "RegionGrid", "region_grid",
           "held_starts", "region_objective", "grow_box", "scaled_box", "box_limits"]

# what `tune` ranks by: the scenarios (the default), the region of attraction, or both
OBJECTIVES = ("scenarios", "roa", "mixed")
# the default grid: 35 starts (with one parameter draw each, 70 runs per gain set) keep a
# region-of-attraction tune within a few minutes on two cores; the report's map is 9 x 11
GRID = (5, 7)
GROW_STEP = 0.1  # --grow-box: the box grows (or shrinks) by this share of its size per step
GROW_STEPS = 20  # and takes at most this many steps
# mixed: one start of the grid outweighs the scenario objective, whose terms stay below 1e5
# (1e4 for the settled share, 1e3 per decade of a slow integral mode, ...)
MIXED_START_WEIGHT = 1e5
NOISE_WEIGHT = 1e3  # low_noise: a decade of noise gain above LQR's, in units of the whole share


@dataclass(frozen=True)
class RegionGrid:
    """A grid of starts and the runs that judge it: every start on the nominal plant and its draws.

    Parameters
    ----------
    shape : (int, int)
        Points in p1 and p2.
    box : ((float, float), (float, float))
        (lo, hi) of p1(0) and of p2(0).
    starts : numpy.ndarray
        (N, 4) starts at rest, p1 major.
    draws : int
        Parameter draws per start besides the nominal plant.
    plant : numpy.ndarray
        (N * (1 + draws), n_plant_params): the nominal plant for the first N runs, then each
        start's draws (start-major).
    periods : tuple of float, optional
        The controller periods every start and draw runs at, s (empty: the model's own only).
    """

    shape: tuple[int, int]
    box: Box
    starts: np.ndarray
    draws: int
    plant: np.ndarray
    periods: tuple[float, ...] = ()

    @property
    def n_starts(self) -> int:
        """The number of starts, n1 * n2.

        Returns
        -------
        int
        """
        return len(self.starts)

    def runs(self, engine: BatchEngine, duration: float) -> Runs:
        """The grid's runs for `engine`'s controller, with its model-file parameters.

        Parameters
        ----------
        engine : BatchEngine
        duration : float
            Run length, s.

        Returns
        -------
        Runs
            N * (1 + draws) rows, in `plant`'s order, once per period of `periods` (period-major).
        """
        q0 = np.vstack([self.starts, np.repeat(self.starts, self.draws, axis=0)])
        if not self.periods:
            return engine.runs(q0=q0, plant_params=self.plant, duration=duration)
        P = len(self.periods)
        return engine.runs(q0=np.tile(q0, (P, 1)), plant_params=np.tile(self.plant, (P, 1)), duration=duration,
                           period=np.repeat(np.asarray(self.periods, dtype=float), len(q0)))

    def describe(self, names: Sequence[str]) -> dict:
        """The grid as tune.json records it.

        Parameters
        ----------
        names : sequence of str
            The state names (p1, p1', p2, p2').

        Returns
        -------
        dict
        """
        rates = {"rates_hz": [1.0 / h for h in self.periods]} if self.periods else {}
        return {"shape": list(self.shape), "box": {names[0]: list(self.box[0]), names[2]: list(self.box[1])},
                "starts": self.n_starts, "draws_per_start": self.draws, **rates,
                "runs_per_gain_set": self.n_starts * (1 + self.draws) * max(1, len(self.periods))}


def box_limits(synthesis: Synthesis) -> Box:
    """How far a grid's box may grow: 98 % of the validity domain of p1 and p2 (the map's margin).

    Parameters
    ----------
    synthesis : Synthesis

    Returns
    -------
    tuple of (float, float)
        (lo, hi) of p1 and of p2, infinite where the domain does not bound them.
    """
    names = synthesis.model.state_names
    out = []
    for n in (names[0], names[2]):
        lo, hi = synthesis.domain.limits.get(n, (None, None))
        out.append((-math.inf if lo is None else 0.98 * float(lo), math.inf if hi is None else 0.98 * float(hi)))
    return out[0], out[1]


def scaled_box(box: Box, scale: float, limits: Box) -> Box:
    """`box` scaled about its centre by `scale`, within `limits`.

    Parameters
    ----------
    box : ((float, float), (float, float))
        (lo, hi) of p1 and of p2.
    scale : float
    limits : ((float, float), (float, float))
        How far it may reach (`box_limits`).

    Returns
    -------
    tuple of (float, float)
    """
    out = []
    for (lo, hi), (llo, lhi) in zip(box, limits):
        c, h = 0.5 * (lo + hi), 0.5 * (hi - lo) * scale
        out.append((float(max(c - h, llo)), float(min(c + h, lhi))))
    return out[0], out[1]


def region_grid(synthesis: Synthesis, scenarios: Scenarios, engine: BatchEngine, shape: tuple[int, int] = GRID,
                box: Box | None = None, rates: Sequence[float] = ()) -> RegionGrid:
    """The grid of starts over the scenario box, each start with the scenarios' parameter draws.

    Parameters
    ----------
    synthesis : Synthesis
    scenarios : Scenarios
        Its box (ibismc_sym.simulation.scenario_runs.scenario_box), `draws`, `uncertainty` and `seed`.
    engine : BatchEngine
        Gives the plant parameters' names and order.
    shape : (int, int), optional
        Points in p1 and p2.
    box : ((float, float), (float, float)), optional
        The (p1(0), p2(0)) box; default the scenario box, the robustness map's range in a
        coordinate where the scenario box is a point.
    rates : sequence of float, optional
        Controller rates, Hz, that every start must settle at (empty: the model's own).

    Returns
    -------
    RegionGrid
    """
    if box is None:
        full = scenario_box(synthesis, scenarios)
        fallback = roa_limits(synthesis)
        box = (full[0] if full[0][1] > full[0][0] else fallback[0], full[2] if full[2][1] > full[2][0] else fallback[1])
    n1, n2 = shape
    _, _, starts = grid_starts(box[0], box[1], n1, n2)
    m = synthesis.model
    nominal = np.array([m.parameters[n] for n in engine.plant_param_names], dtype=float)
    rel = np.array([scenarios.uncertainty.get(n, scenarios.default_uncertainty) for n in engine.plant_param_names])
    draws = scenarios.draws if np.any(rel > 0) else 0
    rng = np.random.default_rng(scenarios.seed)
    drawn = nominal * (1.0 + rel * rng.uniform(-1.0, 1.0, (len(starts) * draws, len(nominal))))
    plant = np.vstack([np.tile(nominal, (len(starts), 1)), drawn])
    return RegionGrid((n1, n2), box, starts, draws, plant, tuple(1.0 / float(r) for r in rates))


def held_starts(result: EngineResult, grid: RegionGrid, n_candidates: int) -> np.ndarray:
    """Which starts of the grid each candidate holds: settled on the nominal plant and every draw.

    Parameters
    ----------
    result : EngineResult
        Row g * R + j: candidate g on the grid's run j (`RegionGrid.runs`).
    grid : RegionGrid
    n_candidates : int

    Returns
    -------
    numpy.ndarray
        (G, N) bool: held at every one of the grid's periods.
    """
    N, D, P = grid.n_starts, grid.draws, max(1, len(grid.periods))
    ok = (classify(result.outcome, result.status, result.settled) == 0).reshape(n_candidates * P, N * (1 + D))
    held = ok[:, :N]
    if D:
        held = held & ok[:, N:].reshape(n_candidates * P, N, D).all(axis=2)
    return held.reshape(n_candidates, P, N).all(axis=1)


def region_objective(kind: str, ev: Evaluation, n_starts: int, duration: float) -> np.ndarray:
    """The objective of ``roa`` or ``mixed`` from the measures with their `region` share.

    Parameters
    ----------
    kind : str
        "roa" (`ev` measured on the grid's runs) or "mixed" (`ev` on the scenarios, its J the
        scenario objective).
    ev : Evaluation
        With `region` set.
    n_starts : int
        The grid's starts.
    duration : float
        Run length, s.

    Returns
    -------
    numpy.ndarray
        (G,) smaller is better.
    """
    assert ev.region is not None
    loud = 0.0 if ev.noise_ratio is None else np.maximum(0.0, np.log10(np.maximum(ev.noise_ratio, 1e-12)))
    lost = 1.0 - ev.region
    if kind == "roa":
        tie = np.minimum(ev.median_settle / (2.0 * duration), 1.0)  # an unsettled run counts as 2 x the run
        return NOISE_WEIGHT * loud + lost + 0.5 / n_starts * tie
    w = MIXED_START_WEIGHT * n_starts
    return NOISE_WEIGHT * w * loud + w * lost + ev.J


def grow_box(share_of: Callable[[RegionGrid], float], grid_at: Callable[[Box], RegionGrid], grid: RegionGrid,
             share: float, threshold: float, limits: Box,
             step: float = GROW_STEP, max_steps: int = GROW_STEPS) -> dict:
    """Grow the box by `step` of its size at a time while the share holds `threshold`; shrink it
    the same way when the box itself does not hold it.

    Parameters
    ----------
    share_of : callable
        The share a grid's starts hold (the tuned gains').
    grid_at : callable
        The grid (same shape and draws) over a box.
    grid : RegionGrid
        The tuned-on grid.
    share : float
        Its share, already measured.
    threshold : float
        The share a box must hold, in (0, 1].
    limits : ((float, float), (float, float))
        How far a box may grow (`box_limits`).
    step : float, optional
    max_steps : int, optional

    Returns
    -------
    dict
        ``threshold``, ``step``, ``steps`` (scale, box, share each, the tuned-on box first),
        ``largest_held`` (the largest box whose share holds `threshold`, None if none did) and
        ``stopped`` (why the growth ended).
    """
    steps: list[dict[str, Any]] = [{"scale": 1.0, "box": [list(b) for b in grid.box], "share": share}]
    grows = share >= threshold
    stopped = f"the share fell below {threshold:g}" if grows else ""
    last = grid.box
    for k in range(1, max_steps + 1):
        scale = round(1.0 + k * step if grows else 1.0 - k * step, 12)  # 0.7, not 0.7000000000000001
        if scale <= 0.0:
            stopped = "the box shrank to nothing"
            break
        box = scaled_box(grid.box, scale, limits)
        if np.allclose(box, last):
            stopped = "the box reached the validity domain"
            break
        last = box
        s = share_of(grid_at(box))
        steps.append({"scale": scale, "box": [list(b) for b in box], "share": s})
        if (s < threshold) == grows:  # grown past the threshold, or shrunk back within it
            stopped = (f"the share fell below {threshold:g}" if grows else f"the share reached {threshold:g}")
            break
    else:
        stopped = f"{max_steps} steps of {step:g}"
    held = [r for r in steps if r["share"] >= threshold]
    largest = max(held, key=lambda r: r["scale"]) if held else None
    return {"threshold": threshold, "step": step, "steps": steps, "largest_held": largest, "stopped": stopped}

