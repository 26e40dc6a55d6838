"""The robustness tests: the IBISMC beside the LQR baseline on four tests, each estimator, the NMPC.

    result = robustness_tests(synthesis, quick=True)
    result.data      # the content of robustness.json

Both controllers run through the same batch engine and the same settling rule
(ibismc_sym.simulation.batch, ibismc_sym.simulation.metrics.settle_dwell), on four tests: the region
of attraction, parameter errors, controller rates and sensor noise (the scenarios of
ibismc_sym.analysis.robustness); then each estimator on the model's sensor and, on request, an
NMPC variant on a subgrid.  `ibismc_sym.reports.robustness_report` writes robustness.md,
robustness.json and the region-of-attraction map from the result.  Every sweep runs through
`ibismc_sym.simulation.sweep_cache.run_sweep`: inside a `sweep_cache` context (what the
robustness command opens unless --no-cache) its finished chunks are kept, and an interrupted
run resumes from them (the NMPC's one run at a time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ibismc_sym.analysis.robustness import (
    OUTCOME_CLASSES,
    classify,
    estimator_variants,
    noise_sensor,
    p2_is_angle,
    parameter_draws,
    roa_starts,
)
from ibismc_sym.controllers.nmpc import NmpcOptions
from ibismc_sym.core.outputs import json_ready
from ibismc_sym.simulation.batch import BatchEngine
from ibismc_sym.simulation.metrics import settle_dwell
from ibismc_sym.simulation.nmpc_engine import NmpcEngine
from ibismc_sym.simulation.scenario_runs import settle_bands
from ibismc_sym.simulation.sweep_cache import run_sweep
from ibismc_sym.synthesis import conditions

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["RobustnessResult", "robustness_tests", "estimator_rows", "nmpc_subgrid", "NMPC_DRAWS"]

# The NMPC solves an NLP every sample, some ten thousand times the IBISMC's step: it runs on a
# subgrid of the region-of-attraction grid and on the first of the parameter draws, and the
# IBISMC and the LQR are shown on the same starts and draws beside it.
NMPC_DRAWS = 10


@dataclass
class RobustnessResult:
    """What `robustness_tests` ran and found: robustness.json's content and the map's grid.

    Parameters
    ----------
    data : dict
        The content of robustness.json (JSON-ready): the model's name, the settling bands, the
        dwell and the tests by name.
    names : tuple of str
        The model's state names.
    grid : tuple of numpy.ndarray
        The region of attraction's p1(0) and p2(0) values.
    classes : dict of str to numpy.ndarray
        Each controller's outcome class (an index of OUTCOME_CLASSES) per start, p1 major, by title.
    scale2 : float
        The factor p2 is shown in: 180/pi for an angle (degrees), else 1.
    rates : list of float
        The controller rates of the rates test, in Hz, fastest first.
    """

    data: dict
    names: tuple[str, ...]
    grid: tuple[np.ndarray, np.ndarray]
    classes: dict[str, np.ndarray]
    scale2: float
    rates: list[float]


def nmpc_subgrid(n1: int, n2: int) -> np.ndarray:
    """The region-of-attraction starts the NMPC runs: about 3 x 5 points of the n1 x n2 grid, its corners included.

    Parameters
    ----------
    n1, n2 : int
        The grid's size in p1 and p2.

    Returns
    -------
    numpy.ndarray
        (n1 * n2,) bool, p1 major as `roa_starts`.
    """
    sub = np.zeros((n1, n2), bool)
    sub[::max(1, (n1 - 1) // 2), ::max(1, (n2 - 1) // 4)] = True
    return sub.ravel()


def estimator_rows(synthesis: Synthesis, starts: np.ndarray, draws: np.ndarray, q0: np.ndarray,
                   bands: np.ndarray, scheduler: str | None) -> dict:
    """The region of attraction, the parameter draws and the run from the model's start, each
    estimator on the sensor of `estimator_variants`, the IBISMC and LQR on the same readings.

    Parameters
    ----------
    synthesis : Synthesis
    starts : numpy.ndarray
        (n, 4) the region of attraction's starts.
    draws : numpy.ndarray
        (n, n_plant_params) the parameter draws, run from `q0`.
    q0 : numpy.ndarray
        The model's start.
    bands : numpy.ndarray
        The settling bands.
    scheduler : str or None
        A dask.distributed scheduler.

    Returns
    -------
    dict
        The sensor (``signals``, ``delay``) and one row per estimator, the exact state's first.
    """
    sensors, variants = estimator_variants(synthesis)
    rows = []
    for kind, sensing in [("exact state", None), *variants]:
        if isinstance(sensing, str):
            rows.append({"kind": kind, "note": sensing, "designed": False})
            continue
        note = "the law reads the plant's state" if sensing is None else "; ".join(sensing.design.notes)
        row: dict = {"kind": kind, "note": note, "designed": True}
        for c in ("ibismc", "lqr"):
            engine = BatchEngine(synthesis, controller=c, sensing=sensing)
            read = {"sensed": False} if sensing is None else {
                "sensed": True, "noise_std": np.array(sensing.noise, dtype=float), "seed": 1}
            roa, mc, start = (run_sweep(engine, engine.runs(q0=q, **read, **extra),  # type: ignore[arg-type]  # noqa: E501  # their keywords
                                        bands, scheduler, label=f"{what}, {kind}, {c}")
                              for what, q, extra in (("region of attraction", starts, {}),
                                                     ("parameter draws", q0, {"plant_params": draws}),
                                                     ("start", q0, {})))
            row[c] = {"roa_settled_share": float(np.mean(roa.settled)), "mc_settled_share": float(np.mean(mc.settled)),
                      "settled": bool(start.settled[0]), "u_rms": float(start.u_rms[0])}
        rows.append(row)
    return {"signals": [{"name": s.name, "resolution": s.resolution, "noise": s.noise} for s in sensors.signals],
            "delay": sensors.delay, "rows": rows}


def robustness_tests(synthesis: Synthesis, *, scheduler: str | None = None, quick: bool = False,
                     progress: bool = False, nmpc: tuple[str, ...] = ()) -> RobustnessResult:
    """The IBISMC beside LQR on four tests, each estimator, and the NMPC variants asked for.

    1. region of attraction: a grid of (p1(0), p2(0)), zero velocities, each cell's outcome;
    2. Monte Carlo: every model parameter but g drawn within +-20 %, from the model's start;
    3. controller rates from 1 kHz down to 50 Hz;
    4. measurement noise on the positions with velocities from a filtered backward
       difference (tau = 10 ms): the RMS of u over the second half of the run;
    5. each estimator on the model's sensor (ibismc_sym.analysis.robustness.estimator_variants):
       tests 1 and 2 and the run from the model's start, every run read through it.

    Parameters
    ----------
    synthesis : Synthesis
    scheduler : str, optional
        A dask.distributed scheduler for the IBISMC runs.
    quick : bool, optional
        Smaller grids.
    progress : bool, optional
        tqdm bars.
    nmpc : tuple of str, optional
        NMPC variants ("nmpc", "nmpc-rti") to run beside them, on `nmpc_subgrid` of the region of
        attraction, the first `NMPC_DRAWS` parameter draws and the noisy sensor, at the NMPC's
        own rate, in this process (not on the scheduler).

    Returns
    -------
    RobustnessResult
    """
    m = synthesis.model
    names = m.state_names
    engine = BatchEngine(synthesis)
    lqr = BatchEngine(synthesis, controller="lqr")
    scen = m.scenarios
    bands = settle_bands(synthesis, scen)
    scale2 = 180.0 / math.pi if p2_is_angle(m, names) else 1.0
    q0 = np.array(conditions.initial_state(synthesis), dtype=float)
    tests: dict[str, dict] = {}

    def both(runs, what: str):
        """The IBISMC and the LQR on the same runs, through the same engine and settling rule."""
        return (run_sweep(engine, runs, bands, scheduler, label=f"{what}, IBISMC"),
                run_sweep(lqr, lqr.own(runs), bands, scheduler, label=f"{what}, LQR"))

    # 1. region of attraction
    g1, g2, starts = roa_starts(synthesis, quick)
    ib, lq = both(engine.runs(q0=starts), "region of attraction")
    c_ib = classify(ib.outcome, ib.status, ib.settled)
    c_lq = classify(lq.outcome, lq.status, lq.settled)

    def largest_settling(cls, row_value):
        j = int(np.argmin(np.abs(g1 - row_value)))
        row = cls.reshape(len(g1), len(g2))[j]
        pos = [g2[k] for k in range(len(g2)) if g2[k] >= 0 and all(row[i] == 0 for i in range(len(g2))
                                                                  if 0 <= g2[i] <= g2[k])]
        neg = [g2[k] for k in range(len(g2)) if g2[k] <= 0 and all(row[i] == 0 for i in range(len(g2))
                                                                  if g2[k] <= g2[i] <= 0)]
        return (max(pos) * scale2 if pos else None, min(neg) * scale2 if neg else None)
    tests["region_of_attraction"] = {
        "grid": {names[0]: [float(g1[0]), float(g1[-1]), len(g1)], names[2]: [float(g2[0]), float(g2[-1]), len(g2)]},
        "ibismc": {c: int(np.sum(c_ib == i)) for i, c in enumerate(OUTCOME_CLASSES)},
        "lqr": {c: int(np.sum(c_lq == i)) for i, c in enumerate(OUTCOME_CLASSES)},
        "ibismc_settled_share": float(np.mean(c_ib == 0)), "lqr_settled_share": float(np.mean(c_lq == 0)),
        "largest_start_settling_at_model_p1": {"ibismc": largest_settling(c_ib, q0[0]),
                                               "lqr": largest_settling(c_lq, q0[0])},
    }
    # 2. Monte Carlo of parameter errors
    n_draws = 40 if quick else 200
    draws, rel = parameter_draws(engine, n_draws)
    ib, lq = both(engine.runs(q0=q0, plant_params=draws), "parameter draws")
    mc_ib, mc_lq = ib.settled, lq.settled
    tests["parameter_error"] = {"draws": n_draws, "relative": 0.2,
                                "parameters": [n for n, r in zip(engine.plant_param_names, rel) if r > 0],
                                "ibismc_settled_share": float(np.mean(ib.settled)),
                                "lqr_settled_share": float(np.mean(lq.settled))}
    # 3. controller rates
    rates = sorted({1000.0, 500.0, 250.0, 200.0, 125.0, 100.0, 50.0, 1.0 / m.simulation.controller_period},
                   reverse=True)
    ib, lq = both(engine.runs(q0=q0, period=1.0 / np.array(rates)), "rates")
    tests["rates"] = {"rates_hz": rates, "ibismc_settled": [bool(v) for v in ib.settled],
                      "lqr_settled": [bool(v) for v in lq.settled],
                      "ibismc_outcome": [ib.describe(i) for i in range(len(rates))]}
    # 4. noise through the sensor model and the estimator
    noise = noise_sensor(synthesis)
    std = engine.sensing.noise_for(noise)
    ib, lq = both(engine.runs(q0=q0, noise_std=std, seed=1, sensed=True), "noise")
    tests["noise"] = {"std": dict(zip(engine.sensing.names, std.tolist())),
                      "estimator": "; ".join(engine.sensing.design.notes),
                      "rms_after_s": float(0.5 * m.simulation.duration),
                      "ibismc": {"settled": bool(ib.settled[0]), "u_rms": float(ib.u_rms[0]),
                                 "u_tv": float(ib.u_tv[0])},
                      "lqr": {"settled": bool(lq.settled[0]), "u_rms": float(lq.u_rms[0]),
                              "u_tv": float(lq.u_tv[0])}}
    # 5. each estimator on the sensor the rig has
    tests["estimators"] = estimator_rows(synthesis, starts, draws, q0, bands, scheduler)
    if nmpc:
        tests["nmpc"] = _nmpc_tests(synthesis, nmpc, bands, starts, len(g1), len(g2), draws, q0, std,
                                    {"roa": (c_ib, c_lq), "draws": (mc_ib, mc_lq)}, progress)
    data = json_ready({"model": m.name, "bands": dict(zip(names, bands.tolist())),
                       "dwell_s": float(settle_dwell(m.simulation.duration)), "tests": tests})
    return RobustnessResult(data=data, names=tuple(names), grid=(g1, g2), classes={"IBISMC": c_ib, "LQR": c_lq},
                            scale2=scale2, rates=rates)


def _nmpc_tests(synthesis: Synthesis, variants, bands, starts, n1: int, n2: int, draws, q0, std, others: dict,
                progress: bool) -> dict:
    """The NMPC's share of the tests, with the IBISMC's and the LQR's on the same starts and draws."""
    sub = nmpc_subgrid(n1, n2)
    roa_ib, roa_lq = others["roa"]
    mc_ib, mc_lq = others["draws"]
    k = min(NMPC_DRAWS, len(draws))
    out = {"roa_starts": int(sub.sum()), "draws": k,
           "ibismc": {"roa_settled_share": float(np.mean(roa_ib[sub] == 0)), "draws_settled_share":
                      float(np.mean(mc_ib[:k]))},
           "lqr": {"roa_settled_share": float(np.mean(roa_lq[sub] == 0)), "draws_settled_share":
                   float(np.mean(mc_lq[:k]))}}
    for v in variants:
        eng = NmpcEngine(synthesis, NmpcOptions(variant=v))
        # one run a chunk: an NMPC run is long, and an interrupted sweep resumes from the last one finished
        roa, mc, nz = (run_sweep(eng, runs, bands, label=f"{what}, {v}", progress=progress, chunk_runs=1)
                       for what, runs in (("region of attraction", eng.runs(q0=starts[sub])),
                                          ("parameter draws", eng.runs(q0=q0, plant_params=draws[:k])),
                                          ("noise", eng.runs(q0=q0, noise_std=std, seed=1, sensed=True))))
        solves = [r.solves for r in (roa, mc, nz)]  # type: ignore[attr-defined]  # NmpcEngine's results
        total = {key: sum(x.summary()[key] for x in solves) for key in ("solves", "failed", "late")}
        times = np.concatenate([x.times for x in solves])
        out[v] = {"options": eng.options.describe(), "roa_settled_share": float(np.mean(roa.settled)),
                  "draws_settled_share": float(np.mean(mc.settled)),
                  "noise": {"settled": bool(nz.settled[0]), "u_rms": float(nz.u_rms[0])},
                  "solves": {**total, "median_s": float(np.median(times)), "max_s": float(np.max(times))}}
    return out
