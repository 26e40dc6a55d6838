"""A scenario set as the batch engine's runs: starts, parameter draws, rates, disturbances, noise.

    s = scenario_runs(engine, synthesis, scenarios)    # ScenarioSet: runs, labels, kinds
    bands = settle_bands(synthesis, scenarios)

The scenarios themselves (what a controller is judged on, with their defaults) are the model
file's specification, ibismc_sym.model.scenarios.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from ibismc_sym.model.scenarios import Scenarios
from ibismc_sym.simulation.batch import BatchEngine
from ibismc_sym.simulation.batch_runs import Runs
from ibismc_sym.synthesis import conditions
from ibismc_sym.synthesis.conditions import initial_state, reference_function

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["ScenarioSet", "settle_bands", "scenario_box", "scenario_runs"]


@dataclass
class ScenarioSet:
    """The runs of a scenario set, without the controller parameters (crossed in later).

    Parameters
    ----------
    runs : Runs
        One row per scenario (the controller's parameters are the model file's).
    labels : list of str
        What each scenario is, for reports.
    kind : numpy.ndarray
        (S,) str: "start", "parameters", "rate", "disturbance" or "noise".
    """

    runs: Runs
    labels: list[str]
    kind: np.ndarray


def settle_bands(synthesis: Synthesis, scenarios: Scenarios) -> np.ndarray:
    """The absolute settling band per coordinate (p1, p1', p2, p2').

    Default: 5 % of the larger of the start's |p| and 0.1 for a position, five times the
    position's band (per second) for its velocity.

    Parameters
    ----------
    synthesis : Synthesis
    scenarios : Scenarios

    Returns
    -------
    numpy.ndarray
        (4,)
    """
    return np.array(conditions.settle_bands(synthesis.model, scenarios), dtype=float)


def scenario_box(synthesis: Synthesis, scenarios: Scenarios) -> list[tuple[float, float]]:
    """The box the scenarios' starts are drawn in, per coordinate (p1, p1', p2, p2').

    The model file's `scenarios.box` where it names a coordinate, else 1.25 times the model's
    start both ways (a point where the start is 0); within 90 % of the validity domain.

    Parameters
    ----------
    synthesis : Synthesis
    scenarios : Scenarios

    Returns
    -------
    list of (float, float)
        (lo, hi) per coordinate.
    """
    names = synthesis.model.state_names
    q0 = initial_state(synthesis)
    box = []
    for i, n in enumerate(names):
        if n in scenarios.box:
            lo, hi = scenarios.box[n]
        elif q0[i] != 0.0:
            lo, hi = -1.25 * abs(q0[i]), 1.25 * abs(q0[i])
        else:
            lo = hi = 0.0
        dlo, dhi = synthesis.domain.limits.get(n, (-math.inf, math.inf))
        margin = 0.9
        lo, hi = max(float(lo), margin * float(dlo)), min(float(hi), margin * float(dhi))
        box.append((lo, hi))
    return box


def _starts(synthesis: Synthesis, scenarios: Scenarios, rng: np.random.Generator) -> np.ndarray:
    box = scenario_box(synthesis, scenarios)
    q0 = np.array(initial_state(synthesis), dtype=float)
    wide = [i for i, (lo, hi) in enumerate(box) if hi > lo]
    starts = [q0]
    for corner in range(2 ** len(wide)):
        q = np.array([0.5 * (lo + hi) for lo, hi in box])
        for bit, i in enumerate(wide):
            q[i] = box[i][1] if corner >> bit & 1 else box[i][0]
        starts.append(q)
    lo = np.array([b[0] for b in box])
    hi = np.array([b[1] for b in box])
    starts += list(lo + (hi - lo) * rng.random((scenarios.count, 4)))
    return np.array(starts)


def scenario_runs(engine: BatchEngine, synthesis: Synthesis, scenarios: Scenarios) -> ScenarioSet:
    """The batch runs of a scenario set, with the model file's controller parameters.

    Parameters
    ----------
    engine : BatchEngine
    synthesis : Synthesis
    scenarios : Scenarios

    Returns
    -------
    ScenarioSet
    """
    m = synthesis.model
    rng = np.random.default_rng(scenarios.seed)
    names = m.state_names
    starts = _starts(synthesis, scenarios, rng)
    duration = float(m.simulation.duration if scenarios.duration is None else scenarios.duration)
    nominal = np.array([m.parameters[n] for n in engine.plant_param_names], dtype=float)
    rel = np.array([scenarios.uncertainty.get(n, scenarios.default_uncertainty) for n in engine.plant_param_names])
    parts, labels, kinds = [], [], []

    def add(runs, label_list, kind):
        parts.append(runs)
        labels.extend(label_list)
        kinds.extend([kind] * len(label_list))

    def fmt(q: Sequence[float]) -> str:
        return ", ".join(f"{n} = {v:.3g}" for n, v in zip(names, q) if v != 0.0) or "rest"

    add(engine.runs(q0=starts, duration=duration), [f"start {fmt(q)}" for q in starts], "start")
    if scenarios.draws > 0 and np.any(rel > 0):
        draws = nominal * (1.0 + rel * rng.uniform(-1.0, 1.0, (len(starts) * scenarios.draws, len(nominal))))
        q = np.repeat(starts, scenarios.draws, axis=0)
        add(engine.runs(q0=q, plant_params=draws, duration=duration),
            [f"parameters {', '.join(f'{n} = {v:.4g}' for n, v in zip(engine.plant_param_names, d))} from {fmt(s)}"
             for d, s in zip(draws, q)], "parameters")
    q_model = np.array(initial_state(synthesis), dtype=float)
    for rate in scenarios.rates:
        add(engine.runs(q0=q_model, period=1.0 / float(rate), duration=duration), [f"{rate:g} Hz"], "rate")
    q_rest = np.array([reference_function(synthesis)(0.0)[0], 0.0, 0.0, 0.0])
    onto = {"unactuated": f"{m.unactuated.name}''", "actuated": f"{m.actuated.name}''", "matched": "U (matched)"}
    for d in scenarios.disturbances:
        key = {"unactuated": "accel_p1", "actuated": "accel_p2", "matched": "accel_matched"}[d.channel]
        add(engine.runs(q0=q_rest, duration=duration, accel_t_on=d.at, **{key: d.value}),  # type: ignore[arg-type]  # accel_*
            [f"{d.value:g} on {onto[d.channel]} from t = {d.at:g} s, from rest"], "disturbance")
    if scenarios.noise:
        sensing = engine.sensing
        std = sensing.noise_for(scenarios.noise)
        add(engine.runs(q0=q_model, duration=duration, noise_std=std, seed=scenarios.seed, sensed=True),
            [f"noise {', '.join(f'{n} {v:g}' for n, v in zip(sensing.names, std))}; "
             f"{'; '.join(sensing.design.notes)}"], "noise")
    return ScenarioSet(Runs.concat(parts), labels, np.array(kinds))
